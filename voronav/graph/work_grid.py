"""The coarser grid the RVG is computed on, and the way back to map cells.

A work cell covers ``factor`` x ``factor`` map cells. It is explored only if all of them are
and an obstacle if any is, so work free space is free in every map cell it covers (a node
or path cell mapped back is never an obstacle cell), and thin walls survive coarsening.
"""

from __future__ import annotations

import numpy as np


def coarsen(explored: np.ndarray, obstacle: np.ndarray, factor: int) -> tuple[np.ndarray, np.ndarray]:
    """Work-grid (explored, obstacle) of map masks (h, w) bool; shape (ceil(h/f), ceil(w/f)).
    Map cells past the edge count as unexplored."""
    if factor == 1:
        return explored, obstacle
    h, w = explored.shape
    hh, ww = -(-h // factor) * factor, -(-w // factor) * factor

    def blocks(mask: np.ndarray, reduce: np.ufunc) -> np.ndarray:
        if (hh, ww) != (h, w):
            mask = np.pad(mask, ((0, hh - h), (0, ww - w)))
        out = mask[::factor, ::factor].copy()
        for i in range(factor):  # f^2 strided views: much faster than reducing a 4D reshape
            for j in range(factor):
                if i or j:
                    reduce(out, mask[i::factor, j::factor], out=out)
        return out

    return blocks(explored, np.logical_and), blocks(obstacle, np.logical_or)


def map_cell(rc: np.ndarray, factor: int) -> np.ndarray:
    """Map cell (..., 2) int at the centre of work cells ``rc`` (..., 2)."""
    return np.asarray(rc) * factor + factor // 2


def map_path(path: np.ndarray, factor: int) -> np.ndarray:
    """An 8-connected work-cell path (N, 2) as an 8-connected map-cell path ((N-1)*f + 1, 2),
    through the centres of its work cells."""
    if factor == 1 or len(path) < 2:
        return map_cell(path, factor)
    step = np.diff(path, axis=0)  # entries in {-1, 0, 1}
    k = np.arange(factor)[None, :, None]
    inner = map_cell(path[:-1], factor)[:, None, :] + step[:, None, :] * k
    return np.concatenate([inner.reshape(-1, 2), map_cell(path[-1:], factor)])


def map_mask(mask: np.ndarray, factor: int, shape: tuple[int, int]) -> np.ndarray:
    """A work-grid mask blown up to map cells, cut to ``shape`` (h, w)."""
    if factor == 1:
        return mask
    return np.kron(mask, np.ones((factor, factor), dtype=bool))[: shape[0], : shape[1]]
