"""The Reduced Voronoi Graph (paper 3.3, appendix A.1): ``extract_rvg`` and its result.

Pipeline, all on the explored bounding box plus a margin (so cost follows the explored
area, not the map size), coordinates offset back to the full map at the end:
free space cleaned (``free_space``) -> GVD skeleton -> raw graph (skan) -> reductions
(``reduce``) -> node roles (``roles``) -> exploratory paths (``paths``).

Degenerate inputs give an empty RVG (no nodes, ``agent_node`` None) instead of an error:
nothing explored, no free space, or an agent cell that is neither in free space nor within
``agent_snap_m`` of a free component of at least ``min_component_m2``. An agent standing
just outside free space (in an obstacle cell, a cleaned-away sliver) is moved to the
nearest free cell within ``agent_snap_m``; ``RVG.agent_rc`` says where.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import networkx as nx
import numpy as np

from voronav.graph.clearance import Surroundings
from voronav.graph.config import RVGConfig
from voronav.graph.free_space import Crop, explored_crop, free_space
from voronav.graph.paths import shortest_paths
from voronav.graph.reduce import reduce_graph
from voronav.graph.roles import agent_node, exploratory_nodes, near_frontier, node_role
from voronav.graph.skeleton_graph import gvd_skeleton, oriented_path, skeleton_graph


@dataclass(frozen=True)
class RVGNode:
    """A node: ``id`` (0..n-1, in raster order), full-map cell (row, col), ``role`` (one of
    ``roles.ROLES``), ``exploratory`` flag (may be set whatever the role), ``degree``
    (edges), ``clearance_m`` (distance to the nearest non-free cell)."""

    id: int
    row: int
    col: int
    role: str
    exploratory: bool
    degree: int
    clearance_m: float


@dataclass(frozen=True)
class RVGEdge:
    """An edge u-v along the GVD: ``path`` (N, 2) int full-map cells (rows, cols) from u's
    cell to v's cell; ``length_m`` along the path."""

    u: int
    v: int
    path: np.ndarray
    length_m: float


@dataclass(frozen=True)
class ExploratoryPath:
    """Shortest path from the agent node to exploratory node ``target``, leaving the agent
    node through neighbor ``via``: ``nodes`` from agent node to target, ``path`` (N, 2) int
    full-map cells along it, ``length_m``."""

    target: int
    via: int
    nodes: tuple[int, ...]
    path: np.ndarray
    length_m: float


@dataclass(frozen=True)
class RVG:
    """Result of ``extract_rvg``.

    skeleton, free: (h, w) bool masks of the working crop (the GVD skeleton and the cleaned
    free space); ``origin`` is the full-map cell of their (0, 0), ``map_shape`` the full
    map's (H, W). agent_rc: the agent's full-map cell after snapping onto free space, None
    when it could not be placed. Empty (no nodes) for degenerate inputs, see module doc.
    """

    nodes: tuple[RVGNode, ...]
    edges: tuple[RVGEdge, ...]
    agent_node: int | None
    neighbors: tuple[int, ...]
    exploratory_paths: tuple[ExploratoryPath, ...]
    skeleton: np.ndarray
    free: np.ndarray
    origin: tuple[int, int]
    map_shape: tuple[int, int]
    agent_rc: tuple[int, int] | None
    cell_m: float

    @property
    def empty(self) -> bool:
        return not self.nodes

    def node(self, node_id: int) -> RVGNode:
        """The node with id ``node_id`` (ids are positions in ``nodes``)."""
        return self.nodes[node_id]

    def paths_via(self, neighbor: int) -> tuple[ExploratoryPath, ...]:
        """Exploratory paths leaving the agent node through ``neighbor``."""
        return tuple(p for p in self.exploratory_paths if p.via == neighbor)

    def full_mask(self, mask: np.ndarray) -> np.ndarray:
        """A crop mask (``skeleton`` or ``free``) pasted into an (H, W) bool map."""
        out = np.zeros(self.map_shape, dtype=bool)
        r0, c0 = self.origin
        out[r0 : r0 + mask.shape[0], c0 : c0 + mask.shape[1]] = mask
        return out


def _empty(shape: tuple[int, int], crop: Crop, cell_m: float, free: np.ndarray | None = None) -> RVG:
    blank = np.zeros((crop.rows, crop.cols), dtype=bool)
    return RVG((), (), None, (), (), blank, blank if free is None else free,
               (crop.row0, crop.col0), shape, None, cell_m)


def _check_inputs(explored: np.ndarray, obstacle: np.ndarray, agent_rc) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    explored, obstacle = np.asarray(explored), np.asarray(obstacle)
    if explored.ndim != 2 or explored.shape != obstacle.shape:
        raise ValueError(
            f"extract_rvg: explored and obstacle must be 2D maps of one shape, got {explored.shape} and {obstacle.shape}"
        )
    try:
        row, col = (int(v) for v in agent_rc)
    except (TypeError, ValueError):
        raise ValueError(f"extract_rvg: agent_rc must be (row, col) integers, got {agent_rc!r}") from None
    return explored.astype(bool, copy=False), obstacle.astype(bool, copy=False), (row, col)


def extract_rvg(explored: np.ndarray, obstacle: np.ndarray, agent_rc: tuple[int, int],
                config: RVGConfig = RVGConfig()) -> RVG:
    """The RVG of an occupancy map.

    explored, obstacle: (H, W) bool maps (cells seen; cells occupied). agent_rc: the agent's
    (row, col) cell, possibly outside free space or the map. Thresholds from ``config``.
    """
    explored, obstacle, agent_rc = _check_inputs(explored, obstacle, agent_rc)
    shape = explored.shape
    margin = max(2, math.ceil(config.cells(config.crop_margin_m)))
    crop = explored_crop(explored, agent_rc, margin)
    if crop is None:
        return _empty(shape, Crop(0, 0, 0, 0), config.cell_m)
    origin = crop.origin
    local_agent = (agent_rc[0] - crop.row0, agent_rc[1] - crop.col0)
    space = free_space(explored[crop.slices], obstacle[crop.slices], local_agent, config)
    if space.agent_rc is None:
        return _empty(shape, crop, config.cell_m, space.free)

    skeleton = gvd_skeleton(space.free)
    graph = skeleton_graph(skeleton)
    surroundings = Surroundings.build(space.free, space.frontier)
    frontier_margin = config.cells(config.frontier_dist_m)

    def props(rc: tuple[int, int]) -> dict:
        cell = np.array([rc])
        clearance = surroundings.clearance(cell)
        return {"clearance": float(clearance[0]),
                "near_frontier": bool(near_frontier(cell, clearance, surroundings, frontier_margin)[0])}

    if graph.number_of_nodes():
        ids = list(graph.nodes)
        cells = np.array([graph.nodes[n]["rc"] for n in ids])
        clearance = surroundings.clearance(cells)
        near = near_frontier(cells, clearance, surroundings, frontier_margin)
        nx.set_node_attributes(graph, dict(zip(ids, clearance.tolist())), "clearance")
        nx.set_node_attributes(graph, dict(zip(ids, near.tolist())), "near_frontier")
    reduce_graph(graph, config.cells(config.prune_length_m), config.cells(config.merge_dist_m), props)
    agent = agent_node(graph, space.agent_rc, space.free)
    full_agent = (space.agent_rc[0] + crop.row0, space.agent_rc[1] + crop.col0)
    if agent is None:
        return RVG((), (), None, (), (), skeleton, space.free, (crop.row0, crop.col0), shape, full_agent, config.cell_m)
    neighbors = set(graph.neighbors(agent)) - {agent}
    exploratory = exploratory_nodes(graph)
    routes = shortest_paths(graph, agent, exploratory)

    # Ids in raster order of the nodes' cells, so that equal maps give equal ids.
    order = sorted(graph.nodes, key=lambda n: graph.nodes[n]["rc"])
    new_id = {n: i for i, n in enumerate(order)}
    nodes = tuple(
        RVGNode(new_id[n], graph.nodes[n]["rc"][0] + crop.row0, graph.nodes[n]["rc"][1] + crop.col0,
                node_role(n, agent, neighbors, exploratory), n in exploratory, graph.degree(n),
                graph.nodes[n]["clearance"] * config.cell_m)
        for n in order
    )
    edges = []
    for u, v, data in graph.edges(data=True):
        a, b = sorted((new_id[u], new_id[v]))
        edges.append(RVGEdge(a, b, oriented_path(data, order[a]) + origin, data["length"] * config.cell_m))
    edges.sort(key=lambda e: (e.u, e.v, e.length_m))
    paths = tuple(
        ExploratoryPath(new_id[t], new_id[r.nodes[1]], tuple(new_id[n] for n in r.nodes), r.pixels + origin,
                        r.length * config.cell_m)
        for t, r in sorted(routes.items(), key=lambda item: new_id[item[0]])
    )
    return RVG(nodes, tuple(edges), new_id[agent], tuple(sorted(new_id[n] for n in neighbors)), paths,
               skeleton, space.free, (crop.row0, crop.col0), shape, full_agent, config.cell_m)
