"""Episode metrics of the paper (section 4.1 and 4.3.3) and the failure taxonomy (appendix B.2).

Per episode: Success S in {0, 1}; SPL = S * l / max(p, l) (Anderson et al. 2018) with l the
start-to-goal geodesic distance and p the path length; SCA = S * (1 - eta * C / F) with C
collisions and F forward steps; SEA = S * gamma * sqrt(A) / L with A the explored area and
L the path length. The paper leaves the units of A unstated; here A is in square metres
and L in metres, so sqrt(A) / L is dimensionless and gamma defaults to 1 (the paper's
0.002 / 0.01 would scale it down without meaning in these units). Dataset values are means
over episodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class MetricConfig:
    """Discount factors of SCA (eta: 0.1 HM3D, 1 HSSD in the paper) and SEA (gamma)."""

    sca_eta: float = 0.1
    sea_gamma: float = 1.0


def spl(success: bool, geodesic_m: float, path_m: float) -> float:
    """Success weighted by path length, in [0, 1]."""
    if not success:
        return 0.0
    if geodesic_m <= 0.0:
        return 1.0
    return geodesic_m / max(path_m, geodesic_m)


def sca(success: bool, collisions: int, forward_steps: int, eta: float) -> float:
    """Success weighted by collision avoidance; an episode with no forward step counts no collision."""
    if not success:
        return 0.0
    if forward_steps <= 0:
        return 1.0
    return 1.0 - eta * collisions / forward_steps


def sea(success: bool, explored_m2: float, path_m: float, gamma: float) -> float:
    """Success weighted by explored area: gamma * sqrt(A m^2) / L m (0 when L is 0)."""
    if not success or path_m <= 0.0:
        return 0.0
    return gamma * math.sqrt(max(explored_m2, 0.0)) / path_m


def failure_class(success: bool, target_detected: bool, target_seen: bool) -> str:
    """Failure taxonomy of appendix B.2 for one episode.

    ``target_detected``: the agent believed it found the target (a goal on its map).
    ``target_seen``: a real goal object was in the agent's view at some step.
    Returns "" on success; "detection" when it went for a false target or overlooked a
    target it saw; "planning" when it had the real target but did not reach it; and
    "exploration" when it never came across the target.
    """
    if success:
        return ""
    if target_detected and target_seen:
        return "planning"
    if target_detected or target_seen:
        return "detection"
    return "exploration"
