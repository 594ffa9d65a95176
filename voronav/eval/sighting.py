"""The harness's ground truth for the failure taxonomy (paper appendix B.2).

While an episode runs, the harness checks in every frame whether a true goal object is
visible (:func:`target_visible`, from the frame's instance ids and depth); at the end it
checks whether the places the agent took for the target lie near a true goal object's
footprint (:func:`detection_correct`), and how many of the candidates it set out for were
not goal objects (:func:`count_false_targets`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from skimage.measure import points_in_poly

from voronav.eval.metrics import EvalConfig
from voronav.sim.categories import GOAL_CATEGORIES
from voronav.sim.env import ObjectNavEnv
from voronav.sim.house import House, HouseObject
from voronav.sim.renderer import PixelGrid


def goal_objects(house: House, category: str) -> list[HouseObject]:
    """Every object of the house that counts as ``category`` (reachable or not)."""
    return house.objects_of_type(*GOAL_CATEGORIES[category])


def goal_instance_ids(env: ObjectNavEnv, category: str) -> np.ndarray:
    """(K,) int32 instance ids (as in ``obs["instance"]``) of the objects that count as ``category``."""
    types = GOAL_CATEGORIES[category]
    return np.array([k + 1 for k, t in enumerate(env.mesh.object_types) if t in types], dtype=np.int32)


def sighting_pixels(width: int, config: EvalConfig) -> PixelGrid:
    """The pixels :func:`target_visible` reads in frames ``width`` pixels wide: the centre of
    each k x k block, k such that about ``seen_width_px`` columns remain. Centres, as the
    semantic map samples its blocks (:func:`agent_pixels`): at the default 640 px and
    ``agent.map.downscale=4`` they are the pixels the env casts anyway, and the check casts
    nothing more (it cast a second grid each step until the target was seen, 15 % of an
    evaluation's time, docs/performance.md)."""
    k = max(1, width // config.seen_width_px)
    return PixelGrid(k, k // 2)


def target_visible(instance: np.ndarray, depth: np.ndarray, goal_ids: np.ndarray, config: EvalConfig) -> bool:
    """Whether a goal object is in view: ``instance`` (H, W) int ids, ``depth`` (H, W) or
    (H, W, 1) metres (0 = no reading), ``goal_ids`` (K,) the goal instance ids. See
    :class:`EvalConfig` for the thresholds."""
    if goal_ids.size == 0:
        return False
    grid = sighting_pixels(instance.shape[1], config)
    read = np.s_[grid.offset :: grid.stride, grid.offset :: grid.stride]
    ids = instance[read]
    d = depth.reshape(instance.shape)[read]
    hit = np.isin(ids, goal_ids) & (d > 0) & (d <= config.seen_max_depth_m)
    count = int(np.count_nonzero(hit))
    return count > 0 and count >= config.seen_min_fraction * hit.size


def footprint_distance(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """(N,) metres from world points (N, 2) (x, z) to a closed polygon (M, 2): 0 inside,
    else the distance to the nearest edge."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    a = np.asarray(polygon, dtype=float)
    b = np.roll(a, -1, axis=0)
    ab = b - a  # (M, 2) edges
    ap = points[:, None, :] - a[None]  # (N, M, 2)
    t = np.clip(np.einsum("nmk,mk->nm", ap, ab) / np.maximum(np.einsum("mk,mk->m", ab, ab), 1e-12), 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    d = np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)
    d[points_in_poly(points, a)] = 0.0
    return d


def detection_correct(points: Sequence[tuple[float, float]], objects: Sequence[HouseObject], radius_m: float) -> bool | None:
    """Whether the agent's target points (world (x, z)) mark a true goal object: at least half
    of them within ``radius_m`` of some object's footprint. None when there are no points."""
    if len(points) == 0:
        return None
    return bool(np.mean(goal_distance_m(points, objects) <= radius_m) >= 0.5)



def goal_distance_m(points: Sequence[tuple[float, float]], objects: Sequence[HouseObject]) -> np.ndarray:
    """(N,) metres from each world point (x, z) to the nearest footprint of ``objects``
    (inf when there are none)."""
    if len(points) == 0 or not objects:
        return np.full(len(points), np.inf)
    return np.min([footprint_distance(np.asarray(points), o.footprint()) for o in objects], axis=0)


def count_false_targets(points: Sequence[tuple[float, float]], objects: Sequence[HouseObject], radius_m: float) -> int:
    """How many of the target candidates an agent set out for (world (x, z), one per chase)
    lie farther than ``radius_m`` from every true goal object's footprint."""
    return int(np.count_nonzero(goal_distance_m(points, objects) > radius_m))
