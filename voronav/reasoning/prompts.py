"""Prompt templates and the text the agent's observations turn into (paper 3.3, appendix B.4).

Every template is plain text with named ``{fields}``, kept in this one module so a user can
read and change them.
"""

from __future__ import annotations

from voronav.planning.scoring import NeighborContext


def objects_text(neighbor: NeighborContext, origin_xz: tuple[float, float] | None = None) -> str:
    """The paper's Template(...) input for one neighbor: per exploratory path through it, the
    objects met along the path with their locations (metres, relative to ``origin_xz`` when
    given, e.g. the agent), e.g. ``"Path 1: sink at (1.2, -0.4), towel at (2.0, 0.3)"``.
    Paths without objects read ``"no objects seen"``."""
    ox, oz = origin_xz or (0.0, 0.0)
    lines = []
    for i, objects in enumerate(neighbor.paths_objects, start=1):
        items = ", ".join(f"{o.category} at ({o.x - ox:.1f}, {o.z - oz:.1f})" for o in objects)
        lines.append(f"Path {i}: {items or 'no objects seen'}")
    return "\n".join(lines) if lines else "No explored path leads through this area."
