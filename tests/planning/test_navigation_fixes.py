"""The navigation defects of issue 8, each on a synthetic map or a small house that failed before the fix."""

from __future__ import annotations

import math

import numpy as np

from tests.planning.test_agents import SMALL, run
from tests.sim.test_navgrid import box, one_room_house
from voronav.geometry.camera import CameraConfig
from voronav.geometry.pose import Pose
from voronav.graph.synthetic import masks, paint_map
from voronav.mapping.config import MapConfig
from voronav.mapping.semantic_map import SemanticMap
from voronav.mapping.synthetic import Box, BoxRoom, render_box_room
from voronav.planning.agents import make_agent
from voronav.planning.navigator import PHASES, SelectionContext, Subgoal
from voronav.planning.selectors import FrontierSelector, SelectorConfig
from voronav.settings import load_settings
from voronav.sim.actions import Action

CAM = CameraConfig(width=160, height=120)


def navigator(name: str = "frontier", overrides=()):
    """An agent of ``name`` with an empty map (map created at the world origin)."""
    settings = load_settings(None, SMALL + list(overrides))
    agent = make_agent(name, settings)
    agent.reset("bed", seed=0)
    m = agent.memory
    m.map = SemanticMap.create(settings.agent.map, settings.env.camera, 0.0, 0.0)
    m.failed = np.zeros(m.map.grid.shape, bool)
    m.ignored_target = np.zeros(m.map.grid.shape, bool)
    agent.policy.reset(m.map.grid.shape)
    return agent


def _paint_target(m: SemanticMap, rows: slice, cols: slice) -> None:
    k = m.category_index("bed")
    m.category_counts[k, rows, cols] = m.config.category_threshold
    m.obstacle_counts[rows, cols] = m.config.obstacle_threshold
    m.explored[rows, cols] = True
    m._touch(rows.start, rows.stop, cols.start, cols.stop)


def test_stop_band_does_not_reach_through_a_wall_but_over_furniture():
    # Target cells at col 100; 0.5 m away in a straight line (col 110) lies the other side of
    # a wall at col 105 (before the fix the band reached through it: dev/38:0), or of a sofa.
    for blocker, reaches in (("wall", False), ("sofa", True)):
        agent = navigator()
        m = agent.memory.map
        _paint_target(m, slice(400, 440), slice(98, 101))
        m.obstacle_counts[300:540, 105] = 1
        if blocker == "wall":
            m.walls[300:540, 105] = True
        band = agent._target_goal().mask
        assert band[420, 100] and band[420, 104]  # the target's own side
        assert band[420, 110] == reaches, blocker


def test_low_objects_that_block_the_robot_are_mapped_and_the_floor_is_not():
    # A dog bed 0.11 m high (the simulator blocks at 0.05 m; the old 0.25 m band missed it).
    room = BoxRoom(-3.0, -3.0, 3.0, 5.0, boxes=(Box(-0.4, 2.0, 0.4, 2.6, 0.11),))
    pose = Pose(0.0, 0.0, 0.0, 0.0)
    depth, _ = render_box_room(room, CAM, pose)
    m = SemanticMap.create(MapConfig(downscale=1), CAM, 0.0, 0.0)
    m.update(depth, pose)
    rows, cols = np.nonzero(m.obstacle_mask())
    x, z = m.grid.to_world(rows, cols)
    on_bed = (np.abs(x) < 0.45) & (z > 1.95) & (z < 2.65)
    assert on_bed.sum() >= 5  # the dog bed is an obstacle
    floor = (np.abs(x) < 2.5) & ((z > 1.45) & (z < 1.95) | (z > 2.7) & (z < 4.9))
    assert not floor.any()  # and the floor around it is not
    assert m.explored[m.world_to_cell(0.0, 1.7)]


def test_a_blocked_forward_step_marks_the_agents_map():
    agent = navigator()
    house = one_room_house(6.0, 5.0)
    info, agent = run(house, (3.0, 1.0), 0.0, "bed", "frontier", ["env.max_steps=2"])
    m = agent.memory
    pose = m.last_pose
    before = m.map.obstacle_mask().sum()
    m.last_action = Action.MOVE_FORWARD  # as if the last step had been a forward step that did not move
    obs = {"pose": np.array([pose.x, pose.z, pose.yaw, pose.tilt]), "depth": np.zeros((120, 160, 1), np.float32),
           "semantic": np.zeros((120, 160), np.int32)}
    agent.act(obs)
    ahead = m.map.world_to_cell(pose.x + 0.22 * math.sin(pose.yaw), pose.z + 0.22 * math.cos(pose.yaw))
    assert m.map.obstacle_mask()[ahead] and m.map.obstacle_mask().sum() > before


def test_a_failed_subgoal_blocks_its_neighbourhood():
    agent = navigator()
    agent._block(Subgoal(np.zeros((1, 1), bool), "node", cell=(480, 480)))
    failed = agent.memory.failed
    radius = agent.config.failed_radius_m / agent.memory.map.grid.cell_m
    assert failed[480, 480 + int(radius) - 1] and not failed[480, 480 + int(radius) + 2]


def _context(agent, occ, agent_rc, *, step=0, first=False):
    explored, obstacle = masks(occ)
    m = agent.memory.map
    h, w = occ.shape
    m.explored[:h, :w] = explored
    m.obstacle_counts[:h, :w] = obstacle
    m._touch(0, h, 0, w)
    return SelectionContext(m, agent.policy, Pose(0, 0, 0, 0), agent_rc, "bed", np.random.default_rng(0),
                            agent.memory.failed, [], [], agent.memory.stats, step, first)


def test_the_trip_to_the_nearest_node_is_only_the_first_decision_and_nodes_are_reviewed():
    # A corridor into unexplored space: the agent stands 0.8 m off the corridor's centre line.
    occ = paint_map((120, 200), [(40, 10, 80, 150)], unexplored=[(40, 150, 80, 200)])
    agent = navigator("voronoi")
    selector = agent.selector
    first = selector.choose(_context(agent, occ, (48, 60), first=True))
    assert first.reason == "nearest node"
    later = selector.choose(_context(agent, occ, (48, 60), step=1))
    assert later.reason == "W = P + C + L" and later.kind == "node"
    # Review: a subgoal whose node vanished from the graph is re-decided, on the steps the RVG
    # is extracted anew (every node_check_steps from the subgoal's step) ...
    k = selector.config.node_check_steps
    assert k > 1
    gone = Subgoal(later.mask, "node", cell=(5, 5), origin_rc=(48, 60), step=2)
    assert selector.review(_context(agent, occ, (48, 60), step=2 + 1), gone) is None
    ctx = _context(agent, occ, (48, 60), step=2 + k)
    assert selector.review(ctx, gone) == "redecide"
    # ... and reaching another node of the current graph on the way counts as arriving, on
    # those steps and, against the last graph's nodes, on the steps between.
    rvg = selector.rvg(ctx)
    far = max(rvg.nodes, key=lambda n: n.col)
    on_the_way = next(n for n in rvg.nodes if n.id != far.id and n.col < far.col - 20)
    for step in (2 + k, 2 + k + 1):
        goal = Subgoal(later.mask, "node", cell=(far.row, far.col), origin_rc=(48, 10), step=2)
        ctx = _context(agent, occ, (on_the_way.row, on_the_way.col), step=step)
        assert selector.review(ctx, goal) == "arrived"


def test_frontier_re_decides_at_the_reference_interval():
    selector = FrontierSelector(SelectorConfig())
    agent = navigator()
    goal = Subgoal(np.zeros((1, 1), bool), "frontier", step=10)
    ctx = _context(agent, paint_map((40, 40), [(5, 5, 35, 35)]), (20, 20), step=10 + 24)
    assert selector.review(ctx, goal) is None
    ctx.step = 10 + 25
    assert selector.review(ctx, goal) == "redecide"
    assert FrontierSelector(SelectorConfig(decision_interval_steps=0)).review(ctx, goal) is None


def test_step_breakdown_adds_up_and_every_subgoal_is_logged():
    house = one_room_house(6.0, 5.0, objects=[box("bed", "Bed", 5.0, 4.3, 1.4, 1.0, sy=0.6),
                                              box("w", "Dresser", 3.0, 2.6, 4.0, 0.3, sy=1.8)])
    for name in ("frontier", "voronoi"):
        info, agent = run(house, (1.0, 1.0), 0.0, "bed", name)
        stats = agent.stats()
        total = sum(getattr(stats, f"steps_{p}") for p in PHASES)
        assert total == info["steps"] - int(info["stopped"]), name
        assert len(stats.log) == stats.decisions > 0
        assert {e["kind"] for e in stats.log} >= {"target", "frontier" if name == "frontier" else "node"}


def test_small_frontier_clusters_are_used_when_no_large_one_is_left():
    # One 0.5 m gap (10 cells of frontier) out of a closed room: below frontier_min_cells (20),
    # but the only way on; before, the agent gave up after its first look-around.
    occ = paint_map((80, 80), [(10, 10, 70, 70), (70, 35, 72, 45)], unexplored=[(72, 30, 80, 50)])
    agent = navigator()
    selector = FrontierSelector(agent.config and SelectorConfig())
    found = selector.candidates(_context(agent, occ, (40, 40)))
    assert len(found) == 1 and len(found[0][0]) < SelectorConfig().frontier_min_cells
    strict = FrontierSelector(SelectorConfig(frontier_noise_cells=20))
    assert strict.candidates(_context(agent, occ, (40, 40))) == []
