"""The RVG picture draws on a given Axes and writes PNGs, also for an empty RVG."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from voronav.graph.config import RVGConfig
from voronav.graph.rvg import extract_rvg
from voronav.graph.synthetic import house_map, masks
from voronav.viz.rvg_plot import map_image, plot_rvg, save_rvg_picture


def test_plot_on_given_axes_has_nodes_paths_and_legend():
    occ, agent = house_map(seed=2)
    explored, obstacle = masks(occ)
    rvg = extract_rvg(explored, obstacle, agent, RVGConfig())
    fig = Figure()
    ax = fig.subplots()
    plot_rvg(ax, rvg, explored, obstacle, origin="lower")
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"agent", "neighbor", "exploratory", "ordinary", "exploratory path"} <= set(labels)
    assert len(ax.collections) >= len(rvg.nodes)  # one scatter per node (and the agent cell)
    assert len(ax.lines) >= len(rvg.edges) + len(rvg.exploratory_paths)
    r0, c0 = rvg.origin
    assert ax.get_xlim()[0] == c0 - 0.5 and ax.get_ylim()[0] == r0 - 0.5  # zoomed on the crop


def test_save_picture_and_empty_rvg(tmp_path):
    explored = np.zeros((20, 20), bool)
    rvg = extract_rvg(explored, explored, (5, 5))
    path = save_rvg_picture(tmp_path / "empty.png", rvg, explored, explored, title="empty")
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_map_greys_order():
    explored = np.array([[False, True, True]])
    obstacle = np.array([[False, False, True]])
    unexplored, free, wall = map_image(explored, obstacle)[0]
    assert wall < unexplored < free
