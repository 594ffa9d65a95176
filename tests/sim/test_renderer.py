"""Scene mesh and ray-cast renderer against closed-form views of hand-built houses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from voronav.geometry.camera import CameraConfig, pixel_rays
from voronav.geometry.pose import Pose
from voronav.sim.categories import LabelVocabulary
from voronav.sim.house import Hole, House, HouseObject, Room, Wall
from voronav.sim.renderer import PixelGrid, Renderer, median_render_ms
from voronav.sim.scene import build_scene_mesh, category_colour, triangulate_polygon, wall_rectangles

VOCAB = LabelVocabulary(["Bed", "Chair", "Sofa"])
# 90 deg HFoV makes the focal length half the width: f = 32 px at 64x48.
CAM = CameraConfig(width=64, height=48, hfov_deg=90.0, height_m=0.88, min_depth_m=0.5, max_depth_m=10.0)
WALL, FLOOR, CEILING = VOCAB.id("wall"), VOCAB.id("floor"), VOCAB.id("ceiling")


def wall(p0, p1, height=3.0, holes=(), wid="w"):
    return Wall(wid, "r", np.array(p0, float), np.array(p1, float), height, list(holes))


def box(oid, otype, center, size, yaw_deg=0.0):
    return HouseObject(oid, "asset", otype, np.array(center, float), np.array(size, float), yaw_deg)


def rect_room(x0, z0, x1, z1, rid="r"):
    return Room(rid, "LivingRoom", np.array([[x0, z0], [x1, z0], [x1, z1], [x0, z1]], float))


def render(walls=(), objects=(), rooms=(), pose=Pose(0.0, 0.0, 0.0), cam=CAM):
    house = House("h", list(rooms), list(walls), list(objects))
    mesh = build_scene_mesh(house, VOCAB)
    return Renderer(mesh, cam).render(pose), mesh


def polygon_area(p):
    x, z = p[:, 0], p[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1)))


# ----------------------------------------------------------------------------- mesh


@pytest.mark.parametrize(
    "polygon",
    [
        [[0, 0], [4, 0], [4, 3], [0, 3]],
        [[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]],  # L shape (non-convex)
        [[0, 0], [5, 0], [5, 4], [4, 4], [4, 1], [1, 1], [1, 4], [0, 4]],  # U shape
        [[0, 0], [3, 1], [6, 0], [5, 4], [3, 2], [1, 4]],  # non-rectilinear, non-convex
        [[0, 0], [6, 0], [6, 1.5], [3, 2], [6, 2.5], [6, 4], [0, 4]],  # notch: edges leave one vertex
        [[0, 0], [6, 0], [6, 4], [0, 4], [0, 2.5], [3, 2], [0, 1.5]],  # notch: edges meet at one vertex
    ],
)
@pytest.mark.parametrize("reverse", [False, True])
def test_floor_triangulation_covers_polygon_exactly(polygon, reverse):
    from matplotlib.path import Path

    poly = np.array(polygon, float)[:: -1 if reverse else 1]
    tris = triangulate_polygon(poly)
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    areas = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    assert areas.sum() == pytest.approx(polygon_area(poly), rel=1e-9)
    assert Path(poly).contains_points(tris.mean(axis=1)).all()


def test_wall_rectangles_leave_holes_open_and_clip_them():
    w = wall((0, 0), (6, 0), 3.0, [Hole("d", "door", "a", 1, 2, 0, 2), Hole("win", "window", "a", 4, 7, 1, 2)])
    rects = np.array(wall_rectangles(w))
    area = ((rects[:, 1] - rects[:, 0]) * (rects[:, 3] - rects[:, 2])).sum()
    assert area == pytest.approx(6 * 3 - 1 * 2 - 2 * 1)  # the window is clipped at the wall end
    with pytest.raises(ValueError, match="hole 'bad'"):
        wall_rectangles(wall((0, 0), (6, 0), 3.0, [Hole("bad", "door", "a", 2, 1, 0, 2)]))


def test_mesh_labels_instances_and_colours():
    objs = [box("bed|1", "Bed", (0, 0.3, 3), (1, 0.6, 2)), box("chair|2", "Chair", (2, 0.5, 3), (0.5, 1, 0.5))]
    house = House("h", [rect_room(-3, -3, 3, 5)], [wall((-3, 5), (3, 5))], objs)
    mesh = build_scene_mesh(house, VOCAB)
    assert mesh.vertices.dtype == np.float32 and mesh.triangles.dtype == np.int32
    assert mesh.label.shape == mesh.instance.shape == (mesh.num_triangles,)
    assert (np.bincount(mesh.instance)[1:] == 12).all()  # a box is 12 triangles
    assert set(mesh.label[mesh.instance == 1]) == {VOCAB.id("Bed")}
    assert set(mesh.label[mesh.instance == 0]) == {FLOOR, CEILING, WALL}
    assert mesh.object_of_instance(2) == "chair|2" and mesh.object_of_instance(0) is None
    np.testing.assert_array_equal(mesh.colour[mesh.instance == 2][0], category_colour("Chair"))
    assert not np.allclose(category_colour("Chair"), category_colour("Bed"))
    # Ceiling at the room's wall height.
    ceiling_y = mesh.vertices[mesh.triangles[mesh.label == CEILING]][..., 1]
    assert np.allclose(ceiling_y, 3.0)


def test_unknown_object_type_is_a_clear_error():
    house = House("h", [], [], [box("lamp|1", "FloorLamp", (0, 0.5, 2), (0.3, 1, 0.3))])
    with pytest.raises(ValueError, match="'lamp\\|1'.*'FloorLamp'"):
        build_scene_mesh(house, VOCAB)


# ----------------------------------------------------------------------------- renderer


def test_frontal_wall_has_constant_z_depth():
    d = 3.0
    frame, _ = render(walls=[wall((-20, d), (20, d), height=10.0)])
    assert frame.depth.shape == (48, 64) and frame.depth.dtype == np.float32
    assert frame.depth[24, 32] == pytest.approx(d, rel=1e-5)
    rays = pixel_rays(CAM)
    # The wall covers every pixel whose ray reaches it above the floor line (y = 0).
    expected = rays[..., 1] * d < CAM.height_m
    np.testing.assert_array_equal(frame.semantic == WALL, expected)
    np.testing.assert_allclose(frame.depth[expected], d, rtol=1e-5)
    assert (frame.depth[~expected] == 0).all() and (frame.semantic[~expected] == 0).all()
    assert (frame.rgb[~expected] == 0).all()


def test_box_face_on_size_depth_and_labels():
    size, d = 2.0, 2.5  # front face at z = d
    bed = box("bed|1", "Bed", (0.0, CAM.height_m, d + 0.5), (size, size, 1.0))
    sofa = box("sofa|1", "Sofa", (0.0, 0.5, 9.0), (20.0, 1.0, 1.0))  # background, not the target
    frame, mesh = render(objects=[sofa, bed])
    f = CAM.focal_px
    row = frame.instance[24]
    assert abs((row == 2).sum() - f * size / d) <= 1.0
    col = frame.instance[:, 32]
    assert abs((col == 2).sum() - f * size / d) <= 1.0
    assert frame.depth[24, 32] == pytest.approx(d, rel=1e-5)
    assert frame.semantic[24, 32] == VOCAB.id("Bed")
    assert mesh.object_of_instance(int(frame.instance[24, 32])) == "bed|1"
    assert mesh.object_types[frame.instance[24, 32] - 1] == "Bed"
    assert frame.semantic[24, 2] == VOCAB.id("Sofa") and mesh.object_of_instance(int(frame.instance[24, 2])) == "sofa|1"


def test_box_yaw_turns_its_extents():
    # Turned 90 deg, a 2 x 0.5 (x by z) box shows its 0.5 m side to a camera on the z axis.
    frame, _ = render(objects=[box("c", "Chair", (0.0, CAM.height_m, 3.0), (2.0, 1.0, 0.5), yaw_deg=90.0)])
    assert frame.depth[24, 32] == pytest.approx(3.0 - 1.0, rel=1e-5)
    assert abs((frame.instance[24] == 1).sum() - CAM.focal_px * 0.5 / 2.0) <= 1.0


@pytest.mark.parametrize("reverse", [False, True])
def test_door_hole_shows_the_wall_behind(reverse):
    near, far = 2.0, 6.0
    p0, p1 = ((5, near), (-5, near)) if reverse else ((-5, near), (5, near))
    # Door from world x = -1.5 to -0.25: hole x is measured along the wall from p0.
    x0, x1 = (5.25, 6.5) if reverse else (3.5, 4.75)
    door = Hole("d", "door", "Doorway", x0, x1, 0.0, 2.0)
    frame, _ = render(walls=[wall(p0, p1, 3.0, [door], "near"), wall((-20, far), (20, far), 3.0, wid="far")])
    f, cx = CAM.focal_px, CAM.width / 2
    col_at = lambda x: int(cx + f * x / near)  # noqa: E731 - pixel column of world x on the near wall
    assert frame.depth[24, col_at(-1.0)] == pytest.approx(far, rel=1e-5)  # through the door
    assert frame.depth[24, col_at(-0.5)] == pytest.approx(far, rel=1e-5)
    assert frame.semantic[24, col_at(-0.5)] == WALL
    assert frame.depth[24, col_at(-2.0)] == pytest.approx(near, rel=1e-5)  # wall left of the door
    assert frame.depth[24, col_at(0.75)] == pytest.approx(near, rel=1e-5)  # wall where a mirrored door would be
    assert frame.depth[2, col_at(-1.0)] == pytest.approx(near, rel=1e-5)  # wall above the door


def test_window_hole_is_open_only_between_sill_and_lintel():
    near, far = 2.0, 6.0
    window = Hole("win", "window", "Window", 3.0, 7.0, 1.2, 2.0)  # world x -2..2, y 1.2..2.0
    frame, _ = render(walls=[wall((-5, near), (5, near), 3.0, [window]), wall((-20, far), (20, far), 8.0)])
    f, cy = CAM.focal_px, CAM.height / 2
    row_at = lambda y: int(cy - f * (y - CAM.height_m) / near)  # noqa: E731 - pixel row of height y
    assert frame.depth[row_at(1.6), 32] == pytest.approx(far, rel=1e-5)
    assert frame.depth[row_at(0.6), 32] == pytest.approx(near, rel=1e-5)  # below the sill
    assert frame.depth[row_at(2.2), 32] == pytest.approx(near, rel=1e-5)  # above the lintel


def test_depth_range_zeroes_depth_but_keeps_labels():
    cam = CameraConfig(width=64, height=48, hfov_deg=90.0, height_m=0.88, min_depth_m=0.5, max_depth_m=5.0)
    for d in (0.3, 7.0):
        frame, _ = render(walls=[wall((-20, d), (20, d), height=10.0)], cam=cam)
        wall_px = frame.semantic == WALL
        assert wall_px[24, 32] and wall_px.sum() > 1000
        assert (frame.depth == 0).all()
    frame, _ = render(walls=[wall((-20, 4.0), (20, 4.0), height=10.0)], cam=cam)
    assert frame.depth[24, 32] == pytest.approx(4.0, rel=1e-5)


def test_tilt_down_sees_the_floor_at_h_over_sin():
    # Odd frame size puts a pixel centre on the optical axis.
    cam = CameraConfig(width=65, height=49, hfov_deg=90.0, height_m=1.2, min_depth_m=0.1, max_depth_m=20.0)
    room = rect_room(-30, -30, 30, 30)
    frame, _ = render(rooms=[room], pose=Pose(0.0, 0.0, 0.7, tilt=math.radians(-45)), cam=cam)
    assert frame.semantic[24, 32] == FLOOR
    assert frame.depth[24, 32] == pytest.approx(1.2 / math.sin(math.radians(45)), rel=1e-5)
    # Floor z-depth depends on the row only, and shrinks towards the bottom of the image.
    floor_rows = frame.depth[30:]
    np.testing.assert_allclose(floor_rows, floor_rows[:, :1].repeat(65, axis=1), rtol=1e-5)
    assert (np.diff(floor_rows[:, 0]) < 0).all()
    up, _ = render(rooms=[room], walls=[wall((-30, 30), (30, 30), 3.0)], pose=Pose(0, 0, 0, math.radians(45)), cam=cam)
    assert up.semantic[24, 32] == CEILING
    assert up.depth[24, 32] == pytest.approx((3.0 - 1.2) / math.sin(math.radians(45)), rel=1e-5)


@pytest.mark.parametrize("yaw_deg, expected", [(0, 6.5), (90, 2.0), (180, 2.5), (-90, 3.0)])
def test_yaw_turns_the_view(yaw_deg, expected):
    # Walls at z = 5 (north), x = 3 (east), z = -4, x = -2; camera at (1, -1.5); yaw +90 deg faces +x.
    corners = [(-2, -4), (3, -4), (3, 5), (-2, 5)]
    walls = [wall(corners[i], corners[(i + 1) % 4], wid=f"w{i}") for i in range(4)]
    frame, _ = render(walls=walls, rooms=[rect_room(-2, -4, 3, 5)], pose=Pose(1.0, -1.5, math.radians(yaw_deg)))
    assert frame.semantic[24, 32] == WALL
    # Pixel (24, 32) sits half a pixel off the axis; its z-depth is still the wall distance.
    assert frame.depth[24, 32] == pytest.approx(expected, rel=1e-5)


def test_rgb_shading_is_deterministic_and_brightest_face_on():
    walls = [wall((-20, 3.0), (20, 3.0), height=10.0)]
    frame, mesh = render(walls=walls)
    again, _ = render(walls=walls)
    np.testing.assert_array_equal(frame.rgb, again.rgb)
    assert frame.rgb.shape == (48, 64, 3) and frame.rgb.dtype == np.uint8
    base = 255 * category_colour("wall")
    np.testing.assert_allclose(frame.rgb[24, 32], base, atol=2)  # |cos| ~ 1 at the centre
    assert frame.rgb[2, 2].sum() < frame.rgb[24, 32].sum()  # oblique at the corner


def test_median_render_ms_reports_a_positive_time():
    house = House("h", [rect_room(-2, -2, 2, 2)], [wall((-2, 2), (2, 2))], [])
    renderer = Renderer(build_scene_mesh(house, VOCAB), CAM)
    assert median_render_ms(renderer, [Pose(0, 0, 0), Pose(0, 0, 1)]) > 0
    with pytest.raises(ValueError):
        median_render_ms(renderer, [])


# ----------------------------------------------------------------------------- casting some pixels


def furnished_room():
    objs = [box("bed|1", "Bed", (0.5, 0.3, 3.0), (1.4, 0.6, 2.0)), box("chair|2", "Chair", (-1.2, 0.5, 2.0), (0.5, 1, 0.5))]
    house = House("h", [rect_room(-3, -1, 3, 5)], [wall((-3, 5), (3, 5)), wall((-3, -1), (-3, 5))], objs)
    return Renderer(build_scene_mesh(house, VOCAB), CAM)


def test_pixel_grid_index_and_validation():
    np.testing.assert_array_equal(PixelGrid(2, 1).index(4, 6), [7, 9, 11, 19, 21, 23])
    np.testing.assert_array_equal(PixelGrid().index(2, 3), np.arange(6))
    assert PixelGrid(4, 9).index(8, 8).size == 0  # an offset past the frame selects nothing
    for stride, offset in ((0, 0), (2, -1)):
        with pytest.raises(ValueError, match="PixelGrid"):
            PixelGrid(stride, offset)


@pytest.mark.parametrize("grid", [PixelGrid(4, 2), PixelGrid(3), PixelGrid(5, 4)])
def test_a_grids_rays_are_written_as_a_block_with_the_scattered_values(grid):
    renderer, pose = furnished_room(), Pose(0.2, 0.1, 0.3)
    rays = renderer.rays(grid.index(48, 64))
    assert rays.lattice is not None
    np.testing.assert_array_equal(np.arange(48 * 64).reshape(48, 64)[rays.lattice].ravel(), grid.index(48, 64))
    part = renderer.render(pose, rays)
    index = np.append(grid.index(48, 64), 48 * 64 - 1)  # one more pixel: no grid, scattered
    assert renderer.rays(index).lattice is None and renderer.rays(grid.index(48, 64)[::-1]).lattice is None
    assert renderer.rays(np.array([-1])).lattice is None  # negative indices count from the end: scattered
    other = renderer.render(pose, renderer.rays(index))
    for name in ("depth", "semantic", "instance"):
        np.testing.assert_array_equal(getattr(part, name).ravel()[index[:-1]], getattr(other, name).ravel()[index[:-1]])
        assert not np.delete(getattr(part, name).ravel(), index[:-1]).any(), name


@pytest.mark.parametrize("pose", [Pose(0.2, 0.1, 0.0), Pose(-0.5, 0.4, -0.2, tilt=math.radians(-30))])
def test_casting_some_pixels_gives_the_full_frames_values_there(pose):
    renderer = furnished_room()
    full = renderer.render(pose)
    index = np.union1d(PixelGrid(4, 2).index(48, 64), PixelGrid(3).index(48, 64))
    part = renderer.render(pose, renderer.rays(index))
    rest = np.setdiff1d(np.arange(48 * 64), index)
    for name in ("depth", "semantic", "instance"):
        got, want = getattr(part, name).ravel(), getattr(full, name).ravel()
        assert got.dtype == want.dtype and got.shape == want.shape
        np.testing.assert_array_equal(got[index], want[index], err_msg=name)  # bit for bit: the same rays
        assert not got[rest].any(), name
    assert len(np.unique(full.instance.ravel()[index])) == 3  # the view shows the bed, the chair and structure
    assert not part.rgb.any()  # rgb is shaded for whole frames only
    renderer.fill(part, pose, renderer.rays(rest))  # the remaining pixels complete the frame
    for name in ("depth", "semantic", "instance"):
        np.testing.assert_array_equal(getattr(part, name), getattr(full, name), err_msg=name)
    renderer.fill(part, pose, renderer.rays(None))
    np.testing.assert_array_equal(part.rgb, full.rgb)
    renderer.fill(part, pose, renderer.rays(np.empty(0, np.int64)))  # nothing to cast
