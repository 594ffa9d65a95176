"""Agent pose on the floor plane."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Pose:
    """Agent pose in the world frame: position (x, z) in metres, heading ``yaw`` and camera
    ``tilt`` in radians (yaw 0 faces +z and grows to the right; tilt > 0 looks up)."""

    x: float
    z: float
    yaw: float
    tilt: float = 0.0

    @property
    def forward(self) -> tuple[float, float]:
        """Unit heading vector (dx, dz)."""
        return math.sin(self.yaw), math.cos(self.yaw)


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
