"""Loading ProcTHOR houses: the format facts on the dev houses, errors, holes, sources."""

from __future__ import annotations

import copy
import gzip
import json
import math
import warnings

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from voronav.errors import InputError
from voronav.sim.assets import load_asset_database, load_placement_annotations, load_receptacle_table
from voronav.sim.procthor_format import HouseFormatError, house_from_dict
from voronav.sim.sources import load_houses

WALL_MOUNTED = ("Painting", "Television")  # the only dev-house top-level objects off the floor


def _xyz(x, y, z):
    return {"x": x, "y": y, "z": z}


def _wall(wall_id, room_id, p0, p1, height=2.5):
    return {
        "id": wall_id,
        "roomId": room_id,
        "polygon": [_xyz(p0[0], 0, p0[1]), _xyz(p1[0], 0, p1[1]), _xyz(p0[0], height, p0[1]), _xyz(p1[0], height, p1[1])],
    }


def _room_walls(room_id, corners):
    return [
        _wall(f"wall|{room_id}|{i}", f"room|{room_id}", a, b)
        for i, (a, b) in enumerate(zip(corners, corners[1:] + corners[:1]))
    ]


def two_room_house() -> dict:
    """Rooms a (x 0..4) and b (x 4..8), z 0..3, clockwise polygons; the shared wall runs
    (4,3)->(4,0) in room a (wall|a|2) and (4,0)->(4,3) in room b (wall|b|0)."""
    a = [(0, 0), (0, 3), (4, 3), (4, 0)]
    b = [(4, 0), (4, 3), (8, 3), (8, 0)]
    return {
        "rooms": [
            {"id": "room|a", "roomType": "Bedroom", "floorPolygon": [_xyz(x, 0, z) for x, z in a]},
            {"id": "room|b", "roomType": "Kitchen", "floorPolygon": [_xyz(x, 0, z) for x, z in b]},
        ],
        "walls": _room_walls("a", a) + _room_walls("b", b),
        "doors": [
            {
                "id": "door|a|b", "assetId": "Doorway_2", "wall0": "wall|a|2", "wall1": "wall|b|0",
                "holePolygon": [_xyz(0.5, 0, 0), _xyz(1.5, 2.0, 0)], "openness": 1,
            },
            {   # a closed front door: not cut
                "id": "door|1|a", "assetId": "Doorway_3", "wall0": "wall|a|0", "wall1": "wall|exterior|0.00|0.00|0.00|3.00",
                "holePolygon": [_xyz(1.0, 0, 0), _xyz(2.0, 2.0, 0)], "openness": 0,
            },
        ],
        "windows": [
            {
                "id": "window|b|0", "assetId": "Window_Fixed_60x48", "wall0": "wall|b|2",
                "wall1": "wall|exterior|4.00|0.00|8.00|0.00", "holePolygon": [_xyz(1.0, 0.8, 0), _xyz(2.5, 2.0, 0)],
            }
        ],
        "objects": [
            {
                "id": "a|0", "assetId": "Bed_1", "position": _xyz(1.0, 0.4551, 1.5), "rotation": _xyz(0, 90, 0),
                "children": [{"id": "small|a|0", "assetId": "Book_1", "position": _xyz(1.0, 1.0, 1.5), "rotation": _xyz(0, 0, 0)}],
            }
        ],
        "metadata": {"agent": {"position": _xyz(6.0, 0.95, 1.5), "rotation": _xyz(0, 90, 0)}},
    }


# ----------------------------------------------------------------------------- asset database


def test_asset_database_lookup_and_annotations():
    db = load_asset_database()
    object_type, size = db.lookup("Bed_1")
    assert object_type == "Bed"
    np.testing.assert_allclose(size, [1.4668, 0.9102, 2.0747], atol=1e-3)
    size[0] = 99.0  # callers get a copy; the cached database is untouched
    assert db.lookup("Bed_1")[1][0] == pytest.approx(1.4668, abs=1e-3)
    assert load_asset_database() is db
    with pytest.raises(KeyError, match="nope_42"):
        db.lookup("nope_42")
    ann = load_placement_annotations()
    assert ann.room_weight("Toilet", "Bathroom") == 2 and ann.room_weight("Toilet", "Kitchen") == 0
    assert ann.flag("onFloor", "Bed") and not ann.flag("onFloor", "Painting")
    assert "HousePlant" in load_receptacle_table()["SideTable"]


# ----------------------------------------------------------------------------- dev houses


@pytest.fixture(scope="module")
def dev_houses(dev_houses_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no dev-house asset may be missing from the database
        return load_houses(dev_houses_path)


def _wall_points(house, step=0.02):
    pts = []
    for w in house.walls:
        t = np.linspace(0.0, 1.0, max(2, int(w.length / step) + 1))[:, None]
        pts.append(w.p0 + t * (w.p1 - w.p0))
    return np.concatenate(pts)


def test_dev_houses_objects_sit_on_floor_inside_rooms(dev_houses):
    """DESIGN.md's pivot fact: position = bounding-box centre. Floor objects' bottoms are at
    y = 0 and their footprints lie inside a room without crossing a wall. (Measured: 3358 of
    3358 top-level floor objects inside a room polygon with 0 tolerance, none crossing a wall.)"""
    assert len(dev_houses) == 109
    assert dev_houses[0].id == "dev/0"
    n_floor = n_inside = n_crossing = 0
    tol = 0.02
    for house in dev_houses:
        assert house.rooms and house.walls and house.start is not None
        rooms = [MplPath(r.polygon) for r in house.rooms]
        wall_pts = _wall_points(house)
        for obj in house.objects:
            if obj.parent_id is not None:
                continue
            bottom = obj.center[1] - obj.size[1] / 2
            if obj.object_type in WALL_MOUNTED:
                assert bottom > 0.3, (house.id, obj.id)
                continue
            assert abs(bottom) < 0.01, (house.id, obj.id, bottom)
            n_floor += 1
            fp = obj.footprint()
            # Grow the footprint by tol (either orientation of the room polygon).
            n_inside += any(r.contains_points(fp, radius=tol).all() or r.contains_points(fp, radius=-tol).all() for r in rooms)
            shrunk = obj.center[[0, 2]] + (fp - obj.center[[0, 2]]) * np.maximum(0.0, 1.0 - 2 * tol / obj.size[[0, 2]].min())
            n_crossing += bool(MplPath(shrunk).contains_points(wall_pts).any())
    assert n_floor > 3000
    assert n_inside == n_floor
    assert n_crossing == 0


def _min_distance_to_boxes(point, footprints):
    best = np.inf
    for fp in footprints:
        if MplPath(fp).contains_point(point):
            return 0.0
        for a, b in zip(fp, np.roll(fp, -1, axis=0)):
            t = np.clip(np.dot(point - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
            best = min(best, float(np.linalg.norm(a + t * (b - a) - point)))
    return best


def test_dev_house_holes_measured_from_wall0_first_corner(dev_houses):
    """ProcTHOR keeps the floor in front of each door free of objects; that holds with hole x
    measured from wall0's first floor corner (nearest object >= 0.39 m from every door centre)
    and fails with the reverse convention (28% of doors within 0.3 m). The same door shows
    in both walls at the same world position."""
    near_loaded = near_reversed = n = 0
    for house in dev_houses:
        walls = {w.id: w for w in house.walls}
        fps = [o.footprint() for o in house.objects if o.parent_id is None and o.on_floor]
        by_hole: dict[str, list] = {}
        for w in walls.values():
            for h in w.holes:
                by_hole.setdefault(h.id, []).append((w, h))
        for hole_id, cuts in by_hole.items():
            if cuts[0][1].kind != "door":
                continue
            assert len(cuts) == 2, hole_id  # interior doors: both room walls
            centres = [w.p0 + (w.p1 - w.p0) / w.length * (h.x0 + h.x1) / 2 for w, h in cuts]
            np.testing.assert_allclose(centres[0], centres[1], atol=1e-6)
            w, h = cuts[0]
            mirrored = w.p0 + (w.p1 - w.p0) / w.length * (w.length - (h.x0 + h.x1) / 2)
            if np.linalg.norm(mirrored - centres[0]) < 0.3:
                continue  # door near the wall's middle: both conventions agree
            n += 1
            near_loaded += _min_distance_to_boxes(centres[0], fps) < 0.3
            near_reversed += _min_distance_to_boxes(mirrored, fps) < 0.3
    assert n > 300
    assert near_loaded == 0
    assert near_reversed > 0.1 * n


# ----------------------------------------------------------------------------- parsing


def test_holes_cut_into_both_walls_in_each_walls_frame():
    house = house_from_dict(two_room_house(), "two")
    walls = {w.id: w for w in house.walls}
    (ha,) = walls["wall|a|2"].holes  # wall0: x from its first corner (4, 3)
    (hb,) = walls["wall|b|0"].holes  # wall1 runs the other way, from (4, 0)
    assert (ha.id, ha.kind, ha.x0, ha.x1, ha.y0, ha.y1) == ("door|a|b", "door", 0.5, 1.5, 0.0, 2.0)
    assert (hb.x0, hb.x1) == pytest.approx((1.5, 2.5))
    # A window whose wall1 (exterior) is not listed is cut into wall0 only.
    (hw,) = walls["wall|b|2"].holes
    assert (hw.kind, hw.x0, hw.x1, hw.y0) == ("window", 1.0, 2.5, 0.8)
    # The closed front door is not cut.
    assert walls["wall|a|0"].holes == []
    assert sum(len(w.holes) for w in house.walls) == 3


def test_objects_children_and_start_pose():
    house = house_from_dict(two_room_house(), "two")
    bed, book = house.objects
    assert (bed.object_type, bed.parent_id, bed.yaw_deg) == ("Bed", None, 90.0)
    np.testing.assert_allclose(bed.center, [1.0, 0.4551, 1.5])
    assert (book.object_type, book.parent_id) == ("Book", "a|0")
    assert house.start == pytest.approx((6.0, 1.5, math.pi / 2))
    assert house.room_at(1.0, 1.0).id == "room|a"
    no_meta = two_room_house()
    del no_meta["metadata"]
    assert house_from_dict(no_meta).start is None


def test_unknown_asset_skipped_and_reported():
    data = two_room_house()
    data["objects"][0]["assetId"] = "objaverse_3fa9c0d1"
    with pytest.warns(UserWarning, match="objaverse_3fa9c0d1"):
        house = house_from_dict(data, "objv")
    assert house.skipped_assets == ["objaverse_3fa9c0d1"]
    # The child's asset is known: it stays, without its dropped parent.
    assert [(o.object_type, o.parent_id) for o in house.objects] == [("Book", None)]


def test_room_without_floor_polygon_names_house_and_field():
    data = two_room_house()
    del data["rooms"][1]["floorPolygon"]
    with pytest.raises(HouseFormatError, match=r"house 'h7': rooms\[1\]\.floorPolygon"):
        house_from_dict(data, "h7")


@pytest.mark.parametrize(
    "edit, where",
    [
        (lambda d: d["walls"][3]["polygon"].pop(), r"walls\[3\]\.polygon: expected 4 corners"),
        (lambda d: d["doors"][0].update(wall1="wall|zz|0"), r"doors\[0\]\.wall1: expected the id of a wall"),
        (lambda d: d["objects"][0]["position"].update(x="1.0"), r"objects\[0\]\.position\.x: expected a finite number"),
        (lambda d: d["objects"][0]["children"][0].pop("assetId"), r"objects\[0\]\.children\[0\]\.assetId"),
        (lambda d: d["windows"][0]["holePolygon"].pop(), r"windows\[0\]\.holePolygon: expected two corners"),
        (lambda d: d["walls"][0].update(roomId="room|q"), r"walls\[0\]\.roomId: expected the id of a room"),
    ],
)
def test_malformed_fields_are_named(edit, where):
    data = copy.deepcopy(two_room_house())
    edit(data)
    with pytest.raises(HouseFormatError, match=where):
        house_from_dict(data, "bad")


# ----------------------------------------------------------------------------- sources


def test_truncated_json_file_names_the_file(tmp_path):
    path = tmp_path / "house_a.json"
    path.write_text(json.dumps(two_room_house())[:200])
    with pytest.raises(HouseFormatError, match=r"house_a\.json: invalid JSON .*truncated"):
        load_houses(path)


def test_split_file_ids_and_errors_name_file_and_line(tmp_path):
    lines = [json.dumps(two_room_house()), json.dumps({**two_room_house(), "id": "mine"})]
    good = tmp_path / "val.jsonl.gz"
    with gzip.open(good, "wt") as f:
        f.write("\n".join(lines) + "\n")
    assert [h.id for h in load_houses(good)] == ["val/0", "mine"]

    bad_line = tmp_path / "bad.jsonl.gz"
    with gzip.open(bad_line, "wt") as f:
        f.write(lines[0] + "\n" + lines[1][:150] + "\n")
    with pytest.raises(HouseFormatError, match=r"bad\.jsonl\.gz: line 2: invalid JSON"):
        load_houses(bad_line)

    cut = tmp_path / "cut.jsonl.gz"
    cut.write_bytes(good.read_bytes()[:-40])
    with pytest.raises(HouseFormatError, match=r"cut\.jsonl\.gz: unreadable"):
        load_houses(cut)

    broken = two_room_house()
    del broken["rooms"][0]["roomType"]
    field_err = tmp_path / "field.jsonl"
    field_err.write_text(lines[0] + "\n" + json.dumps(broken) + "\n")
    with pytest.raises(HouseFormatError, match=r"field\.jsonl: line 2: house 'field/1': rooms\[0\]\.roomType"):
        load_houses(field_err)


def test_directory_and_generated_specs(tmp_path):
    for name in ("b.json", "a.json"):
        (tmp_path / name).write_text(json.dumps(two_room_house()))
    (tmp_path / "notes.txt").write_text("not a house")
    assert [h.id for h in load_houses(tmp_path)] == ["a", "b"]
    generated = load_houses("generated:3:5")
    assert [h.id for h in generated] == ["generated-5-0", "generated-5-1", "generated-5-2"]
    assert [h.id for h in load_houses("generated:1")] == ["generated-0-0"]
    # House i of a generated spec does not depend on N.
    assert len(load_houses("generated:2:5")[1].objects) == len(generated[1].objects)


@pytest.mark.parametrize("spec", ["houses.yaml", "generated:x", "generated:0", "generated:2:3:4"])
def test_unknown_spec_lists_accepted_forms(spec):
    with pytest.raises(InputError, match="generated:N"):
        load_houses(spec)


def test_missing_file_is_named(tmp_path):
    with pytest.raises(InputError, match="nothere.jsonl.gz: no such file"):
        load_houses(tmp_path / "nothere.jsonl.gz")
