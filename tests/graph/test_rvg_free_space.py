"""Free-space cleaning, cropping, coarsening and the documented results of degenerate inputs."""

from __future__ import annotations

import numpy as np
import pytest

from voronav.graph.config import RVGConfig
from voronav.graph.free_space import explored_crop, free_space
from voronav.graph.rvg import extract_rvg
from voronav.graph.synthetic import FREE, OBSTACLE, UNEXPLORED, masks, paint_map
from voronav.graph.work_grid import coarsen, map_path

CFG = RVGConfig(cell_m=0.1, work_cell_m=0.1, min_frontier_m=0.2, min_unexplored_m2=0.5, agent_radius_m=0.0, smooth_radius_m=0.1)  # the cleaning steps, without the erosion
ROOM = paint_map((40, 40), [(5, 5, 35, 35)])  # 3 m square room, walls around, unexplored outside


def rvg_of(occ, agent, cfg=CFG):
    explored, obstacle = masks(occ)
    return extract_rvg(explored, obstacle, agent, cfg)


def assert_empty(rvg):
    assert rvg.empty and rvg.nodes == () and rvg.edges == () and rvg.exploratory_paths == ()
    assert rvg.agent_node is None and rvg.neighbors == ()


def test_empty_map_gives_an_empty_rvg():
    rvg = extract_rvg(np.zeros((30, 30), bool), np.zeros((30, 30), bool), (10, 10), CFG)
    assert_empty(rvg)
    assert rvg.agent_rc is None and rvg.full_mask(rvg.skeleton).shape == (30, 30)


def test_map_without_free_space_gives_an_empty_rvg():
    occ = np.full((30, 30), OBSTACLE, dtype=np.int8)
    rvg = rvg_of(occ, (10, 10))
    assert_empty(rvg)
    assert rvg.agent_rc is None and not rvg.free.any()


def test_agent_just_outside_free_space_is_moved_onto_it():
    rvg = rvg_of(ROOM, (4, 20))  # in the north wall, 0.1 m from the room
    assert not rvg.empty and rvg.agent_node is not None
    assert rvg.agent_rc == (5, 20)
    assert rvg_of(ROOM, (20, 20)).agent_rc == (20, 20)  # an agent in free space stays where it is


@pytest.mark.parametrize("agent", [(0, 0), (-50, 20), (20, 400)])
def test_agent_far_from_free_space_gives_an_empty_rvg(agent):
    # (0, 0) is unexplored, 0.7 m from the room: beyond agent_snap_m = 0.5 m. The others lie off the map.
    rvg = rvg_of(ROOM, agent)
    assert_empty(rvg)
    assert rvg.agent_rc is None


def test_snap_radius_is_a_setting():
    wide = RVGConfig(cell_m=0.1, work_cell_m=0.1, min_frontier_m=0.2, min_unexplored_m2=0.5, agent_snap_m=1.0, agent_radius_m=0.0, smooth_radius_m=0.1)
    assert rvg_of(ROOM, (0, 0), wide).agent_rc == (5, 6)  # the corner cell (5, 5) is smoothed off


def test_agent_component_is_kept_and_specks_are_not_snapped_to():
    occ = ROOM.copy()
    occ[20, 5:40] = OBSTACLE  # a wall through the room's middle
    occ[2, 2] = 1  # a one-cell free speck outside the room
    explored, obstacle = masks(occ)
    space = free_space(explored, obstacle, (10, 10), CFG)
    assert space.free[10, 10] and not space.free[30, 30]  # only the agent's half
    assert free_space(explored, obstacle, (1, 1), CFG).agent_rc is None  # near the speck only: nothing
    # Standing on the speck: specks are dropped, and the room 0.42 m away is taken.
    assert free_space(explored, obstacle, (2, 2), CFG).agent_rc == (5, 6)


def test_small_holes_are_filled_and_large_ones_kept():
    occ = ROOM.copy()
    occ[12, 12] = OBSTACLE  # a speck of 0.01 m^2
    occ[25:27, 25:27] = UNEXPLORED  # an unexplored gap of 0.04 m^2
    explored, obstacle = masks(occ)
    space = free_space(explored, obstacle, (20, 20), CFG)
    assert space.free[12, 12] and space.free[25, 25]
    assert not space.frontier[25:27, 25:27].any()
    pillar = paint_map((40, 40), [(5, 5, 35, 35)], obstacles=[(18, 18, 23, 23)])  # 0.25 m^2
    explored, obstacle = masks(pillar)
    assert not free_space(explored, obstacle, (10, 10), CFG).free[20, 20]


def test_smoothing_cuts_slivers():
    occ = paint_map((40, 60), [(5, 5, 35, 35), (19, 35, 20, 55)])  # a room and a 0.1 m wide sliver
    explored, obstacle = masks(occ)
    space = free_space(explored, obstacle, (20, 20), CFG)
    assert space.free[20, 20] and not space.free[19, 45]
    raw = free_space(explored, obstacle, (20, 20), RVGConfig(cell_m=0.1, work_cell_m=0.1, min_frontier_m=0.2, min_unexplored_m2=0.5, smooth_radius_m=0.0))
    assert raw.free[19, 45]


def test_frontier_is_unexplored_space_bordering_free_space_only():
    occ = paint_map((30, 60), [(10, 5, 20, 55)], unexplored=[(8, 55, 22, 60)])
    explored, obstacle = masks(occ)
    space = free_space(explored, obstacle, (15, 30), CFG)
    assert space.frontier[10:20, 55].all()
    assert not space.frontier[:, :54].any()  # unexplored cells behind walls are not frontier


def test_small_unexplored_pockets_are_not_frontier():
    occ = ROOM.copy()
    occ[0:3, 13:22] = OBSTACLE  # a cap over the north wall ...
    occ[3:5, 15:20] = UNEXPLORED  # ... enclosing an unseen 0.1 m^2 pocket at the wall's foot
    explored, obstacle = masks(occ)
    assert not free_space(explored, obstacle, (20, 20), CFG).frontier.any()
    keep_all = RVGConfig(cell_m=0.1, work_cell_m=0.1, min_frontier_m=0.2, min_unexplored_m2=0.0)
    assert free_space(explored, obstacle, (20, 20), keep_all).frontier[4, 15:20].all()
    # Unexplored space reaching the array's border goes on outside it: never a pocket,
    # though here only 0.37 m^2 of it is inside.
    occ[0:3, :] = OBSTACLE
    occ[0:3, 13:22] = UNEXPLORED
    explored, obstacle = masks(occ)
    assert free_space(explored, obstacle, (20, 20), CFG).frontier[4, 15:20].all()


def test_crop_is_the_explored_box_plus_margin():
    explored = np.zeros((100, 100), bool)
    explored[40:50, 60:70] = True
    crop = explored_crop(explored, (45, 65), margin_cells=3)
    assert (crop.row0, crop.col0, crop.rows, crop.cols) == (37, 57, 16, 16)
    assert explored_crop(explored, (90, 65), margin_cells=3).rows == 57  # the agent's cell is included
    assert explored_crop(np.zeros((5, 5), bool), (1, 1), 3) is None


def test_coarsening_keeps_walls_and_frees_only_whole_blocks():
    explored = np.ones((5, 5), bool)
    explored[0, 0] = False
    obstacle = np.zeros((5, 5), bool)
    obstacle[3, 3] = True
    ex, ob = coarsen(explored, obstacle, 2)
    assert ex.shape == (3, 3)
    assert not ex[0, 0] and ex[0, 1] and not ex[2, 2]  # a block with an unexplored (or off-map) cell
    assert ob[1, 1] and ob.sum() == 1


def test_work_path_maps_to_a_connected_map_path():
    path = np.array([[0, 0], [1, 1], [1, 2], [2, 2]])
    fine = map_path(path, 2)
    assert fine.tolist() == [[1, 1], [2, 2], [3, 3], [3, 4], [3, 5], [4, 5], [5, 5]]


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(ValueError, match="one shape"):
        extract_rvg(np.zeros((5, 5), bool), np.zeros((5, 6), bool), (1, 1))
    with pytest.raises(ValueError, match="agent_rc"):
        extract_rvg(np.zeros((5, 5), bool), np.zeros((5, 5), bool), (1,))
    with pytest.raises(ValueError, match="merge_dist_m"):
        RVGConfig(merge_dist_m=-1)
    with pytest.raises(ValueError, match="cell_m"):
        RVGConfig(cell_m=0)


def test_free_space_is_eroded_by_the_robot_radius_so_narrow_gaps_carry_no_path():
    # Two rooms (5 cm cells) joined by a 0.3 m gap, narrower than the 0.36 m robot (the old
    # 0.1 m opening on 10 cm work cells let the graph through it), or by a 0.8 m door.
    def two_rooms(gap_cells):
        occ = paint_map((80, 140), [(10, 10, 70, 66), (10, 74, 70, 130)])
        occ[36:36 + gap_cells, 66:74] = FREE
        return occ

    robot = RVGConfig(cell_m=0.05, work_cell_m=0.1)
    for gap, crosses in ((6, False), (16, True)):
        rvg = rvg_of(two_rooms(gap), (40, 30), robot)
        assert not rvg.empty
        assert (max(n.col for n in rvg.nodes) > 74) == crosses, gap
        assert rvg.full_mask(rvg.free)[:, 74:].any() == crosses


def test_without_smoothing_the_agents_component_is_not_searched_twice():
    """With smooth_radius_m 0 the agent's component is taken once: the same free space and
    cell as keeping the component of that component again (the cleaning's last step), for
    agents on free space and snapped onto it."""
    from scipy import ndimage as ndi
    from skimage.morphology import remove_small_holes

    from voronav.graph.free_space import _component_at

    cfg = RVGConfig(cell_m=0.1, work_cell_m=0.1)
    assert cfg.smooth_radius_m == 0
    rng = np.random.default_rng(5)
    min_cells, snap = cfg.area_cells(cfg.min_component_m2), cfg.cells(cfg.agent_snap_m)
    snapped = 0
    for _ in range(150):
        explored = rng.random((30, 40)) < 0.95
        obstacle = ndi.binary_dilation(rng.random((30, 40)) < 0.02, iterations=int(rng.integers(1, 3)))
        agent = (int(rng.integers(-2, 32)), int(rng.integers(-2, 42)))
        space = free_space(explored, obstacle, agent, cfg)
        raw = remove_small_holes(explored & ~obstacle, max_size=cfg.area_cells(cfg.hole_area_m2))
        region, _ = _component_at(raw, agent, snap, min_cells)
        if region is None:
            assert space.agent_rc is None and not space.free.any()
            continue
        free, cell = _component_at(region, agent, snap, min_cells)
        np.testing.assert_array_equal(space.free, free)
        assert space.agent_rc == cell
        snapped += cell != agent
    assert snapped > 10
