"""voronav-plus's additions, each on a synthetic map, and switched off."""

from __future__ import annotations

import numpy as np
import pytest

from tests.planning.test_navigation_fixes import navigator
from voronav.geometry.pose import Pose
from voronav.planning.navigator import Subgoal
from voronav.planning.plus import (
    PlusConfig,
    blend_gain,
    lookaround_turns,
    sector_unexplored_m2,
    unexplored_near,
    within_gain_band,
)
from voronav.sim.actions import Action

CELL = 0.05


def _room(unexplored_cols=None, unexplored_rows=None):
    explored = np.ones((200, 200), bool)
    obstacle = np.zeros((200, 200), bool)
    if unexplored_cols is not None:
        explored[:, unexplored_cols] = False
    if unexplored_rows is not None:
        explored[unexplored_rows, :] = False
    return explored, obstacle


def test_sectors_count_the_unexplored_floor_the_rays_reach():
    explored, obstacle = _room(unexplored_cols=slice(120, 200))  # unexplored 1 m to the agent's right (+col)
    area = sector_unexplored_m2(explored, obstacle, (100.5, 100.5), 0.0, 3.0, CELL)
    assert area.argmax() == 3  # three right turns face +col
    assert area[[0, 6, 9]].max() == 0.0  # ahead, behind and left see nothing new
    # a wall between the agent and that space hides it
    obstacle[:, 110] = True
    assert sector_unexplored_m2(explored, obstacle, (100.5, 100.5), 0.0, 3.0, CELL).max() == 0.0


def test_look_around_turns_the_shorter_way_and_only_as_far_as_needed():
    assert lookaround_turns(np.zeros(12), 0.5) == (0, +1)
    right = np.zeros(12)
    right[3] = 2.0
    assert lookaround_turns(right, 0.5) == (2, +1)  # the view at two turns covers sector 3
    left = np.zeros(12)
    left[9] = 2.0
    assert lookaround_turns(left, 0.5) == (2, -1)
    assert lookaround_turns(np.full(12, 2.0), 0.5)[0] == 10


def test_sector_look_around_on_arrival_and_switched_off():
    for enabled, expected in ((True, 0), (False, 11)):
        agent = navigator("voronav-plus", [f"agent.plus.sector_lookaround={str(enabled).lower()}"])
        m = agent.memory
        m.look_around_left = 0  # the episode's first look-around is done
        m.map.explored[:] = True  # everything around is seen: nothing to turn for
        pose = Pose(0.0, 0.0, 0.0, 0.0)
        looked = agent._arrive(Subgoal(np.zeros((1, 1), bool), "node", look_around_on_arrival=True), {}, pose)
        assert looked == bool(expected) and m.look_around_left == expected
        assert m.lookarounds  # the spot counts as looked around either way
    # unexplored floor on the left: a short turn to the left
    agent = navigator("voronav-plus")
    m = agent.memory
    m.look_around_left = 0
    m.map.explored[:] = True
    row, col = m.map.world_to_cell(0.0, 0.0)
    m.map.explored[:, :col - 20] = False  # -col is the agent's left at yaw 0
    assert agent._arrive(Subgoal(np.zeros((1, 1), bool), "node", look_around_on_arrival=True), {}, Pose(0, 0, 0, 0))
    assert m.look_around_action == Action.TURN_LEFT and m.look_around_left < 11


def test_unexplored_gain_prefers_the_neighbor_that_leads_to_more_unexplored_space():
    explored, obstacle = _room(unexplored_rows=slice(0, 40))
    explored[:, 190:] = False
    small = unexplored_near(explored, obstacle, np.array([[100, 185]]), 40)  # next to a thin unexplored strip
    large = unexplored_near(explored, obstacle, np.array([[45, 100]]), 40)  # next to a wide unexplored band
    assert large > small > 0
    blended = blend_gain(np.array([0.6, 0.4]), np.array([small, large]), 0.5)
    assert blended[1] > blended[0]  # the gain outweighs a small semantic edge
    assert np.allclose(blend_gain(np.array([0.6, 0.4]), np.array([small, large]), 0.0), [0.6, 0.4])  # off: L alone
    assert blend_gain(None, np.zeros(2), 0.5).tolist() == [0.0, 0.0]


def test_straight_to_the_exploratory_node_and_switched_off():
    from tests.planning.test_navigation_fixes import _context
    from voronav.graph.synthetic import paint_map

    # A room with a side passage (rows 90-120) into unexplored space, and a second room beyond a door.
    occ = paint_map((120, 300), [(30, 10, 90, 120), (30, 130, 90, 240), (50, 120, 70, 130), (90, 60, 120, 80)],
                    obstacles=[(50, 170, 70, 190)], unexplored=[(30, 240, 90, 300), (100, 60, 120, 80)])
    for direct in (True, False):
        agent = navigator("voronav-plus", [f"agent.plus.direct_to_exploratory={str(direct).lower()}",
                                           "agent.rvg.min_unexplored_m2=0.5", "agent.rvg.min_frontier_m=0.2"])  # a 1 m passage
        goal = agent.selector.choose(_context(agent, occ, (60, 30), step=1))
        assert goal.kind == "node" and goal.toward is not None
        assert (goal.cell == goal.toward) == direct  # the exploratory node itself, or the neighbor on the way


def test_decide_from_start_skips_the_trip_to_the_nearest_node_and_switched_off():
    from tests.planning.test_navigation_fixes import _context
    from voronav.graph.synthetic import paint_map

    # A corridor into unexplored space: the agent stands 0.8 m off the corridor's centre line.
    occ = paint_map((120, 200), [(40, 10, 80, 150)], unexplored=[(40, 150, 80, 200)])
    for on, reason in ((True, "W = P + C + L"), (False, "nearest node")):
        agent = navigator("voronav-plus", [f"agent.plus.decide_from_start={str(on).lower()}"])
        assert agent.selector.choose(_context(agent, occ, (48, 60), first=True)).reason == reason


def test_continuation_outranks_the_gain_between_neighbors_equal_on_exploration_and_efficiency():
    import dataclasses

    from tests.planning.test_navigation_fixes import _context
    from voronav.graph.synthetic import paint_map
    from voronav.planning.plus import blend_continuation

    assert blend_continuation(np.array([0.9, 0.2]), np.array([False, True]), 0.5).argmax() == 1
    assert np.allclose(blend_continuation(None, np.array([True, False]), 0.5), [0.5, 0.0])
    # A corridor open to unexplored space at both ends; the agent at a side passage 2 m from
    # the left end's small unexplored pocket and 8 m from the right end's large one.
    occ = paint_map((100, 300), [(20, 10, 40, 290), (40, 60, 90, 80)], unexplored=[(15, 0, 45, 25), (0, 240, 80, 300)])
    small = ["agent.rvg.min_unexplored_m2=0.5", "agent.rvg.min_frontier_m=0.2"]
    agent = navigator("voronav-plus", small)
    ctx = _context(agent, occ, (30, 70), step=1)
    assert agent.selector.choose(ctx).toward[1] > 70  # no route under way: the larger gain
    left = next((n.row, n.col) for n in agent.selector.rvg(ctx).nodes if n.exploratory and n.col < 70)
    toward = {}
    for on in (True, False):
        agent = navigator("voronav-plus", [*small, f"agent.plus.continue_exploration={str(on).lower()}"])
        previous = Subgoal(np.zeros((1, 1), bool), "node", toward=left)
        goal = agent.selector.choose(dataclasses.replace(_context(agent, occ, (30, 70), step=1), previous=previous))
        assert goal.log["P"][:2] == [2.0, 2.0] and goal.log["C"][:2] == [1.0, 1.0]  # L decides
        toward[on] = goal.toward
    assert toward[True][1] < 70 < toward[False][1]  # the route under way, or the larger gain without


def test_semantics_choose_only_among_neighbors_with_about_the_best_gain():
    semantic = np.array([1.0, 0.2, 0.6])
    gain = np.array([10.0, 100.0, 60.0])
    # the nook (a tenth of the best gain) loses its L; the others keep theirs
    np.testing.assert_allclose(within_gain_band(semantic, gain, 0.5), [0.0, 0.2, 0.6])
    np.testing.assert_allclose(within_gain_band(semantic, gain, 1.0), semantic)  # band 1: all keep L
    np.testing.assert_allclose(within_gain_band(semantic, np.zeros(3), 0.5), semantic)  # no gain anywhere
    with pytest.raises(ValueError, match="semantic_gain_band"):
        PlusConfig(semantic_gain_band=1.5)


def test_a_sighting_outranks_the_geometry_and_switched_off():
    from tests.planning.test_navigation_fixes import _context
    from voronav.graph.synthetic import paint_map
    from voronav.planning.scoring import ScoreResult

    class SightsTheWestEnd:
        """Says the target shows toward the neighbors whose exploratory nodes lie the farthest west."""

        def score(self, target, neighbors):
            west = [min((x for x, _ in n.exploratory_xz), default=np.inf) for n in neighbors]
            return ScoreResult(np.full(len(neighbors), 0.5), sighted=np.isclose(west, min(west)))

    # As above: a corridor open at both ends, a small unexplored pocket 2 m to the left, a large one 8 m right.
    occ = paint_map((100, 300), [(20, 10, 40, 290), (40, 60, 90, 80)], unexplored=[(15, 0, 45, 25), (0, 240, 80, 300)])
    small = ["agent.rvg.min_unexplored_m2=0.5", "agent.rvg.min_frontier_m=0.2"]
    toward = {}
    for on in (True, False):
        agent = navigator("voronav-plus", [*small, f"agent.plus.follow_sighting={str(on).lower()}"])
        agent.selector.scorer = SightsTheWestEnd()
        goal = agent.selector.choose(_context(agent, occ, (30, 70), step=1))
        assert goal.log.get("scorer", {}).get("followed_sighting", False) == on
        toward[on] = goal.toward
    assert toward[True][1] < 70 < toward[False][1]  # toward the sighting, or the larger gain without it
