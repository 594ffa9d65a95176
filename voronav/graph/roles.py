"""Node roles of the RVG (paper 3.3): agent, neighbor, exploratory and ordinary nodes.

- agent node: the node nearest to the agent that it can see in a straight line through
  free space (falling back to the nearest node when it sees none); all nodes lie in the
  agent's free component, so each is reachable;
- neighbor nodes: the nodes joined to the agent node by an edge;
- exploratory nodes: nodes with a single edge that are adjacent to unexplored space. A
  node is adjacent to unexplored space when a frontier cell lies within its clearance
  (distance to the nearest non-free cell) plus ``frontier_dist_m``: a branch of the GVD
  stops about one clearance short of the boundary it runs into, so this asks whether that
  boundary is a frontier. Walls hide the unexplored cells behind them (the frontier only
  holds cells bordering free space), so an end node against a wall is not exploratory;
- ordinary nodes: all others.

A node may be both a neighbor and exploratory (or the agent node and exploratory): its
``role`` is then ``neighbor`` (``agent``) and its exploratory flag is set.
"""

from __future__ import annotations

from collections.abc import Sequence

import networkx as nx
import numpy as np
from skimage.draw import line

from voronav.graph.clearance import Surroundings

ROLES = ("agent", "neighbor", "exploratory", "ordinary")


def near_frontier(rc: np.ndarray, clearance: np.ndarray, surroundings: Surroundings, margin_cells: float,
                  wide: bool = False) -> np.ndarray:
    """(n,) bool: frontier (of a wide opening with ``wide``) within ``clearance`` (n,) +
    ``margin_cells`` of cells ``rc`` (n, 2)."""
    return surroundings.frontier_distance(rc, wide) <= clearance + margin_cells


def exploratory_nodes(graph: nx.MultiGraph) -> set[int]:
    """Nodes with a single edge whose ``near_frontier`` attribute is set."""
    return {n for n, d in graph.degree() if d == 1 and graph.nodes[n]["near_frontier"]}


def _sees(free: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    rr, cc = line(a[0], a[1], b[0], b[1])
    return bool(free[rr, cc].all())


def agent_node(ids: Sequence[int], rc: np.ndarray, agent_rc: tuple[int, int], free: np.ndarray) -> int | None:
    """The agent node (see module doc) among nodes ``ids`` at cells ``rc`` (n, 2) int; None
    when there are none. ``free`` (h, w) bool. Nearer nodes first, equal distances by id."""
    if len(ids) == 0:
        return None
    ids = np.asarray(ids)
    order = np.lexsort((ids, np.hypot(rc[:, 0] - agent_rc[0], rc[:, 1] - agent_rc[1])))
    for i in order:
        if _sees(free, agent_rc, tuple(rc[i])):
            return int(ids[i])
    return int(ids[order[0]])


def node_role(node: int, agent: int | None, neighbors: set[int], exploratory: set[int]) -> str:
    """One of ROLES, with precedence agent > neighbor > exploratory > ordinary."""
    if node == agent:
        return "agent"
    if node in neighbors:
        return "neighbor"
    return "exploratory" if node in exploratory else "ordinary"
