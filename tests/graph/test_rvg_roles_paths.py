"""Node roles and exploratory paths on synthetic maps (10 cm cells, no coarsening)."""

from __future__ import annotations

import numpy as np
import pytest

from voronav.graph.config import RVGConfig
from voronav.graph.rvg import extract_rvg
from voronav.graph.synthetic import masks, paint_map

CFG = RVGConfig(cell_m=0.1, work_cell_m=0.1, min_frontier_m=0.2, min_unexplored_m2=0.5)


def rvg_of(occ, agent, cfg=CFG):
    explored, obstacle = masks(occ)
    return extract_rvg(explored, obstacle, agent, cfg)


def node_near(rvg, row, col, within=4):
    hits = [n for n in rvg.nodes if np.hypot(n.row - row, n.col - col) <= within]
    assert len(hits) == 1, f"expected one node near ({row}, {col}), got {hits}"
    return hits[0]


# A corridor closed by a wall at its west end and opening onto unexplored space at its east
# end; everything behind the walls is unexplored too.
CORRIDOR = paint_map((30, 60), [(10, 5, 20, 55)], unexplored=[(8, 55, 22, 60)])


def test_end_touching_unexplored_space_is_exploratory_and_end_at_wall_is_not():
    rvg = rvg_of(CORRIDOR, (15, 30))
    east, west = node_near(rvg, 15, 50, within=6), node_near(rvg, 15, 10, within=6)
    assert east.exploratory and east.degree == 1
    assert not west.exploratory and west.degree == 1
    # Unexplored space right behind the west wall does not make the west end exploratory.
    explored, _ = masks(CORRIDOR)
    assert not explored[15, 2]


def test_exploratory_needs_the_frontier_within_clearance_plus_the_configured_distance():
    # The west end lies about 4 m from the frontier at the east end.
    usual = rvg_of(CORRIDOR, (15, 30), RVGConfig(cell_m=0.1, work_cell_m=0.1, min_frontier_m=0.2, min_unexplored_m2=0.5, frontier_dist_m=0.3))
    wide = rvg_of(CORRIDOR, (15, 30), RVGConfig(cell_m=0.1, work_cell_m=0.1, min_frontier_m=0.2, min_unexplored_m2=0.5, frontier_dist_m=4.5))
    assert not node_near(usual, 15, 10, within=6).exploratory
    assert node_near(wide, 15, 10, within=6).exploratory


# The corridor with a 0.3 m alcove of PRUNE (test_rvg_structure), here open to unexplored space above.
ALCOVE_OPEN = paint_map((50, 80), [(20, 5, 30, 75), (17, 15, 20, 23), (30, 50, 50, 58)],
                        unexplored=[(10, 15, 17, 23)])


def test_short_dead_end_towards_unexplored_space_is_kept():
    rvg = rvg_of(ALCOVE_OPEN, (25, 60))
    alcove = [n for n in rvg.nodes if n.row < 22 and 15 <= n.col < 23]
    assert len(alcove) == 1 and alcove[0].exploratory and alcove[0].degree == 1


PLUS_OPEN = paint_map((61, 61), [(25, 5, 35, 56), (5, 25, 56, 35)],
                      unexplored=[(0, 23, 5, 37), (23, 56, 37, 61)])  # north and east ends open


def test_agent_node_neighbors_and_role_precedence():
    rvg = rvg_of(PLUS_OPEN, (30, 30))
    agent = rvg.node(rvg.agent_node)
    assert agent.role == "agent" and agent.degree == 4
    assert set(rvg.neighbors) == {n.id for n in rvg.nodes if n.degree == 1}
    north, east = node_near(rvg, 10, 30), node_near(rvg, 30, 51)
    # Neighbor and exploratory at once: role "neighbor", flag set.
    assert (north.role, north.exploratory) == ("neighbor", True)
    assert (east.role, east.exploratory) == ("neighbor", True)
    assert sorted(n.role for n in rvg.nodes) == ["agent", "neighbor", "neighbor", "neighbor", "neighbor"]


def test_agent_node_is_the_nearest_node_it_sees():
    rvg = rvg_of(PLUS_OPEN, (30, 12))  # in the west arm, near its end
    agent = rvg.node(rvg.agent_node)
    assert agent.degree == 1 and agent.col < 20
    assert [rvg.node(i).degree for i in rvg.neighbors] == [4]


def test_exploratory_paths_through_each_neighbor():
    rvg = rvg_of(PLUS_OPEN, (30, 30))
    north, east = node_near(rvg, 10, 30), node_near(rvg, 30, 51)
    expected = sorted([(north.id, north.id), (east.id, east.id)])
    assert sorted((p.target, p.via) for p in rvg.exploratory_paths) == expected
    assert [p.target for p in rvg.paths_via(north.id)] == [north.id]
    assert rvg.paths_via(node_near(rvg, 30, 10).id) == ()


# West-east corridor; at column 45 a branch north opens onto unexplored space, a branch south is closed.
T_OPEN = paint_map((70, 70), [(30, 5, 40, 65), (5, 40, 30, 50), (40, 40, 62, 50)], unexplored=[(0, 38, 5, 52)])


def test_exploratory_path_through_a_given_neighbor():
    rvg = rvg_of(T_OPEN, (35, 8))
    agent = rvg.node(rvg.agent_node)
    junction, north = node_near(rvg, 35, 45, within=6), node_near(rvg, 10, 45, within=6)
    assert agent.col < 15 and rvg.neighbors == (junction.id,)
    (path,) = rvg.exploratory_paths
    assert (path.target, path.via, path.nodes) == (north.id, junction.id, (agent.id, junction.id, north.id))
    edge_lengths = {frozenset((e.u, e.v)): e.length_m for e in rvg.edges}
    assert path.length_m == pytest.approx(edge_lengths[frozenset((agent.id, junction.id))]
                                          + edge_lengths[frozenset((junction.id, north.id))])
    assert tuple(path.path[0]) == (agent.row, agent.col) and tuple(path.path[-1]) == (north.row, north.col)
    assert (np.abs(np.diff(path.path, axis=0)).max(axis=1) == 1).all()
    assert rvg.paths_via(junction.id) == (path,)


def test_agent_node_that_is_exploratory_is_no_path_target():
    rvg = rvg_of(PLUS_OPEN, (8, 30))  # at the open north end
    agent = rvg.node(rvg.agent_node)
    assert agent.role == "agent" and agent.exploratory
    targets = [p.target for p in rvg.exploratory_paths]
    assert agent.id not in targets and targets == [node_near(rvg, 30, 51).id]
    assert rvg.exploratory_paths[0].via == rvg.neighbors[0]
