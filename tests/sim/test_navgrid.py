"""Navigable grid against hand-built houses with known answers: corridors, an L-shaped room,
two rooms joined by a door, boxes on the floor."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from voronav.sim.house import Hole, House, HouseObject, Room, Wall
from voronav.sim.navgrid import (
    NavGridConfig,
    build_navgrid,
    geodesic_distance,
    geodesic_distance_field,
    solid_wall_spans,
    try_move,
)

CFG = NavGridConfig()
R, CELL = CFG.agent_radius_m, CFG.cell_m


# ----------------------------------------------------------------------------- house builders
# (also used by test_episodes.py)


def polygon_room(rid: str, corners) -> Room:
    return Room(rid, "LivingRoom", np.asarray(corners, dtype=float))


def rect_room(rid: str, x0: float, z0: float, x1: float, z1: float) -> Room:
    return polygon_room(rid, [[x0, z0], [x1, z0], [x1, z1], [x0, z1]])


def walls_around(room: Room, holes: dict[int, list[Hole]] | None = None) -> list[Wall]:
    """One wall per polygon edge (edge i from corner i to i+1), with ``holes[i]`` cut in edge i."""
    holes = holes or {}
    corners = np.asarray(room.polygon, dtype=float)
    return [
        Wall(f"{room.id}-w{i}", room.id, p0, p1, 2.5, list(holes.get(i, [])))
        for i, (p0, p1) in enumerate(zip(corners, np.roll(corners, -1, axis=0)))
    ]


def box(oid: str, otype: str, x: float, z: float, sx: float, sz: float, sy: float = 0.5, yaw_deg: float = 0.0,
        bottom: float = 0.0) -> HouseObject:
    """A box of footprint sx x sz (metres) centred at (x, z), from ``bottom`` up ``sy`` metres."""
    return HouseObject(oid, f"{otype}_1", otype, np.array([x, bottom + sy / 2, z]), np.array([sx, sy, sz]), yaw_deg)


def door(x0: float, x1: float, kind: str = "door", y0: float = 0.0, y1: float = 2.1) -> Hole:
    return Hole(f"{kind}-{x0}", kind, "Doorway_1", x0, x1, y0, y1)


def one_room_house(w: float = 4.0, d: float = 3.0, objects=()) -> House:
    room = rect_room("r", 0.0, 0.0, w, d)
    return House("one-room", [room], walls_around(room), list(objects))


def two_room_house(hole: Hole | None = None, objects=()) -> House:
    """Rooms a = [0, 4] x [0, 3] and b = [4, 8] x [0, 3]; their shared wall x = 4 appears once
    per room (as in ProcTHOR), with ``hole`` cut at z in [hole.x0, hole.x1] in both copies."""
    a, b = rect_room("a", 0, 0, 4, 3), rect_room("b", 4, 0, 8, 3)
    holes_a = {1: [hole]} if hole else {}  # edge 1 of a runs (4, 0) -> (4, 3)
    # edge 3 of b runs (4, 3) -> (4, 0): the same opening measured from the other end
    holes_b = {3: [Hole(hole.id, hole.kind, hole.asset_id, 3 - hole.x1, 3 - hole.x0, hole.y0, hole.y1)]} if hole else {}
    return House("two-rooms", [a, b], walls_around(a, holes_a) + walls_around(b, holes_b), list(objects))


def l_room_house() -> House:
    """L-shaped room: arms [0, 6] x [0, 2] and [0, 2] x [0, 6], reflex corner at (2, 2)."""
    room = polygon_room("l", [[0, 0], [6, 0], [6, 2], [2, 2], [2, 6], [0, 6]])
    return House("l-room", [room], walls_around(room), [])


def goal_at(navgrid, x: float, z: float) -> np.ndarray:
    mask = np.zeros(navgrid.frame.shape, dtype=bool)
    mask[navgrid.frame.to_cell(x, z)] = True
    return mask


def cell_centre(navgrid, x: float, z: float) -> tuple[float, float]:
    return tuple(float(v) for v in navgrid.frame.to_world(*navgrid.frame.to_cell(x, z)))


def path_around_corner(s, g, c, r: float) -> float:
    """Shortest path from s to g around a disc of radius r at c, when segment s-g crosses the
    disc's side of c: two tangents plus the arc between them."""
    s, g, c = (np.asarray(p, float) for p in (s, g, c))
    d1, d2 = np.linalg.norm(s - c), np.linalg.norm(g - c)
    theta = math.acos(np.dot(s - c, g - c) / (d1 * d2))  # the angle on the obstacle's side
    arc = 2 * math.pi - theta - math.acos(r / d1) - math.acos(r / d2)
    return math.sqrt(d1**2 - r**2) + math.sqrt(d2**2 - r**2) + r * arc


# ----------------------------------------------------------------------------- rasterisation


def test_navigable_keeps_the_agent_radius_from_walls():
    house = one_room_house(4.0, 3.0)
    g = build_navgrid(house)
    rows, cols = np.indices(g.frame.shape)
    x, z = g.frame.to_world(rows, cols)
    wall_dist = np.minimum.reduce([x, 4.0 - x, z, 3.0 - z])  # to the nearest wall plane, inside the room
    assert g.navigable.any()
    assert wall_dist[g.navigable].min() > R - CELL
    assert g.navigable[wall_dist >= R + CELL].all()
    assert not g.navigable[wall_dist < R - CELL].any()
    assert g.components.max() == 1
    assert g.floor.sum() * CELL**2 == pytest.approx(12.0, rel=0.05)


@pytest.mark.parametrize("p0,p1", [((0.0, 0.3), (4.0, 3.7)), ((0.0, 3.9), (4.0, 0.2)), ((0.5, 0.0), (3.3, 4.0))])
def test_slanted_wall_leaves_no_diagonal_leak(p0, p1):
    room = rect_room("r", 0, 0, 4, 4)
    house = House("h", [room], walls_around(room) + [Wall("cut", "r", np.array(p0), np.array(p1), 2.5)], [])
    g = build_navgrid(house, NavGridConfig(agent_radius_m=0.0))
    _, n = ndimage.label(g.free, structure=np.ones((3, 3)))  # 8-connected: diagonal steps allowed
    assert n == 2


def test_short_wall_blocks_at_least_one_cell():
    room = rect_room("r", 0, 0, 4, 4)
    stub = Wall("stub", "r", np.array([2.01, 2.01]), np.array([2.02, 2.01]), 2.5)
    g = build_navgrid(House("h", [room], walls_around(room) + [stub], []), NavGridConfig(agent_radius_m=0.0))
    assert not g.free[g.frame.to_cell(2.015, 2.01)]


def test_solid_spans_skip_only_floor_doors():
    wall = Wall("w", "r", np.array([0.0, 0.0]), np.array([5.0, 0.0]), 2.5,
                [door(1.0, 2.0), door(3.0, 4.0, kind="window", y0=0.8)])
    assert solid_wall_spans(wall, CFG) == [(0.0, 1.0), (2.0, 5.0)]
    full = Wall("w", "r", np.array([0.0, 0.0]), np.array([1.0, 0.0]), 2.5, [door(-0.1, 1.1)])
    assert solid_wall_spans(full, CFG) == []


def test_object_height_band_decides_what_blocks():
    objects = [
        box("bed", "Bed", 1.0, 1.0, 0.6, 0.6),
        box("rug", "Rug", 2.0, 1.0, 0.6, 0.6, sy=0.02),  # top below the obstacle band
        box("shelf", "Shelf", 3.0, 1.0, 0.6, 0.6, sy=0.3, bottom=1.2),  # above the robot
        box("cup", "Cup", 2.0, 2.0, 0.02, 0.02, sy=0.1, bottom=0.5),  # thinner than a cell, on a table
    ]
    g = build_navgrid(one_room_house(4.0, 3.0, objects))
    assert not g.free[g.frame.to_cell(1.0, 1.0)]
    assert g.free[g.frame.to_cell(2.0, 1.0)] and g.navigable[g.frame.to_cell(2.0, 1.0)]
    assert g.free[g.frame.to_cell(3.0, 1.0)]
    assert not g.free[g.frame.to_cell(2.0, 2.0)]


def test_is_navigable_scalars_arrays_and_outside():
    g = build_navgrid(one_room_house())
    assert g.is_navigable(2.0, 1.5) is True
    assert g.is_navigable(0.05, 1.5) is False
    assert g.is_navigable(-5.0, 1.5) is False and g.is_navigable(2.0, 99.0) is False
    np.testing.assert_array_equal(g.is_navigable(np.array([2.0, 0.05, -9.0]), np.array([1.5, 1.5, 1.5])),
                                  [True, False, False])


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="cell_m"):
        NavGridConfig(cell_m=0.0)
    with pytest.raises(ValueError, match="margin_m"):
        NavGridConfig(margin_m=0.01)


# ----------------------------------------------------------------------------- geodesic distance


def test_corridor_geodesic_is_euclidean():
    g = build_navgrid(one_room_house(10.0, 1.2))
    field = geodesic_distance_field(g, goal_at(g, 0.6, 0.6))
    assert field[g.frame.to_cell(0.6, 0.6)] == 0.0
    for x in (1.0, 3.0, 9.4):
        # distances run between cell centres
        expected = math.dist(cell_centre(g, x, 0.6), cell_centre(g, 0.6, 0.6))
        assert field[g.frame.to_cell(x, 0.6)] == pytest.approx(expected, rel=0.01, abs=0.005)
    # off the axis, still Euclidean in open space (no 4/8-neighbour staircase)
    g = build_navgrid(one_room_house(8.0, 8.0))
    d = geodesic_distance(g, (7.0, 7.0), goal_at(g, 1.0, 1.0))
    assert d == pytest.approx(math.dist(cell_centre(g, 7.0, 7.0), cell_centre(g, 1.0, 1.0)), rel=0.01)


def test_l_room_geodesic_wraps_around_the_corner():
    g = build_navgrid(l_room_house())
    s, t = (0.6, 5.5), (5.5, 0.6)
    d = geodesic_distance(g, s, goal_at(g, *t))
    # navigable cells keep >= one cell more than the radius (0.2 m) from the corner's wall cells
    expected = path_around_corner(s, t, (2.0, 2.0), R + 0.02)
    assert d == pytest.approx(expected, rel=0.015)
    assert d > 1.08 * math.dist(s, t)


def test_door_geodesic_goes_through_the_door():
    g = build_navgrid(two_room_house(door(1.5, 2.5)))
    s, t = (2.0, 0.6), (6.0, 0.6)
    d = geodesic_distance(g, s, goal_at(g, *t))
    # straight segments via the jamb z = 1.5, passed at the agent's radius
    expected = 2 * math.hypot(2.0, 1.5 + R - 0.6)
    assert d == pytest.approx(expected, rel=0.03)
    assert g.components.max() == 1


@pytest.mark.parametrize(
    "hole",
    [None, door(1.5, 2.5, "window", 0.8, 2.0), door(1.5, 2.5, "window", 0.0, 2.0), door(1.5, 2.5, "door", 0.5, 2.1),
     door(1.5, 2.5, "door", 0.0, 0.6), door(1.5, 1.7)],
    ids=["no-hole", "window", "window-at-floor", "raised-door", "low-door", "door-narrower-than-agent"],
)
def test_closed_wall_separates_the_rooms(hole):
    g = build_navgrid(two_room_house(hole))
    assert geodesic_distance(g, (2.0, 1.5), goal_at(g, 6.0, 1.5)) == math.inf
    assert g.component_at(2.0, 1.5) != g.component_at(6.0, 1.5)
    assert np.isfinite(geodesic_distance(g, (2.0, 1.5), goal_at(g, 3.0, 2.5)))


def test_geodesic_field_edge_cases():
    g = build_navgrid(one_room_house())
    empty = np.zeros(g.frame.shape, dtype=bool)
    assert np.isinf(geodesic_distance_field(g, empty)).all()
    blocked = goal_at(g, 0.01, 0.01)  # in the wall: ignored
    assert np.isinf(geodesic_distance_field(g, blocked)).all()
    everywhere = geodesic_distance_field(g, g.navigable)
    np.testing.assert_array_equal(np.isfinite(everywhere), g.navigable)
    assert (everywhere[g.navigable] == 0).all()
    assert geodesic_distance(g, (-3.0, 1.0), goal_at(g, 2.0, 1.5)) == math.inf
    with pytest.raises(ValueError, match="shape"):
        geodesic_distance_field(g, empty[:-1])


# ----------------------------------------------------------------------------- motion


def test_try_move_stops_before_a_wall():
    g = build_navgrid(two_room_house(door(1.5, 2.5)))
    x, z, hit = try_move(g, 3.0, 0.6, math.pi / 2, 2.0)  # +x towards the wall x = 4, away from the door
    assert hit
    assert z == pytest.approx(0.6)
    assert R - CELL <= 4.0 - x <= R + CELL
    assert g.is_navigable(x, z)
    assert try_move(g, x, z, math.pi / 2, 0.25) == pytest.approx((x, z, True))  # pressed against it: no progress


def test_try_move_free_and_through_a_door():
    g = build_navgrid(two_room_house(door(1.5, 2.5)))
    assert try_move(g, 1.0, 1.0, 0.0, 0.25) == pytest.approx((1.0, 1.25, False))  # yaw 0 moves +z
    assert try_move(g, 2.0, 1.0, -math.pi / 2, 0.5) == pytest.approx((1.5, 1.0, False))  # negative yaw: -x
    x, z, hit = try_move(g, 3.0, 2.0, math.pi / 2, 2.0)
    assert not hit and (x, z) == pytest.approx((5.0, 2.0))
    assert try_move(g, 2.0, 2.0, 0.3, 0.0) == (2.0, 2.0, False)


@pytest.mark.parametrize("yaw_deg,half_extent", [(0.0, 0.3), (45.0, 0.3 * math.sqrt(2))])
def test_try_move_collides_with_a_box(yaw_deg, half_extent):
    g = build_navgrid(one_room_house(5.0, 3.0, [box("b", "Box", 2.5, 1.5, 0.6, 0.6, yaw_deg=yaw_deg)]))
    x, z, hit = try_move(g, 1.0, 1.5, math.pi / 2, 3.0)
    assert hit
    gap = (2.5 - half_extent) - x
    assert R - CELL <= gap <= R + CELL
