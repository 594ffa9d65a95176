"""Typed configuration: nested dataclasses that round-trip through YAML and take
``section.field=value`` overrides from the command line.

Every stage of the pipeline owns a small config dataclass next to its code; this module
only knows how to serialise, load and override any of them.

Values are taken as their field's exact type, never converted with loss: an ``int`` field
takes only integers (``1.5`` is an error, not 1), a ``float`` field only finite numbers, a
``str`` field only strings (an unquoted ``0123`` is the number 83 to YAML, so it is refused
rather than written as "83"). A class's own checks (``__post_init__``) raise ValueError;
:func:`from_dict` reports them as ConfigError naming the section.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

import yaml

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration file or override names an unknown field or a value of the wrong type."""


def to_dict(cfg: Any) -> dict:
    """Plain nested dict of a config dataclass (tuples become lists), ready for YAML/JSON."""
    if not dataclasses.is_dataclass(cfg):
        raise TypeError(f"expected a dataclass instance, got {type(cfg).__name__}")
    out = {}
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        if dataclasses.is_dataclass(value):
            value = to_dict(value)
        elif isinstance(value, tuple):
            value = list(value)
        out[f.name] = value
    return out


def _coerce(value: Any, annotation: Any, where: str) -> Any:
    """Convert a YAML/CLI value to the field's annotated type, or raise ConfigError naming ``where``."""
    origin = typing.get_origin(annotation)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(annotation)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _coerce(value, arg, where)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError("; ".join(errors))
    if origin is typing.Literal:
        if value not in typing.get_args(annotation):
            raise ConfigError(f"{where}: expected one of {list(typing.get_args(annotation))}, got {value!r}")
        return value
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {value!r}")
        args = typing.get_args(annotation)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(args) != len(value):
                raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
            return tuple(_coerce(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
        item = args[0] if args else Any
        items = [_coerce(v, item, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict:
        if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
            raise ConfigError(f"{where}: expected a mapping with text keys, got {value!r}")
        return dict(value)
    if dataclasses.is_dataclass(annotation):
        if isinstance(value, annotation):
            return value
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a mapping for {annotation.__name__}, got {value!r}")
        return from_dict(annotation, value, where)
    if annotation is Any:
        return value
    if annotation is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false", "1", "0", "yes", "no"):
            return value.lower() in ("true", "1", "yes")
        raise ConfigError(f"{where}: expected true/false, got {value!r}")
    if annotation is float:
        # A string is read too: YAML 1.1 (PyYAML) takes "1e-3", without a dot, for a string.
        number = None
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            number = float(value)
        elif isinstance(value, str):
            try:
                number = float(value)
            except ValueError:
                pass
        if number is None or not math.isfinite(number):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        return number
    if annotation is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if annotation is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r} (quote it to mean text)")
        return value
    return value


def from_dict(cls: type[T], data: dict, where: str = "") -> T:
    """Build config dataclass ``cls`` from a nested dict; unknown keys and bad types raise ConfigError."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = set(data) - names
    if unknown:
        raise ConfigError(
            f"{where or cls.__name__}: unknown field(s) {sorted(unknown)}; expected some of {sorted(names)}"
        )
    kwargs = {k: _coerce(v, hints[k], f"{where}.{k}" if where else k) for k, v in data.items()}
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:  # the class's own checks
        raise ConfigError(f"{where}: {exc}" if where else str(exc)) from None


def save_yaml(cfg: Any, path: str | Path) -> None:
    """Write a config dataclass to a YAML file."""
    Path(path).write_text(yaml.safe_dump(to_dict(cfg), sort_keys=False))


def load_yaml(cls: type[T], path: str | Path) -> T:
    """Read a config dataclass of type ``cls`` from a YAML file (missing fields keep their defaults)."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    try:
        return from_dict(cls, data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def apply_overrides(cfg: T, overrides: list[str]) -> T:
    """Return a copy of ``cfg`` with ``dotted.name=value`` overrides applied (values parsed as YAML).

    >>> apply_overrides(settings, ["agent.map.cell_m=0.1", "env.camera.width=160"])  # doctest: +SKIP
    """
    data = to_dict(cfg)
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"override {item!r}: expected NAME=VALUE, e.g. env.camera.width=160")
        name, raw = item.split("=", 1)
        keys = name.strip().split(".")
        node, cls = data, type(cfg)  # cls: the dataclass node stands for; None below a free mapping
        for key in keys[:-1]:
            if cls is None and key not in node:  # a mapping's new key: a new nested mapping
                node[key] = {}
            if not isinstance(node.get(key), dict):
                raise ConfigError(f"override {item!r}: {key!r} is not a config section")
            node, cls = node[key], _section_type(cls, key)
        if cls is not None and keys[-1] not in node:
            raise ConfigError(f"override {item!r}: unknown field {keys[-1]!r}; expected one of {sorted(node)}")
        node[keys[-1]] = yaml.safe_load(raw)
    return from_dict(type(cfg), data)


def _section_type(cls: type | None, key: str) -> type | None:
    """The dataclass of field ``key`` of dataclass ``cls``; None for a mapping field (a
    ``dict``, whose keys are free) or below one."""
    if cls is None:
        return None
    annotation = typing.get_type_hints(cls)[key]
    return annotation if dataclasses.is_dataclass(annotation) else None
