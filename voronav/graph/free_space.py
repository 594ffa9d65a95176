"""Free space of an occupancy map, cleaned as in appendix A.1, and the crop it is worked on.

Free space = explored minus obstacles. It is cleaned in four steps: small holes (unexplored
or obstacle specks enclosed by free space) are filled; the component the agent stands in is
kept; its boundary is smoothed by a morphological opening, which also cuts slivers and
passages narrower than the disk; and the component of the agent is kept again. Specks
(components smaller than ``min_component_m2``) are dropped, even one under the agent: an
agent outside the remaining free space is moved to the nearest free cell within
``agent_snap_m``, and without one there is no free space.

The frontier is the set of unexplored, non-obstacle cells bordering the agent's
(unsmoothed) free region, so a free-space edge against an obstacle is a wall and an edge
against unexplored space is a frontier; small unexplored pockets and frontier fragments
are not frontier (see ``_frontier``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage as ndi
from skimage.morphology import disk, remove_small_holes

from voronav.geometry.masks import EIGHT, dilate8
from voronav.graph.config import RVGConfig


@dataclass(frozen=True)
class Crop:
    """Window ``[row0, row0 + rows) x [col0, col0 + cols)`` of a full map, in cells."""

    row0: int
    col0: int
    rows: int
    cols: int

    @property
    def slices(self) -> tuple[slice, slice]:
        return slice(self.row0, self.row0 + self.rows), slice(self.col0, self.col0 + self.cols)

    @property
    def origin(self) -> np.ndarray:
        """(2,) int: the full-map cell of the crop's cell (0, 0)."""
        return np.array([self.row0, self.col0])


def explored_crop(explored: np.ndarray, agent_rc: tuple[int, int], margin_cells: int) -> Crop | None:
    """Bounding box of the explored cells and the agent's cell, grown by ``margin_cells`` and
    clipped to the map; None when nothing is explored.

    explored: (H, W) bool. agent_rc: (row, col) cell, may lie outside the map (then ignored).
    """
    rows = np.flatnonzero(explored.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(explored[rows[0] : rows[-1] + 1].any(axis=0))  # only the rows with explored cells
    r_lo, r_hi, c_lo, c_hi = rows[0], rows[-1], cols[0], cols[-1]
    h, w = explored.shape
    ar, ac = agent_rc
    if 0 <= ar < h and 0 <= ac < w:
        r_lo, r_hi, c_lo, c_hi = min(r_lo, ar), max(r_hi, ar), min(c_lo, ac), max(c_hi, ac)
    r0, c0 = max(int(r_lo) - margin_cells, 0), max(int(c_lo) - margin_cells, 0)
    r1, c1 = min(int(r_hi) + margin_cells + 1, h), min(int(c_hi) + margin_cells + 1, w)
    return Crop(r0, c0, r1 - r0, c1 - c0)


@dataclass(frozen=True, eq=False)  # holds arrays: compared by identity
class FreeSpace:
    """Cleaned free space around the agent, all arrays in the coordinates of the arrays given.

    free: (h, w) bool, the smoothed component the agent stands in (all False when none).
    frontier: (h, w) bool, unexplored non-obstacle cells bordering the agent's free region,
        pockets smaller than ``min_unexplored_m2`` and fragments shorter than
        ``min_frontier_m`` dropped.
    agent_rc: the agent's cell, moved onto ``free`` when it stood outside; None when no
        free component lies within ``agent_snap_m``.
    wide: (h, w) bool, the part of ``frontier`` in wide openings (the first rule of
        ``_frontier``), without the fragments kept only as passages.
    """

    free: np.ndarray
    frontier: np.ndarray
    agent_rc: tuple[int, int] | None
    wide: np.ndarray


def _snap(labels: np.ndarray, candidate: np.ndarray, rc: tuple[int, int], radius_cells: float) -> tuple[int, int] | None:
    """Nearest cell to ``rc`` within ``radius_cells`` whose label in ``labels`` (h, w) int is a
    ``candidate`` ((n_labels,) bool); ties go to the first in raster order. ``rc`` may lie
    outside the array. Only the cells within reach are looked at."""
    h, w = labels.shape
    r, c = rc
    if 0 <= r < h and 0 <= c < w and candidate[labels[r, c]]:
        return int(r), int(c)
    reach = int(np.ceil(radius_cells))
    r0, c0 = max(r - reach, 0), max(c - reach, 0)
    window = candidate[labels[r0 : max(r + reach + 1, 0), c0 : max(c + reach + 1, 0)]]
    cells = np.argwhere(window)
    if cells.size == 0:
        return None
    d2 = (cells[:, 0] + r0 - r) ** 2 + (cells[:, 1] + c0 - c) ** 2
    best = int(np.argmin(d2))
    if d2[best] > radius_cells**2:
        return None
    return int(cells[best, 0] + r0), int(cells[best, 1] + c0)


def _sizes(labels: np.ndarray) -> np.ndarray:
    """Cells per label of a label image; the background (label 0) counts 0."""
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return sizes


def _component_at(mask: np.ndarray, rc: tuple[int, int], radius_cells: float, min_cells: int):
    """The 4-connected component of ``mask`` of at least ``min_cells`` cells that holds ``rc``
    or lies nearest to it within ``radius_cells``, and the cell chosen; (None, None) if none."""
    labels, n = ndi.label(mask)
    if n == 0:
        return None, None
    cell = _snap(labels, _sizes(labels) >= max(min_cells, 1), rc, radius_cells)
    if cell is None:
        return None, None
    return labels == labels[cell], cell


def free_space(explored: np.ndarray, obstacle: np.ndarray, agent_rc: tuple[int, int], config: RVGConfig) -> FreeSpace:
    """Cleaned free space of the agent (appendix A.1). Arrays (h, w) bool; ``agent_rc`` in their cells."""
    raw = explored & ~obstacle
    hole_cells = config.area_cells(config.hole_area_m2)
    if hole_cells > 0:
        raw = remove_small_holes(raw, max_size=hole_cells)
    snap = config.cells(config.agent_snap_m)
    min_cells = config.area_cells(config.min_component_m2)
    empty = FreeSpace(np.zeros_like(raw), np.zeros_like(raw), None, np.zeros_like(raw))
    region, cell = _component_at(raw, agent_rc, snap, min_cells)
    if region is None:
        return empty
    radius = int(round(config.cells(config.smooth_radius_m)))
    free = region  # without smoothing, keeping the agent's component again would give region and cell back
    if radius >= 1:
        smooth = ndi.binary_opening(region, structure=disk(radius).astype(bool))
        free, cell = _component_at(smooth, agent_rc, snap, min_cells)
        if free is None:
            return empty
    frontier, wide = _frontier(region, explored, obstacle, config)
    return FreeSpace(free, frontier, cell, wide)


def _large_parts(mask: np.ndarray, min_cells: int, border_is_large: bool = False) -> np.ndarray:
    """Cells of the 8-connected components of ``mask`` with at least ``min_cells`` cells (or,
    with ``border_is_large``, touching the array's border: they go on outside it)."""
    if min_cells <= 1 or not mask.any():
        return mask
    labels, _ = ndi.label(mask, structure=EIGHT)
    sizes = _sizes(labels)
    if border_is_large:
        edge = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
        sizes[edge[edge > 0]] = min_cells
    large = sizes >= min_cells
    if large[1:].all():  # the usual case: nothing to drop
        return mask
    return np.take(large, labels)


def _frontier(region: np.ndarray, explored: np.ndarray, obstacle: np.ndarray,
              config: RVGConfig) -> tuple[np.ndarray, np.ndarray]:
    """Unexplored cells bordering ``region`` (free space eroded by the robot radius), in
    fragments that are either wide openings of at least ``min_frontier_m`` onto unexplored
    areas of at least ``min_unexplored_m2`` (pockets under furniture or between obstacle
    specks do not count), or passages: openings the robot can drive through (at least
    ``passage_width_m``) onto unexplored space of at least ``passage_unexplored_m2``, the
    size of a room or a hallway, whatever the clutter thresholds are. Areas reaching the
    crop's border count as large (they go on outside it); widths are :func:`opening_widths`.
    Returns the frontier and its part kept by the first rule (wide openings)."""
    open_space = ~explored & ~obstacle & ~region
    border = dilate8(region) & open_space
    rules = ((config.min_frontier_m, config.area_cells(config.min_unexplored_m2)),
             (config.passage_width_m, config.area_cells(config.passage_unexplored_m2)))
    # the border cells on unexplored areas of each size the rules ask for (one labelling per size)
    on_area = {cells: border & _large_parts(open_space, cells, border_is_large=True) for cells in {c for _, c in rules}}
    candidates = on_area[min(on_area)]
    if not candidates.any():
        return candidates, candidates
    labels, n = ndi.label(candidates, structure=EIGHT)
    widths = opening_widths(labels, n, config.cell_m, config.agent_radius_m)
    kept = []
    for min_width, min_cells in rules:
        on_large = np.zeros(n + 1, dtype=bool)
        on_large[np.unique(labels[on_area[min_cells]])] = True
        keep = np.zeros(n + 1, dtype=bool)
        keep[1:] = on_large[1:] & (widths >= min_width - 1e-9)
        kept.append(keep)
    return (kept[0] | kept[1])[labels], kept[0][labels]


def opening_widths(labels: np.ndarray, n: int, cell_m: float, agent_radius_m: float) -> np.ndarray:
    """(n,) metres: the width of the opening each frontier fragment (labels 1..n of an
    8-connected label image, cells of ``cell_m``) spans in the free space before its erosion by
    ``agent_radius_m``: the fragment's span plus the radius taken from each side. Beyond a
    doorway or a corridor's end the grown walls cut the fragment's corners, so it spans the
    eroded opening. A span is the distance between the centres of the bounding box's corner
    cells plus one cell: the cell count of a straight fragment, at least the width of a bent one."""
    spans = np.zeros(n)
    for i, box in enumerate(ndi.find_objects(labels, max_label=n)):
        if box is not None:
            spans[i] = math.hypot(box[0].stop - box[0].start - 1, box[1].stop - box[1].start - 1) + 1
    return spans * cell_m + 2 * agent_radius_m
