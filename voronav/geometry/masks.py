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


def read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a`` (the caller's own array stays writable)."""
    a = a.view()
    a.flags.writeable = False
    return a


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


def bounding_box(mask: np.ndarray) -> Box | None:
    """Half-open box (r0, r1, c0, c1) of the True cells of an (h, w) bool mask; None if none."""
    mask = np.asarray(mask)
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask[rows[0] : rows[-1] + 1].any(axis=0))
    return int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1


def box_union(a: Box | None, b: Box | None) -> Box | None:
    """The smallest box holding boxes ``a`` and ``b`` (None: no box)."""
    if a is None or b is None:
        return a or b
    return min(a[0], b[0]), max(a[1], b[1]), min(a[2], b[2]), max(a[3], b[3])


def grow_box(box: Box, n: int, shape: tuple[int, int]) -> Box:
    """``box`` grown by ``n`` cells on every side, clipped to an array of ``shape``."""
    return max(box[0] - n, 0), min(box[1] + n, shape[0]), max(box[2] - n, 0), min(box[3] + n, shape[1])


def shift_box(box: Box, dr: int, dc: int) -> Box:
    """``box`` moved by (dr, dc) cells: from a window's coordinates to its array's, for one."""
    return box[0] + dr, box[1] + dr, box[2] + dc, box[3] + dc


def box_slices(box: Box) -> tuple[slice, slice]:
    return slice(box[0], box[1]), slice(box[2], box[3])


@dataclass
class InflatedMask:
    """:func:`inflate` of a mask that changes a little between calls (a map's obstacles,
    step after step): the dilation is redone only around the cells that changed since the
    last call, with the same cells as a whole :func:`inflate` (tests/geometry/test_masks.py).

    ``mask`` and ``inflated``: the last mask (h, w) bool and its dilation by ``radius_cells``;
    ``box``: the bounding box (r0, r1, c0, c1) of the True cells of ``mask`` (None: none).
    One instance can follow one map after another (a new episode's map is one large change)."""

    radius_cells: float
    mask: np.ndarray | None = field(default=None, repr=False)
    inflated: np.ndarray | None = field(default=None, repr=False)
    box: Box | None = None

    def update(self, mask: np.ndarray) -> np.ndarray:
        """The dilation (h, w) bool of ``mask`` (h, w) bool; read-only, valid until the next call."""
        mask = np.asarray(mask, dtype=bool)
        if self.mask is None or self.mask.shape != mask.shape:
            self.mask, self.inflated = mask.copy(), inflate(mask, self.radius_cells)
            self.box = bounding_box(mask)
        elif (changed := bounding_box(mask != self.mask)) is not None:
            # Only cells within the radius of a changed cell can change, and their dilation
            # reads the mask within the radius of them: two radii around the change.
            r = int(math.floor(self.radius_cells)) if self.radius_cells > 0 else 0
            inner, outer = grow_box(changed, r, mask.shape), grow_box(changed, 2 * r, mask.shape)
            grown = inflate(mask[box_slices(outer)], self.radius_cells)
            self.inflated.flags.writeable = True
            self.inflated[box_slices(inner)] = grown[box_slices(shift_box(inner, -outer[0], -outer[2]))]
            self.mask[box_slices(changed)] = mask[box_slices(changed)]
            # True cells lie only in the old box and the change: look for the new box there.
            around = box_union(self.box, changed)
            inside = bounding_box(self.mask[box_slices(around)])
            self.box = None if inside is None else shift_box(inside, around[0], around[2])
        self.inflated.flags.writeable = False
        return self.inflated
