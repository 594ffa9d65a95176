"""FMM local policy on synthetic maps, driven through a tiny kinematic simulator on the same grid."""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest
from scipy import ndimage

from voronav.geometry.masks import collision_patch
from voronav.planning.local_policy import LocalPolicy, LocalPolicyConfig, PlanStatus
from voronav.planning.recovery import RecoveryConfig
from voronav.sim.actions import Action

CFG = LocalPolicyConfig()
RCFG = RecoveryConfig()
FORWARD_M = 0.25
TURN = math.radians(CFG.turn_deg)


def room(rows: int, cols: int) -> np.ndarray:
    """(rows, cols) bool obstacle map: a one-cell wall around the border."""
    obs = np.zeros((rows, cols), bool)
    obs[0, :] = obs[-1, :] = obs[:, 0] = obs[:, -1] = True
    return obs


class Sim:
    """Kinematic agent on the grid: turns 30 deg, moves 0.25 m forward in 1 cm sub-steps and stops
    where its centre comes closer than ~2.5 cells to a true obstacle (looser than the planner's
    3.6-cell dilation, so planned paths are free and only unknown obstacles block)."""

    def __init__(self, true_obstacle: np.ndarray) -> None:
        self.clear = ndimage.distance_transform_edt(~true_obstacle)

    def free(self, r: float, c: float) -> bool:
        i, j = math.floor(r), math.floor(c)
        h, w = self.clear.shape
        return 0 <= i < h and 0 <= j < w and self.clear[i, j] >= 2.5

    def step(self, pose, action):
        r, c, yaw = pose
        if action == Action.TURN_LEFT:
            return r, c, yaw - TURN
        if action == Action.TURN_RIGHT:
            return r, c, yaw + TURN
        if action == Action.MOVE_FORWARD:
            sub = 0.01 / CFG.cell_m
            for _ in range(round(FORWARD_M / 0.01)):
                nr, nc = r + sub * math.cos(yaw), c + sub * math.sin(yaw)
                if not self.free(nr, nc):
                    break
                r, c = nr, nc
        return r, c, yaw


def mark(known: np.ndarray, pose) -> None:
    """Collision marks in the known map, as SemanticMap.mark_collision puts them (0.10 x 0.36 m)."""
    rows, cols = collision_patch(pose[0], pose[1], pose[2], CFG.agent_radius_m / CFG.cell_m, 0.10 / CFG.cell_m,
                                 0.36 / CFG.cell_m)
    inside = (rows >= 0) & (rows < known.shape[0]) & (cols >= 0) & (cols < known.shape[1])
    known[rows[inside], cols[inside]] = True


def run(policy, true_obstacle, known_obstacle, goal, pose, max_steps=200):
    """Drive until the policy stops moving; returns (last PlanStep, steps taken, poses, collisions).
    Collisions are marked in ``known_obstacle`` (in place)."""
    sim = Sim(true_obstacle)
    visited = np.zeros(known_obstacle.shape, bool)
    poses, collisions = [pose], 0
    step = None
    for t in range(max_steps):
        visited[math.floor(pose[0]), math.floor(pose[1])] = True
        step = policy.act(known_obstacle, visited, goal, pose[:2], pose[2])
        if step.status != PlanStatus.MOVING:
            return step, t, poses, collisions
        new = sim.step(pose, step.action)
        if policy.recovery.observe_step(pose[:2], new[:2], step.action):
            collisions += 1
            mark(known_obstacle, new)
        # the centre's trajectory line is visited
        for s in np.linspace(0.0, 1.0, 8):
            visited[math.floor(pose[0] + s * (new[0] - pose[0])), math.floor(pose[1] + s * (new[1] - pose[1]))] = True
        pose = new
        poses.append(pose)
    return step, max_steps, poses, collisions


def turns_needed(yaw: float, heading: float) -> int:
    return max(0, math.ceil((abs(math.remainder(heading - yaw, 2 * math.pi)) - TURN / 2) / TURN))


@pytest.mark.parametrize("proximity", [True, False])
def test_empty_room_reaches_goal_close_to_minimum_steps(proximity):
    obs = room(100, 100)
    policy = LocalPolicy(shape=obs.shape, config=dataclasses.replace(CFG, proximity_cost=proximity))
    start, goal = (20.5, 20.5, 0.0), (80, 70)
    step, steps, poses, collisions = run(policy, obs, obs, np.array([goal]), start)
    assert step.status == PlanStatus.REACHED and step.action == Action.STOP
    dist_m = math.hypot(goal[0] + 0.5 - start[0], goal[1] + 0.5 - start[1]) * CFG.cell_m
    minimum = math.ceil((dist_m - CFG.goal_reached_m - CFG.cell_m) / FORWARD_M)
    heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    assert minimum <= steps <= minimum + turns_needed(start[2], heading) + 5
    assert collisions == 0
    end = poses[-1]
    assert math.hypot(end[0] - goal[0], end[1] - goal[1]) * CFG.cell_m <= CFG.goal_reached_m + CFG.cell_m


def u_room() -> tuple[np.ndarray, tuple, tuple]:
    """6 x 6 m room; a cup of walls open towards -row around the agent, the goal behind its closed end."""
    obs = room(120, 120)
    obs[70, 30:91] = True  # closed end
    obs[30:71, 30] = obs[30:71, 90] = True  # sides, open at row 30
    return obs, (60.5, 60.5, 0.0), (100, 60)


def test_u_shaped_wall_finds_the_way_out_and_around():
    obs, start, goal = u_room()
    policy = LocalPolicy(shape=obs.shape)
    first = policy.act(obs, np.zeros_like(obs), np.array([goal]), start[:2], start[2])
    assert first.status == PlanStatus.MOVING
    # the way out of the cup and around a side is far longer than the 2 m straight line
    assert first.distance_m > 6.0
    policy.reset(obs.shape)
    step, steps, poses, collisions = run(policy, obs, obs, np.array([goal]), start)
    assert step.status == PlanStatus.REACHED
    assert steps <= 1.5 * first.distance_m / FORWARD_M + 12
    assert collisions == 0
    assert min(p[0] for p in poses) < 30  # it left the cup through its open side


def test_ellipse_crop_gives_the_full_map_distance():
    obs, start, goal = u_room()
    goal = np.array([goal])
    cropped = LocalPolicy(shape=obs.shape).act(obs, np.zeros_like(obs), goal, start[:2], start[2])
    full = LocalPolicy(shape=obs.shape, config=dataclasses.replace(CFG, crop_extra_m=1e3)).act(
        obs, np.zeros_like(obs), goal, start[:2], start[2])
    assert cropped.distance_m == pytest.approx(full.distance_m, rel=1e-3)
    assert cropped.waypoint == full.waypoint


def test_unreachable_goal_is_reported():
    obs = room(100, 100)
    obs[60:81, 60] = obs[60:81, 80] = obs[60, 60:81] = obs[80, 60:81] = True  # closed box around the goal
    policy = LocalPolicy(shape=obs.shape)
    for _ in range(2):
        step = policy.act(obs, np.zeros_like(obs), np.array([(70, 70)]), (20.5, 20.5), 0.0)
        assert step.status == PlanStatus.UNREACHABLE
        assert step.action == Action.STOP and step.waypoint is None and step.distance_m == math.inf


def test_goal_off_the_map_or_empty_is_unreachable_and_partly_off_is_clipped():
    obs = room(60, 60)
    policy = LocalPolicy(shape=obs.shape)
    free = np.zeros_like(obs)
    assert policy.act(obs, free, np.array([(-5, 10), (10, 70)]), (20.5, 20.5), 0.0).status == PlanStatus.UNREACHABLE
    assert policy.act(obs, free, np.zeros_like(obs), (20.5, 20.5), 0.0).status == PlanStatus.UNREACHABLE
    assert policy.act(obs, free, np.zeros((0, 2)), (20.5, 20.5), 0.0).status == PlanStatus.UNREACHABLE
    step = policy.act(obs, free, np.array([(-5, 10), (40, 40)]), (20.5, 20.5), 0.0)
    assert step.status == PlanStatus.MOVING and math.isfinite(step.distance_m)


def test_goal_mask_and_goal_cells_agree():
    obs = room(80, 80)
    mask = np.zeros_like(obs)
    mask[60:63, 50:54] = True
    a = LocalPolicy(shape=obs.shape).act(obs, np.zeros_like(obs), mask, (15.5, 15.5), 0.3)
    b = LocalPolicy(shape=obs.shape).act(obs, np.zeros_like(obs), np.argwhere(mask), (15.5, 15.5), 0.3)
    assert a == b and a.status == PlanStatus.MOVING


def test_goal_on_an_obstacle_is_approached_within_reach():
    obs = room(80, 80)
    obs[55:65, 55:65] = True  # the goal object itself
    goal = np.argwhere(obs[55:65, 55:65]) + 55
    step, _, poses, _ = run(LocalPolicy(shape=obs.shape), obs, obs, goal, (15.5, 15.5, 0.0))
    assert step.status == PlanStatus.REACHED


def test_agent_boxed_in_by_known_obstacles_is_unreachable():
    obs = room(80, 80)
    rr, cc = np.mgrid[:80, :80]
    obs |= np.abs(np.hypot(rr - 40, cc - 40) - 8) < 1  # ring 8 cells around the agent
    step = LocalPolicy(shape=obs.shape).act(obs, np.zeros_like(obs), np.array([(70, 70)]), (40.5, 40.5), 0.0)
    assert step.status == PlanStatus.UNREACHABLE


def test_agent_boxed_in_by_unseen_obstacles_gets_stuck_in_bounded_steps():
    true = room(80, 80)
    rr, cc = np.mgrid[:80, :80]
    true |= np.abs(np.hypot(rr - 40, cc - 40) - 7) < 1  # the map never sees this ring
    known = room(80, 80)
    policy = LocalPolicy(shape=known.shape)
    step, steps, _, collisions = run(policy, true, known, np.array([(70, 70)]), (40.5, 40.5, 0.0))
    assert step.status in (PlanStatus.STUCK, PlanStatus.UNREACHABLE)
    assert collisions >= 1
    assert steps <= 2 * RCFG.progress_steps


def test_failed_forward_step_is_a_collision_and_the_marked_patch_is_avoided():
    obs = room(80, 80)
    policy = LocalPolicy(shape=obs.shape)
    pose = (20.5, 40.5, 0.0)  # facing +row, the goal straight ahead
    goal = np.array([(60, 40)])
    first = policy.act(obs, np.zeros_like(obs), goal, pose[:2], pose[2])
    assert first.action == Action.MOVE_FORWARD
    assert policy.recovery.observe_step(pose[:2], (20.6, 40.5), Action.MOVE_FORWARD)  # moved 5 mm
    assert policy.recovery.state.consecutive_collisions == 1
    marked = obs.copy()
    mark(marked, (20.6, 40.5, 0.0))
    rim = CFG.agent_radius_m / CFG.cell_m
    assert marked[math.floor(20.6 + rim) + 1, 40] and not marked[1:21, 1:-1].any()  # ahead of the rim only
    nxt = policy.act(marked, np.zeros_like(obs), goal, (20.6, 40.5), 0.0)
    assert nxt.status == PlanStatus.MOVING and nxt.action != Action.MOVE_FORWARD
    assert abs(nxt.waypoint[1] - 40.5) > 2  # it goes around the marks
    # a forward step that moved clears the count
    assert not policy.recovery.observe_step((20.6, 40.5), (25.6, 40.5), Action.MOVE_FORWARD)
    assert policy.recovery.state.consecutive_collisions == 0


def test_unseen_wall_is_bypassed_after_collisions():
    known = room(100, 100)
    true = known.copy()
    true[50, 25:76] = True  # a glass wall the map does not know
    policy = LocalPolicy(shape=known.shape)
    pose, total = (20.5, 50.5, 0.0), 0
    for _ in range(3):  # the navigator retries a target that timed out; the marks stay on the map
        step, steps, poses, collisions = run(policy, true, known, np.array([(85, 50)]), pose)
        pose, total = poses[-1], total + collisions
        if step.status == PlanStatus.REACHED:
            break
    assert step.status == PlanStatus.REACHED
    assert total >= 1


def test_circling_without_getting_closer_times_out():
    obs = room(60, 60)
    policy = LocalPolicy(shape=obs.shape)
    # the agent walks a loop around a goal it never gets closer to (as around a node on an unseen dog bed)
    loop = [(30.5 + 8 * math.cos(a), 30.5 + 8 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)]
    statuses = [policy.act(obs, np.zeros_like(obs), np.array([(30, 30)]), loop[t % 12], 0.0)
                for t in range(RCFG.goal_patience_steps + 2)]
    assert statuses[-1].status == PlanStatus.STUCK and statuses[-1].reason == "no progress"
    assert all(s.status == PlanStatus.MOVING for s in statuses[:RCFG.goal_patience_steps])


def test_repeated_collisions_end_in_stuck_and_the_next_goal_starts_fresh():
    obs = room(60, 60)
    policy = LocalPolicy(shape=obs.shape)
    pose = (20.5, 20.5, 0.0)
    for _ in range(RCFG.max_collisions):
        policy.recovery.observe_step(pose[:2], pose[:2], Action.MOVE_FORWARD)
    step = policy.act(obs, np.zeros_like(obs), np.array([(50, 50)]), pose[:2], pose[2])
    assert step.status == PlanStatus.STUCK and step.action == Action.STOP
    again = policy.act(obs, np.zeros_like(obs), np.array([(50, 50)]), pose[:2], pose[2])
    assert again.status == PlanStatus.MOVING


def test_no_progress_ends_in_stuck_within_progress_steps():
    obs = room(60, 60)
    policy = LocalPolicy(shape=obs.shape)
    statuses = [policy.act(obs, np.zeros_like(obs), np.array([(50, 50)]), (10.5, 10.5), 0.0).status
                for _ in range(RCFG.progress_steps + 1)]
    assert statuses[:-1] == [PlanStatus.MOVING] * RCFG.progress_steps
    assert statuses[-1] == PlanStatus.STUCK


def test_a_detour_that_comes_back_is_not_stuck():
    obs = room(80, 80)
    policy = LocalPolicy(shape=obs.shape)
    rows = [10 + 5 * i for i in range(6)] + [35 - 5 * i for i in range(6)] + [10] * (RCFG.progress_steps - 11)
    assert len(rows) == RCFG.progress_steps + 1  # back where it was progress_steps calls ago
    statuses = {policy.act(obs, np.zeros_like(obs), np.array([(70, 70)]), (r + 0.5, 10.5), 0.0).status for r in rows}
    assert statuses == {PlanStatus.MOVING}


def test_alternating_turns_are_broken():
    obs = room(60, 60)
    policy = LocalPolicy(shape=obs.shape)
    goal = np.array([(20, 55)])  # due +col: heading pi/2
    # a heading that flips between 45 deg right and 45 deg left of the goal every call
    yaws = [math.pi / 4, 3 * math.pi / 4] * 4
    actions = [policy.act(obs, np.zeros_like(obs), goal, (20.5, 10.5), y).action for y in yaws]
    assert actions[:2] == [Action.TURN_RIGHT, Action.TURN_LEFT]
    assert actions[2] == Action.TURN_LEFT  # the third alternation is replaced by the last turn
    assert len(set(actions[2:])) == 1  # and it keeps turning that way


def test_visited_cells_stay_free_under_the_dilation():
    obs = room(80, 80)
    obs[40, :] = True
    obs[40, 38:42] = False  # a 4-cell gap that the 3.6-cell dilation closes
    goal = np.array([(70, 40)])
    start = (10.5, 40.5)
    policy = LocalPolicy(shape=obs.shape, config=dataclasses.replace(CFG, proximity_cost=False))  # plain distances
    assert policy.act(obs, np.zeros_like(obs), goal, start, 0.0).status == PlanStatus.UNREACHABLE
    visited = np.zeros_like(obs)
    visited[30:51, 40] = True  # the agent's centre went through the gap before
    step = policy.act(obs, visited, goal, start, 0.0)
    assert step.status == PlanStatus.MOVING
    assert step.distance_m == pytest.approx((70 - 10.5) * CFG.cell_m, rel=0.05)  # straight through the gap


def test_agent_on_an_obstacle_cell_still_plans():
    obs = room(80, 80)
    obs[18:23, 18:23] = True  # mapping noise under the agent
    true = room(80, 80)
    policy = LocalPolicy(shape=obs.shape)
    step = policy.act(obs, np.zeros_like(obs), np.array([(60, 60)]), (20.5, 20.5), 0.0)
    assert step.status == PlanStatus.MOVING and math.isfinite(step.distance_m)
    step, _, _, _ = run(LocalPolicy(shape=obs.shape), true, obs, np.array([(60, 60)]), (20.5, 20.5, 0.0))
    assert step.status == PlanStatus.REACHED


def test_agent_off_the_map_is_unreachable():
    obs = room(40, 40)
    step = LocalPolicy(shape=obs.shape).act(obs, np.zeros_like(obs), np.array([(20, 20)]), (-3.0, 10.0), 0.0)
    assert step.status == PlanStatus.UNREACHABLE


def test_proximity_cost_keeps_clear_of_obstacles_at_little_cost():
    obs = room(100, 100)
    obs[45:56, 40:52] = True  # a table that the straight lines below graze
    clear = ndimage.distance_transform_edt(~obs) * CFG.cell_m
    steps = {True: 0, False: 0}
    for start, goal in (((15.5, 55.5), (85, 40)), ((15.5, 30.5), (85, 60)), ((15.5, 46.5), (85, 46))):
        clearance = {}
        for proximity in (True, False):
            policy = LocalPolicy(shape=obs.shape, config=dataclasses.replace(CFG, proximity_cost=proximity))
            step, n, poses, _ = run(policy, obs, obs, np.array([goal]), (*start, 0.0))
            assert step.status == PlanStatus.REACHED
            steps[proximity] += n
            clearance[proximity] = min(clear[math.floor(r), math.floor(c)] for r, c, _ in poses)
        assert clearance[True] > clearance[False] + 0.1
    assert steps[True] <= 1.1 * steps[False]


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(ValueError, match="min_speed"):
        LocalPolicyConfig(min_speed=0.0)
    with pytest.raises(ValueError, match="step_cells"):
        LocalPolicyConfig(step_cells=0)
    policy = LocalPolicy(shape=(20, 20))
    with pytest.raises(ValueError, match="obstacle has shape"):
        policy.act(np.zeros((10, 10), bool), np.zeros((20, 20), bool), np.array([(5, 5)]), (1.5, 1.5), 0.0)
    with pytest.raises(ValueError, match="goal mask"):
        policy.act(np.zeros((20, 20), bool), np.zeros((20, 20), bool), np.zeros((5, 5), bool), (1.5, 1.5), 0.0)
    with pytest.raises(ValueError, match="finite"):
        policy.act(np.zeros((20, 20), bool), np.zeros((20, 20), bool), np.array([(5, 5)]), (math.nan, 1.5), 0.0)


def test_act_needs_a_map_shape_first():
    with pytest.raises(ValueError, match="reset"):
        LocalPolicy().act(np.zeros((20, 20), bool), np.zeros((20, 20), bool), np.array([(5, 5)]), (1.5, 1.5), 0.0)


def test_explored_window_inside_a_large_map_gives_the_same_step():
    big = np.zeros((400, 400), bool)
    obs, start, goal = u_room()
    big[100:220, 150:270] = obs
    window = (slice(100, 220), slice(150, 270))
    args = (big, np.zeros_like(big), np.array([(goal[0] + 100, goal[1] + 150)]), (start[0] + 100, start[1] + 150), 0.0)
    with_window = LocalPolicy(shape=big.shape).act(*args, window=window)
    without = LocalPolicy(shape=big.shape).act(*args)
    small = LocalPolicy(shape=obs.shape).act(obs, np.zeros_like(obs), np.array([goal]), start[:2], 0.0)
    assert with_window == without
    assert with_window.distance_m == pytest.approx(small.distance_m, rel=1e-6)
    assert with_window.waypoint == (small.waypoint[0] + 100, small.waypoint[1] + 150)


def _without_cache(policy: LocalPolicy) -> LocalPolicy:
    """A copy of ``policy`` that has forgotten its last FMM field and its clearances (so it plans from scratch)."""
    twin = copy.deepcopy(policy)
    twin.state.fmm_key = twin.state.fmm_field = twin.state.clearance = None
    return twin


def test_the_fmm_field_is_reused_only_while_its_inputs_are_the_same():
    obs, start, goal = u_room()
    free, goal = np.zeros_like(obs), np.array([goal])
    policy = LocalPolicy(shape=obs.shape)
    policy.act(obs, free, goal, start[:2], start[2])
    policy.act(obs, free, goal, start[:2], start[2])  # the crop guess settles on the planned distance
    field = policy.state.fmm_field

    # a turn in place on the same map: the same field, and the step a fresh plan gives
    twin = _without_cache(policy)
    assert policy.act(obs, free, goal, start[:2], start[2] + TURN) == twin.act(obs, free, goal, start[:2], start[2] + TURN)
    assert policy.state.fmm_field is field

    # an obstacle cell next to the path, another goal cell, the escape radius: planned anew
    blocked = obs.copy()
    blocked[55, 62] = True
    changes = [(blocked, goal, False), (obs, np.array([(100, 61)]), False), (obs, goal, True)]
    for obstacle, target, escape in changes:
        before = copy.deepcopy(policy)
        if escape:
            before.escape()
        twin = _without_cache(before)
        step = before.act(obstacle, free, target, start[:2], start[2])
        assert step == twin.act(obstacle, free, target, start[:2], start[2])
        assert before.state.fmm_field is not field
        assert np.array_equal(before.state.fmm_field, twin.state.fmm_field)


def test_cached_clearances_give_the_traversible_map_and_speed_of_a_fresh_plan():
    rng = np.random.default_rng(3)
    obs = rng.random((150, 150)) < 0.01
    visited = np.zeros_like(obs)
    visited[60:90, 75] = True
    policy = LocalPolicy(shape=obs.shape)

    def check(box, agent):
        twin = _without_cache(policy)
        got, want = policy._traversible(obs, visited, box, agent), twin._traversible(obs, visited, box, agent)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])

    box, agent = (50, 100, 50, 100), (75, 75)
    check(box, agent)
    e = policy.state.clearance.reach_cells
    check((55, 105, 53, 103), (80, 78))  # moved: the new cells are computed
    check((55, 105, 53, 103), (80, 78))  # nothing changed: all cached
    obs[60, 60] = not obs[60, 60]  # a cell inside the crop changes: the cells within e of it are redone ...
    check((55, 105, 53, 103), (80, 78))
    valid = policy.state.clearance.valid
    assert not valid[60 - e:55, 60 - e:60 + e].any() and valid[55:60 + e, 53:60 + e].all()  # ... when asked for
    assert valid[50:55, 60 + e + 1:100].all()  # and the others are kept
    obs[45, 100] = True  # beyond the box but within e of it
    check((55, 105, 53, 103), (80, 78))
    obs[2, 2] = True  # off every crop so far: seen when a crop first covers it
    check((0, 40, 0, 40), (20, 20))
    obs[79:82, 77:80] = True  # obstacles under the agent's footprint are not cached ...
    check((55, 105, 53, 103), (80, 78))
    obs[79:82, 77:80] = False  # ... and leave the cache as it was
    check((55, 105, 53, 103), (80, 78))
    policy.escape()  # another radius, another reach: the cache starts over
    check((55, 105, 53, 103), (80, 78))
    assert policy.state.clearance.reach_cells < e
