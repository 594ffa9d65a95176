"""HM3D-scale houses (``generated-large:N[:SEED]``): sizes, hallways, determinism, every room
reachable, goal categories that vary between houses, bad specs. The invariants both
generators share (objects, doors, windows, start) are in test_generator.py."""

from __future__ import annotations

import json

import networkx as nx
import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from voronav.errors import InputError
from voronav.sim.categories import GOAL_CATEGORIES, goal_category_of
from voronav.sim.generator import HALLWAY, GeneratorConfig, LargeHouseConfig, generate_large_house_dict
from voronav.sim.navgrid import build_navgrid
from voronav.sim.procthor_export import floor_area_m2, summarize_houses
from voronav.sim.sources import load_houses

FAMILY_ROOMS = {"LivingRoom", "Kitchen", "Bedroom", "Bathroom"}


@pytest.fixture(scope="module")
def houses():
    return load_houses("generated-large:16:3")


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_sixteen_houses_have_hm3d_size(seed):
    summary = summarize_houses(load_houses(f"generated-large:16:{seed}"))
    assert summary.houses == 16 and summary.median_rooms >= 8 and summary.median_floor_m2 >= 150


def test_rooms_of_a_family_home_along_hallways(houses):
    for house in houses:
        types = [r.room_type for r in house.rooms]
        assert 8 <= len(types) <= 14, house.id
        assert 1 <= types.count(HALLWAY) <= 2 and set(types) - {HALLWAY} == FAMILY_ROOMS, house.id
        assert types.count("Bedroom") >= 3 and types.count("Bathroom") >= 1, house.id
        for room in house.rooms:
            if room.room_type == HALLWAY:
                lo, hi = room.polygon.min(axis=0), room.polygon.max(axis=0)
                assert 1.4 <= min(hi - lo) <= 1.8, house.id  # a corridor, not a room
                assert max(hi - lo) >= 4.0, house.id
    assert any([r.room_type for r in h.rooms].count(HALLWAY) == 2 for h in houses)  # some hallways branch


def test_same_seed_same_house():
    a, b = generate_large_house_dict(5), generate_large_house_dict(5)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert a != generate_large_house_dict(6)
    assert [h.id for h in load_houses("generated-large:2:7")] == ["generated-large-7-0", "generated-large-7-1"]
    # House i does not depend on N.
    assert floor_area_m2(load_houses("generated-large:3:7")[1]) == floor_area_m2(load_houses("generated-large:2:7")[1])


def test_every_room_reachable_through_doors_and_on_the_navigable_grid(houses):
    for house in houses[:6]:
        data_doors = [(h.id, w.room_id) for w in house.walls for h in w.holes if h.kind == "door"]
        graph = nx.Graph()
        graph.add_nodes_from(r.id for r in house.rooms)
        rooms_of = {}
        for door_id, room_id in data_doors:
            rooms_of.setdefault(door_id, set()).add(room_id)
        graph.add_edges_from(tuple(rs) for rs in rooms_of.values() if len(rs) == 2)
        assert nx.is_connected(graph), house.id
        grid = build_navgrid(house)
        start = grid.component_at(house.start[0], house.start[1])
        assert start > 0, house.id
        f = grid.frame
        cx = f.x0 + (np.arange(f.cols) + 0.5) * f.cell_m
        cz = f.z0 + (np.arange(f.rows) + 0.5) * f.cell_m
        centres = np.stack(np.meshgrid(cx, cz), axis=-1).reshape(-1, 2)
        for room in house.rooms:
            inside = MplPath(room.polygon).contains_points(centres).reshape(f.shape)
            assert np.any(inside & (grid.components == start)), (house.id, room.id, room.room_type)


def test_rooms_next_to_a_hallway_open_onto_one():
    for seed in range(8):
        data = generate_large_house_dict(seed)
        types = {r["id"]: r["roomType"] for r in data["rooms"]}
        halls = {i for i, t in types.items() if t == HALLWAY}
        onto_hall = {d["room0"] for d in data["doors"] if d["room1"] in halls} | {
            d["room1"] for d in data["doors"] if d["room0"] in halls}
        # A room's walls carry the id of the room across only through doors, so use geometry:
        # a room touches a hallway along a door-wide stretch when their polygons share it.
        polys = {r["id"]: np.array([[p["x"], p["z"]] for p in r["floorPolygon"]]) for r in data["rooms"]}
        for rid, poly in polys.items():
            if rid in halls:
                continue
            touching = any(_shared_length(poly, polys[h]) >= 1.3 - 1e-6 for h in halls)
            assert not touching or rid in onto_hall, (seed, rid, types[rid])


def _shared_length(a: np.ndarray, b: np.ndarray) -> float:
    """Length (metres) of the boundary two axis-aligned rectangles' polygons share."""
    (ax0, az0), (ax1, az1) = a.min(axis=0), a.max(axis=0)
    (bx0, bz0), (bx1, bz1) = b.min(axis=0), b.max(axis=0)
    if np.isclose(ax1, bx0) or np.isclose(bx1, ax0):
        return max(0.0, min(az1, bz1) - max(az0, bz0))
    if np.isclose(az1, bz0) or np.isclose(bz1, az0):
        return max(0.0, min(ax1, bx1) - max(ax0, bx0))
    return 0.0


def test_goal_categories_vary_between_houses():
    present = {name: 0 for name in GOAL_CATEGORIES}
    houses = load_houses("generated-large:40:11")
    for house in houses:
        for name in {goal_category_of(o.object_type) for o in house.objects} - {None}:
            present[name] += 1
    assert all(0 < n < len(houses) for n in present.values()), present


def test_omitted_categories_leave_no_object():
    none = GeneratorConfig(large=LargeHouseConfig(omit_goal_probability=1.0))
    for seed in range(3):
        house = load_houses(f"generated-large:1:{seed}", none)[0]
        assert not [o.id for o in house.objects if goal_category_of(o.object_type)], house.id
        assert len(house.objects) > 20  # the rest is furnished as usual


@pytest.mark.parametrize("spec", ["generated-large:0", "generated-large:-2:1", "generated-large:x", "generated-large:2.5",
                                  "generated-large:3:1:2", "generated-large:"])
def test_bad_spec_names_itself(spec):
    with pytest.raises(InputError, match="generated-large:N") as err:
        load_houses(spec)
    assert repr(spec) in str(err.value)


def test_unknown_source_lists_accepted_forms():
    with pytest.raises(InputError, match="generated-large:N") as err:
        load_houses("generated-huge:3")
    assert "'generated-huge:3'" in str(err.value)


def test_bad_large_config_is_rejected():
    with pytest.raises(ValueError, match="min_rooms"):
        LargeHouseConfig(min_rooms=5)
    with pytest.raises(ValueError, match="hallway_width_m"):
        LargeHouseConfig(hallway_width_m=(1.8, 1.4))
    with pytest.raises(ValueError, match="hallway_width_m"):
        GeneratorConfig(large=LargeHouseConfig(hallway_width_m=(1.0, 1.2)))  # no door fits where hallways meet
    with pytest.raises(ValueError, match="omit_goal_probability"):
        LargeHouseConfig(omit_goal_probability=1.5)
