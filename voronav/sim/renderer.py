"""CPU ray-cast renderer: RGB, z-depth, semantic and instance frames of a :class:`SceneMesh`.

One Embree ray per pixel (``embreex`` used directly: trimesh's wrapper rescales the
distances it returns). Directions are the camera-frame pixel rays with z = 1 turned into
the world, so Embree's hit distance ``tfar`` (in units of the direction vector) is the
z-depth itself.

Semantic and instance ids are reported for every hit, also nearer than ``min_depth_m``
or beyond ``max_depth_m`` (as Habitat's semantic sensor does); only depth is zeroed
outside that range. Pixels that hit nothing are label 0, instance 0, depth 0, black.

embreex traces the rays of one ``run`` call serially on the calling thread (Embree's
TBB threads only build the BVH once, when the scene is committed), so a frame costs one
core.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from embreex.mesh_construction import TriangleMesh
from embreex.rtcore_scene import EmbreeScene
from numpy.lib.stride_tricks import as_strided

from voronav.geometry.camera import CameraConfig, camera_axes, pixel_rays
from voronav.geometry.pose import Pose
from voronav.sim.scene import SceneMesh


@dataclass(frozen=True)
class ShadingConfig:
    """Headlight shading of the RGB frame: ``colour * (ambient + (1 - ambient) * |cos|)``,
    where cos is the angle between the ray and the surface normal."""

    ambient: float = 0.3  # brightness of surfaces seen edge-on, in [0, 1]
    levels: int = 256  # quantisation steps of |cos| (lookup-table size per colour)

    def __post_init__(self) -> None:
        if not 0.0 <= self.ambient <= 1.0:
            raise ValueError(f"ShadingConfig.ambient must be in [0, 1], got {self.ambient}")
        if self.levels < 2:
            raise ValueError(f"ShadingConfig.levels must be >= 2, got {self.levels}")


@dataclass
class Frame:
    """One rendered view.

    rgb : (H, W, 3) uint8.
    depth : (H, W) float32 z-depth in metres; 0 where nothing was hit or the hit lies
        outside [min_depth_m, max_depth_m].
    semantic : (H, W) int32 semantic label ids (0 = nothing hit), for every hit.
    instance : (H, W) int32 instance ids (0 = structure or nothing; k + 1 = object k).
    """

    rgb: np.ndarray
    depth: np.ndarray
    semantic: np.ndarray
    instance: np.ndarray


class Renderer:
    """Renders frames of one scene mesh with one camera.

    The camera sits ``camera.height_m`` above the floor at the agent's (x, z), turned by
    :func:`~voronav.geometry.camera.camera_axes` (pose.yaw, pose.tilt). Per-pixel rays
    and work buffers are allocated once here and reused by :meth:`render`, so one
    Renderer must not render from two threads at once.
    """

    def __init__(self, mesh: SceneMesh, camera: CameraConfig, shading: ShadingConfig = ShadingConfig()):
        if mesh.num_triangles == 0:
            raise ValueError("scene mesh has no triangles")
        self.mesh = mesh
        self.camera = camera
        self.shading = shading
        self._scene = EmbreeScene()
        TriangleMesh(self._scene, mesh.vertices.astype(np.float32), mesh.triangles.astype(np.int32))

        n = camera.width * camera.height
        rays = pixel_rays(camera).reshape(n, 3)
        self._ray_u = np.ascontiguousarray(rays[:, 0], dtype=np.float32)  # camera-frame x (z = 1)
        self._ray_v = np.ascontiguousarray(rays[:, 1], dtype=np.float32)  # camera-frame y (down)
        self._inv_ray_len = (1.0 / np.linalg.norm(rays, axis=1)).astype(np.float32)
        # Per-triangle tables get one extra last row for "no hit": Embree reports a miss
        # as primID -1 (RTC_INVALID_GEOMETRY_ID as int32), which indexes that row.
        tri = mesh.vertices[mesh.triangles].astype(np.float64)
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        self._normal = normal
        self._plane_offset = np.einsum("ij,ij->i", normal, tri[:, 0])
        self._plane_dist = np.zeros(mesh.num_triangles + 1, dtype=np.float32)
        self._label = np.append(mesh.label, 0).astype(np.int32)
        self._instance = np.append(mesh.instance, 0).astype(np.int32)
        # RGB through a lookup table of (base colour, quantised |cos|) -> packed RGBA
        # uint32: a shaded pixel is then two integer gathers instead of float RGB maths.
        palette, colour_id = np.unique(mesh.colour, axis=0, return_inverse=True)
        palette = np.vstack([palette, np.zeros((1, 3))])  # last: black for "no hit"
        self._colour_id = np.append(colour_id.ravel(), len(palette) - 1).astype(np.int32)
        levels = np.arange(shading.levels) / (shading.levels - 1)
        bright = shading.ambient + (1.0 - shading.ambient) * levels
        rgba = np.zeros((len(palette), shading.levels, 4), dtype=np.uint8)
        rgba[..., :3] = np.round(255.0 * palette[:, None, :] * bright[None, :, None])
        self._shade_lut = rgba.view(np.uint32).ravel()

        # Every ray starts at the camera: an (n, 3) view of one point (stride 0) instead
        # of n copies refilled per frame. embreex needs a writable float32 buffer.
        self._origin = np.zeros(3, dtype=np.float32)
        self._origins = as_strided(self._origin, shape=(n, 3), strides=(0, self._origin.itemsize), writeable=True)
        self._dirs = np.empty((n, 3), dtype=np.float32)
        self._tmp = np.empty(n, dtype=np.float32)
        self._shade = np.empty(n, dtype=np.float32)
        self._lut_index = np.empty(n, dtype=np.int32)

    def render(self, pose: Pose) -> Frame:
        """Render the view from ``pose``; see :class:`Frame` for the arrays returned."""
        cam = self.camera
        h, w = cam.height, cam.width
        # World ray directions u * right + v * down + forward, one component at a time: a
        # matmul would go through BLAS, whose thread pool costs more than it saves here.
        axes = camera_axes(pose.yaw, pose.tilt).astype(np.float32)
        for j in range(3):
            np.multiply(self._ray_u, axes[j, 0], out=self._dirs[:, j])
            np.multiply(self._ray_v, axes[j, 1], out=self._tmp)
            np.add(self._tmp, axes[j, 2], out=self._tmp)
            np.add(self._dirs[:, j], self._tmp, out=self._dirs[:, j])
        self._origin[:] = (pose.x, cam.height_m, pose.z)
        hit = self._scene.run(self._origins, self._dirs, output=1)
        prim, tfar = hit["primID"], hit["tfar"]

        depth = np.where((tfar >= cam.min_depth_m) & (tfar <= cam.max_depth_m), tfar, np.float32(0.0))
        semantic = np.take(self._label, prim)
        instance = np.take(self._instance, prim)

        # Headlight |cos| between ray d and unit normal n: the hit lies at z-depth t on
        # the triangle's plane, whose distance from the camera is D = |n . (hit - o)| =
        # t |n . d|, so |cos| = |n . d| / |d| = D / (t |d|). D is per triangle (cheap
        # to refresh per frame), which saves a per-pixel normal gather and dot product.
        origin = self._origin.astype(np.float64)
        self._plane_dist[:-1] = np.abs(np.einsum("ij,j->i", self._normal, origin) - self._plane_offset)
        shade = np.take(self._plane_dist, prim, out=self._shade)
        shade *= self._inv_ray_len
        shade /= tfar
        np.fmin(shade, np.float32(1.0), out=shade)  # float error, and a hit at t = 0
        shade *= np.float32(self.shading.levels - 1)
        shade += np.float32(0.5)
        index = self._lut_index
        np.copyto(index, shade, casting="unsafe")  # truncation after +0.5: rounding
        index += np.take(self._colour_id, prim) * np.int32(self.shading.levels)
        rgb = np.take(self._shade_lut, index).view(np.uint8).reshape(-1, 4)[:, :3]

        return Frame(
            rgb=np.ascontiguousarray(rgb).reshape(h, w, 3),
            depth=depth.reshape(h, w),
            semantic=semantic.reshape(h, w),
            instance=instance.reshape(h, w),
        )


def median_render_ms(
    renderer: Renderer, poses: Sequence[Pose], repeats: int = 1, clock: Callable[[], float] = time.perf_counter
) -> float:
    """Median milliseconds of one :meth:`Renderer.render` call over ``repeats`` passes
    through ``poses``, after one untimed warm-up frame. ``clock`` (seconds) is wall time by
    default; ``time.thread_time`` gives CPU time, steadier on a shared machine."""
    if not poses:
        raise ValueError("median_render_ms needs at least one pose")
    renderer.render(poses[0])
    times = []
    for _ in range(repeats):
        for pose in poses:
            t0 = clock()
            renderer.render(pose)
            times.append(1000.0 * (clock() - t0))
    return statistics.median(times)
