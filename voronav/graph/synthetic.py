"""Synthetic occupancy maps with known layouts, for tests, examples and the RVG benchmark.

An occupancy map is (H, W) int8: ``UNEXPLORED`` 0, ``FREE`` 1, ``OBSTACLE`` 2 (the format of
``voronav rvg``). Rectangles are ``(row0, col0, row1, col1)`` in cells, half-open.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage as ndi

UNEXPLORED, FREE, OBSTACLE = 0, 1, 2

Rect = tuple[int, int, int, int]


def masks(occupancy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(explored, obstacle) (H, W) bool masks of an occupancy map."""
    return occupancy != UNEXPLORED, occupancy == OBSTACLE


def _fill(mask: np.ndarray, rects) -> np.ndarray:
    for r0, c0, r1, c1 in rects:
        mask[max(r0, 0) : max(r1, 0), max(c0, 0) : max(c1, 0)] = True
    return mask


def paint_map(shape: tuple[int, int], free: list[Rect], *, obstacles: list[Rect] = (), unexplored: list[Rect] = (),
              wall_cells: int = 2) -> np.ndarray:
    """Occupancy map: the union of ``free`` rectangles, enclosed by walls ``wall_cells`` thick
    (the non-free cells that close to free space), with ``obstacles`` rectangles inside,
    and ``unexplored`` rectangles painted last (an opening in a wall there looks onto
    unexplored space). Everything else is unexplored."""
    free_mask = _fill(np.zeros(shape, dtype=bool), free)
    obstacle_mask = _fill(np.zeros(shape, dtype=bool), obstacles)
    walls = ndi.binary_dilation(free_mask, structure=np.ones((3, 3), bool), iterations=wall_cells) & ~free_mask
    occ = np.full(shape, UNEXPLORED, dtype=np.int8)
    occ[walls | obstacle_mask] = OBSTACLE
    occ[free_mask & ~obstacle_mask] = FREE
    occ[_fill(np.zeros(shape, dtype=bool), unexplored)] = UNEXPLORED
    return occ


def house_map(*, size_m: float = 10.0, cell_m: float = 0.05, map_m: float = 24.0, seed: int = 0,
              look_in_m: float = 1.5) -> tuple[np.ndarray, tuple[int, int]]:
    """A ``size_m`` square house of four rooms with doors and furniture, centred in a
    ``map_m`` square map, three rooms explored and the fourth seen only through its two
    doors (cells within ``look_in_m`` of a door); returns (occupancy (H, W) int8, agent cell).

    Furniture is placed at random (seeded); the agent stands in free space of room 0.
    """
    rng = np.random.default_rng(seed)

    def c(metres: float) -> int:  # metres to cells
        return int(round(metres / cell_m))

    n, house, wall = c(map_m), c(size_m), max(c(0.1), 1)
    o = (n - house) // 2  # the house's first cell
    split_col, split_left, split_right = c(size_m * 0.5), c(size_m * 0.45), c(size_m * 0.6)
    rooms = [  # interiors: top-left, bottom-left, top-right, bottom-right (the unexplored one)
        (wall, wall, split_left, split_col),
        (split_left + wall, wall, house - wall, split_col),
        (wall, split_col + wall, split_right, house - wall),
        (split_right + wall, split_col + wall, house - wall, house - wall),
    ]
    rooms = [(r0 + o, c0 + o, r1 + o, c1 + o) for r0, c0, r1, c1 in rooms]
    door = c(0.9)

    def door_rows(a: Rect, b: Rect) -> Rect:  # door in the vertical wall between a (left) and b (right)
        mid = rng.integers(max(a[0], b[0]) + door, min(a[2], b[2]) - 2 * door)
        return mid, a[3], mid + door, b[1]

    def door_cols(a: Rect, b: Rect) -> Rect:  # door in the horizontal wall between a (above) and b (below)
        mid = rng.integers(max(a[1], b[1]) + door, min(a[3], b[3]) - 2 * door)
        return a[2], mid, b[0], mid + door

    doors = [door_cols(rooms[0], rooms[1]), door_rows(rooms[0], rooms[2]), door_rows(rooms[1], rooms[3]),
             door_cols(rooms[2], rooms[3])]
    furniture = []
    margin = c(0.6)
    for r0, c0, r1, c1 in rooms:
        for _ in range(2):
            h, w = c(rng.uniform(0.4, 1.4)), c(rng.uniform(0.4, 1.4))
            fr = int(rng.integers(r0 + margin, max(r1 - margin - h, r0 + margin + 1)))
            fc = int(rng.integers(c0 + margin, max(c1 - margin - w, c0 + margin + 1)))
            furniture.append((fr, fc, fr + h, fc + w))
    occ = paint_map((n, n), rooms + doors, obstacles=furniture, wall_cells=wall)

    # Hide the last room except what is seen through its doors.
    last = rooms[3]
    hidden = _fill(np.zeros((n, n), dtype=bool), [(last[0] - wall, last[1] - wall, last[2] + wall, last[3] + wall)])
    seen_walls = ndi.binary_dilation(_fill(np.zeros((n, n), dtype=bool), rooms[:3] + doors[:2]),
                                     structure=np.ones((3, 3), bool), iterations=wall)
    rr, cc = np.ogrid[:n, :n]
    seen = np.zeros((n, n), dtype=bool)
    for d in doors[2:]:
        seen |= (rr - (d[0] + d[2]) / 2) ** 2 + (cc - (d[1] + d[3]) / 2) ** 2 <= c(look_in_m) ** 2
    occ[hidden & ~seen & ~seen_walls] = UNEXPLORED

    free_cells = np.argwhere(occ[rooms[0][0] : rooms[0][2], rooms[0][1] : rooms[0][3]] == FREE)
    agent = free_cells[len(free_cells) // 2] + np.array(rooms[0][:2])
    return occ, (int(agent[0]), int(agent[1]))
