"""Distances from skeleton cells to the free-space boundary: walls and frontier.

Only the few graph nodes need them, so instead of a full distance transform the boundary
cells are put in k-d trees and queried per node.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage as ndi
from scipy.spatial import cKDTree

from voronav.geometry.masks import dilate8


@dataclass(frozen=True, eq=False)  # holds arrays: compared by identity
class Surroundings:
    """Boundary cells of a free-space mask and of its frontier, as k-d trees (None when empty)."""

    boundary: cKDTree | None  # non-free cells 8-adjacent to free space
    frontier: cKDTree | None  # frontier cells (unexplored, bordering free space)
    wide: cKDTree | None = None  # the frontier cells in wide openings (not only passages)

    @staticmethod
    def build(free: np.ndarray, frontier: np.ndarray, wide: np.ndarray | None = None) -> Surroundings:
        """From free space, frontier and wide-opening frontier masks (h, w) bool."""
        def tree(mask: np.ndarray) -> cKDTree | None:
            cells = np.argwhere(mask)
            return cKDTree(cells) if len(cells) else None

        frontier_tree = tree(frontier)
        same = wide is None or np.array_equal(wide, frontier)  # no passage-only frontier: one tree serves both
        return Surroundings(tree(dilate8(free) & ~free), frontier_tree, frontier_tree if same else tree(wide))

    def clearance(self, rc: np.ndarray) -> np.ndarray:
        """(n,) distance in cells from cells ``rc`` (n, 2) to the nearest non-free cell (inf if none)."""
        if self.boundary is None:
            return np.full(len(rc), np.inf)
        return self.boundary.query(rc)[0]

    def frontier_distance(self, rc: np.ndarray, wide: bool = False) -> np.ndarray:
        """(n,) distance in cells from cells ``rc`` (n, 2) to the nearest frontier cell (of a wide
        opening with ``wide``); inf if none."""
        tree = self.wide if wide else self.frontier
        if tree is None:
            return np.full(len(rc), np.inf)
        return tree.query(rc)[0]
