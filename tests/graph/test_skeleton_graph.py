"""The skeleton graph is skan's, node for node and edge for edge, in the same order."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from scipy import ndimage as ndi

from voronav.graph.bench import skan_skeleton_graph
from voronav.graph.skeleton_graph import gvd_skeleton, path_length, skeleton_graph

pytest.importorskip("skan")  # a test dependency: the reference


def assert_same_graph(got: nx.MultiGraph, want: nx.MultiGraph) -> None:
    assert got.graph == want.graph
    assert list(got.nodes(data=True)) == list(want.nodes(data=True))  # ids, cells and insertion order
    got_edges, want_edges = list(got.edges(keys=True, data=True)), list(want.edges(keys=True, data=True))
    assert [e[:3] for e in got_edges] == [e[:3] for e in want_edges]
    for (*_, a), (*_, b) in zip(got_edges, want_edges):
        assert a["src"] == b["src"] and a["length"] == b["length"]
        np.testing.assert_array_equal(a["path"], b["path"])


def _blobs(seed: int, count: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        h, w = rng.integers(5, 90, 2)
        field = ndi.gaussian_filter(rng.random((h, w)), rng.uniform(0.5, 4.0))
        yield gvd_skeleton(field > np.quantile(field, rng.uniform(0.2, 0.6)))


def test_skeletons_of_random_free_space_give_skans_graph():
    for skeleton in _blobs(0, 60):
        assert_same_graph(skeleton_graph(skeleton), skan_skeleton_graph(skeleton))


def test_arbitrary_pixel_sets_give_skans_graph():
    """Not skeletons: thick clusters of junction pixels (the spanning-tree step), many
    isolated pixels and cycles."""
    rng = np.random.default_rng(1)
    for _ in range(40):
        pixels = rng.random(tuple(rng.integers(4, 40, 2))) < rng.uniform(0.05, 0.5)
        pixels[0, :2] = True  # skan fails on pixel sets without a single edge
        assert_same_graph(skeleton_graph(pixels), skan_skeleton_graph(pixels))


def _ring(size: int) -> np.ndarray:
    ring = np.zeros((size, size), dtype=bool)
    ring[1, 1:-1] = ring[-2, 1:-1] = ring[1:-1, 1] = ring[1:-1, -2] = True
    return ring


def test_small_cases():
    line = np.zeros((5, 7), dtype=bool)
    line[2, 1:6] = True
    g = skeleton_graph(line)
    assert list(g.nodes(data="rc")) == [(0, (2, 1)), (4, (2, 5))] and g.graph["next_id"] == 5
    ((u, v, data),) = g.edges(data=True)
    assert (u, v) == (0, 4) and data["src"] == 0 and data["length"] == 4.0
    assert data["path"].tolist() == [[2, c] for c in range(1, 6)]
    # A diagonal step counts sqrt(2).
    assert path_length(np.array([[0, 0], [1, 1], [1, 2]])) == pytest.approx(1 + np.sqrt(2))
    for pixels in (np.zeros((4, 4), bool), np.eye(1, dtype=bool), np.eye(3, dtype=bool), np.ones((1, 2), bool)):
        assert_same_graph(skeleton_graph(pixels), skan_skeleton_graph(pixels))
    assert skeleton_graph(np.zeros((4, 4), bool)).number_of_nodes() == 0


def test_isolated_cycles_become_self_loops_after_the_branches():
    # A thin diamond (every pixel has two neighbours) is an isolated cycle: one self-loop on
    # its lowest pixel, after the branch of a separate line.
    diamond = np.zeros((9, 9), dtype=bool)
    for k in range(4):
        diamond[k, 4 + k] = diamond[k, 4 - k] = diamond[8 - k, 4 + k] = diamond[8 - k, 4 - k] = True
    diamond[4, 0] = diamond[4, 8] = True
    pixels = np.concatenate([diamond, np.zeros((9, 1), bool), np.eye(9, 3, dtype=bool)[:, ::-1]], axis=1)
    g = skeleton_graph(pixels)
    loops = [(u, v) for u, v in g.edges() if u == v]
    assert len(loops) == 1 and g.nodes[loops[0][0]]["rc"] == (0, 4)
    assert_same_graph(g, skan_skeleton_graph(pixels))
    assert_same_graph(skeleton_graph(_ring(8)), skan_skeleton_graph(_ring(8)))
