"""The hierarchical reward decision of VoroNav (paper equations 5-6).

For the n neighbor nodes of the agent node: W = P + C + L with P = 2 * alpha
(alpha_i = 1 when an exploratory path leaves through neighbor i), C = beta (beta_i = 1
when neighbor i is off the travelled trajectory) and 0 <= L <= 1 the semantic score.
Because P and C are integers and L lies in [0, 1], exploration outranks efficiency,
efficiency outranks semantics, and L only orders neighbors tied on P + C (L = 1 could tie
with the next level; it is clipped just below 1 so it never does).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_L_MAX = 1.0 - 1e-9


@dataclass(frozen=True)
class Decision:
    """Reward vectors (n,) and the chosen neighbor index."""

    exploration: np.ndarray  # P
    efficiency: np.ndarray  # C
    semantic: np.ndarray  # L
    total: np.ndarray  # W
    choice: int


def decide(alpha: np.ndarray, beta: np.ndarray, semantic: np.ndarray | None = None,
           tie_break: np.ndarray | None = None) -> Decision:
    """Pick the neighbor with the largest W = 2 alpha + beta + L.

    Parameters
    ----------
    alpha, beta : (n,) bool or 0/1, see module doc.
    semantic : (n,) scores in [0, 1] (None: all 0, the Voronoi baseline); NaN counts as 0.
    tie_break : (n,) costs; among neighbors with equal W the lowest cost wins (e.g. the
        exploratory path length), then the lowest index. Deterministic.
    """
    alpha = np.asarray(alpha, dtype=float)
    n = alpha.shape[0]
    if n == 0:
        raise ValueError("decide: there are no neighbor nodes to choose from")
    beta = np.asarray(beta, dtype=float)
    semantic = np.zeros(n) if semantic is None else np.nan_to_num(np.asarray(semantic, dtype=float))
    if beta.shape != (n,) or semantic.shape != (n,):
        raise ValueError(f"decide: alpha, beta and semantic must all have shape ({n},)")
    semantic = np.clip(semantic, 0.0, _L_MAX)
    p, c = 2.0 * alpha, beta
    total = p + c + semantic
    cost = np.zeros(n) if tie_break is None else np.asarray(tie_break, dtype=float)
    order = np.lexsort((np.arange(n), cost, -total))
    return Decision(p, c, semantic, total, int(order[0]))
