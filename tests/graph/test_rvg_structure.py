"""Graph structure of the RVG on synthetic maps with known answers (10 cm cells, no coarsening)."""

from __future__ import annotations

import numpy as np
import pytest

from voronav.graph.config import RVGConfig
from voronav.graph.rvg import extract_rvg
from voronav.graph.synthetic import FREE, house_map, masks, paint_map

CFG = RVGConfig(cell_m=0.1, work_cell_m=0.1)


def rvg_of(occ, agent, cfg=CFG):
    explored, obstacle = masks(occ)
    return extract_rvg(explored, obstacle, agent, cfg)


def degrees(rvg):
    return sorted(n.degree for n in rvg.nodes)


def cycle_rank(rvg):
    """Independent cycles of the (connected) graph: edges - nodes + 1."""
    return len(rvg.edges) - len(rvg.nodes) + 1


PLUS = paint_map((61, 61), [(25, 5, 35, 56), (5, 25, 56, 35)])  # arms 1 m wide, ends 2.5 m from (30, 30)
T_MAP = paint_map((61, 61), [(25, 5, 35, 56), (30, 25, 56, 35)])


def test_plus_corridor_has_one_junction_and_four_ends():
    rvg = rvg_of(PLUS, (30, 30))
    assert degrees(rvg) == [1, 1, 1, 1, 4]
    (junction,) = [n for n in rvg.nodes if n.degree == 4]
    assert np.hypot(junction.row - 29.5, junction.col - 29.5) <= 2
    ends = [n for n in rvg.nodes if n.degree == 1]
    # One end in each arm, near the corridor's axis.
    arms = {("N" if n.row < 20 else "S" if n.row > 40 else "W" if n.col < 20 else "E") for n in ends}
    assert arms == {"N", "S", "W", "E"}
    for n in ends:
        assert min(abs(n.row - 29.5), abs(n.col - 29.5)) <= 2
    assert all(junction.id in (e.u, e.v) for e in rvg.edges)


def test_t_junction_has_one_junction_and_three_ends():
    rvg = rvg_of(T_MAP, (30, 30))
    assert degrees(rvg) == [1, 1, 1, 3]
    assert cycle_rank(rvg) == 0


def test_room_with_pillar_gives_a_loop_around_it():
    with_pillar = rvg_of(paint_map((50, 50), [(5, 5, 45, 45)], obstacles=[(20, 20, 30, 30)]), (10, 10))
    without = rvg_of(paint_map((50, 50), [(5, 5, 45, 45)]), (10, 10))
    assert cycle_rank(with_pillar) == 1
    assert cycle_rank(without) == 0 and len(without.nodes) == 1  # a closed room is one place
    cells = np.concatenate([e.path for e in with_pillar.edges])
    in_row = cells[cells[:, 0] == 25][:, 1]
    in_col = cells[cells[:, 1] == 25][:, 0]
    assert in_row.min() < 20 and in_row.max() >= 30  # the loop passes left and right of the pillar
    assert in_col.min() < 20 and in_col.max() >= 30  # and above and below it


# A corridor with a branch up at column 27 and a branch down at column 31: two junctions 0.4 m apart.
STAGGERED = paint_map((61, 70), [(25, 5, 35, 65), (5, 22, 30, 32), (30, 26, 56, 36)])


def test_nodes_closer_than_merge_threshold_become_one():
    merged = rvg_of(STAGGERED, (30, 10), RVGConfig(cell_m=0.1, work_cell_m=0.1, merge_dist_m=0.5))
    apart = rvg_of(STAGGERED, (30, 10), RVGConfig(cell_m=0.1, work_cell_m=0.1, merge_dist_m=0.2))
    assert degrees(merged) == [1, 1, 1, 1, 4]
    assert degrees(apart) == [1, 1, 1, 1, 3, 3]
    j1, j2 = [n for n in apart.nodes if n.degree == 3]
    assert np.hypot(j1.row - j2.row, j1.col - j2.col) * 0.1 < 0.5


# A corridor (rows 20-29) with a 0.3 m deep alcove above at columns 15-22 and a 2 m side corridor below.
PRUNE = paint_map((50, 80), [(20, 5, 30, 75), (17, 15, 20, 23), (30, 50, 50, 58)], wall_cells=2)


def test_short_dead_end_is_pruned_and_long_one_kept():
    rvg = rvg_of(PRUNE, (25, 10))
    assert not [n for n in rvg.nodes if n.row < 21]  # nothing left in the alcove
    assert [n for n in rvg.nodes if n.degree == 1 and n.row > 42 and 50 <= n.col < 58]  # side corridor's end
    strict = rvg_of(PRUNE, (25, 10), RVGConfig(cell_m=0.1, work_cell_m=0.1, prune_length_m=3.0))
    assert not [n for n in strict.nodes if n.row > 42]  # a threshold above 2 m prunes the side corridor too


def test_small_room_behind_a_door_keeps_its_node():
    # A 2.4 x 1.2 m room above the corridor, through a 0.8 m door: its branch is short (1.3 m)
    # but leads into open space (the room's clearance), so it is no trivial fork.
    occ = paint_map((45, 80), [(25, 5, 35, 75), (11, 28, 23, 52), (23, 36, 25, 44)])
    rvg = rvg_of(occ, (30, 10))
    (room,) = [n for n in rvg.nodes if n.row < 23]
    assert room.degree == 1 and 12 <= room.row <= 20 and room.clearance_m >= 0.5
    assert degrees(rvg) == [1, 1, 1, 3]


def test_edge_paths_run_node_to_node_through_free_cells():
    occ, agent = house_map(seed=1)  # 5 cm cells, graph on 10 cm work cells
    rvg = rvg_of(occ, agent, RVGConfig())
    assert rvg.work_factor == 2 and len(rvg.nodes) >= 4 and rvg.exploratory_paths
    for e in rvg.edges:
        u, v = rvg.node(e.u), rvg.node(e.v)
        assert tuple(e.path[0]) == (u.row, u.col) and tuple(e.path[-1]) == (v.row, v.col)
        steps = np.abs(np.diff(e.path, axis=0)).max(axis=1)
        assert (steps == 1).all()  # 8-connected, every step moves
        assert e.length_m == pytest.approx(np.hypot(*np.diff(e.path, axis=0).T).sum() * 0.05, rel=1e-6)
        assert (occ[e.path[:, 0], e.path[:, 1]] == FREE).mean() > 0.95
    for n in rvg.nodes:
        assert occ[n.row, n.col] == FREE
    assert sum(n.role == "agent" for n in rvg.nodes) == 1


def test_result_follows_the_map_under_a_shift_and_is_deterministic():
    small = rvg_of(T_MAP, (30, 30))
    big = np.zeros((200, 150), dtype=np.int8)
    big[100:161, 40:101] = T_MAP
    shifted = rvg_of(big, (130, 70))
    assert [(n.row - 100, n.col - 40, n.role, n.degree) for n in shifted.nodes] == \
        [(n.row, n.col, n.role, n.degree) for n in small.nodes]
    assert [e.length_m for e in shifted.edges] == [e.length_m for e in small.edges]
    again = rvg_of(big, (130, 70))
    assert [(n.row, n.col) for n in again.nodes] == [(n.row, n.col) for n in shifted.nodes]
    # The work covered the explored part, not the whole map.
    assert shifted.origin[0] >= 95 and shifted.skeleton.shape[0] <= 70


def test_coarse_work_grid_keeps_the_topology():
    # The plus at 5 cm cells (122 x 122) on 10 cm work cells.
    fine = np.kron(PLUS, np.ones((2, 2), dtype=np.int8))
    rvg = rvg_of(fine, (60, 60), RVGConfig(cell_m=0.05, work_cell_m=0.1))
    assert rvg.work_factor == 2
    assert degrees(rvg) == [1, 1, 1, 1, 4]
    (junction,) = [n for n in rvg.nodes if n.degree == 4]
    assert np.hypot(junction.row - 59.5, junction.col - 59.5) <= 4
    assert rvg.full_mask(rvg.skeleton).shape == fine.shape
    assert rvg.full_mask(rvg.free)[60, 60] and not rvg.full_mask(rvg.free)[0, 0]


def test_graph_cache_inflation_is_the_crops_inflation():
    """With obstacles inside the crop the cache returns the whole map's dilation cut to the
    crop; with one outside (it would reach into the crop) it computes the crop's own."""
    from voronav.geometry.masks import inflate
    from voronav.graph.free_space import Crop
    from voronav.graph.rvg import GraphCache

    obstacle = np.zeros((40, 40), bool)
    obstacle[10:12, 10:30] = True
    crop = Crop(5, 5, 30, 30)
    cache = GraphCache()
    np.testing.assert_array_equal(cache.inflated(obstacle, crop, 3.0), inflate(obstacle[crop.slices], 3.0))
    obstacle[36, 20] = True  # outside the crop, within 3 cells of it
    got = cache.inflated(obstacle, crop, 3.0)
    np.testing.assert_array_equal(got, inflate(obstacle[crop.slices], 3.0))
    assert not got[-1].any()  # the outside obstacle does not reach in


def test_graph_cache_gives_the_extraction_without_it_over_growing_maps_and_episodes(monkeypatch):
    """Two 'episodes' (maps explored from different starts) through one cache, the explored
    area growing each step: every RVG equals the one extracted without a cache, and the
    inflation never falls back to the crop's own (all obstacles lie inside the crop)."""
    import voronav.graph.rvg as rvg_module
    from voronav.graph.rvg import GraphCache

    fallbacks = []
    crop_inflate = rvg_module.inflate
    monkeypatch.setattr(rvg_module, "inflate", lambda *a: fallbacks.append(1) or crop_inflate(*a))
    occ, agent = house_map(seed=2)
    explored_all, obstacle_all = masks(occ)
    cache = GraphCache()
    rows, cols = np.indices(occ.shape)
    for start in (agent, (agent[0] + 60, agent[1] - 40)):
        for radius in range(20, 120, 20):
            seen = (rows - start[0]) ** 2 + (cols - start[1]) ** 2 <= radius**2
            explored, obstacle = explored_all & seen, obstacle_all & seen
            with_cache = extract_rvg(explored, obstacle, start, RVGConfig(), cache)
            monkeypatch.setattr(rvg_module, "inflate", crop_inflate)
            alone = extract_rvg(explored, obstacle, start, RVGConfig())
            monkeypatch.setattr(rvg_module, "inflate", lambda *a: fallbacks.append(1) or crop_inflate(*a))
            assert with_cache.nodes == alone.nodes and with_cache.neighbors == alone.neighbors
            assert len(with_cache.edges) == len(alone.edges)
            for a, b in zip(with_cache.edges, alone.edges):
                assert (a.u, a.v, a.length_m) == (b.u, b.v, b.length_m) and np.array_equal(a.path, b.path)
    assert not fallbacks


def test_graph_cache_reuses_free_space_only_while_the_agent_stands_in_it(monkeypatch):
    """On an unchanged map the cache keeps the cleaned free space while the agent walks in
    it (each RVG equal to one extracted without the cache, the agent placed where it
    stands); an agent outside it (snapped onto it) or a changed map cleans the map again."""
    import voronav.graph.rvg as rvg_module
    from voronav.graph.rvg import GraphCache

    cleanings = []
    clean = rvg_module.free_space
    monkeypatch.setattr(rvg_module, "free_space", lambda *a: cleanings.append(a[2]) or clean(*a))
    occ, agent = house_map(seed=2)
    explored, obstacle = masks(occ)
    first = extract_rvg(explored, obstacle, agent, CFG)
    inside = np.argwhere(first.free) + np.array(first.origin)
    outside = np.argwhere(obstacle)
    near = outside[np.argmin(np.hypot(*(outside - np.array(agent)).T))]  # an obstacle cell next to free space
    spots = [agent, tuple(inside[0]), tuple(inside[-1]), tuple(near), agent]
    cache = GraphCache()
    cached_cleanings = []
    for spot in spots:
        before = len(cleanings)
        with_cache = extract_rvg(explored, obstacle, spot, CFG, cache)
        cached_cleanings.append(len(cleanings) > before)
        alone = extract_rvg(explored, obstacle, spot, CFG)
        assert with_cache.nodes == alone.nodes and with_cache.neighbors == alone.neighbors
        assert with_cache.agent_rc == alone.agent_rc and np.array_equal(with_cache.free, alone.free)
    assert cached_cleanings == [True, False, False, True, False]
    assert with_cache.agent_rc == tuple(agent)
    changed = obstacle.copy()
    changed[tuple(inside[len(inside) // 2])] = True
    before = len(cleanings)
    extract_rvg(explored, changed, agent, CFG, cache)
    assert len(cleanings) == before + 1
