"""The Reduced Voronoi Graph (paper 3.3, appendix A.1): ``extract_rvg`` and its result.

Pipeline, all on the explored bounding box plus a margin (so cost follows the explored
area, not the map size), obstacles grown by the robot radius (``agent_radius_m``), coarsened
to work cells of about ``work_cell_m`` (``work_grid``), results mapped back to full-map cells
at the end: free space cleaned (``free_space``) ->
GVD skeleton -> raw graph (``skeleton_graph``, skan's graph) -> reductions (``reduce``) -> node roles (``roles``) ->
exploratory paths (``paths``).

Degenerate inputs give an empty RVG (no nodes, ``agent_node`` None) instead of an error:
nothing explored, no free space, or an agent cell that is neither in free space nor within
``agent_snap_m`` of a free component of at least ``min_component_m2``. An agent standing
just outside free space (in an obstacle cell, a cleaned-away sliver) is moved to the
nearest free cell within ``agent_snap_m``; ``RVG.agent_rc`` says where.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import networkx as nx
import numpy as np

from voronav.geometry.masks import InflatedMask, inflate
from voronav.graph.clearance import Surroundings
from voronav.graph.config import RVGConfig
from voronav.graph.free_space import Crop, FreeSpace, explored_crop, free_space
from voronav.graph.paths import shortest_paths
from voronav.graph.reduce import reduce_graph
from voronav.graph.roles import agent_node, exploratory_nodes, near_frontier, node_role
from voronav.graph.skeleton_graph import gvd_skeleton, oriented_path, skeleton_graph
from voronav.graph.work_grid import coarsen, map_cell, map_mask, map_path


@dataclass(frozen=True)
class RVGNode:
    """A node: ``id`` (0..n-1, in raster order), full-map cell (row, col), ``role`` (one of
    ``roles.ROLES``), ``exploratory`` flag (may be set whatever the role), ``degree``
    (edges), ``clearance_m`` (distance to the nearest non-free cell), ``wide_opening``: an
    exploratory node at a wide opening, not only at a passage (``free_space._frontier``)."""

    id: int
    row: int
    col: int
    role: str
    exploratory: bool
    degree: int
    clearance_m: float
    wide_opening: bool = False


@dataclass(frozen=True, eq=False)  # holds arrays: compared by identity
class RVGEdge:
    """An edge u-v along the GVD: ``path`` (N, 2) int full-map cells (rows, cols) from u's
    cell to v's cell; ``length_m`` along the path."""

    u: int
    v: int
    path: np.ndarray
    length_m: float


@dataclass(frozen=True, eq=False)  # holds arrays: compared by identity
class ExploratoryPath:
    """Shortest path from the agent node to exploratory node ``target``, leaving the agent
    node through neighbor ``via``: ``nodes`` from agent node to target, ``path`` (N, 2) int
    full-map cells along it, ``length_m``."""

    target: int
    via: int
    nodes: tuple[int, ...]
    path: np.ndarray
    length_m: float


@dataclass(frozen=True, eq=False)  # holds the graph: compared by identity
class _Assembly:
    """What ``RVG.edges`` and ``RVG.exploratory_paths`` are built from, on first use: the
    reduced graph (work cells), its nodes in id order, the agent node and the exploratory
    nodes (graph ids). Most RVGs are only asked for their nodes (the per-step review)."""

    graph: nx.MultiGraph
    order: tuple[int, ...]
    agent: int | None
    exploratory: frozenset[int]
    work_cell_m: float


@dataclass(frozen=True, eq=False)  # holds arrays: compared by identity
class _NodeTable:
    """What the nodes of one reduced graph give every RVG extracted from it, computed once
    per graph (consecutive extractions often share it, see :class:`GraphCache`): graph ids in
    raster order of their cells (``order``, the RVG's ids), their work cells ``rc`` (n, 2)
    int, full-map cells ``cells`` (n, 2) int, degrees, clearances (metres) and the
    exploratory nodes (graph ids)."""

    order: tuple[int, ...]
    rc: np.ndarray
    cells: np.ndarray
    degree: tuple[int, ...]
    clearance_m: tuple[float, ...]
    exploratory: frozenset[int]
    wide: frozenset[int]  # the exploratory nodes at wide openings

    @staticmethod
    def build(graph: nx.MultiGraph, factor: int, origin: tuple[int, int], work_cell_m: float) -> _NodeTable:
        order = tuple(sorted(graph.nodes, key=lambda n: graph.nodes[n]["rc"]))
        rc = np.array([graph.nodes[n]["rc"] for n in order], dtype=np.int64).reshape(-1, 2)
        exploratory = frozenset(exploratory_nodes(graph))
        return _NodeTable(order, rc, map_cell(rc, factor) + np.asarray(origin), tuple(graph.degree(n) for n in order),
                          tuple(graph.nodes[n]["clearance"] * work_cell_m for n in order), exploratory,
                          frozenset(n for n in exploratory if graph.nodes[n]["near_wide"]))


@dataclass(frozen=True, eq=False)  # holds arrays: compared by identity
class RVG:
    """Result of ``extract_rvg``.

    skeleton, free: (h, w) bool masks on the work grid of the crop (the GVD skeleton and the
    cleaned free space), each work cell ``work_factor`` x ``work_factor`` map cells;
    ``origin`` is the full-map cell of their (0, 0) corner, ``map_shape`` the full map's
    (H, W); ``full_mask`` pastes them into the map. agent_rc: the agent's full-map cell
    after snapping onto free space, None when it could not be placed. Empty (no nodes) for
    degenerate inputs, see module doc. ``edges`` and ``exploratory_paths`` are computed when
    first read.
    """

    nodes: tuple[RVGNode, ...]
    agent_node: int | None
    neighbors: tuple[int, ...]
    skeleton: np.ndarray
    free: np.ndarray
    origin: tuple[int, int]
    map_shape: tuple[int, int]
    agent_rc: tuple[int, int] | None
    cell_m: float
    work_factor: int
    _assembly: _Assembly | None = field(default=None, repr=False)

    @property
    def empty(self) -> bool:
        return not self.nodes

    def node(self, node_id: int) -> RVGNode:
        """The node with id ``node_id`` (ids are positions in ``nodes``)."""
        return self.nodes[node_id]

    @functools.cached_property
    def edges(self) -> tuple[RVGEdge, ...]:
        """All edges, sorted by (u, v, length)."""
        a = self._assembly
        if a is None:
            return ()
        new_id = {n: i for i, n in enumerate(a.order)}
        out = []
        for u, v, data in a.graph.edges(data=True):
            lo, hi = sorted((new_id[u], new_id[v]))
            out.append(RVGEdge(lo, hi, self._map_path(oriented_path(data, a.order[lo])), data["length"] * a.work_cell_m))
        out.sort(key=lambda e: (e.u, e.v, e.length_m))
        return tuple(out)

    @functools.cached_property
    def exploratory_paths(self) -> tuple[ExploratoryPath, ...]:
        """Shortest paths from the agent node to every other exploratory node, by target id."""
        a = self._assembly
        if a is None or a.agent is None:
            return ()
        new_id = {n: i for i, n in enumerate(a.order)}
        routes = shortest_paths(a.graph, a.agent, set(a.exploratory))
        return tuple(
            ExploratoryPath(new_id[t], new_id[r.nodes[1]], tuple(new_id[n] for n in r.nodes),
                            self._map_path(r.pixels), r.length * a.work_cell_m)
            for t, r in sorted(routes.items(), key=lambda item: new_id[item[0]])
        )

    def _map_path(self, work_path: np.ndarray) -> np.ndarray:
        return map_path(work_path, self.work_factor) + np.asarray(self.origin)

    def paths_via(self, neighbor: int) -> tuple[ExploratoryPath, ...]:
        """Exploratory paths leaving the agent node through ``neighbor``."""
        return tuple(p for p in self.exploratory_paths if p.via == neighbor)

    def full_mask(self, mask: np.ndarray) -> np.ndarray:
        """A work-grid mask (``skeleton`` or ``free``) as an (H, W) bool map."""
        out = np.zeros(self.map_shape, dtype=bool)
        r0, c0 = self.origin
        cells = map_mask(mask, self.work_factor, (self.map_shape[0] - r0, self.map_shape[1] - c0))
        out[r0 : r0 + cells.shape[0], c0 : c0 + cells.shape[1]] = cells
        return out


def _empty(shape: tuple[int, int], crop: Crop, cell_m: float, factor: int, free: np.ndarray | None = None) -> RVG:
    blank = np.zeros((0, 0), dtype=bool) if free is None else np.zeros_like(free)
    return RVG((), None, (), blank, blank if free is None else free, (crop.row0, crop.col0), shape, None, cell_m, factor)


def _check_inputs(explored, obstacle, agent_rc) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    explored, obstacle = np.asarray(explored), np.asarray(obstacle)
    if explored.ndim != 2 or explored.shape != obstacle.shape:
        raise ValueError("extract_rvg: explored and obstacle must be 2D maps of one shape, "
                         f"got {explored.shape} and {obstacle.shape}")
    try:
        row, col = (int(v) for v in agent_rc)
    except (TypeError, ValueError):
        raise ValueError(f"extract_rvg: agent_rc must be (row, col) integers, got {agent_rc!r}") from None
    return explored.astype(bool, copy=False), obstacle.astype(bool, copy=False), (row, col)


def _node_props(surroundings: Surroundings, frontier_margin: float) -> Callable[[tuple[int, int]], dict]:
    def props(rc: tuple[int, int]) -> dict:
        cell = np.array([rc])
        clearance = surroundings.clearance(cell)
        return {"clearance": float(clearance[0]),
                "near_frontier": bool(near_frontier(cell, clearance, surroundings, frontier_margin)[0]),
                "near_wide": bool(near_frontier(cell, clearance, surroundings, frontier_margin, wide=True)[0])}
    return props


def _reduced_graph(free: np.ndarray, frontier: np.ndarray, wide: np.ndarray,
                   work: RVGConfig) -> tuple[np.ndarray, nx.MultiGraph]:
    """GVD skeleton of ``free`` and its reduced graph with node attributes (all in work cells);
    ``wide``: the frontier cells of wide openings."""
    skeleton = gvd_skeleton(free)
    graph = skeleton_graph(skeleton)
    surroundings = Surroundings.build(free, frontier, wide)
    frontier_margin = work.cells(work.frontier_dist_m)
    if graph.number_of_nodes():
        ids = list(graph.nodes)
        cells = np.array([graph.nodes[n]["rc"] for n in ids])
        clearance = surroundings.clearance(cells)
        near = near_frontier(cells, clearance, surroundings, frontier_margin)
        nx.set_node_attributes(graph, dict(zip(ids, clearance.tolist())), "clearance")
        nx.set_node_attributes(graph, dict(zip(ids, near.tolist())), "near_frontier")
        wide_near = near_frontier(cells, clearance, surroundings, frontier_margin, wide=True)
        nx.set_node_attributes(graph, dict(zip(ids, wide_near.tolist())), "near_wide")
    reduce_graph(graph, work.cells(work.prune_length_m), work.cells(work.merge_dist_m),
                 _node_props(surroundings, frontier_margin))
    return skeleton, graph


@dataclass
class GraphCache:
    """What consecutive extractions from one growing map share. The obstacles grown by the
    agent radius, redone only where they changed (``obstacles``). The cleaned free space of
    the last extraction (``space``), kept while the work-grid map stays the same and the
    agent walks in it (:meth:`free_space`). The reduced graph of the
    last extraction and what it was built from (work-grid free space, frontier, crop
    origin, settings): consecutive extractions often clean the map to the same free space
    (the agent moved through space that was already mapped, or what it saw changed nothing
    at the work grid's resolution), so they reuse the graph and only place the agent on it.
    The graph is never modified after it is built."""

    obstacles: InflatedMask | None = None
    space_inputs: tuple | None = None  # (origin, work explored, work obstacle, settings) of ``space``
    space: FreeSpace | None = None
    origin: tuple[int, int] | None = None
    free: np.ndarray | None = None
    frontier: np.ndarray | None = None
    wide: np.ndarray | None = None
    config: RVGConfig | None = None
    skeleton: np.ndarray | None = None
    graph: nx.MultiGraph | None = None
    table: _NodeTable | None = None  # the nodes of ``graph``, built at its first extraction
    hits: int = 0  # extractions that reused the graph (for profiling and tests)

    def free_space(self, origin: tuple[int, int], explored: np.ndarray, obstacle: np.ndarray,
                   agent_rc: tuple[int, int], work: RVGConfig) -> FreeSpace:
        """``free_space(explored, obstacle, agent_rc, work)``, reused when the work-grid masks,
        the crop origin and the settings are those of the last call and the agent stands in
        its free space: the cleaning keeps the component under the agent, the same one, and
        places the agent where it stands."""
        last, inputs = self.space, self.space_inputs
        r, c = agent_rc
        if (last is not None and last.agent_rc is not None and inputs[0] == origin and inputs[3] == work
                and 0 <= r < last.free.shape[0] and 0 <= c < last.free.shape[1] and last.free[r, c]
                and np.array_equal(explored, inputs[1]) and np.array_equal(obstacle, inputs[2])):
            return FreeSpace(last.free, last.frontier, (r, c), last.wide)
        self.space = free_space(explored, obstacle, agent_rc, work)
        self.space_inputs = (origin, explored.copy(), obstacle.copy(), work)  # copies: coarsen may return views
        return self.space

    def reduced_graph(self, origin: tuple[int, int], free: np.ndarray, frontier: np.ndarray, wide: np.ndarray,
                      work: RVGConfig) -> tuple[np.ndarray, nx.MultiGraph]:
        """``_reduced_graph(free, frontier, wide, work)``, reused when all its inputs are unchanged."""
        if (self.graph is not None and origin == self.origin and work == self.config
                and (free is self.free or np.array_equal(free, self.free))
                and (frontier is self.frontier or np.array_equal(frontier, self.frontier))
                and (wide is self.wide or np.array_equal(wide, self.wide))):
            self.hits += 1
            return self.skeleton, self.graph
        self.skeleton, self.graph = _reduced_graph(free, frontier, wide, work)
        self.origin, self.free, self.frontier, self.wide, self.config, self.table = origin, free, frontier, wide, work, None
        return self.skeleton, self.graph

    def node_table(self, graph: nx.MultiGraph, factor: int, work: RVGConfig) -> _NodeTable:
        """The :class:`_NodeTable` of ``graph``, the graph :meth:`reduced_graph` returned last."""
        if self.table is None:
            self.table = _NodeTable.build(graph, factor, self.origin, work.cell_m)
        return self.table

    def inflated(self, obstacle: np.ndarray, crop: Crop, radius_cells: float) -> np.ndarray:
        """``inflate(obstacle[crop.slices], radius_cells)``: the crop of the whole map's
        dilation, kept up to date step by step, when no obstacle lies outside the crop (none
        can then reach into it); else computed on the crop. Read-only, valid until the next call."""
        if self.obstacles is None or self.obstacles.radius_cells != radius_cells:
            self.obstacles = InflatedMask(radius_cells)
        whole = self.obstacles.update(obstacle)
        box = self.obstacles.box
        if box is None or (box[0] >= crop.row0 and box[1] <= crop.row0 + crop.rows
                           and box[2] >= crop.col0 and box[3] <= crop.col0 + crop.cols):
            return whole[crop.slices]
        return inflate(obstacle[crop.slices], radius_cells)


def extract_rvg(explored: np.ndarray, obstacle: np.ndarray, agent_rc: tuple[int, int],
                config: RVGConfig = RVGConfig(), cache: GraphCache | None = None) -> RVG:
    """The RVG of an occupancy map.

    explored, obstacle: (H, W) bool maps (cells seen; cells occupied). agent_rc: the agent's
    (row, col) cell, possibly outside free space or the map. Thresholds from ``config``;
    the graph is computed on work cells of ``config.work_factor`` map cells, and all
    results are in map cells and metres. ``cache``: a :class:`GraphCache` kept between
    calls (the same result, faster when the cleaned free space did not change).
    """
    explored, obstacle, agent_rc = _check_inputs(explored, obstacle, agent_rc)
    shape = explored.shape
    f = config.work_factor
    work = replace(config, cell_m=config.cell_m * f, work_cell_m=config.cell_m * f)
    margin = f * max(2, math.ceil(work.cells(config.crop_margin_m)))
    crop = explored_crop(explored, agent_rc, margin)
    if crop is None:
        return _empty(shape, Crop(0, 0, 0, 0), config.cell_m, f)
    origin = crop.origin
    radius = config.cells(config.agent_radius_m)
    ob = inflate(obstacle[crop.slices], radius) if cache is None else cache.inflated(obstacle, crop, radius)
    ex, ob = coarsen(explored[crop.slices], ob, f)
    local_agent = ((agent_rc[0] - crop.row0) // f, (agent_rc[1] - crop.col0) // f)
    space = free_space(ex, ob, local_agent, work) if cache is None else cache.free_space(
        (crop.row0, crop.col0), ex, ob, local_agent, work)
    if space.agent_rc is None:
        return _empty(shape, crop, config.cell_m, f, space.free)
    if cache is None:
        skeleton, graph = _reduced_graph(space.free, space.frontier, space.wide, work)
    else:
        skeleton, graph = cache.reduced_graph((crop.row0, crop.col0), space.free, space.frontier, space.wide, work)
    moved = space.agent_rc != local_agent
    full_agent = tuple(int(v) for v in map_cell(space.agent_rc, f) + origin) if moved else agent_rc
    table = (_NodeTable.build(graph, f, (crop.row0, crop.col0), work.cell_m) if cache is None
             else cache.node_table(graph, f, work))
    agent = agent_node(table.order, table.rc, space.agent_rc, space.free)
    neighbors = set(graph.neighbors(agent)) - {agent} if agent is not None else set()
    exploratory = table.exploratory

    # Ids in raster order of the nodes' cells, so that equal maps give equal ids.
    new_id = {n: i for i, n in enumerate(table.order)}
    nodes = tuple(RVGNode(i, row, col, node_role(n, agent, neighbors, exploratory), n in exploratory, degree, clearance,
                          n in table.wide)
                  for i, (n, (row, col), degree, clearance)
                  in enumerate(zip(table.order, table.cells.tolist(), table.degree, table.clearance_m)))
    return RVG(nodes, None if agent is None else new_id[agent], tuple(sorted(new_id[n] for n in neighbors)),
               skeleton, space.free, (crop.row0, crop.col0), shape, full_agent, config.cell_m, f,
               _Assembly(graph, table.order, agent, exploratory, work.cell_m))
