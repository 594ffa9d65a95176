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
