"""Shared geometry: the pinhole camera model, agent poses and world <-> grid frames.

World frame (ProcTHOR's, Unity's): x and z horizontal in metres, y up. An agent's
heading ``yaw`` (radians) is ProcTHOR's ``rotation.y``: yaw 0 faces +z, positive yaw
turns right (clockwise seen from above), so the forward vector is (sin yaw, 0, cos yaw).
"""

from voronav.geometry.camera import CameraConfig, backproject_depth, camera_axes, pixel_rays
from voronav.geometry.grid import GridFrame
from voronav.geometry.pose import Pose

__all__ = ["CameraConfig", "GridFrame", "Pose", "backproject_depth", "camera_axes", "pixel_rays"]
