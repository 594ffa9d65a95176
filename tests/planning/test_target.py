"""Target-centric handling on synthetic frame sequences: evidence is fused per candidate,
a false positive seen once is dropped after a close look, a true target seen from three
views is confirmed, and the agent stops only at a confirmed candidate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from voronav.geometry.camera import CameraConfig
from voronav.geometry.pose import Pose
from voronav.planning.target import TargetConfig, TargetTracker, frame_detections
from voronav.sim.actions import Action

CAMERA = CameraConfig(width=40, height=30)
TARGET = 2


def facing(x: float, z: float, point: tuple[float, float]) -> Pose:
    """The agent at (x, z) turned towards the floor point (x, z)."""
    return Pose(x, z, math.atan2(point[0] - x, point[1] - z))


def frame(detected: bool, distance_m: float, confidence: float = 0.7) -> tuple[np.ndarray, ...]:
    """(labels, confidence, depth) of a view straight at something ``distance_m`` ahead: a
    6 x 6 pixel detection of the target in the middle when ``detected``, else nothing."""
    labels = np.full((30, 40), -1, np.int32)
    conf = np.zeros((30, 40), np.float32)
    depth = np.full((30, 40), distance_m, np.float32)
    if detected:
        labels[12:18, 17:23] = TARGET
        conf[12:18, 17:23] = confidence
    return labels, conf, depth


def tracker(**settings) -> TargetTracker:
    return TargetTracker(TargetConfig(mode="verified", **settings), CAMERA)


def test_a_detection_lands_where_the_object_is():
    (xz, height, conf), = frame_detections(*frame(True, 3.0)[:2], frame(True, 3.0)[2], TARGET, Pose(1.0, 2.0, 0.0),
                                           CAMERA)
    assert xz == pytest.approx([1.0, 5.0], abs=0.05) and height == pytest.approx(CAMERA.height_m, abs=0.1)
    assert conf == pytest.approx(0.7)


def test_a_false_positive_seen_once_is_dropped_after_a_close_look():
    t = tracker()
    obj = (0.0, 4.0)
    assert t.observe(*frame(True, 4.0, 0.45), TARGET, facing(0.0, 0.0, obj)) == []
    (candidate,) = t.candidates
    assert not candidate.confirmed(t.config)
    # Farther than close_range_m a frame without it says nothing ...
    t.observe(*frame(False, 3.5), TARGET, facing(0.0, 0.5, obj))
    assert candidate.close_misses == 0 and not candidate.dropped
    # ... from close by, with the place in view and nothing in front, it counts against it:
    # dropped at the close_misses-th such look.
    for k in range(t.config.close_misses - 1):
        assert t.observe(*frame(False, 1.2), TARGET, facing(0.05 * k, 2.8, obj)) == []
    assert candidate.close_misses == t.config.close_misses - 1 and not candidate.dropped
    dropped = t.observe(*frame(False, 1.2), TARGET, facing(0.1, 2.8, obj))
    assert dropped == [candidate] and candidate.dropped
    # A later detection at the same place joins the dropped candidate: it is not chased again.
    t.observe(*frame(True, 3.0, 0.9), TARGET, facing(0.0, 1.0, obj))
    assert len(t.candidates) == 1 and t.nearest_live(facing(0.0, 1.0, obj)) is None


def test_a_true_target_seen_from_three_views_is_confirmed():
    t = tracker()
    obj = (0.0, 4.0)
    views = [facing(-1.0, 0.0, obj), facing(0.0, 0.5, obj), facing(1.0, 0.0, obj)]
    for k, pose in enumerate(views):
        distance = math.hypot(obj[0] - pose.x, obj[1] - pose.z)
        t.observe(*frame(True, distance, 0.7), TARGET, pose)
        (candidate,) = t.candidates  # all three views are one object
        assert candidate.confirmed(t.config) == (k == 2)
    assert candidate.fused_confidence == pytest.approx(0.7)


def test_low_confidence_views_do_not_confirm_and_occluded_close_looks_do_not_count():
    t = tracker()
    obj = (0.0, 4.0)
    for x in (-1.0, 0.0, 1.0):
        t.observe(*frame(True, 4.0, 0.45), TARGET, facing(x, 0.0, obj))
    (candidate,) = t.candidates
    assert len(candidate.confidences) == 3 and not candidate.confirmed(t.config)
    # close by, but a wall 0.4 m ahead hides the place: no evidence either way
    t.observe(*frame(False, 0.6), TARGET, facing(0.0, 2.5, obj))
    assert candidate.close_misses == 0


def test_a_close_detection_outweighs_hit_weight_close_misses_but_confirming_takes_more():
    obj = (0.0, 3.0)

    def looked_at(weight: float, looks: list[bool]):
        t = tracker(hit_weight=weight, close_misses=2)
        t.observe(*frame(True, 3.0, 0.5), TARGET, facing(0.0, 0.0, obj))
        for k, detected in enumerate(looks):
            t.observe(*frame(detected, 1.5, 0.5), TARGET, facing(0.02 * k, 1.5, obj))
        return t.candidates[0], t.config

    # Counted alike (hit_weight 1), one detection and two misses drop it.
    candidate, _ = looked_at(1.0, [True, False, False])
    assert (candidate.close_hits, candidate.close_misses) == (1, 2) and candidate.dropped
    # Each detection worth 2.5 misses: two detections and four misses keep it, unconfirmed
    # (the agent keeps looking) ...
    candidate, config = looked_at(2.5, [True, False, False, True, False, False])
    assert (candidate.close_hits, candidate.close_misses) == (2, 4)
    assert not candidate.dropped and not candidate.confirmed(config)
    # ... and it is confirmed once its close detections outnumber its close misses.
    candidate, config = looked_at(2.5, [True, False, False, True, False, False, True, True, True])
    assert (candidate.close_hits, candidate.close_misses) == (5, 4) and candidate.confirmed(config)


def test_two_objects_farther_apart_than_the_merge_radius_stay_two_candidates():
    t = tracker(merge_radius_m=1.0)
    t.observe(*frame(True, 4.0), TARGET, facing(0.0, 0.0, (0.0, 4.0)))
    t.observe(*frame(True, 4.0), TARGET, facing(3.0, 0.0, (3.0, 4.0)))
    assert len(t.candidates) == 2


def test_the_agent_stops_only_at_a_confirmed_candidate():
    t = tracker()
    obj = (0.0, 1.0)
    pose = facing(0.0, 0.0, obj)
    t.observe(*frame(True, 1.0, 0.45), TARGET, pose)
    action, given_up = t.at_target(pose, last_action=None)
    assert action != Action.STOP and given_up is None  # unconfirmed: keep looking
    turned_away = Pose(0.0, 0.0, math.radians(90))  # the candidate is to the left
    assert t.at_target(turned_away, None)[0] == Action.TURN_LEFT
    for _ in range(2):
        t.observe(*frame(True, 1.0, 0.7), TARGET, pose)  # close detections confirm it
    assert t.candidates[0].confirmed(t.config)
    assert t.at_target(pose, None) == (Action.STOP, None)


def test_a_candidate_that_stays_unsettled_is_given_up():
    t = tracker(max_verify_steps=3)
    pose = facing(0.0, 0.0, (0.0, 3.0))
    t.observe(*frame(True, 3.0, 0.45), TARGET, pose)
    outcomes = [t.at_target(pose, None) for _ in range(4)]
    assert [g is None for _, g in outcomes] == [True, True, True, False] and t.candidates[0].dropped


def test_bad_settings_are_reported():
    with pytest.raises(ValueError, match="agent.target.mode: expected auto, first or verified"):
        TargetConfig(mode="best")
    with pytest.raises(ValueError, match="agent.target.confirm_views must be >= 1"):
        TargetConfig(confirm_views=0)


def test_each_agent_gets_its_target_mode_and_the_setting_overrides_it():
    from voronav.planning.agents import make_agent
    from voronav.settings import load_settings

    settings = load_settings(None, ["env.camera.width=160", "env.camera.height=120"])
    assert make_agent("voronav", settings).target.mode == "first" and make_agent("voronav", settings).tracker is None
    assert make_agent("voronav-plus", settings).target.mode == "verified"
    verified = load_settings(None, ["agent.target.mode=verified"])
    assert make_agent("frontier", verified).tracker is not None
    first = load_settings(None, ["agent.target.mode=first"])
    assert make_agent("voronav-plus", first).tracker is None


def test_a_verifying_agent_facing_its_target_confirms_it_and_succeeds():
    from tests.planning.test_agents import box, one_room_house, run

    house = one_room_house(6.0, 5.0, objects=[box("bed", "Bed", 3.0, 4.0, 2.0, 1.6, sy=0.6)])
    sure = ["agent.detector=calibrated", "agent.calibration.size_recall=[1.0, 1.0, 1.0]", "agent.calibration.p_hard=0.0",
            "agent.calibration.p_false_positive=0.0", "agent.target.mode=verified"]
    info, agent = run(house, (3.0, 1.0), 0.0, "bed", "frontier", sure)
    assert info["success"], info
    (candidate,) = agent.tracker.candidates
    assert candidate.confirmed(agent.target) and candidate.xz == pytest.approx([3.0, 3.4], abs=0.6)
    assert len(agent.stats().target_candidates_xz) == 1


def test_close_looks_read_only_the_sampled_pixels():
    # At a map downscale of 4 the env casts one pixel per 4 x 4 block: the others hold 0.
    t = TargetTracker(TargetConfig(mode="verified"), CAMERA, stride=4)
    obj = (0.0, 4.0)
    labels, conf, depth = frame(True, 4.0, 0.45)
    t.observe(labels, conf, depth, TARGET, facing(0.0, 0.0, obj))
    for x in (0.0, 0.05, 0.1, 0.15):
        labels, conf, depth = frame(False, 1.2)
        sparse = np.zeros_like(depth)
        sparse[2::4, 2::4] = depth[2::4, 2::4]
        t.observe(labels, conf, sparse, TARGET, facing(x, 2.8, obj))
    assert t.candidates[0].dropped
