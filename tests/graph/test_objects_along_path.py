"""Objects along a path: which category regions lie near it, their centres, their order."""

from __future__ import annotations

import numpy as np
import pytest

from voronav.geometry.grid import GridFrame
from voronav.graph.config import RVGConfig
from voronav.graph.objects_along_path import objects_along_path
from voronav.graph.rvg import extract_rvg
from voronav.graph.synthetic import masks, paint_map

NAMES = ["chair", "bed", "tv"]
PATH = np.stack([np.full(41, 20), np.arange(10, 51)], axis=1)  # row 20, columns 10..50


def category_maps(shape=(60, 80)):
    maps = np.zeros((3, *shape), dtype=bool)
    maps[0, 22:26, 40:44] = True  # chair: 2 cells below the path, centre (23.5, 41.5)
    maps[1, 45:55, 10:20] = True  # bed: 25 cells away
    maps[2, 14:18, 12:14] = True  # tv: 2 cells above the path near its start
    return maps


def test_objects_near_the_path_are_found_in_path_order_with_centres():
    frame = GridFrame(x0=-1.0, z0=2.0, cell_m=0.1, rows=60, cols=80)
    found = objects_along_path(PATH, category_maps(), NAMES, radius_m=0.5, cell_m=0.1, frame=frame)
    assert [o.category for o in found] == ["tv", "chair"]
    tv, chair = found
    assert (chair.row, chair.col) == pytest.approx((23.5, 41.5))
    assert (chair.x, chair.z) == pytest.approx((-1.0 + 42.0 * 0.1, 2.0 + 24.0 * 0.1))
    assert chair.distance_m == pytest.approx(0.2)
    assert chair.area_m2 == pytest.approx(0.16)
    assert chair.channel == 0 and tuple(PATH[chair.path_index]) == (20, 40)
    assert tv.path_index < chair.path_index


def test_radius_and_minimum_area_select_objects():
    maps = category_maps()
    wide = objects_along_path(PATH, maps, NAMES, radius_m=2.6, cell_m=0.1)
    assert {o.category for o in wide} == {"chair", "bed", "tv"}
    assert wide[0].x is None  # no GridFrame, no world location
    big_only = objects_along_path(PATH, maps, NAMES, radius_m=2.6, cell_m=0.1, min_area_m2=0.5)
    assert [o.category for o in big_only] == ["bed"]


def test_an_object_reaching_far_from_the_path_keeps_its_whole_centre():
    maps = np.zeros((1, 60, 80), dtype=bool)
    maps[0, 21:59, 30:32] = True  # a long thin object starting next to the path
    (obj,) = objects_along_path(PATH, maps, ["sofa"], radius_m=0.2, cell_m=0.1)
    assert obj.row == pytest.approx(39.5)


def test_two_objects_of_one_category_are_two_entries():
    maps = np.zeros((1, 60, 80), dtype=bool)
    maps[0, 21:23, 15:17] = True
    maps[0, 21:23, 45:47] = True
    found = objects_along_path(PATH, maps, ["chair"], radius_m=0.3, cell_m=0.1)
    assert [round(o.col, 1) for o in found] == [15.5, 45.5]


def test_objects_along_an_exploratory_path_of_an_rvg():
    occ = paint_map((70, 70), [(30, 5, 40, 65), (5, 40, 30, 50), (40, 40, 62, 50)], unexplored=[(0, 38, 5, 52)])
    explored, obstacle = masks(occ)
    rvg = extract_rvg(explored, obstacle, (35, 8), RVGConfig(cell_m=0.1, work_cell_m=0.1, min_frontier_m=0.2, min_unexplored_m2=0.5))
    maps = np.zeros((2, 70, 70), dtype=bool)
    maps[0, 10:13, 41:43] = True  # in the north branch the path runs up
    maps[1, 55:58, 41:43] = True  # in the south branch, off the path
    (path,) = rvg.exploratory_paths
    found = objects_along_path(path.path, maps, ["plant", "toilet"], radius_m=1.0, cell_m=0.1)
    assert [o.category for o in found] == ["plant"]


def test_bad_inputs_raise_clear_errors():
    with pytest.raises(ValueError, match="names"):
        objects_along_path(PATH, category_maps(), ["chair"], radius_m=0.5, cell_m=0.1)
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        objects_along_path(PATH[:, 0], category_maps(), NAMES, radius_m=0.5, cell_m=0.1)
    with pytest.raises(ValueError, match=r"\(K, H, W\)"):
        objects_along_path(PATH, category_maps()[0], NAMES, radius_m=0.5, cell_m=0.1)
    assert objects_along_path(PATH + 1000, category_maps(), NAMES, radius_m=0.5, cell_m=0.1) == ()
