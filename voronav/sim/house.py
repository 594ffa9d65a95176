"""In-memory house: rooms, walls with door/window holes, and objects as oriented boxes.

This is the simulator's own representation, independent of the file format it came
from (ProcTHOR JSON today; other formats can build the same dataclasses). All
coordinates are the world frame of :mod:`voronav.geometry`: metres, x/z horizontal, y up.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Room:
    """A room's floor: ``polygon`` is (N, 2) floor corners as (x, z), metres, in order."""

    id: str
    room_type: str  # ProcTHOR roomType: Bedroom, Bathroom, Kitchen, LivingRoom, ...
    polygon: np.ndarray


@dataclass
class Hole:
    """A door or window opening in a wall, in wall-local coordinates: ``x0..x1`` metres
    along the wall from its first corner, ``y0..y1`` metres above the floor."""

    id: str
    kind: str  # "door" or "window"
    asset_id: str
    x0: float
    x1: float
    y0: float
    y1: float


@dataclass
class Wall:
    """A zero-thickness vertical wall from floor corner ``p0`` to ``p1`` ((x, z) metres),
    ``height`` metres tall. A wall between two rooms appears once per room (as in ProcTHOR);
    the holes are cut in both copies."""

    id: str
    room_id: str
    p0: np.ndarray
    p1: np.ndarray
    height: float
    holes: list[Hole] = field(default_factory=list)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.p1 - self.p0))


@dataclass
class HouseObject:
    """An object as an oriented box: ``center`` (x, y, z) and ``size`` (sx, sy, sz) of the
    asset's bounding box in metres, turned by ``yaw_deg`` degrees about the vertical axis
    (ProcTHOR's rotation.y: the box's local x/z extents turn with it)."""

    id: str
    asset_id: str
    object_type: str  # ProcTHOR object type: Bed, Chair, Television, ...
    center: np.ndarray
    size: np.ndarray
    yaw_deg: float
    parent_id: str | None = None  # the receptacle this object stands on, for children

    @property
    def on_floor(self) -> bool:
        """True when the box reaches down to the floor (within 5 cm)."""
        return float(self.center[1] - self.size[1] / 2.0) < 0.05

    def footprint(self) -> np.ndarray:
        """(4, 2) corners (x, z) of the box's floor footprint, metres, counter-clockwise order."""
        hx, hz = self.size[0] / 2.0, self.size[2] / 2.0
        local = np.array([[-hx, -hz], [hx, -hz], [hx, hz], [-hx, hz]])
        a = np.radians(self.yaw_deg)
        # yaw turns right (clockwise from above): local +x -> world (cos a, -sin a),
        # local +z -> world (sin a, cos a).
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        return local @ rot + self.center[[0, 2]]


@dataclass
class House:
    """A whole house. ``start`` is the start pose stored with the house (x, z, yaw radians)
    or None; ``skipped_assets`` lists asset ids that were in the file but not in the asset
    database (dropped with a warning)."""

    id: str
    rooms: list[Room]
    walls: list[Wall]
    objects: list[HouseObject]
    start: tuple[float, float, float] | None = None
    skipped_assets: list[str] = field(default_factory=list)

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, zmin, xmax, zmax) of all room polygons, metres."""
        pts = np.concatenate([r.polygon for r in self.rooms])
        return float(pts[:, 0].min()), float(pts[:, 1].min()), float(pts[:, 0].max()), float(pts[:, 1].max())

    def objects_of_type(self, *object_types: str) -> list[HouseObject]:
        return [o for o in self.objects if o.object_type in object_types]

    def room_at(self, x: float, z: float) -> Room | None:
        """The room whose floor polygon contains (x, z), or None."""
        from skimage.measure import points_in_poly

        for room in self.rooms:
            if points_in_poly([(x, z)], room.polygon)[0]:
                return room
        return None
