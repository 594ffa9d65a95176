"""Semantic map built from closed-form depth frames of box rooms (voronav.mapping.synthetic)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from voronav.geometry.camera import CameraConfig, backproject_depth
from voronav.geometry.pose import Pose
from voronav.mapping.config import SCENE_CATEGORIES, MapConfig, category_lookup
from voronav.mapping.semantic_map import SemanticMap
from voronav.mapping.synthetic import Box, BoxRoom, render_box_room
from voronav.sim.categories import GOAL_CATEGORIES, LabelVocabulary

CAM = CameraConfig(width=160, height=120)
CFG = MapConfig(size_m=12.0, downscale=1)
ROOM = BoxRoom(-3.02, -2.51, 2.97, 3.53)  # 6 x 6 m, walls off the cell boundaries
START = Pose(0.2, 0.1, 0.3)
TILT = math.radians(30)


def new_map(cfg: MapConfig = CFG, cam: CameraConfig = CAM) -> SemanticMap:
    return SemanticMap.create(cfg, cam, 0.0, 0.0)


def look_around(m: SemanticMap, room: BoxRoom, x: float, z: float, tilt: float = 0.0) -> None:
    """The paper's LookAround: 12 turns of 30 degrees, one update per view."""
    for i in range(12):
        pose = Pose(x, z, math.radians(30 * i), tilt)
        depth, labels = render_box_room(room, m.camera, pose)
        m.update(depth, pose, labels)


def cell_centres(m: SemanticMap, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = np.nonzero(mask)
    return m.grid.to_world(rows, cols)


def outside_room(room: BoxRoom, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Signed distance outside the room's rectangle (negative inside), metres."""
    return np.maximum.reduce([room.x0 - x, x - room.x1, room.z0 - z, z - room.z1])


def wall_distance(room: BoxRoom, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Distance from points inside or near the room to its nearest wall line, metres."""
    return np.abs(outside_room(room, x, z))


def distance_from(m: SemanticMap, x: float, z: float) -> np.ndarray:
    """(M, M) distance of every cell centre from world point (x, z), metres."""
    cx, cz = m.grid.to_world(*np.indices(m.grid.shape))
    return np.hypot(cx - x, cz - z)


def near(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cells of ``a`` with a cell of ``b`` in their 3 x 3 neighbourhood."""
    return a & ndimage.binary_dilation(b, np.ones((3, 3), bool))


def test_walls_of_one_view_lie_on_the_walls():
    m = new_map()
    depth, _ = render_box_room(ROOM, CAM, START)
    m.update(depth, START)
    obstacle = m.obstacle_mask()
    x, z = cell_centres(m, obstacle)
    assert len(x) > 100
    assert wall_distance(ROOM, x, z).max() <= CFG.cell_m
    # Every visible wall point (inside the FoV, within range) has an obstacle cell next to it.
    t = np.linspace(0.0, 1.0, 2000)
    walls = np.concatenate([
        np.stack([ROOM.x0 + t * (ROOM.x1 - ROOM.x0), np.full_like(t, ROOM.z1)], 1),
        np.stack([np.full_like(t, ROOM.x1), ROOM.z0 + t * (ROOM.z1 - ROOM.z0)], 1),
    ])
    dx, dz = walls[:, 0] - START.x, walls[:, 1] - START.z
    azimuth = np.arctan2(dx, dz) - START.yaw
    visible = (np.abs(azimuth) < math.radians(CAM.hfov_deg / 2 - 2)) & (np.hypot(dx, dz) < 4.0)
    assert visible.sum() > 500
    rows, cols = m.world_to_cell(walls[visible, 0], walls[visible, 1])
    assert ndimage.binary_dilation(obstacle, np.ones((3, 3), bool))[rows, cols].all()


def test_points_match_the_camera_model_backprojection():
    m = new_map()
    pose = Pose(-0.7, 0.4, 2.2, 0.4)
    depth, _ = render_box_room(ROOM, CAM, pose)
    m.update(depth, pose)
    pts = backproject_depth(depth, CAM, pose.x, pose.z, pose.yaw, pose.tilt)
    band = (pts[..., 1] >= CFG.obstacle_min_m) & (pts[..., 1] < CAM.height_m + CFG.obstacle_above_camera_m)
    rows, cols = m.world_to_cell(pts[band, 0], pts[band, 2])
    expected = np.zeros_like(m.explored)
    expected[rows, cols] = True
    obstacle = m.obstacle_mask()
    assert expected.sum() > 100
    assert np.count_nonzero(expected ^ obstacle) <= 0.01 * expected.sum()


def test_look_around_explores_the_room():
    m = new_map()
    look_around(m, ROOM, START.x, START.z)
    x, z = m.grid.to_world(*np.indices(m.grid.shape))
    inside = outside_room(ROOM, x, z) < -CFG.cell_m
    assert m.explored[inside].mean() > 0.9
    assert m.free_space()[inside].mean() > 0.9
    # The floor the camera never sees (closer than ~1.4 m) is carved from the rays.
    blind = distance_from(m, START.x, START.z) < 1.4
    assert m.free_space()[blind].all()
    ex, ez = cell_centres(m, m.explored)
    assert outside_room(ROOM, ex, ez).max() <= CFG.cell_m
    assert m.explored_area_m2() == pytest.approx((ROOM.x1 - ROOM.x0) * (ROOM.z1 - ROOM.z0), rel=0.08)


@pytest.mark.parametrize("tilt", [TILT, -TILT])
def test_tilting_the_camera_keeps_walls_in_place(tilt):
    level, tilted = new_map(), new_map()
    look_around(level, ROOM, START.x, START.z)
    look_around(tilted, ROOM, START.x, START.z, tilt)
    a, b = level.obstacle_mask(), tilted.obstacle_mask()
    x, z = cell_centres(tilted, b)
    assert wall_distance(ROOM, x, z).max() <= CFG.cell_m
    assert near(b, a).sum() == b.sum()
    assert near(a, b).sum() >= 0.95 * a.sum()
    ex, ez = cell_centres(tilted, tilted.explored)
    assert outside_room(ROOM, ex, ez).max() <= CFG.cell_m  # carving stops at the walls' base


def test_looking_up_carves_nothing_under_its_rays():
    # Tilted 30 deg up, the lowest ray passes 0.8 m above the floor at 2 m: a bed is unseen,
    # so the view must not mark its floor free.
    room = BoxRoom(ROOM.x0, ROOM.z0, ROOM.x1, ROOM.z1, boxes=(Box(-0.5, 1.2, 0.9, 2.5, 0.5),))
    m = new_map()
    pose = Pose(0.2, 0.1, 0.0, TILT)
    depth, _ = render_box_room(room, CAM, pose)
    m.update(depth, pose)
    rows, cols = m.world_to_cell(np.array([0.2, 0.0]), np.array([1.8, 2.0]))
    assert not m.free_space()[rows, cols].any()
    assert m.obstacle_mask().sum() > 50  # the wall is still mapped


def test_depth_outside_the_range_is_ignored():
    long_room = BoxRoom(-2.03, -1.02, 2.03, 7.52)  # far wall 7.5 m ahead, beyond max depth
    pose = Pose(0.0, 0.0, 0.0)
    depth, _ = render_box_room(long_room, CAM, pose, clip=False)
    assert depth.max() > CAM.max_depth_m
    m = new_map()
    m.update(depth, pose)
    x, z = cell_centres(m, m.obstacle_mask())
    assert len(x) > 50  # the side walls, within range
    assert np.hypot(x, z).max() <= CAM.max_depth_m * 1.3 + CFG.cell_m  # 1.3: ray length over z-depth at the corners
    assert not (z > 6.5).any()
    # Readings nearer than the minimum depth map nothing.
    near_map = new_map()
    near_map.update(np.full((CAM.height, CAM.width), 0.6 * CAM.min_depth_m, np.float32), pose)
    assert not near_map.obstacle_mask().any()


def test_invalid_pixels_where_the_floor_should_be_stop_the_carving():
    # Something nearer than min depth hides the lower half: its sectors must not be carved.
    depth, _ = render_box_room(ROOM, CAM, START)
    depth[CAM.height // 2 :] = 0.0
    m = new_map()
    m.update(depth, START)
    assert m.obstacle_mask().sum() > 50
    assert not (m.free_space() & (distance_from(m, START.x, START.z) > CFG.agent_radius_m + CFG.cell_m)).any()


def test_category_labels_land_in_the_object_cells():
    box = Box(0.5, 1.0, 2.0, 2.5, 0.5, label=CFG.categories.index("bed"))
    room = BoxRoom(ROOM.x0, ROOM.z0, ROOM.x1, ROOM.z1, boxes=(box,))
    pose = Pose(0.0, 0.0, math.radians(35))
    depth, labels = render_box_room(room, CAM, pose)
    m = new_map(MapConfig(size_m=12.0, downscale=1, category_threshold=1))
    m.update(depth, pose, labels)
    cats = m.category_mask("bed")
    x, z = cell_centres(m, cats)
    assert len(x) > 50
    assert (x >= box.x0 - CFG.cell_m).all() and (x <= box.x1 + CFG.cell_m).all()
    assert (z >= box.z0 - CFG.cell_m).all() and (z <= box.z1 + CFG.cell_m).all()
    assert (m.category_counts.sum(axis=(1, 2)) > 0).sum() == 1
    assert m.obstacle_mask()[cats].mean() > 0.9  # the bed (0.5 m) is an obstacle too
    assert m.channels().shape == (len(CFG.categories) + 2, *m.grid.shape)
    with pytest.raises(KeyError, match="unknown map category"):
        m.category_mask("spaceship")


def test_labels_without_valid_depth_are_ignored():
    # The semantic sensor labels every hit; only labels with valid depth may reach the map.
    far_box = Box(-0.5, 6.0, 0.5, 6.5, 1.0, label=CFG.categories.index("sofa"))
    room = BoxRoom(-2.03, -1.02, 2.03, 7.52, boxes=(far_box,))
    pose = Pose(0.0, 0.0, 0.0)
    depth, labels = render_box_room(room, CAM, pose)
    assert (labels == far_box.label).any() and not depth[labels == far_box.label].any()
    m = new_map(MapConfig(size_m=16.0, downscale=1, category_threshold=1))
    m.update(depth, pose, labels)
    assert not m.category_counts.any()


def test_label_image_is_checked():
    m = new_map()
    depth, labels = render_box_room(ROOM, CAM, START)
    with pytest.raises(ValueError, match="category index"):
        m.update(depth, START, np.full_like(labels, len(CFG.categories)))
    with pytest.raises(ValueError, match="integer image"):
        m.update(depth, START, labels.astype(float))


def test_downscaled_frames_give_nearly_the_same_walls():
    cam = CameraConfig(width=320, height=240)
    full, coarse = new_map(cam=cam), new_map(MapConfig(size_m=12.0, downscale=4), cam)
    depth, _ = render_box_room(ROOM, cam, START)
    full.update(depth, START)
    coarse.update(depth, START)
    a, b = full.obstacle_mask(), coarse.obstacle_mask()
    assert near(b, a).sum() == b.sum()
    assert near(a, b).sum() >= 0.9 * a.sum()
    assert coarse.explored_area_m2() == pytest.approx(full.explored_area_m2(), rel=0.05)


def test_trajectory_is_painted_between_updates():
    m = new_map()
    blank = np.zeros((CAM.height, CAM.width), np.float32)
    path = [(0.0, 0.0), (0.25, 0.0), (0.5, 0.0), (1.0, 0.0), (1.0, 0.75)]
    for x, z in path:
        m.update(blank, Pose(x, z, 0.0))
    assert m.trajectory == path
    t = np.linspace(0, 1, 200)
    line = np.concatenate([[(x0 + s * (x1 - x0), z0 + s * (z1 - z0)) for s in t] for (x0, z0), (x1, z1) in zip(path, path[1:])])
    rows, cols = m.world_to_cell(line[:, 0], line[:, 1])
    assert m.visited_mask()[rows, cols].all()
    vx, vz = cell_centres(m, m.visited)
    dist = np.min(np.hypot(vx[:, None] - line[None, :, 0], vz[:, None] - line[None, :, 1]), axis=1)
    assert dist.max() <= CFG.agent_radius_m + CFG.cell_m
    assert dist.max() >= CFG.agent_radius_m - CFG.cell_m  # painted with the agent's width, not a thin line


def test_blank_and_broken_frames_map_only_the_footprint():
    footprint = None
    for depth in (np.zeros((CAM.height, CAM.width)), np.full((CAM.height, CAM.width), np.nan),
                  np.full((CAM.height, CAM.width), np.inf)):
        m = new_map()
        m.update(depth, START)
        assert not m.obstacle_mask().any()
        x, z = cell_centres(m, m.explored)
        assert np.hypot(x - START.x, z - START.z).max() <= CFG.agent_radius_m + CFG.cell_m
        footprint = footprint if footprint is not None else m.explored.sum()
        assert m.explored.sum() == footprint > 0


def test_poses_outside_the_map_are_clipped():
    m = new_map(MapConfig(size_m=4.0, downscale=1))
    depth, labels = render_box_room(ROOM, CAM, START)
    m.update(depth, Pose(100.0, -50.0, 0.0), labels)  # everything lands outside
    assert m.touched is None and not m.explored.any()
    assert m.explored_bbox() == (slice(0, 0), slice(0, 0))
    m.update(depth, START, labels)  # walls 3 m away lie outside the 4 m map, the near floor inside
    assert m.explored.any() and not m.obstacle_mask().any()
    rows, cols = m.explored_bbox(margin_cells=1000)
    assert (rows.start, rows.stop, cols.start, cols.stop) == (0, m.grid.rows, 0, m.grid.cols)


def test_bad_inputs_raise_clear_errors():
    m = new_map()
    with pytest.raises(ValueError, match="camera expects"):
        m.update(np.zeros((10, 10)), START)
    with pytest.raises(ValueError, match="finite"):
        m.update(np.zeros((CAM.height, CAM.width)), Pose(math.nan, 0.0, 0.0))
    with pytest.raises(ValueError, match="downscale"):
        SemanticMap.create(MapConfig(downscale=3), CAM, 0.0, 0.0)
    with pytest.raises(ValueError, match="cell_m"):
        MapConfig(cell_m=0.0)


def test_explored_bbox_covers_what_was_mapped():
    m = new_map()
    look_around(m, ROOM, START.x, START.z)
    rows, cols = m.explored_bbox(margin_cells=2)
    crop = np.zeros_like(m.explored)
    crop[rows, cols] = True
    assert not (m.explored & ~crop).any()
    assert crop.sum() < 1.3 * ((ROOM.x1 - ROOM.x0) / CFG.cell_m + 4) * ((ROOM.z1 - ROOM.z0) / CFG.cell_m + 4)
    assert np.array_equal(m.free_space((rows, cols)), m.free_space()[rows, cols])


def test_collision_marks_the_cells_just_ahead():
    m = new_map()
    m.mark_collision(0.0, 0.0, math.pi / 2)  # facing +x
    x, z = cell_centres(m, m.obstacle_mask())
    assert len(x) > 0
    assert (x > CFG.agent_radius_m - CFG.cell_m).all() and (x < CFG.agent_radius_m + CFG.collision_depth_m + CFG.cell_m).all()
    assert np.abs(z).max() <= CFG.collision_width_m / 2 + CFG.cell_m


def test_obstacle_mask_follows_every_writer():
    # obstacle_mask() is kept between calls: each writer must renew it, and masks handed out
    # before must not change.
    m = new_map()
    depth, labels = render_box_room(ROOM, CAM, START)
    steps = [
        lambda: m.update(depth, START, labels),
        lambda: m.mark_collision(0.0, 0.0, math.pi / 2),
        lambda: m.update(depth, Pose(0.4, -0.3, 2.0), labels),
        lambda: m.clear_collisions(),
        lambda: m.mark_collision(0.3, 0.2, 0.0),
        lambda: (m.obstacle_counts.__setitem__((slice(10, 12), slice(20, 30)), 1), m._touch(10, 12, 20, 30)),
    ]
    handed_out = []
    for step in steps:
        step()
        fresh = (m.obstacle_counts >= m.config.obstacle_threshold) | m.collisions
        mask = m.obstacle_mask()
        assert np.array_equal(mask, fresh) and mask is m.obstacle_mask()
        assert not mask.flags.writeable
        handed_out.append((mask, mask.copy()))
    assert len({id(mask) for mask, _ in handed_out}) == len(steps)
    assert all(np.array_equal(mask, copy) for mask, copy in handed_out)


def test_category_lookup_maps_object_types_to_channels():
    vocab = LabelVocabulary(["ArmChair", "Chair", "Bed", "Apple", "DiningTable"])
    lut = category_lookup(vocab.names, CFG.categories)
    chair = CFG.categories.index("chair")
    assert lut[vocab.id("ArmChair")] == lut[vocab.id("Chair")] == chair
    assert lut[vocab.id("DiningTable")] == CFG.categories.index("dining table")
    assert lut[vocab.id("Apple")] == lut[vocab.id("floor")] == lut[0] == -1
    with pytest.raises(KeyError, match="no object types"):
        category_lookup(vocab.names, ("chair", "spaceship"))


def test_goal_categories_come_first():
    assert CFG.categories[: len(GOAL_CATEGORIES)] == tuple(GOAL_CATEGORIES)
    assert 15 <= len(SCENE_CATEGORIES) <= 25



def test_counts_saturate_at_the_uint16_maximum():
    """Both ways of adding counts: the plain add when nothing can reach the limit, the
    clipped one when something can (cells already near it and cells far from it)."""
    from voronav.mapping.semantic_map import _saturating_add

    counts = np.array([[0, 10], [65530, 65535]], dtype=np.uint16)
    _saturating_add(counts, np.array([[3, 0], [10, 1]]))
    assert counts.tolist() == [[3, 10], [65535, 65535]]
    low = np.array([1, 2], dtype=np.uint16)
    _saturating_add(low, np.array([4, 0]))
    assert low.tolist() == [5, 2] and low.dtype == np.uint16


def test_a_floor_map_keeps_its_floor_free_seen_from_a_step_below():
    """A floor-aware agent's floor map measures heights from the floor's elevation: from the
    stairs 0.15 m below it the floor is still floor; a map measuring from the feet (the
    paper's single map, a climb's) takes it for a step up, an obstacle."""
    below = 0.15
    low_cam = CameraConfig(width=CAM.width, height=CAM.height, height_m=CAM.height_m - below)
    pose = Pose(0.2, 0.1, 0.3, 0.0, -below)  # world y: the step's surface, the floor at 0
    depth, labels = render_box_room(ROOM, low_cam, pose)
    floor_map = SemanticMap.create(CFG, CAM, 0.0, 0.0, floor_y=0.0)
    feet_map = SemanticMap.create(CFG, CAM, 0.0, 0.0)
    for m in (floor_map, feet_map):
        m.update(depth, pose, labels)
    free = floor_map.explored & ~floor_map.obstacle_mask()
    assert free.sum() > 1000  # the floor ahead, as from the floor itself
    inside = ~floor_map.walls & ndimage.binary_erosion(floor_map.explored, iterations=12)
    assert not (floor_map.obstacle_mask() & inside).any()
    assert (feet_map.obstacle_mask() & inside).sum() > 0.5 * inside.sum()
