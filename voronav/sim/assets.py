"""ProcTHOR's asset database and placement annotations, read from the ``procthor`` wheel.

House files name assets by id only; their object type and bounding-box size come from
``procthor/databases/asset-database.json`` (object type -> list of assets with ``assetId``
and ``boundingBox`` {x, y, z} in metres). The generator also uses
``placement-annotations.json`` (per object type: room weights, floor/wall/corner flags)
and ``receptacles.json`` (which small object types stand on which receptacles).
Both are read with :mod:`importlib.resources`: importing ``procthor.databases`` would pull
in ai2thor.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from importlib.resources import files
from typing import Any

import numpy as np

# Placement-annotation key holding each room type's weight (ProcTHOR roomType -> key).
ROOM_WEIGHT_KEYS: dict[str, str] = {
    "Kitchen": "inKitchens",
    "LivingRoom": "inLivingRooms",
    "Bedroom": "inBedrooms",
    "Bathroom": "inBathrooms",
}


def _read_database_json(name: str) -> Any:
    resource = files("procthor").joinpath("databases", name)
    try:
        return json.loads(resource.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(
            f"{name} not found in the installed procthor package ({resource}); "
            "install procthor>=0.0.1.dev2, whose wheel ships ProcTHOR's databases"
        ) from None


@dataclass(frozen=True)
class AssetInfo:
    """One asset: ``size`` is the (sx, sy, sz) bounding box in metres (read-only array)."""

    asset_id: str
    object_type: str
    size: np.ndarray
    split: str | None  # ProcTHOR's train/val/test asset split, None for shared assets


class AssetDatabase:
    """Asset id -> object type and bounding-box size."""

    def __init__(self, by_type: dict[str, list[dict]]):
        """``by_type``: the asset-database.json layout (object type -> list of asset records)."""
        self._by_id: dict[str, AssetInfo] = {}
        self._by_type: dict[str, list[AssetInfo]] = {}
        for object_type, records in by_type.items():
            infos = []
            for rec in records:
                bb = rec["boundingBox"]
                size = np.array([bb["x"], bb["y"], bb["z"]], dtype=float)
                size.setflags(write=False)  # shared by every caller of the cached database
                info = AssetInfo(rec["assetId"], object_type, size, rec.get("split"))
                self._by_id[info.asset_id] = info
                infos.append(info)
            self._by_type[object_type] = infos

    def __contains__(self, asset_id: object) -> bool:
        return asset_id in self._by_id

    def __len__(self) -> int:
        return len(self._by_id)

    def get(self, asset_id: str) -> AssetInfo | None:
        return self._by_id.get(asset_id)

    def lookup(self, asset_id: str) -> tuple[str, np.ndarray]:
        """(object type, size (3,) metres, a fresh copy) of an asset; KeyError names unknown ids."""
        info = self._by_id.get(asset_id)
        if info is None:
            raise KeyError(f"asset {asset_id!r} is not in ProcTHOR's asset database")
        return info.object_type, info.size.copy()

    @property
    def object_types(self) -> list[str]:
        """All object types, sorted."""
        return sorted(self._by_type)

    def assets_of_type(self, object_type: str) -> list[AssetInfo]:
        """Assets of one object type in database order (empty list for unknown types)."""
        return list(self._by_type.get(object_type, ()))


@functools.lru_cache(maxsize=1)
def load_asset_database() -> AssetDatabase:
    """ProcTHOR's asset database from the procthor wheel, parsed once per process."""
    return AssetDatabase(_read_database_json("asset-database.json"))


class PlacementAnnotations:
    """ProcTHOR's per-object-type placement annotations.

    Keys (``placement-annotations.json``): ``instances``, ``inKitchens``, ``inLivingRooms``,
    ``inBedrooms``, ``inBathrooms`` (integer weights 0-2), ``inCorner``, ``inMiddle``,
    ``onEdge``, ``onFloor``, ``onWall``, ``isPickupable``, ``isKinematic``, ``isStructure``,
    ``multiplePerRoom`` (booleans). Missing values (null in the file) read as ``default``.
    """

    def __init__(self, table: dict[str, dict[str, Any]]):
        self._table = table

    @property
    def keys(self) -> list[str]:
        return list(self._table)

    def value(self, key: str, object_type: str, default: Any = None) -> Any:
        """Annotation ``key`` of ``object_type``; KeyError names an unknown key."""
        if key not in self._table:
            raise KeyError(f"unknown placement annotation {key!r}; expected one of {self.keys}")
        v = self._table[key].get(object_type)
        return default if v is None else v

    def flag(self, key: str, object_type: str) -> bool:
        """Boolean annotation (inCorner, onFloor, ...), False where missing."""
        return bool(self.value(key, object_type, False))

    def room_weight(self, object_type: str, room_type: str) -> float:
        """Weight (0-2) of ``object_type`` in a room of ProcTHOR type ``room_type``; 0 for
        room types without annotations."""
        key = ROOM_WEIGHT_KEYS.get(room_type)
        return 0.0 if key is None else float(self.value(key, object_type, 0))

    def object_types(self) -> list[str]:
        """Annotated object types, sorted."""
        return sorted(self._table["instances"])


@functools.lru_cache(maxsize=1)
def load_placement_annotations() -> PlacementAnnotations:
    """ProcTHOR's placement annotations from the procthor wheel, parsed once per process."""
    return PlacementAnnotations(_read_database_json("placement-annotations.json"))


@functools.lru_cache(maxsize=1)
def load_receptacle_table() -> dict[str, dict[str, float]]:
    """ProcTHOR's receptacles.json: receptacle type -> {object type: probability that a
    receptacle of that type holds one}, parsed once per process (do not mutate)."""
    raw = _read_database_json("receptacles.json")
    return {rec: {obj: float(v["p"]) for obj, v in objs.items()} for rec, objs in raw.items()}
