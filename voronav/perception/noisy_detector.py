"""Ground truth with a detector's mistakes, for the failure study (paper appendix B.2).

Detection failures, "the agent mistakenly identifies non-target items as targets or
overlooks the actual targets", are the paper's most common failure on HM3D. This
detector reproduces them on the simulator's exact masks, per object instance: a missed
object drops out of the label image, a confused one is painted as a similar category,
and now and then some object in view is painted as a random category (a false positive).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from voronav.mapping.config import category_lookup
from voronav.sim.env import frames_at

# Categories a detector mixes up, both ways round (names of map categories).
DEFAULT_CONFUSIONS: tuple[tuple[str, str], ...] = (
    ("sofa", "chair"),
    ("bed", "sofa"),
    ("chair", "stool"),
    ("tv", "painting"),
    ("toilet", "sink"),
    ("dining table", "desk"),
    ("coffee table", "side table"),
)


@dataclass(frozen=True)
class NoiseConfig:
    """Error rates of :class:`NoisyGroundTruthDetector`.

    ``p_miss``: chance an object instance in view is not detected. ``p_confuse``: chance a
    detected instance whose category has partners in ``confusions`` is labelled as one of
    them instead. ``p_false_positive``: chance per frame that one object instance in view
    (of any type, also one no category covers) is labelled as a random other category.
    ``per_frame``: True redraws every frame, like a detector with independent per-image
    errors; False fixes each instance's miss / confusion for the episode, like a detector
    that always fails on the same object.
    """

    p_miss: float = 0.1
    p_confuse: float = 0.05
    p_false_positive: float = 0.02
    confusions: tuple[tuple[str, str], ...] = DEFAULT_CONFUSIONS
    per_frame: bool = True

    def __post_init__(self) -> None:
        for name in ("p_miss", "p_confuse", "p_false_positive"):
            value = getattr(self, name)
            if not 0 <= value <= 1:
                raise ValueError(f"NoiseConfig.{name} must be a probability in [0, 1], got {value!r}")
        for pair in self.confusions:
            if len(pair) != 2 or pair[0] == pair[1]:
                raise ValueError(f"NoiseConfig.confusions: expected pairs of two different categories, got {pair!r}")


@dataclass
class NoiseEvents:
    """What the last frame's noise did: instance ids missed, instance id -> (true, painted)
    category index for confusions and false positives."""

    missed: list[int] = field(default_factory=list)
    confused: dict[int, tuple[int, int]] = field(default_factory=dict)
    false_positive: dict[int, tuple[int, int]] = field(default_factory=dict)


class NoisyGroundTruthDetector:
    """The simulator's semantic frame turned into map-category labels, with misses,
    confusions and false positives drawn per object instance (a :class:`Detector`).

    Needs the observation's ``semantic`` and ``instance`` (H, W) int32 frames (instance 0 =
    structure or nothing, k + 1 = object k). Draws are keyed by (episode seed, frame number,
    instance id), so a run is reproducible given the seed and the frame sequence; call
    :meth:`reset` with each episode's seed.
    """

    def __init__(
        self, label_names: Sequence[str], categories: Sequence[str], config: NoiseConfig | None = None, seed: int = 0
    ):
        self.config = config or NoiseConfig()
        self._lut = category_lookup(label_names, categories)
        self._n_categories = len(categories)
        index = {c: i for i, c in enumerate(categories)}
        partners: list[set[int]] = [set() for _ in categories]
        for a, b in self.config.confusions:
            if a in index and b in index:  # pairs outside this map's categories cannot occur
                partners[index[a]].add(index[b])
                partners[index[b]].add(index[a])
        self._partners = [np.array(sorted(p), dtype=np.int32) for p in partners]
        self.last_events = NoiseEvents()
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """Start an episode: draws restart from ``seed`` (an integer >= 0) at frame 0."""
        if int(seed) < 0:
            raise ValueError(f"NoisyGroundTruthDetector seed must be >= 0, got {seed!r}")
        self._seed = int(seed)
        self._frame = 0
        self.last_events = NoiseEvents()

    def labels(self, observation: dict) -> np.ndarray:
        """(H, W) int32 map-category index per pixel, -1 where no category is (reported) seen."""
        for key in ("semantic", "instance"):
            if key not in observation:
                raise KeyError(
                    f"NoisyGroundTruthDetector needs the observation's {key!r} frame; got keys {sorted(observation)}")
        # Every pixel: which instances are in view decides the draws, also at pixels the map skips.
        observation = frames_at(observation)
        semantic, instance = np.asarray(observation["semantic"]), np.asarray(observation["instance"])
        if semantic.shape != instance.shape or semantic.ndim != 2:
            raise ValueError(
                f"'semantic' {semantic.shape} and 'instance' {instance.shape} must be the same (H, W) shape")
        if instance.size and instance.min() < 0:
            raise ValueError(f"'instance' ids must be >= 0, got {instance.min()}")
        cfg = self.config
        truth = self._lut[semantic]
        present = np.flatnonzero(np.bincount(instance.ravel()))
        present = present[present > 0]
        # Each instance's true category (all its pixels share one object type).
        category = np.full(int(instance.max(initial=0)) + 1, -1, dtype=np.int32)
        category[instance.ravel()] = truth.ravel()
        painted = category.copy()
        events = NoiseEvents()
        # Random streams: (seed, frame + 1, instance) per instance, (seed, frame + 1, 0) for the
        # frame's false positive; frame key 0 holds the per-episode instance draws.
        frame_key = self._frame + 1
        instance_key = frame_key if cfg.per_frame else 0
        for inst in present.tolist():
            true = int(category[inst])
            if true < 0:
                continue
            rng = np.random.default_rng([self._seed, instance_key, inst])
            if rng.random() < cfg.p_miss:
                painted[inst] = -1
                events.missed.append(inst)
            elif len(self._partners[true]) and rng.random() < cfg.p_confuse:
                painted[inst] = rng.choice(self._partners[true])
                events.confused[inst] = (true, int(painted[inst]))
        frame_rng = np.random.default_rng([self._seed, frame_key, 0])
        if len(present) and self._n_categories > 1 and frame_rng.random() < cfg.p_false_positive:
            inst = int(frame_rng.choice(present))
            choices = np.setdiff1d(np.arange(self._n_categories), [category[inst]])
            painted[inst] = frame_rng.choice(choices)
            events.false_positive[inst] = (int(category[inst]), int(painted[inst]))
        self._frame += 1
        self.last_events = events
        return np.where(instance > 0, painted[instance], truth).astype(np.int32)
