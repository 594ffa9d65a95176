"""Closed-form depth and label frames of a box-shaped room, for the mapper's tests and benchmark.

The room is an axis-aligned box (floor at y = 0, walls, ceiling) holding axis-aligned box
objects; every pixel's z-depth comes from exact ray-plane / ray-box intersections of the
camera model's rays, so a map built from these frames can be checked against the known
geometry without the simulator's renderer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voronav.geometry.camera import CameraConfig, camera_axes, pixel_rays
from voronav.geometry.pose import Pose


@dataclass(frozen=True)
class Box:
    """Axis-aligned box object, metres: x in [x0, x1], z in [z0, z1], y in [0, height]."""

    x0: float
    z0: float
    x1: float
    z1: float
    height: float
    label: int = -1  # map category index reported for its pixels (-1 = none)


@dataclass(frozen=True)
class BoxRoom:
    """Room x in [x0, x1], z in [z0, z1], floor y = 0, ceiling y = ``ceiling_m``; room surfaces have label -1."""

    x0: float
    z0: float
    x1: float
    z1: float
    ceiling_m: float = 2.6
    boxes: tuple[Box, ...] = ()


def _slab_entry(origin: np.ndarray, dirs: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Ray parameter where each ray (origin + t * dir) enters the box [lo, hi]; inf if it misses."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (lo - origin) / dirs
        t1 = (hi - origin) / dirs
    near = np.nanmax(np.minimum(t0, t1), axis=-1)
    far = np.nanmin(np.maximum(t0, t1), axis=-1)
    return np.where((far >= near) & (near > 0), near, np.inf)


def render_box_room(room: BoxRoom, cam: CameraConfig, pose: Pose, clip: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Z-depth and label image of ``room`` seen by ``cam`` at ``pose`` (camera inside the room).

    Returns
    -------
    depth : (H, W) float32 z-depth, metres; with ``clip`` 0 outside [min_depth_m, max_depth_m].
    labels : (H, W) int32 box labels, -1 where a room surface was hit.
    """
    dirs = pixel_rays(cam) @ camera_axes(pose.yaw, pose.tilt).T  # z-depth 1 per ray, so t is z-depth
    origin = np.array([pose.x, cam.height_m, pose.z])
    # From inside the room every ray leaves through the nearest plane ahead of it.
    lo = np.array([room.x0, 0.0, room.z0])
    hi = np.array([room.x1, room.ceiling_m, room.z1])
    with np.errstate(divide="ignore", invalid="ignore"):
        t_exit = np.where(dirs > 0, (hi - origin) / dirs, (lo - origin) / dirs)
    t_exit[dirs == 0] = np.inf
    depth = t_exit.min(axis=-1)
    labels = np.full(depth.shape, -1, np.int32)
    for box in room.boxes:
        t = _slab_entry(origin, dirs, np.array([box.x0, 0.0, box.z0]), np.array([box.x1, box.height, box.z1]))
        nearer = t < depth
        depth[nearer] = t[nearer]
        labels[nearer] = box.label
    if clip:
        depth[(depth < cam.min_depth_m) | (depth > cam.max_depth_m)] = 0.0
    return depth.astype(np.float32), labels
