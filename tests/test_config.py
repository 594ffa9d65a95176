from dataclasses import dataclass, field

import pytest

from voronav.config import ConfigError, apply_overrides, from_dict, load_yaml, save_yaml, to_dict


@dataclass(frozen=True)
class Inner:
    cell_m: float = 0.05
    names: tuple[str, ...] = ("bed", "chair")


@dataclass(frozen=True)
class Outer:
    inner: Inner = field(default_factory=Inner)
    steps: int = 500
    debug: bool = False


def test_yaml_round_trip(tmp_path):
    cfg = Outer(Inner(0.1, ("tv",)), 42, True)
    save_yaml(cfg, tmp_path / "c.yaml")
    assert load_yaml(Outer, tmp_path / "c.yaml") == cfg


def test_overrides_parse_types():
    cfg = apply_overrides(Outer(), ["inner.cell_m=0.1", "steps=20", "debug=true", "inner.names=[sofa]"])
    assert cfg == Outer(Inner(0.1, ("sofa",)), 20, True)


def test_bad_values_name_the_field(tmp_path):
    with pytest.raises(ConfigError, match="inner.cell_m"):
        from_dict(Outer, {"inner": {"cell_m": "wide"}})
    with pytest.raises(ConfigError, match="unknown field"):
        apply_overrides(Outer(), ["inner.size=3"])
    with pytest.raises(ConfigError, match="NAME=VALUE"):
        apply_overrides(Outer(), ["steps"])
    (tmp_path / "bad.yaml").write_text("steps: [1, 2\n")
    with pytest.raises(ConfigError, match="bad.yaml"):
        load_yaml(Outer, tmp_path / "bad.yaml")
    assert to_dict(Outer())["inner"]["names"] == ["bed", "chair"]


@dataclass(frozen=True)
class Ranges:
    area: tuple[float, float] = (4.0, 9.0)
    rooms: tuple[int, int, str] = (1, 10, "x")


def test_fixed_length_tuples_round_trip():
    cfg = Ranges((1.5, 2.5), (2, 3, "y"))
    assert from_dict(Ranges, to_dict(cfg)) == cfg
    with pytest.raises(ConfigError, match="expected 2 values"):
        from_dict(Ranges, {"area": [1.0]})


@dataclass(frozen=True)
class Checked:
    name: str = "x"
    rate: float = 0.5

    def __post_init__(self):
        if not 0 <= self.rate <= 1:
            raise ValueError(f"Checked.rate must be in [0, 1], got {self.rate}")


@dataclass(frozen=True)
class WithChecked:
    inner: Checked = field(default_factory=Checked)


@pytest.mark.parametrize("data, match", [
    ({"steps": 1.5}, "steps: expected an integer, got 1.5"),  # never truncated to 1
    ({"steps": 2.0}, "steps: expected an integer"),
    ({"steps": "5"}, "steps: expected an integer"),
    ({"steps": True}, "steps: expected an integer"),
    ({"inner": {"cell_m": float("nan")}}, "inner.cell_m: expected a finite number"),
    ({"inner": {"cell_m": ".inf"}}, "inner.cell_m: expected a finite number"),
    ({"inner": {"names": [83]}}, r"inner.names\[0\]: expected a string, got 83"),
])
def test_types_are_exact(data, match):
    with pytest.raises(ConfigError, match=match):
        from_dict(Outer, data)


def test_exact_types_still_read_what_yaml_gives():
    # PyYAML reads 1e-3 (no dot) as a string; it is a number all the same. Ints are floats too.
    cfg = apply_overrides(Outer(), ["inner.cell_m=1e-3", "steps=7"])
    assert cfg.inner.cell_m == 0.001 and cfg.steps == 7
    assert apply_overrides(Outer(), ["inner.cell_m=2"]).inner.cell_m == 2.0


def test_a_class_check_names_its_section():
    with pytest.raises(ConfigError, match=r"^inner: Checked.rate must be in \[0, 1\], got 2.0$"):
        from_dict(WithChecked, {"inner": {"rate": 2.0}})


@pytest.mark.parametrize("override, match", [
    ("env.camera.width=-5", r"env.camera.width: expected an integer >= 1 \(pixels\), got -5"),
    ("env.camera.height=0", "env.camera.height: expected an integer >= 1"),
    ("env.camera.hfov_deg=180", r"env.camera.hfov_deg: expected degrees in \(0, 180\)"),
    ("env.camera.max_depth_m=0.4", "env.camera.max_depth_m: expected metres > env.camera.min_depth_m"),
    ("env.turn_deg=-30", "env.turn_deg"),
    ("env.max_steps=0", "env.max_steps: expected an integer >= 1"),
    ("env.max_steps=1.5", "env.max_steps: expected an integer, got 1.5"),
    ("env.camera.width=66", "agent.map.downscale: expected a divisor of env.camera.width"),
    ("agent.map.downscale=0", r"agent.map: MapConfig.downscale must be >= 1"),
])
def test_settings_are_checked_when_loaded(override, match):
    from voronav.settings import load_settings

    with pytest.raises(ConfigError, match=match):
        load_settings(None, [override])
    load_settings(None, ["env.camera.width=64", "env.camera.height=48"])  # fine
