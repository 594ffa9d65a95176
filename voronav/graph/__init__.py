"""Free space -> GVD skeleton -> Reduced Voronoi Graph, node roles and exploratory paths (paper 3.3, appendix A.1)."""

