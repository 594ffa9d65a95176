"""Semantic reward L from a co-occurrence prior (``--llm prior``): trained on houses, not zero-shot.

A neighbor's evidence is the map categories of the objects along its exploratory paths and
those covering at least ``min_view_share`` of its farsight view's pixels; its score is the
prior's largest P(target close by | category) over them (the most telling object decides:
a sink says "bathroom" whatever else lies on the way), or the prior's base rate when
nothing was seen.
"""

from __future__ import annotations

import numpy as np

from voronav.mapping.config import category_lookup
from voronav.planning.scoring import NeighborContext, ScoreResult
from voronav.reasoning.evidence import farsight_categories
from voronav.reasoning.cooccurrence import CooccurrencePrior


class PriorScorer:
    """A :class:`~voronav.planning.scoring.SemanticScorer` over a :class:`CooccurrencePrior`.

    ``label_names``: the simulator's semantic label names (label id -> name), ``categories``:
    the map's category names, to read farsight views; ``use_path`` / ``use_farsight`` as for
    the other scorers.
    """

    def __init__(self, prior: CooccurrencePrior, label_names, categories, use_path: bool = True,
                 use_farsight: bool = True, min_view_share: float = 0.01):
        self.prior = prior
        self.categories = tuple(categories)
        self._lut = category_lookup(label_names, self.categories)
        self.use_path = use_path
        self.use_farsight = use_farsight
        self.min_view_share = min_view_share

    def evidence(self, neighbor: NeighborContext) -> list[str]:
        """The categories seen toward ``neighbor``: along its paths, then in its farsight view."""
        seen = []
        if self.use_path:
            seen += [o.category for path in neighbor.paths_objects for o in path]
        if self.use_farsight:
            seen += farsight_categories(neighbor.farsight, self._lut, self.categories, self.min_view_share)
        return list(dict.fromkeys(seen))

    def score(self, target: str, neighbors: list[NeighborContext]) -> ScoreResult:
        table = self.prior.probability.get(target)
        if table is None:
            raise ValueError(f"PriorScorer: the prior has no goal {target!r}; it knows {sorted(self.prior.probability)}")
        seen = [self.evidence(n) for n in neighbors]
        base = self.prior.base[target]
        scores = np.array([max((table.get(c, base) for c in cats), default=base) for cats in seen], dtype=float)
        return ScoreResult(scores, log={"scorer": "prior", "evidence": seen})
