"""Invariants of the RVG on random maps: no exception, consistent ids, paths and roles."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from voronav.graph.config import RVGConfig
from voronav.graph.rvg import extract_rvg
from voronav.graph.synthetic import masks, paint_map

rects = st.lists(
    st.tuples(st.integers(0, 40), st.integers(0, 40), st.integers(2, 25), st.integers(2, 25)).map(
        lambda t: (t[0], t[1], t[0] + t[2], t[1] + t[3])),
    min_size=1, max_size=5)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(free=rects, obstacles=st.lists(rects.map(lambda r: r[0]), max_size=3),
       unexplored=st.lists(rects.map(lambda r: r[0]), max_size=2),
       agent=st.tuples(st.integers(-5, 55), st.integers(-5, 55)), factor=st.sampled_from([1, 2]))
def test_random_maps_give_consistent_rvgs(free, obstacles, unexplored, agent, factor):
    occ = paint_map((50, 50), free, obstacles=obstacles, unexplored=unexplored)
    explored, obstacle = masks(occ)
    rvg = extract_rvg(explored, obstacle, agent, RVGConfig(cell_m=0.1 / factor, work_cell_m=0.1))
    if rvg.empty:
        assert rvg.agent_node is None and not rvg.edges and not rvg.exploratory_paths
        return
    assert [n.id for n in rvg.nodes] == list(range(len(rvg.nodes)))
    assert sum(n.role == "agent" for n in rvg.nodes) == 1 and rvg.node(rvg.agent_node).role == "agent"
    degree = np.zeros(len(rvg.nodes), int)
    for e in rvg.edges:
        assert e.u != e.v and e.length_m > 0
        assert tuple(e.path[0]) == (rvg.node(e.u).row, rvg.node(e.u).col)
        assert tuple(e.path[-1]) == (rvg.node(e.v).row, rvg.node(e.v).col)
        assert (np.abs(np.diff(e.path, axis=0)).max(axis=1) == 1).all()
        degree[[e.u, e.v]] += 1
    assert degree.tolist() == [n.degree for n in rvg.nodes]
    neighbors = {v for e in rvg.edges for u, v in ((e.u, e.v), (e.v, e.u)) if u == rvg.agent_node}
    assert set(rvg.neighbors) == neighbors
    for n in rvg.nodes:
        assert explored[n.row, n.col] and not obstacle[n.row, n.col]
        assert n.role in ("agent", "neighbor", "exploratory", "ordinary")
        assert not n.exploratory or n.degree == 1
    targets = {n.id for n in rvg.nodes if n.exploratory and n.id != rvg.agent_node}
    assert {p.target for p in rvg.exploratory_paths} == targets
    for p in rvg.exploratory_paths:
        assert p.nodes[0] == rvg.agent_node and p.nodes[-1] == p.target and p.via == p.nodes[1]
        assert p.via in rvg.neighbors
