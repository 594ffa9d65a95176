"""Objects along an exploratory path (paper 3.3, "Path Description"): which mapped objects
lie within a distance of the path, and where their centres are. This is the input of the
path-description prompt: ``(o_j, l_j)`` pairs in the order the path meets them.

An object is a connected region (8-connected) of one category map; it is along the path
when one of its cells lies within ``radius_m`` of a path cell. Its location is the centre
of the whole region (not only of the part near the path).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import ndimage as ndi

from voronav.geometry.grid import GridFrame
from voronav.geometry.masks import EIGHT


@dataclass(frozen=True)
class PathObject:
    """An object along a path.

    category: its name; channel: index in the category maps. row, col: centre of its region
    in map cells (fractional). x, z: the same in world metres, None without a GridFrame.
    distance_m: from the path to the object's nearest cell. path_index: index of the path
    cell nearest to the object (the order along the path). area_m2: area of the region.
    """

    category: str
    channel: int
    row: float
    col: float
    x: float | None
    z: float | None
    distance_m: float
    path_index: int
    area_m2: float


def _check(path: np.ndarray, category_maps: np.ndarray, names: Sequence[str]) -> np.ndarray:
    path = np.asarray(path)
    if path.ndim != 2 or path.shape[1] != 2:
        raise ValueError(f"objects_along_path: path must be (N, 2) cells, got shape {path.shape}")
    if category_maps.ndim != 3:
        raise ValueError(f"objects_along_path: category_maps must be (K, H, W), got shape {category_maps.shape}")
    if len(names) != category_maps.shape[0]:
        raise ValueError(f"objects_along_path: {len(names)} names for {category_maps.shape[0]} category maps")
    return path.astype(np.int64, copy=False)


def objects_along_path(path: np.ndarray, category_maps: np.ndarray, names: Sequence[str], *, radius_m: float,
                       cell_m: float, frame: GridFrame | None = None,
                       min_area_m2: float = 0.0) -> tuple[PathObject, ...]:
    """Objects within ``radius_m`` of ``path``, ordered along the path (then by channel).

    path: (N, 2) int map cells (rows, cols), e.g. ``ExploratoryPath.path``. category_maps:
    (K, H, W) bool, one map per category, named by ``names`` (K). cell_m: metres per cell.
    frame: GridFrame of the map, for world locations. Regions smaller than ``min_area_m2``
    are ignored. Path cells outside the map are ignored.
    """
    path = _check(path, category_maps, names)
    _, h, w = category_maps.shape
    inside = (path[:, 0] >= 0) & (path[:, 0] < h) & (path[:, 1] >= 0) & (path[:, 1] < w)
    order = np.flatnonzero(inside)
    if order.size == 0:
        return ()
    reach = int(np.ceil(radius_m / cell_m))
    r0, c0 = np.maximum(path[order].min(axis=0) - reach, 0)
    r1, c1 = np.minimum(path[order].max(axis=0) + reach + 1, (h, w))
    # Distance from every window cell to the path, and which path cell is nearest.
    index = np.full((r1 - r0, c1 - c0), -1, dtype=np.int64)
    index[path[order[::-1], 0] - r0, path[order[::-1], 1] - c0] = order[::-1]  # first visit wins
    dist, (nr, nc) = ndi.distance_transform_edt(index < 0, return_indices=True)
    near = dist <= radius_m / cell_m
    min_cells = max(int(np.ceil(min_area_m2 / cell_m**2)), 1)

    found = []
    for k in range(category_maps.shape[0]):
        hits = near & category_maps[k, r0:r1, c0:c1]
        if not hits.any():
            continue
        # Label the category where it has cells at all, so an object reaching out of the window stays whole.
        channel = category_maps[k]
        rows, cols = np.flatnonzero(channel.any(axis=1)), np.flatnonzero(channel.any(axis=0))
        br, bc = rows[0], cols[0]
        labels, _ = ndi.label(channel[br : rows[-1] + 1, bc : cols[-1] + 1], structure=EIGHT)
        hit_r, hit_c = np.nonzero(hits)
        hit_labels = labels[hit_r + r0 - br, hit_c + c0 - bc]
        for lab in np.unique(hit_labels):
            cells = np.argwhere(labels == lab)
            if len(cells) < min_cells:
                continue
            mine = hit_labels == lab
            best = np.argmin(dist[hit_r[mine], hit_c[mine]])
            nearest = hit_r[mine][best], hit_c[mine][best]  # the object's cell nearest to the path
            row, col = cells.mean(axis=0) + (br, bc)
            x, z = (float(v) for v in frame.to_world(row, col)) if frame is not None else (None, None)
            found.append(PathObject(
                category=names[k], channel=k, row=float(row), col=float(col), x=x, z=z,
                distance_m=float(dist[nearest] * cell_m),
                path_index=int(index[nr[nearest], nc[nearest]]),
                area_m2=float(len(cells) * cell_m**2),
            ))
    found.sort(key=lambda o: (o.path_index, o.channel))
    return tuple(found)
