"""A semantic scorer of one's own: scores each way on from the objects seen along it and a
hand-written table of which objects share a room with the target. It plugs in where the
language model does (the reward L of the paper's section 3.3):

    voronav eval --agent voronav --llm room_scorer:make_scorer --benchmark small --out results/rooms.jsonl
"""

from __future__ import annotations

import numpy as np

from voronav.planning.scoring import NeighborContext, ScoreResult

# Objects (the map's categories, voronav.mapping.config.SCENE_CATEGORIES) found in the room
# each goal category is usually in.
ROOMMATES = {
    "toilet": {"sink", "shower", "washing machine"},
    "bed": {"dresser", "side table", "lamp", "desk"},
    "tv": {"sofa", "coffee table", "tv stand", "shelf"},
    "sofa": {"tv", "tv stand", "coffee table", "lamp", "painting"},
    "chair": {"dining table", "desk", "counter", "stool"},
    "plant": {"sofa", "coffee table", "painting", "shelf"},
}


class RoomScorer:
    """Score per neighbor: 0.5 plus half the share of its path objects that are the target's
    roommates (or the target itself); 0.5 where no object is known."""

    def __init__(self, roommates: dict[str, set[str]]):
        self.roommates = roommates

    def score(self, target: str, neighbors: list[NeighborContext]) -> ScoreResult:
        wanted = self.roommates.get(target, set()) | {target}
        scores = []
        for n in neighbors:
            seen = [o.category for path in n.paths_objects for o in path]
            scores.append(0.5 + 0.5 * sum(c in wanted for c in seen) / len(seen) if seen else 0.5)
        return ScoreResult(np.array(scores, dtype=float), log={"scorer": "rooms", "scores": scores})


def make_scorer(settings):
    """The factory ``--llm room_scorer:make_scorer`` names, called with the run's Settings."""
    return RoomScorer(ROOMMATES)
