"""What every navigation agent offers the evaluation harness.

The harness creates one agent per worker (``make_agent``), calls ``reset`` at the start of
each episode and ``act`` once per step with the environment's observation, until the
agent returns Stop or the step limit is hit; then it reads ``stats`` for the results file.
An agent whose ``privileged`` attribute is true (an analysis-only oracle) is also handed
the episode's goals after each env reset, through ``grant_oracle(GoalOracle)``, and its
results are marked ``privileged``. An agent whose ``uses_scorer`` attribute is true (one
that builds its scorer from ``settings.reasoning``, e.g. with
:func:`voronav.planning.agents.make_scorer`) has that scorer named in its results
(``scorer``, ``scorer_kind``), as the built-in semantic agents do.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol


@dataclass
class AgentStats:
    """What the agent knows about its own episode, for RESULTS.jsonl and the failure taxonomy.

    ``target_cells``: (row, col) cells of its map it took for the target (empty if none), in
    the map's grid; ``map_grid``: that grid (a GridFrame), so the harness can check the
    detection against the truth.
    """

    explored_area_m2: float = 0.0
    target_detected: bool = False
    target_world_xz: list[tuple[float, float]] = field(default_factory=list)
    # World (x, z) of each target candidate the agent set out for (one per chase), for the
    # results' false_targets; candidates the target-centric mode dropped after a close look.
    target_candidates_xz: list[tuple[float, float]] = field(default_factory=list)
    dropped_candidates: int = 0
    decisions: int = 0
    llm_calls: int = 0
    llm_tokens: int = 0  # network tokens, prompt + completion (cached answers cost none)
    llm_prompt_tokens: int = 0
    llm_completion_tokens: int = 0
    llm_fallbacks: int = 0  # decisions where the scorer fell back instead of using a model answer
    log: list[dict] = field(default_factory=list)  # per subgoal: what was chosen and why
    # Where the steps went (see voronav.planning.navigator): they add up to the actions sent
    # before the final Stop.
    steps_lookaround: int = 0
    steps_travel: int = 0
    steps_approach: int = 0
    steps_recovery: int = 0


class Agent(Protocol):
    name: str

    def reset(self, target_category: str, seed: int) -> None:
        """Start a new episode looking for ``target_category`` (one of the goal categories)."""

    def act(self, observation: dict) -> int:
        """One action id (voronav.sim.env: 0 Stop .. 5 LookDown) for one observation."""

    def stats(self) -> AgentStats:
        """Statistics of the current episode so far."""
