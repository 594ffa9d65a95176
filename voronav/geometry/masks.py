"""Small grid-mask helpers shared by the map, the graph and the planners (all in cells).

One definition each of the disk around a cell (as offsets, as cells inside a box, as a
mask) and of the 8-neighbourhood structure, so every stage measures "within r of a cell"
the same way: a cell is inside when its centre lies within ``radius_cells`` of the
centre cell's centre.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage

EIGHT = np.ones((3, 3), dtype=bool)  # 8-connectivity structure for scipy.ndimage.label / dilation

Box = tuple[int, int, int, int]  # (r0, r1, c0, c1), half-open, cells


@functools.lru_cache(maxsize=64)  # a few radii, asked for every step (footprints, inflation)
def disk_offsets(radius_cells: float) -> np.ndarray:
    """(n, 2) int (drow, dcol) offsets of the cells whose centres lie within ``radius_cells``
    (read-only: shared between callers)."""
    r = int(math.floor(radius_cells))
    dr, dc = np.mgrid[-r : r + 1, -r : r + 1]
    inside = dr**2 + dc**2 <= radius_cells**2
    out = np.stack([dr[inside], dc[inside]], axis=1)
    out.flags.writeable = False
    return out


def disk_cells(cell: tuple[int, int], radius_cells: float, box: Box) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of the cells within ``radius_cells`` of ``cell`` that lie inside ``box``."""
    off = disk_offsets(radius_cells)
    rows, cols = off[:, 0] + cell[0], off[:, 1] + cell[1]
    ok = (rows >= box[0]) & (rows < box[1]) & (cols >= box[2]) & (cols < box[3])
    return rows[ok], cols[ok]


def disk_mask(shape: tuple[int, int], cell: tuple[int, int], radius_cells: float) -> np.ndarray:
    """(H, W) bool mask of the cells within ``radius_cells`` of ``cell`` (clipped to the map)."""
    mask = np.zeros(shape, bool)
    mask[disk_cells(cell, radius_cells, (0, shape[0], 0, shape[1]))] = True
    return mask


def dilate8(mask: np.ndarray) -> np.ndarray:
    """(h, w) bool: ``mask`` grown by one cell into its 8-neighbourhood (what
    ``ndimage.binary_dilation(mask, EIGHT)`` gives, nothing outside the array), by shifted
    ORs: a tenth of binary_dilation's time on the RVG's work grids."""
    mask = np.asarray(mask, dtype=bool)
    rows = mask.copy()
    rows[1:] |= mask[:-1]
    rows[:-1] |= mask[1:]
    out = rows.copy()
    out[:, 1:] |= rows[:, :-1]
    out[:, :-1] |= rows[:, 1:]
    return out


def point_mask(shape: tuple[int, int], cell: tuple[int, int]) -> np.ndarray:
    """(H, W) bool mask of one cell."""
    mask = np.zeros(shape, bool)
    mask[cell] = True
    return mask


def collision_patch(row: float, col: float, yaw: float, radius_cells: float, depth_cells: float,
                    width_cells: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) int cells of the patch a blocked forward step marks: ``depth_cells`` deep
    from the rim of an agent of ``radius_cells`` at continuous (row, col) facing ``yaw``
    (radians, 0 = +row, growing towards +col), ``width_cells`` wide. May lie off the map."""
    step = 0.5  # sample at half cells so the patch has no holes
    ahead = np.arange(radius_cells, radius_cells + depth_cells + 1e-9, step)
    across = np.arange(-width_cells / 2, width_cells / 2 + 1e-9, step)
    a, b = np.meshgrid(ahead, across)
    # forward is (cos, sin) and right is (-sin, cos) in (row, col)
    rows = np.floor(row + a * math.cos(yaw) - b * math.sin(yaw)).astype(int).ravel()
    cols = np.floor(col + a * math.sin(yaw) + b * math.cos(yaw)).astype(int).ravel()
    return rows, cols


def inflate(mask: np.ndarray, radius_cells: float) -> np.ndarray:
    """(h, w) bool: ``mask`` grown to every cell whose centre lies within ``radius_cells`` of a
    True cell's centre (the set an agent of that radius cannot centre on).

    The disk is a stack of rows, one per row offset, each a run of columns: so the dilation
    is a running maximum along the rows for each run width, OR-ed in at each row offset.
    Five times faster than thresholding a distance transform (which it replaced, with the
    same cells: tests/geometry/test_masks.py), and this is on every RVG extraction."""
    mask = np.asarray(mask, dtype=bool)
    if radius_cells <= 0 or not mask.any() or mask.all():
        return mask.copy()
    off = disk_offsets(radius_cells)
    h = mask.shape[0]
    out = np.zeros_like(mask)
    runs: dict[int, np.ndarray] = {}  # half-width -> mask dilated along its rows by that much
    for dr in np.unique(off[:, 0]):
        half = int(off[off[:, 0] == dr, 1].max())
        if half not in runs:
            runs[half] = ndimage.maximum_filter1d(mask.view(np.uint8), 2 * half + 1, axis=1, mode="constant").view(bool)
        run, dr = runs[half], int(dr)
        if abs(dr) >= h:
            continue
        if dr >= 0:
            out[: h - dr] |= run[dr:]
        else:
            out[-dr:] |= run[: h + dr]
    return out


def _changed_box(a: np.ndarray, b: np.ndarray) -> Box | None:
    """Bounding box (r0, r1, c0, c1) of the cells where masks ``a`` and ``b`` (h, w) differ; None if nowhere."""
    diff = a != b
    rows = np.flatnonzero(diff.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(diff[rows[0] : rows[-1] + 1].any(axis=0))
    return int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1


def _union(a: Box | None, b: Box | None) -> Box | None:
    if a is None or b is None:
        return a or b
    return min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])


@dataclass
class InflatedMask:
    """:func:`inflate` of a mask that changes a little between calls (a map's obstacles,
    step after step): the dilation is redone only around the cells that changed since the
    last call, with the same cells as a whole :func:`inflate` (tests/geometry/test_masks.py).

    ``mask`` and ``inflated``: the last mask (h, w) bool and its dilation by ``radius_cells``;
    ``box``: a box (r0, r1, c0, c1) holding every True cell of ``mask`` (None: none)."""

    radius_cells: float
    mask: np.ndarray | None = field(default=None, repr=False)
    inflated: np.ndarray | None = field(default=None, repr=False)
    box: Box | None = None

    def update(self, mask: np.ndarray) -> np.ndarray:
        """The dilation (h, w) bool of ``mask`` (h, w) bool; read-only, valid until the next call."""
        mask = np.asarray(mask, dtype=bool)
        if self.mask is None or self.mask.shape != mask.shape:
            self.mask, self.inflated = mask.copy(), inflate(mask, self.radius_cells)
            self.box = _changed_box(mask, np.zeros_like(mask))
        elif (changed := _changed_box(mask, self.mask)) is not None:
            # Only cells within the radius of a changed cell can change, and their dilation
            # reads the mask within the radius of them: two radii around the change.
            h, w = mask.shape
            r = int(math.floor(self.radius_cells)) if self.radius_cells > 0 else 0
            r0, r1, c0, c1 = changed
            inner = (max(r0 - r, 0), min(r1 + r, h), max(c0 - r, 0), min(c1 + r, w))
            outer = (max(r0 - 2 * r, 0), min(r1 + 2 * r, h), max(c0 - 2 * r, 0), min(c1 + 2 * r, w))
            grown = inflate(mask[outer[0] : outer[1], outer[2] : outer[3]], self.radius_cells)
            self.inflated.flags.writeable = True
            self.inflated[inner[0] : inner[1], inner[2] : inner[3]] = grown[
                inner[0] - outer[0] : inner[1] - outer[0], inner[2] - outer[2] : inner[3] - outer[2]]
            self.mask[r0:r1, c0:c1] = mask[r0:r1, c0:c1]
            self.box = _union(self.box, changed)
        self.inflated.flags.writeable = False
        return self.inflated
