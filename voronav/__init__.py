"""voronav: zero-shot object navigation with Reduced Voronoi Graphs."""

__version__ = "0.1.0"
