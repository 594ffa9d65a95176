import gzip
import json

from voronav.cli import main

SMALL = ["--set", "env.camera.width=64", "--set", "env.camera.height=48"]


def test_episodes_command_writes_habitat_layout(tmp_path, capsys):
    out = tmp_path / "eps.json.gz"
    assert main(["episodes", "generated:2:0", "--per-house", "2", "--seed", "1", "--out", str(out)]) == 0
    data = json.loads(gzip.open(out, "rt").read())
    assert {"episodes", "goals_by_category", "category_to_task_category_id"} <= set(data)
    assert len(data["episodes"]) == 4 and "wrote 4 episodes" in capsys.readouterr().out


def test_show_command_writes_a_picture(tmp_path):
    assert main(["show", "generated:1:0", "--out", str(tmp_path), *SMALL]) == 0
    pngs = list(tmp_path.glob("*.png"))
    assert len(pngs) == 1 and pngs[0].read_bytes()[:4] == b"\x89PNG"


def test_config_command_and_bad_override(capsys):
    assert main(["config", "--set", "agent.map.cell_m=0.05"]) == 0
    assert "navigator:" in capsys.readouterr().out
    assert main(["config", "--set", "agent.map.nonsense=1"]) == 2
    assert "unknown field" in capsys.readouterr().err


def test_missing_house_file_is_one_clear_line(tmp_path, capsys):
    assert main(["episodes", str(tmp_path / "nope.json"), "--out", str(tmp_path / "e.json.gz")]) == 2
    err = capsys.readouterr().err
    assert "nope.json" in err and "Traceback" not in err
