"""Passages into unexplored space stay exploratory whatever the clutter filters drop (issue 18).

Synthetic maps at the default 5 cm cells and the default RVG settings: a 4 m room with a
corridor of a given width leaving it; the corridor runs 2 m and then goes on unexplored
(a hallway out of depth range), or ends at a wall (closed).
"""

import numpy as np
import pytest
from scipy import ndimage as ndi

from voronav.graph.config import RVGConfig
from voronav.graph.free_space import opening_widths
from voronav.graph.rvg import extract_rvg
from voronav.graph.synthetic import masks, paint_map

CELL = 0.05
ROOM = (40, 40, 120, 120)  # 4 m x 4 m
AGENT = (80, 80)
SPECKS = [(60, 60, 62, 62), (95, 100, 97, 102), (70, 108, 71, 110), (110, 50, 112, 51)]  # furniture legs, boxes


def corridor_map(width_m: float, shift: int = 0, specks: bool = False, closed: bool = False,
                 pocket_m2: float | None = None) -> np.ndarray:
    """The room and a corridor ``width_m`` wide leaving its bottom wall, ``shift`` cells off centre.
    ``pocket_m2``: the corridor's end opens onto an unexplored pocket of that area, walled off."""
    w = int(round(width_m / CELL))
    c0 = 80 - w // 2 + shift
    end = 120 + int(round(2.0 / CELL))
    free = [ROOM, (120, c0, end, c0 + w)]
    unexplored = []
    if pocket_m2 is not None:
        side = int(round(np.sqrt(pocket_m2) / CELL))
        free.append((end, c0 - side // 2, end + side, c0 - side // 2 + side))
        unexplored.append((end, c0 - side // 2, end + side, c0 - side // 2 + side))
    elif not closed:
        unexplored.append((end - 2, 0, 200, 200))
    return paint_map((200 if pocket_m2 is None else 240, 200), free, obstacles=SPECKS if specks else [],
                     unexplored=unexplored)


def corridor_rvg(occupancy, config=RVGConfig()):
    explored, obstacle = masks(occupancy)
    return extract_rvg(explored, obstacle, AGENT, config)


def exploratory_in_corridor(rvg):
    return [n for n in rvg.nodes if n.exploratory and n.row >= 120]


@pytest.mark.parametrize("specks", [False, True])
@pytest.mark.parametrize("shift", [0, 1, 2, 3])
@pytest.mark.parametrize("width_m", [0.7, 0.8, 1.0, 1.2])
def test_every_passable_corridor_into_unexplored_space_gives_an_exploratory_node_and_path(width_m, shift, specks):
    rvg = corridor_rvg(corridor_map(width_m, shift, specks))
    ends = exploratory_in_corridor(rvg)
    assert len(ends) == 1, f"{width_m} m corridor: no exploratory node at its unexplored end"
    paths = [p for p in rvg.exploratory_paths if p.target == ends[0].id]
    assert paths and paths[0].nodes[0] == rvg.agent_node
    assert paths[0].path[-1, 0] >= 140  # the path runs down the corridor, past its middle


@pytest.mark.parametrize("specks", [False, True])
@pytest.mark.parametrize("width_m", [0.7, 1.0, 1.2])
def test_closed_corridors_give_no_exploratory_node(width_m, specks):
    rvg = corridor_rvg(corridor_map(width_m, 0, specks, closed=True))
    assert not any(n.exploratory for n in rvg.nodes)
    assert rvg.exploratory_paths == ()


def test_passages_stay_whatever_the_clutter_thresholds():
    strict = RVGConfig(min_frontier_m=3.0, min_unexplored_m2=50.0)
    assert exploratory_in_corridor(corridor_rvg(corridor_map(0.7), strict))
    # ... and the passage rule is what keeps them: without it the strict filters drop the corridor
    no_passages = RVGConfig(min_frontier_m=3.0, min_unexplored_m2=50.0, passage_width_m=3.0)
    assert not exploratory_in_corridor(corridor_rvg(corridor_map(0.7), no_passages))
    # the sweep's old reading (1 m measured after the erosion, ~1.36 m of doorway) dropped the same corridor
    assert not exploratory_in_corridor(corridor_rvg(corridor_map(1.0), RVGConfig(min_frontier_m=1.36,
                                                                                 passage_width_m=1.36)))


def test_a_gap_the_robot_cannot_pass_is_no_passage():
    assert not exploratory_in_corridor(corridor_rvg(corridor_map(0.3)))


def test_a_passage_onto_a_pocket_smaller_than_a_hallway_is_no_frontier():
    # a 0.8 m opening onto a 1 m^2 walled nook (a closet) is clutter; onto 4 m^2 it is a room
    assert not exploratory_in_corridor(corridor_rvg(corridor_map(0.8, pocket_m2=1.0)))
    assert exploratory_in_corridor(corridor_rvg(corridor_map(0.8, pocket_m2=4.0)))


@pytest.mark.parametrize("width_cells", [3, 5, 8, 12])
def test_opening_width_adds_the_erosion_back_to_the_fragment_span(width_cells):
    labels = np.zeros((20, 20), int)
    labels[10, 4 : 4 + width_cells] = 1  # straight
    labels[2 : 2 + width_cells, 17] = 2
    widths = opening_widths(labels, 2, 0.1, 0.18)
    np.testing.assert_allclose(widths, width_cells * 0.1 + 0.36)
    diagonal = np.eye(width_cells, dtype=int)
    assert opening_widths(ndi.label(diagonal, structure=np.ones((3, 3)))[0], 1, 0.1, 0.0)[0] == pytest.approx(
        ((width_cells - 1) * np.sqrt(2) + 1) * 0.1)


@pytest.mark.parametrize("width_m, wide", [(0.7, False), (0.8, False), (1.2, True), (1.6, True)])
def test_exploratory_nodes_say_whether_they_stand_at_a_wide_opening_or_only_at_a_passage(width_m, wide):
    # openings of at least min_frontier_m (1 m) are wide; narrower ones are passages, still exploratory
    ends = exploratory_in_corridor(corridor_rvg(corridor_map(width_m)))
    assert len(ends) == 1 and ends[0].wide_opening is wide
