"""All settings of a voronav run in one typed tree: each field is the config dataclass of
one pipeline stage. ``voronav config`` prints it; ``--config FILE.yaml`` and
``--set section.field=value`` change it.

Settings are checked when loaded: types by :mod:`voronav.config`, ranges by each stage's
config class, and here (:data:`_RANGES`) the ranges of the camera and motion settings, whose
classes hold no checks of their own, and the rules that tie sections together. An error
names the key, what is allowed and what was given, so a bad value fails before any episode.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any
from dataclasses import dataclass, field

from voronav.config import apply_overrides, load_yaml
from voronav.planning.agents import AgentConfig
from voronav.reasoning.config import LLMConfig
from voronav.eval.metrics import EvalConfig
from voronav.sim.env import EnvConfig
from voronav.sim.episode_config import EpisodeConfig
from voronav.sim.generator import GeneratorConfig


# (dotted key, whether its value v is allowed given all settings s, what is allowed)
_RANGES: tuple[tuple[str, Callable[[object, Settings], bool], str], ...] = (
    ("env.camera.width", lambda v, s: v >= 1, "an integer >= 1 (pixels)"),
    ("env.camera.height", lambda v, s: v >= 1, "an integer >= 1 (pixels)"),
    ("env.camera.hfov_deg", lambda v, s: 0 < v < 180, "degrees in (0, 180)"),
    ("env.camera.height_m", lambda v, s: v > 0, "metres > 0"),
    ("env.camera.min_depth_m", lambda v, s: v >= 0, "metres >= 0"),
    ("env.camera.max_depth_m", lambda v, s: v > s.env.camera.min_depth_m, "metres > env.camera.min_depth_m"),
    ("env.forward_m", lambda v, s: v > 0, "metres > 0"),
    ("env.turn_deg", lambda v, s: 0 < v <= 180, "degrees in (0, 180]"),
    ("env.tilt_step_deg", lambda v, s: 0 < v <= 90, "degrees in (0, 90]"),
    ("env.min_tilt_deg", lambda v, s: -90 <= v <= 0, "degrees in [-90, 0]"),
    ("env.max_tilt_deg", lambda v, s: 0 <= v <= 90, "degrees in [0, 90]"),
    ("env.max_steps", lambda v, s: v >= 1, "an integer >= 1"),
    # The map samples every downscale-th pixel of the frame (voronav.mapping.semantic_map).
    ("agent.map.downscale", lambda v, s: s.env.camera.width % v == 0 and s.env.camera.height % v == 0,
     "a divisor of env.camera.width and env.camera.height"),
)


def _value(settings: Settings, key: str):
    value = settings
    for name in key.split("."):
        value = getattr(value, name)
    return value


@dataclass(frozen=True)
class Settings:
    env: EnvConfig = field(default_factory=EnvConfig)  # agent, camera, actions, step limit
    episodes: EpisodeConfig = field(default_factory=EpisodeConfig)  # goals, success rule, navigable grid
    generator: GeneratorConfig = field(default_factory=GeneratorConfig)  # procedural houses
    agent: AgentConfig = field(default_factory=AgentConfig)  # map, RVG, local policy, goal selection
    reasoning: LLMConfig = field(default_factory=LLMConfig)  # semantic scorer: minilm or openai:MODEL
    eval: EvalConfig = field(default_factory=EvalConfig)  # metric constants, failure-taxonomy thresholds
    # Settings of agents and scorers from outside the project, free-form (docs/agents.md):
    # `--set extensions.my_agent.radius_m=1.5`. They are part of the run id like every other.
    extensions: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for key, allowed, what in _RANGES:
            value = _value(self, key)
            if isinstance(value, float) and not math.isfinite(value) or not allowed(value, self):
                raise ValueError(f"{key}: expected {what}, got {value!r}")

    @property
    def navgrid(self):
        return self.episodes.navgrid


def load_settings(path: str | None = None, overrides: list[str] | None = None) -> Settings:
    """Defaults, then the YAML file at ``path`` (if any), then ``overrides`` (NAME=VALUE)."""
    settings = load_yaml(Settings, path) if path else Settings()
    return apply_overrides(settings, overrides) if overrides else settings
