"""The agents of ``voronav eval --agent``: one navigation loop, different goal selectors."""

from __future__ import annotations

from dataclasses import dataclass, field

from voronav.graph.config import RVGConfig
from voronav.mapping.config import MapConfig
from voronav.perception.detector import GroundTruthDetector
from voronav.planning.local_policy import LocalPolicyConfig
from voronav.planning.navigator import NavigatorConfig, Navigator
from voronav.planning.selectors import FrontierSelector, RandomSelector, SelectorConfig, VoronoiSelector


@dataclass(frozen=True)
class AgentConfig:
    """Settings of the agent side: map, graph, local policy, loop and goal selection."""

    map: MapConfig = field(default_factory=MapConfig)
    rvg: RVGConfig = field(default_factory=RVGConfig)
    policy: LocalPolicyConfig = field(default_factory=LocalPolicyConfig)
    navigator: NavigatorConfig = field(default_factory=NavigatorConfig)
    selector: SelectorConfig = field(default_factory=SelectorConfig)

    def __post_init__(self) -> None:
        for name, value in (("rvg.cell_m", self.rvg.cell_m), ("policy.cell_m", self.policy.cell_m)):
            if abs(value - self.map.cell_m) > 1e-12:
                raise ValueError(f"agent.{name} is {value} but agent.map.cell_m is {self.map.cell_m}: they must match")


def _selectors(config: AgentConfig):
    return {
        "random": lambda: RandomSelector(config.selector),
        "frontier": lambda: FrontierSelector(config.selector),
        "voronoi": lambda: VoronoiSelector(config.selector, config.rvg),
    }


AGENT_NAMES: tuple[str, ...] = ("random", "frontier", "voronoi")


def make_agent(name: str, settings) -> Navigator:
    """Build agent ``name`` (one of AGENT_NAMES) from a :class:`voronav.settings.Settings`:
    its ``agent`` section, the simulator's camera and semantic label ids. Episodes are seeded
    through ``Agent.reset``."""
    from voronav.sim.env import label_vocabulary

    config, camera, label_names = settings.agent, settings.env.camera, label_vocabulary().names
    selectors = _selectors(config)
    if name not in selectors:
        raise ValueError(f"unknown agent {name!r}; expected one of {', '.join(AGENT_NAMES)}")
    detector = GroundTruthDetector(label_names, config.map.categories)
    return Navigator(name, selectors[name](), detector, camera, config.map, config.policy, config.navigator)
