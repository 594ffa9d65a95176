"""Reductions that turn the raw skeleton graph into the RVG (appendix A.1).

- trivial forks are pruned: a dead end (a single-edge node) leads nowhere new when the
  free disk around its tip (radius: the tip's clearance) reaches less than ``prune_cells``
  beyond the free disk around its junction, i.e. length + clearance(tip) -
  clearance(junction) < ``prune_cells``: a room corner or a shallow alcove is pruned, a
  branch into a room or a side corridor is kept. Dead ends adjacent to unexplored space
  are never pruned, and a junction keeps its longest dead end when all its branches are
  dead ends;
- proximate nodes are merged: an edge shorter than ``merge_cells`` between two nodes that
  are not dead ends (or between two dead ends: a lone short edge) is contracted, shortest
  first; the node with the larger clearance (the more open place) survives and the
  other's edges are extended along the contracted one, so every edge path still runs node
  to node. The middle node of a split loop is never merged (that would re-form the loop);
- a node left with two edges to two different nodes is dissolved into one edge;
- the graph keeps no self-loop: a loop (around an obstacle) is split at its middle pixel
  into two parallel edges through a new node, a loop shorter than twice ``merge_cells``
  (the remains of a merged junction cluster) is dropped.

Node attributes used: ``rc``, ``clearance`` (cells) and ``near_frontier`` (bool).
"""

from __future__ import annotations

from collections.abc import Callable

import networkx as nx
import numpy as np

from voronav.graph.skeleton_graph import add_path_edge, oriented_path

# Computes the "clearance" and "near_frontier" attributes of a new node at a cell.
NodeProps = Callable[[tuple[int, int]], dict]


def dissolve_degree_two(graph: nx.MultiGraph) -> None:
    """Replace each node with exactly two edges to two other, distinct nodes by one edge."""
    for n in list(graph.nodes):
        if graph.degree(n) != 2:
            continue
        (_, a, da), (_, b, db) = graph.edges(n, data=True)
        if a == n or b == n or a == b:
            continue
        path = np.concatenate([oriented_path(da, a), oriented_path(db, n)[1:]])
        graph.remove_node(n)
        add_path_edge(graph, a, b, path)


def split_loops(graph: nx.MultiGraph, min_loop_cells: float, props: NodeProps) -> None:
    """Split each self-loop at its middle pixel (see module doc); drop loops shorter than ``min_loop_cells``."""
    for n, _, key, data in list(nx.selfloop_edges(graph, keys=True, data=True)):
        graph.remove_edge(n, n, key)
        path = data["path"]
        if data["length"] < min_loop_cells or len(path) < 3:
            continue
        mid = len(path) // 2
        new = graph.graph["next_id"]
        graph.graph["next_id"] += 1
        rc = (int(path[mid, 0]), int(path[mid, 1]))
        graph.add_node(new, rc=rc, **props(rc))
        add_path_edge(graph, n, new, path[: mid + 1])
        add_path_edge(graph, new, n, path[mid:])


def prune_trivial_forks(graph: nx.MultiGraph, prune_cells: float) -> bool:
    """Remove trivial dead ends (see module doc); True if any was removed."""
    by_junction: dict[int, list[tuple[float, int]]] = {}
    for n, deg in graph.degree():
        if deg != 1 or graph.nodes[n]["near_frontier"]:
            continue
        (_, j, data), = graph.edges(n, data=True)
        if graph.degree(j) < 3:
            continue
        reach = data["length"] + graph.nodes[n]["clearance"] - graph.nodes[j]["clearance"]
        if reach < prune_cells:
            by_junction.setdefault(j, []).append((data["length"], n))
    removed = False
    for j, spurs in by_junction.items():
        spurs.sort()
        if len(spurs) >= graph.degree(j):
            spurs.pop()  # a junction made only of dead ends keeps its longest
        for _, n in spurs:
            graph.remove_node(n)
            removed = True
    return removed


def _contract(graph: nx.MultiGraph, u: int, v: int, key: int) -> None:
    keep, gone = (u, v) if graph.nodes[u]["clearance"] >= graph.nodes[v]["clearance"] else (v, u)
    bridge = oriented_path(graph.edges[u, v, key], keep)
    graph.remove_edge(u, v, key)
    moved = [(x, oriented_path(d, gone)) for _, x, d in graph.edges(gone, data=True)]
    graph.remove_node(gone)
    for x, path in moved:
        # A second edge gone-keep becomes a loop on keep, split (or dropped) below.
        add_path_edge(graph, keep, x, np.concatenate([bridge, path[1:]]))


def _mergeable(graph: nx.MultiGraph, n: int) -> bool:
    # Neither a dead end nor the middle node of a split loop (merging that would re-form the loop).
    deg = graph.degree(n)
    return deg > 2 or (deg == 2 and len(set(graph.neighbors(n))) == 2)


def merge_close_nodes(graph: nx.MultiGraph, merge_cells: float, props: NodeProps) -> bool:
    """Contract short edges between nodes that are not dead ends (see module doc); True if any."""
    merged = False
    while True:
        short = [
            (d["length"], u, v, k)
            for u, v, k, d in graph.edges(keys=True, data=True)
            if u != v and d["length"] < merge_cells
            and ((_mergeable(graph, u) and _mergeable(graph, v)) or graph.degree(u) == graph.degree(v) == 1)
        ]
        if not short:
            return merged
        _, u, v, k = min(short)
        _contract(graph, u, v, k)
        split_loops(graph, 2 * merge_cells, props)
        merged = True


def reduce_graph(graph: nx.MultiGraph, prune_cells: float, merge_cells: float, props: NodeProps) -> None:
    """Apply all reductions in place until none changes the graph."""
    split_loops(graph, 2 * merge_cells, props)
    dissolve_degree_two(graph)
    changed = True
    while changed:
        changed = prune_trivial_forks(graph, prune_cells)
        dissolve_degree_two(graph)
        changed |= merge_close_nodes(graph, merge_cells, props)
        dissolve_degree_two(graph)
