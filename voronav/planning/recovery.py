"""Getting unstuck: collision detection, stuck and no-progress checks, oscillation breaking and
the escape with reduced clearance (SemExp / L3MVN-style heuristics, plus a per-subgoal
progress timeout).

:class:`Recovery` watches the agent's motion between calls of the local policy:

- **Collisions.** A MOVE_FORWARD that moved less than ``collision_move_m`` collided. The caller
  marks the patch ahead of the agent in its map's obstacle layer
  (:meth:`voronav.mapping.semantic_map.SemanticMap.mark_collision`), so the planner, the RVG
  and the frontiers all see it; this module only counts consecutive collisions.
- **Stuck.** ``max_collisions`` consecutive collisions, or ``progress_steps`` calls during
  which the agent stayed within ``progress_m`` of where it is now (turning in place, bumping,
  stepping back and forth). The position history spans goals, so a caller that changes the
  goal every call still learns it.
- **No progress towards the goal.** ``goal_patience_steps`` calls during which the planned
  distance to the current goal never dropped ``goal_progress_m`` below its best: circling an
  unreachable point (a node on a low obstacle) never trips the stuck check, but trips this.
  The count restarts with :meth:`begin_goal`.
- **Oscillation.** ``oscillation_turns`` alternating left/right turns commit to one turn
  direction until the next forward step.
- **Escape.** When every subgoal fails, plan with the radius scaled by
  ``escape_radius_scale`` for ``escape_steps`` calls: the mapped obstacles, slightly off the
  true ones, may box in an agent that got where it is.

Positions are continuous map cells (row, col); yaw in radians; lengths in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from voronav.sim.actions import Action


@dataclass(frozen=True)
class RecoveryConfig:
    """Thresholds of the recovery heuristics (metres, steps)."""

    collision_move_m: float = 0.10  # a forward step that moved less collided (SemExp / L3MVN)
    max_collisions: int = 4  # consecutive collisions before the goal is abandoned
    progress_steps: int = 20  # stuck when over this many calls the agent ...
    progress_m: float = 0.3  # ... never got this far from where it is now
    goal_patience_steps: int = 50  # give up a goal after this many calls without getting ...
    goal_progress_m: float = 0.25  # ... this much closer to it than ever before (one forward step)
    oscillation_turns: int = 3  # this many alternating turns (L, R, L) count as oscillating
    escape_radius_scale: float = 0.5
    escape_steps: int = 8

    def __post_init__(self) -> None:
        for name in ("max_collisions", "progress_steps", "goal_patience_steps", "escape_steps"):
            if not getattr(self, name) > 0:
                raise ValueError(f"RecoveryConfig.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("collision_move_m", "progress_m", "goal_progress_m"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"RecoveryConfig.{name} must be >= 0, got {getattr(self, name)!r}")
        if not self.oscillation_turns >= 2:
            raise ValueError(f"RecoveryConfig.oscillation_turns must be >= 2, got {self.oscillation_turns!r}")
        if not 0 < self.escape_radius_scale <= 1:
            raise ValueError(f"RecoveryConfig.escape_radius_scale must be in (0, 1], got {self.escape_radius_scale!r}")


@dataclass
class RecoveryState:
    """What the recovery heuristics remember between calls."""

    consecutive_collisions: int = 0
    positions: list[tuple[float, float]] = field(default_factory=list)  # agent (row, col) at the last calls
    actions: list[Action] = field(default_factory=list)  # recent actions sent
    turn_commit: Action | None = None  # turn direction forced after an oscillation
    best_distance_m: float = math.inf  # nearest planned distance to the current goal so far
    since_progress: int = 0  # calls since the planned distance last dropped goal_progress_m below the best
    escape_left: int = 0  # calls left with the reduced escape radius


class Recovery:
    """The recovery heuristics of one agent (see module doc); ``reset()`` per episode."""

    def __init__(self, config: RecoveryConfig | None = None, cell_m: float = 0.05) -> None:
        self.config = config or RecoveryConfig()
        self.cell_m = float(cell_m)
        self.state = RecoveryState()

    def reset(self) -> None:
        self.state = RecoveryState()

    def observe_step(self, prev_rc: tuple[float, float], rc: tuple[float, float], last_action: Action | int) -> bool:
        """Whether ``last_action`` from ``prev_rc`` to ``rc`` (continuous cells) was a forward step
        that collided; a forward step that moved resets the collision count."""
        if last_action != Action.MOVE_FORWARD:
            return False
        moved_m = math.hypot(rc[0] - prev_rc[0], rc[1] - prev_rc[1]) * self.cell_m
        if moved_m >= self.config.collision_move_m:
            self.state.consecutive_collisions = 0
            return False
        self.state.consecutive_collisions += 1
        return True

    def begin_goal(self) -> None:
        """A new goal: its progress timeout starts over."""
        self.state.best_distance_m, self.state.since_progress = math.inf, 0

    def end_goal(self) -> None:
        """The goal ended (reached or stuck): the next one starts with a fresh history."""
        st = self.state
        st.positions, st.actions, st.turn_commit, st.consecutive_collisions = [], [], None, 0
        self.begin_goal()

    def note_position(self, rc: tuple[float, float]) -> None:
        """Remember where the agent is at this call (for the stuck check)."""
        self.state.positions = (self.state.positions + [(float(rc[0]), float(rc[1]))])[-(self.config.progress_steps + 1):]

    def note_distance(self, distance_m: float) -> None:
        """The planned distance to the goal at this call (for the progress timeout)."""
        st = self.state
        if distance_m <= st.best_distance_m - self.config.goal_progress_m:  # the first call always (best = inf)
            st.best_distance_m, st.since_progress = distance_m, 0
        else:
            st.since_progress += 1

    def stuck_reason(self) -> str | None:
        """Why the current goal should be given up ("collisions", "no motion", "no progress"), or None."""
        cfg, st = self.config, self.state
        if st.consecutive_collisions >= cfg.max_collisions:
            return "collisions"
        if st.since_progress >= cfg.goal_patience_steps:
            return "no progress"
        if len(st.positions) > cfg.progress_steps:
            p = np.asarray(st.positions)
            if float(np.hypot(*(p - p[-1]).T).max()) * self.cell_m < cfg.progress_m:
                return "no motion"
        return None

    def break_oscillation(self, action: Action) -> Action:
        """``action`` as sent: after ``oscillation_turns`` alternating turns, the last turn
        direction is kept until the agent steps forward."""
        cfg, st = self.config, self.state
        if action == Action.MOVE_FORWARD:
            st.turn_commit = None
        elif st.turn_commit is not None:
            action = st.turn_commit
        elif action in (Action.TURN_LEFT, Action.TURN_RIGHT):
            recent = st.actions[-(cfg.oscillation_turns - 1):] + [action]
            if len(recent) == cfg.oscillation_turns and _alternating(recent):
                st.turn_commit = action = recent[-2]
        st.actions = (st.actions + [action])[-cfg.oscillation_turns:]
        return action

    # -- escape ---------------------------------------------------------------------------

    def escape(self) -> None:
        """Plan with the reduced radius for the next ``escape_steps`` calls."""
        self.state.escape_left = self.config.escape_steps

    @property
    def escaping(self) -> bool:
        return self.state.escape_left > 0

    @property
    def radius_scale(self) -> float:
        """Factor on the agent radius the planner should use now."""
        return self.config.escape_radius_scale if self.escaping else 1.0

    def tick(self) -> None:
        """One planner call done: count down the escape."""
        if self.state.escape_left > 0:
            self.state.escape_left -= 1


def _alternating(actions: list[Action]) -> bool:
    turns = (Action.TURN_LEFT, Action.TURN_RIGHT)
    return all(a in turns for a in actions) and all(a != b for a, b in zip(actions, actions[1:]))
