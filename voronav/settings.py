"""All settings of a voronav run in one typed tree: each field is the config dataclass of
one pipeline stage. ``voronav config`` prints it; ``--config FILE.yaml`` and
``--set section.field=value`` change it."""

from __future__ import annotations

from dataclasses import dataclass, field

from voronav.config import apply_overrides, load_yaml
from voronav.planning.agents import AgentConfig
from voronav.reasoning.config import LLMConfig
from voronav.eval.metrics import EvalConfig
from voronav.sim.env import EnvConfig
from voronav.sim.episodes import EpisodeConfig
from voronav.sim.generator import GeneratorConfig


@dataclass(frozen=True)
class Settings:
    env: EnvConfig = field(default_factory=EnvConfig)  # agent, camera, actions, step limit
    episodes: EpisodeConfig = field(default_factory=EpisodeConfig)  # goals, success rule, navigable grid
    generator: GeneratorConfig = field(default_factory=GeneratorConfig)  # procedural houses
    agent: AgentConfig = field(default_factory=AgentConfig)  # map, RVG, local policy, goal selection
    reasoning: LLMConfig = field(default_factory=LLMConfig)  # semantic scorer: minilm or openai:MODEL
    eval: EvalConfig = field(default_factory=EvalConfig)  # metric constants, failure-taxonomy thresholds

    @property
    def navgrid(self):
        return self.episodes.navgrid


def load_settings(path: str | None = None, overrides: list[str] | None = None) -> Settings:
    """Defaults, then the YAML file at ``path`` (if any), then ``overrides`` (NAME=VALUE)."""
    settings = load_yaml(Settings, path) if path else Settings()
    return apply_overrides(settings, overrides) if overrides else settings
