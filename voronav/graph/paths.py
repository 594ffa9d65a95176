"""Exploratory paths (paper 3.3): shortest paths on the RVG from the agent node to each
exploratory node, found by Dijkstra on the edge lengths (the graph form of the paper's
wavefront propagation on the GVD).

The agent node itself is never a target, even when it is exploratory: its path would be
empty and pass through no neighbor. Each path records ``via``, the neighbor node it leaves
the agent node through (its second node), which is what the decision scores.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np

from voronav.graph.skeleton_graph import oriented_path


@dataclass(frozen=True, eq=False)  # holds arrays: compared by identity
class GraphPath:
    """A path on the graph, in the working (cropped) cells.

    nodes: node ids from the agent node to the target. pixels: (N, 2) int cells along the
    edges, node to node. length: cells.
    """

    nodes: tuple[int, ...]
    pixels: np.ndarray
    length: float


def _pixels(graph: nx.MultiGraph, nodes: list[int]) -> np.ndarray:
    parts = [np.array([graph.nodes[nodes[0]]["rc"]])]
    for a, b in zip(nodes[:-1], nodes[1:]):
        data = min(graph[a][b].values(), key=lambda d: d["length"])  # shortest of parallel edges
        parts.append(oriented_path(data, a)[1:])
    return np.concatenate(parts)


def shortest_paths(graph: nx.MultiGraph, source: int, targets: set[int]) -> dict[int, GraphPath]:
    """Shortest paths (by ``length``) from ``source`` to each reachable target other than itself."""
    lengths, routes = nx.single_source_dijkstra(graph, source, weight="length")
    return {
        t: GraphPath(tuple(routes[t]), _pixels(graph, routes[t]), float(lengths[t]))
        for t in sorted(targets)
        if t != source and t in routes
    }
