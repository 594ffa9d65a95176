"""Benchmark: median time of one RVG extraction on a synthetic 10 x 10 m four-room house.

    python benchmarks/rvg_bench.py [--json] [--repeats N] [--seeds K]

The house (voronav.graph.synthetic.house_map) has 5 cm cells in a 24 m (480 x 480) map;
the explored part crops to about 212 x 212 cells. Reported: the whole ``extract_rvg`` at
10 cm work cells (the default) and at 5 cm, its stages, and the skeleton-to-graph step
side by side: voronav's own (used: skan's graph computed with arrays), skan.Skeleton
(the reference it reproduces), skan's pixel graph + PathGraph without the junction
spanning tree, and sknw when it is importable (it is not a dependency). skan comes with
``voronav[test]``. Target (issue):
whole extraction <= 10 ms median.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import statistics
from unittest import mock

import networkx as nx
import numpy as np
from skan.csr import PathGraph, pixel_graph

import voronav.graph.rvg as rvg_module
from voronav.graph.bench import median_ms, median_rvg_ms, skan_skeleton_graph
from voronav.graph.clearance import Surroundings
from voronav.graph.config import RVGConfig
from voronav.graph.free_space import explored_crop, free_space
from voronav.graph.reduce import reduce_graph
from voronav.graph.roles import near_frontier
from voronav.graph.skeleton_graph import add_path_edge, gvd_skeleton, skeleton_graph
from voronav.graph.synthetic import house_map, masks
from voronav.graph.work_grid import coarsen


def _graph_from_paths(coords: np.ndarray, degrees: np.ndarray, indptr, indices) -> nx.MultiGraph:
    graph = nx.MultiGraph(next_id=len(coords))
    for pid in np.flatnonzero(degrees == 0):
        graph.add_node(int(pid), rc=tuple(int(v) for v in coords[pid]))
    for i in range(len(indptr) - 1):
        ids = indices[indptr[i] : indptr[i + 1]]
        for n in (int(ids[0]), int(ids[-1])):
            if n not in graph:
                graph.add_node(n, rc=tuple(int(v) for v in coords[n]))
        add_path_edge(graph, int(ids[0]), int(ids[-1]), coords[ids])
    return graph


def skan_pathgraph_graph(skeleton: np.ndarray) -> nx.MultiGraph:
    """Alternative: skan's pixel graph and PathGraph tracing, skipping the junction MST
    (touching junction pixels stay separate nodes; the merge reduction joins them)."""
    if not skeleton.any():
        return nx.MultiGraph(next_id=0)
    adj, pixels = pixel_graph(skeleton, mask=skeleton, connectivity=2)
    coords = np.stack(np.unravel_index(pixels, skeleton.shape), axis=1)
    pg = PathGraph.from_graph(adj=adj, node_coordinates=coords)
    return _graph_from_paths(coords, pg.degrees, pg.paths.indptr, pg.paths.indices)


def sknw_graph(skeleton: np.ndarray) -> nx.MultiGraph:
    """Alternative: sknw (junction clusters become one node). Raises ImportError without it."""
    import sknw

    g = sknw.build_sknw(skeleton.astype(np.uint16), multi=True)
    graph = nx.MultiGraph(next_id=g.number_of_nodes())
    for n, d in g.nodes(data=True):
        graph.add_node(n, rc=tuple(int(v) for v in np.round(d["o"])))
    for u, v, d in g.edges(data=True):
        pts = d["pts"].astype(np.int64)
        start = np.array(graph.nodes[u]["rc"])
        if np.abs(pts[0] - start).sum() > np.abs(pts[-1] - start).sum():
            pts = pts[::-1]
        add_path_edge(graph, u, v, np.concatenate([[graph.nodes[u]["rc"]], pts, [graph.nodes[v]["rc"]]]))
    return graph


BUILDERS = {"voronav": skeleton_graph, "skan.Skeleton": skan_skeleton_graph, "skan PathGraph": skan_pathgraph_graph,
            "sknw": sknw_graph}


def stage_ms(config: RVGConfig, seed: int, repeats: int) -> dict[str, float]:
    """Median ms of each stage of extract_rvg, run one after the other as it does."""
    occ, agent = house_map(seed=seed, cell_m=config.cell_m)
    explored, obstacle = masks(occ)
    f = config.work_factor
    work = dataclasses.replace(config, cell_m=config.cell_m * f, work_cell_m=config.cell_m * f)
    crop = explored_crop(explored, agent, f * max(2, math.ceil(work.cells(config.crop_margin_m))))
    ex, ob = coarsen(explored[crop.slices], obstacle[crop.slices], f)
    local = ((agent[0] - crop.row0) // f, (agent[1] - crop.col0) // f)
    space = free_space(ex, ob, local, work)
    skeleton = gvd_skeleton(space.free)
    surroundings = Surroundings.build(space.free, space.frontier)
    margin = work.cells(work.frontier_dist_m)

    def reduced():
        graph = skeleton_graph(skeleton)
        cells = np.array([graph.nodes[n]["rc"] for n in graph.nodes])
        clearance = surroundings.clearance(cells)
        near = near_frontier(cells, clearance, surroundings, margin)
        for n, c, b in zip(list(graph.nodes), clearance, near):
            graph.nodes[n].update(clearance=float(c), near_frontier=bool(b))

        def props(rc):
            c = surroundings.clearance(np.array([rc]))
            return {"clearance": float(c[0]),
                    "near_frontier": bool(near_frontier(np.array([rc]), c, surroundings, margin)[0])}

        reduce_graph(graph, work.cells(work.prune_length_m), work.cells(work.merge_dist_m), props)

    return {
        "coarsen": median_ms(lambda: coarsen(*(m[crop.slices] for m in (explored, obstacle)), f), repeats),
        "free_space": median_ms(lambda: free_space(ex, ob, local, work), repeats),
        "skeletonize": median_ms(lambda: gvd_skeleton(space.free), repeats),
        "skeleton_graph": median_ms(lambda: skeleton_graph(skeleton), repeats),
        "surroundings": median_ms(lambda: Surroundings.build(space.free, space.frontier), repeats),
        "graph+reductions": median_ms(reduced, repeats),
        "work_cells": int(space.free.size),
    }


def builder_ms(config: RVGConfig, seeds: int, repeats: int) -> dict[str, dict[str, float]]:
    """Per builder: median ms of the graph step alone and of the whole extraction using it."""
    out = {}
    for name, build in BUILDERS.items():
        try:
            build(np.eye(3, dtype=bool))
        except ImportError:
            out[name] = {"available": False}
            continue
        alone, whole = [], []
        for seed in range(seeds):
            occ, agent = house_map(seed=seed, cell_m=config.cell_m)
            explored, obstacle = masks(occ)
            crop = explored_crop(explored, agent, 2 * config.work_factor)
            ex, ob = coarsen(explored[crop.slices], obstacle[crop.slices], config.work_factor)
            skeleton = gvd_skeleton(ex & ~ob)
            alone.append(median_ms(lambda build=build, skeleton=skeleton: build(skeleton), repeats))
            with mock.patch.object(rvg_module, "skeleton_graph", build):
                whole.append(median_rvg_ms(repeats, config=config, seed=seed))
        out[name] = {"available": True, "graph_ms": statistics.median(alone),
                     "extract_rvg_ms": statistics.median(whole)}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--seeds", type=int, default=3, help="houses (furniture seeds) to average over")
    args = parser.parse_args()
    settings = {"10cm work cells (default)": RVGConfig(), "5cm work cells": RVGConfig(work_cell_m=0.05)}
    result = {
        "machine": f"{platform.processor() or platform.machine()}, python {platform.python_version()}",
        "repeats": args.repeats,
        "seeds": args.seeds,
        "extract_rvg_ms": {name: statistics.median(median_rvg_ms(args.repeats, config=cfg, seed=s)
                                                   for s in range(args.seeds))
                           for name, cfg in settings.items()},
        "stages_ms": {name: stage_ms(cfg, 0, args.repeats) for name, cfg in settings.items()},
        "builders": {name: builder_ms(cfg, args.seeds, args.repeats) for name, cfg in settings.items()},
    }
    if args.json:
        print(json.dumps(result, indent=1))
        return
    print(f"RVG extraction, synthetic 10 x 10 m house at 5 cm cells, {result['machine']}")
    for name, ms in result["extract_rvg_ms"].items():
        print(f"  extract_rvg, {name:<26} {ms:6.2f} ms median")
    for name, stages in result["stages_ms"].items():
        print(f"  stages, {name}: " + ", ".join(f"{k} {v:.2f}" if isinstance(v, float) else f"{k} {v}"
                                              for k, v in stages.items()))
    for name, builders in result["builders"].items():
        for builder, r in builders.items():
            if not r["available"]:
                print(f"  graph builder {builder:<15} ({name}): not installed")
            else:
                print(f"  graph builder {builder:<15} ({name}): graph {r['graph_ms']:.2f} ms, "
                      f"whole extraction {r['extract_rvg_ms']:.2f} ms")


if __name__ == "__main__":
    main()
