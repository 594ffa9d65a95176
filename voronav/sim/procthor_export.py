"""Any house source -> a ProcTHOR split file (``voronav houses SOURCE --out HOUSES.jsonl.gz``).

Each house is written as the ProcTHOR house JSON object it was read or generated as (rooms
with ``floorPolygon``, walls, doors, windows, objects with ``assetId``, ``position``,
``rotation`` and ``children``, ``metadata.agent``), one per line, with its voronav house id
in the ``id`` field, so loading the file gives the same houses under the same ids, hence
the same navigable grids and the same sampled episodes. Writing the source's own dict
rather than re-serialising the parsed :class:`~voronav.sim.house.House` keeps every field
other ProcTHOR tools read (and objects whose assets voronav skips).
"""

from __future__ import annotations

import gzip
import json
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from voronav.errors import InputError
from voronav.sim.generator import GeneratorConfig
from voronav.sim.house import House
from voronav.sim.sources import iter_house_records


def floor_area_m2(house: House) -> float:
    """Sum of the rooms' floor polygon areas (shoelace formula), m^2."""
    total = 0.0
    for room in house.rooms:
        x, z = room.polygon[:, 0], room.polygon[:, 1]
        total += 0.5 * abs(float(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1))))
    return total


@dataclass(frozen=True)
class HouseSetSummary:
    """Size of a set of houses: count, median rooms per house, median floor area (m^2)."""

    houses: int
    median_rooms: float
    median_floor_m2: float

    def line(self) -> str:
        return f"{self.houses} houses, median {self.median_rooms:g} rooms, median floor area {self.median_floor_m2:.1f} m^2"


def summarize_houses(houses: Iterable[House]) -> HouseSetSummary:
    rooms, areas = [], []
    for house in houses:
        rooms.append(len(house.rooms))
        areas.append(floor_area_m2(house))
    if not rooms:
        return HouseSetSummary(0, 0.0, 0.0)
    return HouseSetSummary(len(rooms), float(np.median(rooms)), float(np.median(areas)))


def export_houses(spec: str | os.PathLike, out: str | os.PathLike | None,
                  generator: GeneratorConfig | None = None) -> HouseSetSummary:
    """Write every house of ``spec`` (any HOUSES spec) to the split file ``out`` (``.jsonl.gz``
    or ``.jsonl``), one ProcTHOR house JSON object per line, and return their summary;
    ``out`` None only summarises. The file appears complete or not at all (written next to
    it, then renamed). InputError on an ``out`` that is not a split file name."""
    if out is None:
        return summarize_houses(house for _, house in iter_house_records(spec, generator))
    out = Path(out)
    if not out.name.endswith((".jsonl.gz", ".jsonl")):
        raise InputError(f"--out {str(out)!r}: expected a split file name ending in .jsonl.gz (or .jsonl)")
    out.parent.mkdir(parents=True, exist_ok=True)
    partial = out.with_name(out.name + ".partial")
    opener = gzip.open if out.name.endswith(".gz") else open

    def written(f) -> Iterator[House]:
        for data, house in iter_house_records(spec, generator):
            record = {"id": house.id, **{k: v for k, v in data.items() if k != "id"}}
            f.write(json.dumps(record, separators=(",", ":")) + "\n")
            yield house

    try:
        with opener(partial, "wt", encoding="utf-8") as f:
            summary = summarize_houses(written(f))
        os.replace(partial, out)
    finally:
        partial.unlink(missing_ok=True)
    return summary
