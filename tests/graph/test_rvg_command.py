"""`voronav rvg` implementation: JSON fields, picture, and errors for bad files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from voronav.errors import InputError
from voronav.graph.command import rvg_command
from voronav.graph.synthetic import paint_map

# Plus-shaped corridors at 10 cm cells, north and east ends open onto unexplored space.
PLUS_OPEN = paint_map((61, 61), [(23, 5, 37, 56), (5, 23, 56, 37)],  # arms 1.4 m wide: 1 m frontier fragments
                      unexplored=[(0, 23, 5, 37), (23, 56, 37, 61)])


@pytest.fixture
def map_file(tmp_path):
    path = tmp_path / "plus.npy"
    np.save(path, PLUS_OPEN.astype(np.int64))
    return path


def test_json_fields(map_file):
    result = rvg_command(map_file, (30, 30), cell_m=0.1)
    json.dumps(result)  # JSON-able
    assert result["shape"] == [61, 61] and result["picture"] is None
    assert len(result["nodes"]) == 5
    for node in result["nodes"]:
        assert set(node) == {"id", "row", "col", "role", "exploratory", "degree"}
        assert node["role"] in {"agent", "neighbor", "exploratory", "ordinary"}
    roles = sorted(n["role"] for n in result["nodes"])
    assert roles == ["agent", "neighbor", "neighbor", "neighbor", "neighbor"]
    assert sum(n["exploratory"] for n in result["nodes"]) == 2
    assert result["agent_node"] == next(n["id"] for n in result["nodes"] if n["role"] == "agent")
    for edge in result["edges"]:
        assert set(edge) == {"u", "v", "length_m"} and edge["length_m"] > 1.0
    exploratory = {n["id"] for n in result["nodes"] if n["exploratory"]}
    assert {p["target"] for p in result["exploratory_paths"]} == exploratory
    for p in result["exploratory_paths"]:
        assert set(p) >= {"target", "via", "length_m"} and p["via"] == p["target"]


def test_picture_is_written(map_file, tmp_path):
    out = tmp_path / "pics" / "rvg.png"
    result = rvg_command(map_file, (30, 30), cell_m=0.1, out=out)
    assert result["picture"] == str(out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_agent_far_from_free_space_is_an_error_not_an_empty_graph(map_file):
    with pytest.raises(InputError, match=r"agent cell \(0, 0\) .* is unexplored \(0\).*agent_snap_m"):
        rvg_command(map_file, (0, 0), cell_m=0.1)
    # An unexplored cell next to the free space snaps onto it.
    assert rvg_command(map_file, (2, 30), cell_m=0.1)["agent_rc"] == [5, 30]


def save(tmp_path, array, name="bad.npy"):
    path = tmp_path / name
    np.save(path, array)
    return path


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda t: t / "missing.npy", "no such map file"),
        (lambda t: save(t, np.zeros((3, 4, 5), dtype=np.int8)), r"2D occupancy map.*\(3, 4, 5\)"),
        (lambda t: save(t, np.zeros((4, 5), dtype=np.float32)), "integer cells.*float32"),
        (lambda t: save(t, np.array([[0, 1], [3, 7]])), r"found \[3, 7\] in 2 cells"),
    ],
)
def test_bad_files_name_the_file_and_the_problem(tmp_path, make, message):
    path = make(tmp_path)
    with pytest.raises(InputError, match=message) as info:
        rvg_command(path, (0, 0))
    assert str(path) in str(info.value)


def test_not_a_npy_file(tmp_path):
    path = tmp_path / "map.npy"
    path.write_text("hello")
    with pytest.raises(InputError, match="not a .npy array"):
        rvg_command(path, (0, 0))


def test_agent_outside_the_map_and_bad_cell_size(map_file):
    with pytest.raises(InputError, match=r"agent cell \(61, 3\) lies outside the map .*\(61, 61\)"):
        rvg_command(map_file, (61, 3))
    with pytest.raises(InputError, match="cell size"):
        rvg_command(map_file, (30, 30), cell_m=0.0)
