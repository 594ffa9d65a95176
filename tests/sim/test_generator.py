"""Procedural houses: determinism, layout, doors, furniture, round trip through the loader.

The invariants are checked for both generators (``generated`` and ``generated-large``);
tests/sim/test_large_houses.py has what only the large houses promise."""

from __future__ import annotations

import hashlib
import json
import warnings

import networkx as nx
import numpy as np
import pytest

from voronav.sim.categories import GOAL_CATEGORIES, goal_category_of
from voronav.sim.generator import HALLWAY, GeneratorConfig, generate_house_dict, generate_large_house_dict
from voronav.sim.procthor_format import house_from_dict

SEEDS = range(30)


@pytest.fixture(scope="module", params=[generate_house_dict, generate_large_house_dict], ids=["small", "large"])
def generated(request):
    """(dict, House) for each seed of SEEDS with the default config, for each generator."""
    out = []
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # every generated asset is in the database
        for seed in SEEDS:
            data = request.param(seed)
            out.append((data, house_from_dict(data, f"g{seed}")))
    return out


def _box(obj):
    """Axis-aligned (x0, z0, x1, z1) of an object's footprint (yaw is a multiple of 90)."""
    assert obj.yaw_deg % 90 == 0, obj.id
    fp = obj.footprint()
    return (*fp.min(axis=0), *fp.max(axis=0))


def _overlap(a, b, eps=1e-6):
    return a[0] < b[2] - eps and b[0] < a[2] - eps and a[1] < b[3] - eps and b[1] < a[3] - eps


def test_same_seed_same_house_and_json_serialisable():
    a, b = generate_house_dict(11), generate_house_dict(11)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert a != generate_house_dict(12)


def test_small_houses_unchanged():
    """The small generator's output stays what earlier results were measured on (a change
    here means every earlier generated:N result is on other houses)."""
    digests = {seed: hashlib.sha256(json.dumps(generate_house_dict(seed), sort_keys=True).encode()).hexdigest()[:16]
               for seed in range(4)}
    assert digests == {0: "6590525c93541dd0", 1: "343409c49e26a748", 2: "39ba7899c28587aa", 3: "1acf48900296fa2b"}


def test_room_count_within_configured_range():
    cfg = GeneratorConfig(min_rooms=3, max_rooms=5)
    counts = {len(generate_house_dict(seed, cfg)["rooms"]) for seed in range(12)}
    assert counts <= {3, 4, 5} and len(counts) >= 2
    assert {len(generate_house_dict(s, GeneratorConfig(min_rooms=1, max_rooms=1))["rooms"]) for s in range(3)} == {1}


def test_bad_config_is_rejected():
    with pytest.raises(ValueError, match="min_rooms"):
        GeneratorConfig(min_rooms=4, max_rooms=2)
    with pytest.raises(ValueError, match="wall_height_m"):
        GeneratorConfig(wall_height_m=(3.0, 2.5))


def test_rooms_connected_through_doors_cut_into_both_walls(generated):
    for data, house in generated:
        graph = nx.Graph()
        graph.add_nodes_from(r.id for r in house.rooms)
        graph.add_edges_from((d["room0"], d["room1"]) for d in data["doors"])
        assert nx.is_connected(graph), house.id
        walls = {w.id: w for w in house.walls}
        assert len(walls) == sum(len(r.polygon) for r in house.rooms)  # one wall per room side
        for d in data["doors"]:
            h0 = [h for h in walls[d["wall0"]].holes if h.id == d["id"]]
            h1 = [h for h in walls[d["wall1"]].holes if h.id == d["id"]]
            assert len(h0) == len(h1) == 1, (house.id, d["id"])
            assert 0.9 <= h0[0].x1 - h0[0].x0 <= 1.0 and 2.0 <= h0[0].y1 <= 2.2 and h0[0].y0 == 0.0
            assert h1[0].x1 - h1[0].x0 == pytest.approx(h0[0].x1 - h0[0].x0)
            assert 0.0 < h0[0].x0 and h0[0].x1 < walls[d["wall0"]].length


def test_objects_inside_rooms_non_overlapping_and_doors_clear(generated):
    for data, house in generated:
        floor_objects = [o for o in house.objects if o.parent_id is None]
        assert floor_objects, house.id
        rooms = [(r.polygon.min(axis=0), r.polygon.max(axis=0)) for r in house.rooms]
        boxes = [_box(o) for o in floor_objects]
        for obj, box in zip(floor_objects, boxes):
            assert obj.on_floor and abs(obj.center[1] - obj.size[1] / 2) < 1e-9
            assert any(lo[0] - 1e-9 <= box[0] and lo[1] - 1e-9 <= box[1] and box[2] <= hi[0] + 1e-9 and box[3] <= hi[1] + 1e-9
                       for lo, hi in rooms), (house.id, obj.id)
        for i in range(len(boxes)):
            for j in range(i):
                assert not _overlap(boxes[i], boxes[j]), (house.id, floor_objects[i].id, floor_objects[j].id)
        # Nothing stands within 0.95 m in front of (or behind) a door.
        for wall in house.walls:
            u = (wall.p1 - wall.p0) / wall.length
            n = np.array([-u[1], u[0]])
            for hole in wall.holes:
                if hole.kind != "door":
                    continue
                ends = wall.p0 + np.outer([hole.x0, hole.x1], u)
                pts = np.concatenate([ends + 0.95 * n, ends - 0.95 * n])
                zone = (*pts.min(axis=0), *pts.max(axis=0))
                assert not any(_overlap(zone, b) for b in boxes), (house.id, hole.id)


def test_children_stand_on_their_receptacle(generated):
    n_children = n_tvs = 0
    for _, house in generated:
        by_id = {o.id: o for o in house.objects}
        assert len(by_id) == len(house.objects)  # ids unique within a house
        for child in (o for o in house.objects if o.parent_id is not None):
            parent = by_id[child.parent_id]
            assert child.center[1] - child.size[1] / 2 == pytest.approx(parent.center[1] + parent.size[1] / 2)
            c, p = _box(child), _box(parent)
            assert p[0] - 1e-9 <= c[0] and p[1] - 1e-9 <= c[1] and c[2] <= p[2] + 1e-9 and c[3] <= p[3] + 1e-9
            n_children += 1
            if child.object_type == "Television":
                assert parent.object_type == "TVStand"
                n_tvs += 1
    assert n_children > len(generated) and n_tvs > 0


def test_start_pose_on_free_floor(generated):
    for _, house in generated:
        x, z, _ = house.start
        room = house.room_at(x, z)
        assert room is not None, house.id
        lo, hi = room.polygon.min(axis=0), room.polygon.max(axis=0)
        assert min(x - lo[0], z - lo[1], hi[0] - x, hi[1] - z) >= 0.25
        for obj in house.objects:
            b = _box(obj)
            gap = max(b[0] - x, x - b[2], b[1] - z, z - b[3])
            assert gap >= 0.2, (house.id, obj.id)


def test_every_goal_category_in_some_houses_not_all(generated):
    counts = {name: 0 for name in GOAL_CATEGORIES}
    for _, house in generated:
        for name in {goal_category_of(o.object_type) for o in house.objects} - {None}:
            counts[name] += 1
    assert all(0 < c < len(SEEDS) for c in counts.values()), counts


def test_round_trip_keeps_every_object(generated):
    def count(objs):
        return sum(1 + count(o.get("children", [])) for o in objs)

    for data, house in generated:
        assert house.skipped_assets == []
        assert len(house.objects) == count(data["objects"])
        assert [r.room_type for r in house.rooms] == [r["roomType"] for r in data["rooms"]]
        assert {r.room_type for r in house.rooms} <= {"Bedroom", "Bathroom", "Kitchen", "LivingRoom", HALLWAY}
        assert 2.5 <= house.walls[0].height <= 3.0
    assert any(w.holes and w.holes[0].kind == "window" for _, h in generated for w in h.walls)
