"""Frontiers (Yamauchi 1997): explored, unoccupied cells on the border of unexplored space.

As in L3MVN, the frontier is the boundary of the explored area minus the dilated
obstacles, split into 8-connected clusters, and clusters smaller than a few cells are
dropped as noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage


@dataclass(frozen=True)
class FrontierCluster:
    """One frontier cluster: ``cells`` (N, 2) int (row, col) map cells and its ``centre``
    (the member cell closest to the cluster's mean)."""

    cells: np.ndarray
    centre: tuple[int, int]


def frontier_mask(explored: np.ndarray, obstacle: np.ndarray, obstacle_margin_cells: int) -> np.ndarray:
    """(H, W) bool frontier cells: explored, not within ``obstacle_margin_cells`` of an obstacle,
    and 4-adjacent to an unexplored cell."""
    unexplored_nearby = ndimage.binary_dilation(~explored, structure=ndimage.generate_binary_structure(2, 1))
    near_obstacle = ndimage.binary_dilation(obstacle, iterations=max(int(obstacle_margin_cells), 0)) if obstacle_margin_cells > 0 else obstacle
    return explored & unexplored_nearby & ~near_obstacle


def frontier_clusters(frontier: np.ndarray, min_cells: int = 4) -> list[FrontierCluster]:
    """8-connected clusters of a frontier mask with at least ``min_cells`` cells, in label order."""
    labels, n = ndimage.label(frontier, structure=np.ones((3, 3), bool))
    if n == 0:
        return []
    rows, cols = np.nonzero(labels)
    ids = labels[rows, cols]
    order = np.argsort(ids, kind="stable")
    rows, cols, ids = rows[order], cols[order], ids[order]
    starts = np.searchsorted(ids, np.arange(1, n + 1))
    ends = np.append(starts[1:], ids.size)
    clusters = []
    for s, e in zip(starts, ends):
        if e - s < min_cells:
            continue
        cells = np.stack([rows[s:e], cols[s:e]], axis=1)
        mean = cells.mean(axis=0)
        centre = cells[np.argmin(((cells - mean) ** 2).sum(axis=1))]
        clusters.append(FrontierCluster(cells, (int(centre[0]), int(centre[1]))))
    return clusters
