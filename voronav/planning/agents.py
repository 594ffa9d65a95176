"""The agents of ``voronav eval --agent``: one navigation loop, different goal selectors."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from voronav.graph.config import RVGConfig
from voronav.mapping.config import MapConfig
from voronav.perception.calibrated_detector import CalibratedDetector, CalibrationConfig
from voronav.perception.detector import GroundTruthDetector
from voronav.perception.noisy_detector import NoiseConfig, NoisyGroundTruthDetector
from voronav.planning.floors import DOWN, UP, FloorsConfig
from voronav.planning.local_policy import LocalPolicyConfig
from voronav.planning.navigator import Navigator, NavigatorConfig
from voronav.planning.plus import PlusConfig
from voronav.planning.recovery import RecoveryConfig
from voronav.planning.scoring import NeutralScorer
from voronav.planning.target import TargetConfig
from voronav.planning.selectors import (
    FrontierSelector,
    L3MVNSelector,
    RandomSelector,
    SelectorConfig,
    VoronoiSelector,
)


@dataclass(frozen=True)
class AgentConfig:
    """Settings of the agent side: map, graph, local policy, loop and goal selection."""

    map: MapConfig = field(default_factory=MapConfig)
    rvg: RVGConfig = field(default_factory=RVGConfig)
    policy: LocalPolicyConfig = field(default_factory=LocalPolicyConfig)
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    plus: PlusConfig = field(default_factory=PlusConfig)  # only voronav-plus reads it
    navigator: NavigatorConfig = field(default_factory=NavigatorConfig)
    selector: SelectorConfig = field(default_factory=SelectorConfig)
    # Where masks come from: "ground_truth" (simulator semantics, the paper's appendix B.3
    # setting), "noisy" (ground truth with the fixed-rate noise model below), "calibrated"
    # (ground truth with a detector model whose errors follow published detectors', see
    # voronav/perception/calibrated_detector.py) or "grounded_sam" (Grounding DINO + SAM on
    # the RGB frames, weights from the two local paths).
    detector: str = "ground_truth"
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    calibration: CalibrationConfig = field(default_factory=CalibrationConfig)
    target: TargetConfig = field(default_factory=TargetConfig)
    grounding_dino_path: str = ""
    sam_path: str = ""
    # Floor-aware navigation: one map per floor, stairs as ways to other floors (mode auto: on
    # for voronav-plus; the paper's agents keep their single 2D map). voronav/planning/floors.py
    floors: FloorsConfig = field(default_factory=FloorsConfig)

    def __post_init__(self) -> None:
        if self.detector not in DETECTORS:
            raise ValueError(f"agent.detector: expected one of {', '.join(DETECTORS)}, got {self.detector!r}")
        if self.detector == "grounded_sam" and not (self.grounding_dino_path and self.sam_path):
            raise ValueError("agent.detector grounded_sam needs agent.grounding_dino_path and agent.sam_path "
                             "(local folders or Hugging Face cache ids of the weights)")
        for name, value in (("rvg.cell_m", self.rvg.cell_m), ("policy.cell_m", self.policy.cell_m)):
            if abs(value - self.map.cell_m) > 1e-12:
                raise ValueError(f"agent.{name} is {value} but agent.map.cell_m is {self.map.cell_m}: they must match")
        # One robot: the map's footprint and collision marks, the graph's erosion and the planner's clearance.
        for name, value in (("rvg.agent_radius_m", self.rvg.agent_radius_m),
                            ("policy.agent_radius_m", self.policy.agent_radius_m)):
            if abs(value - self.map.agent_radius_m) > 1e-12:
                raise ValueError(f"agent.{name} is {value} but agent.map.agent_radius_m is {self.map.agent_radius_m}: "
                                 "they must match")


DETECTORS = ("ground_truth", "noisy", "calibrated", "grounded_sam")
# Agents whose agent.target.mode=auto verifies targets; the others take the first detection.
VERIFYING_AGENTS = ("voronav-plus",)
# Agents whose agent.floors.mode=auto maps floor by floor; the paper's keep one 2D map.
FLOOR_AWARE_AGENTS = ("voronav-plus",)

# Agents with a semantic scorer: (use path descriptions, use farsight descriptions); Table 2.
_SEMANTIC_AGENTS = {"voronav": (True, True), "voro-path": (True, False), "voro-farsight": (False, True)}
AGENT_NAMES: tuple[str, ...] = ("random", "frontier", "voronoi", "voronav", "l3mvn", "voro-path", "voro-farsight",
                                "voronav-plus", "shortest-path")


def make_scorer(reasoning, label_names, categories, use_path: bool = True, use_farsight: bool = True,
                settings=None):
    """The semantic scorer of ``reasoning.backend`` (:class:`voronav.reasoning.config.LLMConfig`):
    ``minilm`` (offline sentence embeddings), ``openai:MODEL`` (an OpenAI-compatible chat
    endpoint), ``local[:PATH]`` (a GGUF model on the llama.cpp server at ``reasoning.base_url``,
    :mod:`voronav.reasoning.local_server`), ``none`` (neutral), ``prior`` (the co-occurrence prior of ``reasoning.prior_path``),
    ``oracle`` (privileged), or a scorer from outside the project (a ``voronav.scorers`` entry
    point or ``MODULE:ATTR``: a factory called with ``settings``, the run's
    :class:`voronav.settings.Settings`, which ``use_path`` and ``use_farsight`` do not reach). Farsight views are captioned from the
    simulator's semantic frames (the built-in simulator's captioner)."""
    from voronav.reasoning import config as rc

    if rc.is_custom(reasoning.backend):
        return make_custom_scorer(reasoning.backend, settings)
    if reasoning.backend == rc.NONE_BACKEND:
        return NeutralScorer()
    if reasoning.backend == rc.ORACLE_BACKEND:
        from voronav.reasoning.oracle_scorer import OracleScorer

        return OracleScorer(reasoning.oracle_noise)
    if reasoning.backend == rc.PRIOR_BACKEND:
        from voronav.reasoning.cooccurrence import load_prior
        from voronav.reasoning.prior_scorer import PriorScorer

        return PriorScorer(load_prior(reasoning.prior_path), label_names, categories, use_path, use_farsight)
    from voronav.perception.captioner import SemanticCaptioner

    captioner = SemanticCaptioner(label_names) if use_farsight else None
    if reasoning.backend == rc.OFFLINE_BACKEND:
        from voronav.reasoning.embedding_scorer import EmbeddingScorer, EmbeddingScorerConfig

        return EmbeddingScorer(captioner=captioner, use_path=use_path, use_farsight=use_farsight,
                               config=EmbeddingScorerConfig(method=reasoning.minilm_method))
    from voronav.reasoning.llm_client import make_client
    from voronav.reasoning.llm_scorer import LLMScorer

    # openai:MODEL and local[:PATH] alike: a chat model behind an OpenAI-compatible endpoint.
    # make_client points a local backend at its loopback server (reasoning.base_url), asks for
    # the model file's name (the name that server reports) and caches answers by the file.
    return LLMScorer(make_client(reasoning), captioner, use_path=use_path, use_farsight=use_farsight)


def make_custom_scorer(backend: str, settings):
    """The scorer that factory ``backend`` (``voronav.scorers`` entry point or ``MODULE:ATTR``)
    builds from ``settings``; InputError, one line, when it cannot be imported or gives no
    scorer (an object with ``score(target, neighbors) -> ScoreResult``)."""
    from voronav.errors import InputError
    from voronav.registry import SCORER_GROUP, load_factory

    scorer = load_factory(backend, SCORER_GROUP, "scorer")(settings)
    if not callable(getattr(scorer, "score", None)):
        raise InputError(f"scorer {backend!r}: the factory returned a {type(scorer).__name__}, not a scorer (it lacks "
                         "score); expected a callable settings -> SemanticScorer (see voronav.planning.scoring)")
    return scorer


def scorer_backend(name: str, settings) -> str:
    """The scorer backend agent ``name`` uses under ``settings`` ("" for agents without one)."""
    return settings.reasoning.backend if name in _SEMANTIC_AGENTS or name in ("l3mvn", "voronav-plus") else ""


def make_agent(name: str, settings) -> Navigator:
    """Build agent ``name`` (one of AGENT_NAMES) from a :class:`voronav.settings.Settings`:
    its ``agent`` and ``reasoning`` sections, the simulator's camera and semantic label ids.
    Episodes are seeded through ``Agent.reset``."""
    from voronav.sim.env import label_vocabulary

    if name not in AGENT_NAMES:
        raise ValueError(f"unknown agent {name!r}; expected one of {', '.join(AGENT_NAMES)}")
    config, label_names = settings.agent, label_vocabulary().names
    if name == "shortest-path":  # privileged: follows the true geodesic (checks a tier's episodes)
        from voronav.planning.shortest_path import ShortestPathAgent, ShortestPathConfig

        return ShortestPathAgent(ShortestPathConfig(settings.env.forward_m, settings.env.turn_deg,
                                                    settings.episodes.success_distance_m))
    if name == "random":
        selector = RandomSelector(config.selector)
    elif name == "frontier":
        selector = FrontierSelector(config.selector)
    elif name == "voronoi":
        selector = VoronoiSelector(config.selector, config.rvg)
    elif name == "l3mvn":
        # L3MVN scores frontiers from the objects around them; it has no farsight images.
        selector = L3MVNSelector(config.selector, make_scorer(settings.reasoning, label_names, config.map.categories, True, False, settings))
    elif name == "voronav-plus":
        selector = VoronoiSelector(config.selector, config.rvg, make_scorer(settings.reasoning, label_names, config.map.categories, settings=settings), config.plus)
    else:
        use_path, use_farsight = _SEMANTIC_AGENTS[name]
        selector = VoronoiSelector(config.selector, config.rvg,
                                   make_scorer(settings.reasoning, label_names, config.map.categories, use_path, use_farsight, settings))
    return make_navigator(name, selector, settings)


def make_navigator(name: str, selector, settings) -> Navigator:
    """An agent named ``name`` made of the framework's navigation loop (semantic map, detector,
    local policy, look-arounds, target approach, recovery; :class:`Navigator`) and ``selector``,
    any :class:`voronav.planning.navigator.GoalSelector` (what an agent of one's own usually
    changes: examples/minimal_agent.py), all set up from ``settings`` (``agent.*`` sections)."""
    from voronav.sim.env import label_vocabulary

    config, camera, label_names = settings.agent, settings.env.camera, label_vocabulary().names
    floors = config.floors if config.floors.mode == "always" or (config.floors.mode == "auto" and name in FLOOR_AWARE_AGENTS) \
        else None
    map_config = config.map
    if floors is not None:  # the stairs on the map, walkable where the agent chooses to climb
        map_config = dataclasses.replace(map_config, categories=(*map_config.categories, UP, DOWN), walkable=(UP, DOWN),
                                         drop_m=floors.drop_m, drop_category=DOWN)
    if config.detector == "noisy":
        detector = NoisyGroundTruthDetector(label_names, map_config.categories, config.noise)
    elif config.detector == "calibrated":
        detector = CalibratedDetector(label_names, map_config.categories, config.calibration)
    elif config.detector == "grounded_sam":
        from voronav.perception.grounded_sam import GroundedSAMDetector

        detector = GroundedSAMDetector(config.grounding_dino_path, config.sam_path, map_config.categories)
    else:
        detector = GroundTruthDetector(label_names, map_config.categories)
    target = config.target
    if target.mode == "auto":
        target = dataclasses.replace(target, mode="verified" if name in VERIFYING_AGENTS else "first")
    return Navigator(name, selector, detector, camera, map_config, config.policy, config.navigator, config.recovery,
                     config.plus if name == "voronav-plus" else None, target, floors)
