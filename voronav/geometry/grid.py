"""Regular grid over the floor plane: world (x, z) metres <-> (row, col) cells."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GridFrame:
    """Axis-aligned grid: row i covers z in [z0 + i*cell, z0 + (i+1)*cell), col j covers x
    likewise from x0. Rows grow with z, so pictures use ``origin="lower"`` to show +z up."""

    x0: float  # world x of the grid's left edge, metres
    z0: float  # world z of the grid's bottom edge, metres
    cell_m: float  # cell size, metres
    rows: int
    cols: int

    @property
    def shape(self) -> tuple[int, int]:
        return self.rows, self.cols

    def to_cell(self, x, z):
        """Cell indices (row, col) containing world points; arrays in, int arrays out (may be outside)."""
        col = np.floor((np.asarray(x) - self.x0) / self.cell_m).astype(int)
        row = np.floor((np.asarray(z) - self.z0) / self.cell_m).astype(int)
        return row, col

    def to_world(self, row, col):
        """World (x, z) of cell centres."""
        x = self.x0 + (np.asarray(col) + 0.5) * self.cell_m
        z = self.z0 + (np.asarray(row) + 0.5) * self.cell_m
        return x, z

    def contains(self, row, col):
        """Boolean mask: which cells lie inside the grid."""
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < self.rows) & (col >= 0) & (col < self.cols)

    @staticmethod
    def covering(xmin: float, zmin: float, xmax: float, zmax: float, cell_m: float, margin_m: float = 0.0) -> "GridFrame":
        """Smallest grid of ``cell_m`` cells covering the box, grown by ``margin_m`` on each side."""
        x0, z0 = xmin - margin_m, zmin - margin_m
        cols = int(np.ceil((xmax + margin_m - x0) / cell_m))
        rows = int(np.ceil((zmax + margin_m - z0) / cell_m))
        return GridFrame(x0, z0, cell_m, max(rows, 1), max(cols, 1))
