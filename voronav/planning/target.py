"""Target handling (``agent.target.*``): which detections of the goal category the agent
goes for and when it may stop there.

``first`` is the paper's behaviour (Algorithm 1): the first detection above the detector's
threshold that lands on the map is the goal, and the agent stops on arrival.

``verified`` is target-centric, after ApexNav's confidence fusion and target memory
(arXiv 2504.14478): every detection of the goal category in a frame is assigned to a
candidate object (a place on the floor, within ``merge_radius_m``), whose evidence
accumulates over frames: the confidence of each view that detected it, and from close by
(``close_range_m``) the views that detected it and those that had it in the frame but did
not. A candidate is confirmed by ``confirm_views`` views of mean confidence at least
``confirm_confidence``, or by at least ``confirm_close_hits`` close detections that
outnumber its close misses. It is dropped, and marked on the map so that it is not chased
again, when its close misses (at least ``close_misses``) outweigh its close detections,
each of which weighs ``hit_weight`` misses (a true object is missed from close by about as
often as it is detected, a false one is hardly ever detected there), or when
``max_verify_steps`` steps at it settle nothing. Between the two (detected from close by,
but not often enough) the agent keeps looking: stopping at a false target ends the
episode, so confirming asks more than keeping. The agent stops only at a
confirmed candidate; arrived at an unconfirmed one, it turns to keep it in view until it
is confirmed or dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy import ndimage

from voronav.geometry.camera import CameraConfig, camera_axes, pixel_rays
from voronav.geometry.masks import EIGHT
from voronav.geometry.pose import Pose, wrap_angle
from voronav.sim.actions import Action

TargetMode = Literal["auto", "first", "verified"]


@dataclass(frozen=True)
class TargetConfig:
    """Settings of target handling (see the module doc); lengths in metres.

    ``mode``: "first", "verified", or "auto" (each agent's default: voronav-plus verifies,
    the paper's agents and the baselines take the first detection). ``min_confidence``:
    detections scored below it are ignored (in both modes; 0 keeps all the detector
    reports)."""

    mode: TargetMode = "auto"
    min_confidence: float = 0.0
    merge_radius_m: float = 1.0
    confirm_views: int = 3
    confirm_confidence: float = 0.6
    confirm_close_hits: int = 2
    close_range_m: float = 2.0
    # How much one close detection outweighs one close miss, the ratio of their log-likelihood
    # ratios: a true object is detected from close by with recall about 0.55 (0.62 / 0.38 for
    # large / medium objects within 2 m, benchmarks/calibration_check.py), a look-alike about
    # 0.1 (the calibrated detector's close confusion rate): log(0.55 / 0.1) / -log(0.45 / 0.9)
    # = 2.5. 1 counts them alike (the first version of this mode). It protects candidates
    # from being dropped only: confirming by close looks still takes more detections than misses.
    hit_weight: float = 2.5
    # Close misses before a candidate with no close detection is dropped: each halves its odds
    # (0.45 / 0.9 above), so 4 leave a true object 1 : 16 against a look-alike. The first
    # version dropped after 2, which lost true objects the detector missed twice in a row.
    close_misses: int = 4
    max_verify_steps: int = 12
    facing_deg: float = 15.0  # a candidate this close to straight ahead counts as faced

    def __post_init__(self) -> None:
        if self.mode not in ("auto", "first", "verified"):
            raise ValueError(f"agent.target.mode: expected auto, first or verified, got {self.mode!r}")
        for name in ("min_confidence", "confirm_confidence"):
            if not 0 <= getattr(self, name) <= 1:
                raise ValueError(f"agent.target.{name} must be in [0, 1], got {getattr(self, name)!r}")
        for name in ("merge_radius_m", "close_range_m", "facing_deg", "hit_weight"):
            if not getattr(self, name) > 0:
                raise ValueError(f"agent.target.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("confirm_views", "confirm_close_hits", "close_misses", "max_verify_steps"):
            if not getattr(self, name) >= 1:
                raise ValueError(f"agent.target.{name} must be >= 1, got {getattr(self, name)!r}")


@dataclass
class Candidate:
    """One place the detector reported the goal category: floor position ``xz`` (metres, the
    running mean of its detections), ``height_m`` (mean height of its points), each detecting
    view's confidence, close-range detections and misses, and the steps spent verifying it."""

    xz: np.ndarray
    height_m: float
    confidences: list[float] = field(default_factory=list)
    close_hits: int = 0
    close_misses: int = 0
    verify_steps: int = 0
    dropped: bool = False

    @property
    def fused_confidence(self) -> float:
        """Mean confidence over the views that detected it (0 before any)."""
        return float(np.mean(self.confidences)) if self.confidences else 0.0

    def confirmed(self, config: TargetConfig) -> bool:
        if self.dropped:
            return False
        by_views = len(self.confidences) >= config.confirm_views and self.fused_confidence >= config.confirm_confidence
        close = self.close_hits >= config.confirm_close_hits and self.close_hits > self.close_misses
        return by_views or close

    def outweighed(self, config: TargetConfig) -> bool:
        """Whether its close misses (at least ``close_misses``) outweigh its close detections,
        each worth ``hit_weight`` misses: the drop rule."""
        return self.close_misses >= config.close_misses and self.close_misses > config.hit_weight * self.close_hits


def frame_detections(labels: np.ndarray, confidence: np.ndarray, depth: np.ndarray, target: int,
                     pose: Pose, camera: CameraConfig, stride: int = 1,
                     rays: np.ndarray | None = None) -> list[tuple[np.ndarray, float, float]]:
    """The goal category's detections in one frame, one per connected image region of
    ``labels == target`` with a depth reading: (floor position (2,) metres (x, z), mean
    height metres, mean confidence). ``labels``, ``confidence``, ``depth`` (H, W) as the
    camera's frame; only every ``stride``-th pixel (offset stride // 2, the map's samples)
    is read. ``rays``: :func:`pixel_rays` of ``camera``, when cached by the caller."""
    read = np.s_[stride // 2 :: stride, stride // 2 :: stride]
    d = np.asarray(depth, dtype=float).reshape(labels.shape)[read]
    hit = (labels[read] == target) & (d > 0)
    if not hit.any():
        return []
    regions, n = ndimage.label(hit, structure=EIGHT)
    rays = pixel_rays(camera) if rays is None else rays
    points = rays[read] * d[..., None]
    world = points @ camera_axes(pose.yaw, pose.tilt).T + np.array([pose.x, camera.height_m, pose.z])
    conf = confidence[read]
    out = []
    for k in range(1, n + 1):
        inside = regions == k
        p = world[inside]
        out.append((np.median(p[:, [0, 2]], axis=0), float(p[:, 1].mean()), float(conf[inside].mean())))
    return out


def in_view(point: np.ndarray, pose: Pose, camera: CameraConfig, depth: np.ndarray, stride: int = 1,
            margin_px: int = 2, occluder_m: float = 0.5) -> bool:
    """Whether the world point (x, y up, z) metres falls inside the frame (``margin_px``
    from its edges) and nothing in ``depth`` (H, W) z-depth metres, read at every
    ``stride``-th pixel (offset stride // 2), lies more than ``occluder_m`` in front of it
    around its pixel. Without a reading there (nearer than the camera's minimum range) it
    cannot tell: False."""
    axes = camera_axes(pose.yaw, pose.tilt)
    local = axes.T @ (np.asarray(point, dtype=float) - np.array([pose.x, camera.height_m, pose.z]))
    if local[2] <= 1e-6:
        return False
    f = camera.focal_px
    u, v = f * local[0] / local[2] + camera.width / 2.0, f * local[1] / local[2] + camera.height / 2.0
    if not (margin_px <= u < camera.width - margin_px and margin_px <= v < camera.height - margin_px):
        return False
    d = np.asarray(depth, dtype=float).reshape(camera.height, camera.width)[stride // 2 :: stride, stride // 2 :: stride]
    row, col = int((v - stride // 2) / stride), int((u - stride // 2) / stride)
    window = d[max(row - 1, 0): row + 2, max(col - 1, 0): col + 2]
    window = window[window > 0]
    return window.size > 0 and float(window.max()) >= local[2] - occluder_m


class TargetTracker:
    """Per-object evidence of the goal category over an episode (the ``verified`` mode)."""

    def __init__(self, config: TargetConfig, camera: CameraConfig, stride: int = 1):
        self.config = config
        self.camera = camera
        self.stride = stride
        self._rays = pixel_rays(camera)
        self.candidates: list[Candidate] = []

    def reset(self) -> None:
        self.candidates = []

    def observe(self, labels: np.ndarray, confidence: np.ndarray, depth: np.ndarray, target: int,
                pose: Pose) -> list[Candidate]:
        """Add one frame's evidence; returns the candidates dropped by it. ``labels`` (H, W)
        map-category indices, ``confidence`` (H, W) in [0, 1], ``depth`` (H, W) z-depth metres,
        all read at the tracker's sampled pixels (``stride``, as the map)."""
        cfg = self.config
        seen: dict[int, float] = {}
        for xz, height, conf in frame_detections(labels, confidence, depth, target, pose, self.camera, self.stride,
                                                 self._rays):
            index = self._nearest(xz)
            if index is None:
                self.candidates.append(Candidate(xz, height))
                index = len(self.candidates) - 1
            else:
                c = self.candidates[index]
                n = len(c.confidences)
                c.xz = (c.xz * n + xz) / (n + 1)
                c.height_m = (c.height_m * n + height) / (n + 1)
            seen[index] = max(seen.get(index, 0.0), conf)
        dropped = []
        agent = np.array([pose.x, pose.z])
        for index, c in enumerate(self.candidates):
            if c.dropped:
                continue
            close = float(np.linalg.norm(c.xz - agent)) <= cfg.close_range_m
            if index in seen:
                c.confidences.append(seen[index])
                c.close_hits += close
            elif close and in_view(np.array([c.xz[0], c.height_m, c.xz[1]]), pose, self.camera, depth, self.stride):
                c.close_misses += 1
                if c.outweighed(cfg) and not c.confirmed(cfg):
                    c.dropped = True
                    dropped.append(c)
        return dropped

    def _nearest(self, xz: np.ndarray) -> int | None:
        """Index of the candidate (dropped ones too: their place stays marked) nearest ``xz``
        within ``merge_radius_m``, or None."""
        best, best_d = None, self.config.merge_radius_m
        for index, c in enumerate(self.candidates):
            d = float(np.linalg.norm(c.xz - xz))
            if d <= best_d:
                best, best_d = index, d
        return best

    def nearest_live(self, pose: Pose) -> Candidate | None:
        """The candidate not dropped nearest the agent, or None."""
        live = [c for c in self.candidates if not c.dropped]
        if not live:
            return None
        return min(live, key=lambda c: float(np.hypot(c.xz[0] - pose.x, c.xz[1] - pose.z)))

    def at_target(self, pose: Pose, last_action: int | None) -> tuple[Action, Candidate | None]:
        """What to do in the stop band of the mapped target: Stop at a confirmed candidate (or
        where no candidate is known: nothing left to check), else turn to keep the nearest
        unconfirmed one in view, alternating sides while it is ahead. Also returns a
        candidate given up on after ``max_verify_steps`` (dropped now), or None."""
        c = self.nearest_live(pose)
        if c is None or c.confirmed(self.config):
            return Action.STOP, None
        c.verify_steps += 1
        if c.verify_steps > self.config.max_verify_steps:
            c.dropped = True
            return Action.TURN_RIGHT, c
        dx, dz = c.xz[0] - pose.x, c.xz[1] - pose.z
        # heading yaw faces (sin yaw, cos yaw) in (x, z); positive bearings are to the right
        bearing = wrap_angle(math.atan2(dx, dz) - pose.yaw)
        if abs(math.degrees(bearing)) > self.config.facing_deg:
            return (Action.TURN_RIGHT if bearing > 0 else Action.TURN_LEFT), None
        return (Action.TURN_LEFT if last_action == int(Action.TURN_RIGHT) else Action.TURN_RIGHT), None
