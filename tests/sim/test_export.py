"""`voronav houses`: any house source -> ProcTHOR split file -> the same houses, grids and episodes."""

from __future__ import annotations

import gzip
import itertools
import json

import numpy as np
import pytest

from voronav.cli import main
from voronav.errors import InputError
from voronav.sim.episodes import sample_episodes
from voronav.sim.navgrid import build_navgrid
from voronav.sim.procthor_export import export_houses, floor_area_m2
from voronav.sim.sources import load_houses


def _geometry(house) -> dict:
    """Everything the simulator builds from a house, as comparable plain values."""
    return {
        "id": house.id,
        "rooms": [(r.id, r.room_type, r.polygon.tolist()) for r in house.rooms],
        "walls": [(w.id, w.room_id, w.p0.tolist(), w.p1.tolist(), w.height,
                   [(h.id, h.kind, h.asset_id, h.x0, h.x1, h.y0, h.y1) for h in w.holes]) for w in house.walls],
        "objects": [(o.id, o.asset_id, o.object_type, o.center.tolist(), o.size.tolist(), o.yaw_deg, o.parent_id)
                    for o in house.objects],
        "start": house.start,
    }


def _assert_same_houses(a, b):
    assert [_geometry(h) for h in a] == [_geometry(h) for h in b]
    for ha, hb in zip(a, b):
        ga, gb = build_navgrid(ha), build_navgrid(hb)
        assert np.array_equal(ga.navigable, gb.navigable) and np.array_equal(ga.walls, gb.walls), ha.id
    assert sample_episodes(a, 2, 3).to_dict() == sample_episodes(b, 2, 3).to_dict()


@pytest.mark.parametrize("spec", ["generated-large:2:4", "generated:3:1"])
def test_generated_houses_round_trip(tmp_path, spec):
    out = tmp_path / "houses.jsonl.gz"
    summary = export_houses(spec, out)
    source, loaded = load_houses(spec), load_houses(out)
    _assert_same_houses(source, loaded)
    assert summary.houses == len(source)
    assert summary.median_floor_m2 == pytest.approx(float(np.median([floor_area_m2(h) for h in source])))
    with gzip.open(out, "rt") as f:
        lines = [json.loads(line) for line in f]
    for line, house in zip(lines, source):
        assert line["id"] == house.id
        # What other ProcTHOR tools read.
        assert {"rooms", "walls", "doors", "windows", "objects", "metadata"} <= set(line)
        assert all("floorPolygon" in r and "roomType" in r for r in line["rooms"])
        assert all({"assetId", "position", "rotation"} <= set(o) for o in line["objects"])
        assert all({"wall0", "wall1", "holePolygon", "assetId"} <= set(d) for d in line["doors"])


def test_loaded_houses_round_trip_unchanged(tmp_path, dev_houses_path):
    subset = tmp_path / "dev3.jsonl"  # houses with and without ids of their own
    with gzip.open(dev_houses_path, "rt") as f:
        subset.write_text("".join(itertools.islice(f, 3)))
    out = tmp_path / "again.jsonl"
    export_houses(subset, out)
    _assert_same_houses(load_houses(subset), load_houses(out))
    original = [json.loads(line) for line in subset.read_text().splitlines()]
    written = [json.loads(line) for line in out.read_text().splitlines()]
    assert [{k: v for k, v in w.items() if k != "id"} for w in written] == [
        {k: v for k, v in o.items() if k != "id"} for o in original]


def test_bad_out_name_leaves_nothing(tmp_path):
    with pytest.raises(InputError, match="jsonl.gz"):
        export_houses("generated:1", tmp_path / "houses.json")
    with pytest.raises(InputError, match="generated:N"):
        export_houses("generated:0", tmp_path / "houses.jsonl.gz")
    assert list(tmp_path.iterdir()) == []


def test_houses_command_summary_and_file_other_commands_read(tmp_path, capsys):
    out = tmp_path / "large.jsonl.gz"
    assert main(["houses", "generated-large:2:0", "--out", str(out)]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("2 houses, median ") and "rooms, median floor area" in line and str(out) in line
    assert main(["episodes", str(out), "--per-house", "1", "--out", str(tmp_path / "e.json.gz")]) == 0
    assert main(["houses", "generated-large:0"]) == 2
    assert "generated-large:0" in capsys.readouterr().err
