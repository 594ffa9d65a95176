"""``voronav rvg``: the RVG of an occupancy map file, as a JSON-able dict and a picture."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from voronav.errors import InputError
from voronav.graph.config import RVGConfig
from voronav.graph.rvg import RVG, extract_rvg
from voronav.graph.synthetic import masks


def load_occupancy(map_path: str | Path) -> np.ndarray:
    """Read a 2D integer occupancy map ``.npy`` (0 unexplored, 1 free, 2 obstacle; row 0 at
    the top); InputError naming the file and the problem otherwise."""
    path = Path(map_path)
    if not path.is_file():
        raise InputError(f"{path}: no such map file (expected a .npy occupancy map)")
    try:
        occ = np.load(path, allow_pickle=False)
    except (ValueError, OSError) as exc:
        raise InputError(f"{path}: not a .npy array ({exc})") from None
    if occ.ndim != 2:
        raise InputError(f"{path}: expected a 2D occupancy map, got an array of shape {occ.shape}")
    if not np.issubdtype(occ.dtype, np.integer):
        raise InputError(f"{path}: expected integer cells (0 unexplored, 1 free, 2 obstacle), got dtype {occ.dtype}")
    bad = np.setdiff1d(np.unique(occ), [0, 1, 2])
    if bad.size:
        raise InputError(f"{path}: cell values must be 0 (unexplored), 1 (free) or 2 (obstacle); "
                         f"found {bad[:5].tolist()} in {int(np.isin(occ, bad).sum())} cells")
    return occ


def rvg_to_dict(rvg: RVG) -> dict:
    """JSON-able summary: nodes (id, row, col, role, exploratory, degree), edges (u, v,
    length_m), exploratory_paths (target, via, nodes, length_m), agent node and cell."""
    return {
        "agent_node": rvg.agent_node,
        "agent_rc": None if rvg.agent_rc is None else list(rvg.agent_rc),
        "nodes": [{"id": n.id, "row": n.row, "col": n.col, "role": n.role, "exploratory": n.exploratory,
                   "degree": n.degree} for n in rvg.nodes],
        "edges": [{"u": e.u, "v": e.v, "length_m": round(e.length_m, 4)} for e in rvg.edges],
        "exploratory_paths": [{"target": p.target, "via": p.via, "nodes": list(p.nodes),
                               "length_m": round(p.length_m, 4)} for p in rvg.exploratory_paths],
    }


def rvg_command(map_path: str | Path, agent_rc: tuple[int, int], cell_m: float = 0.05,
                out: str | Path | None = None) -> dict:
    """Extract the RVG of the map file with the agent at ``agent_rc`` (row, col) and default
    thresholds; write the picture to ``out`` (PNG) if given. Returns ``rvg_to_dict`` plus
    ``map``, ``shape``, ``cell_m`` and ``picture``. InputError when the agent cell lies
    outside the map, or too far from its free space for the graph to reach it."""
    occ = load_occupancy(map_path)
    if not (cell_m > 0 and np.isfinite(cell_m)):
        raise InputError(f"cell size must be a positive number of metres, got {cell_m!r}")
    row, col = agent_rc
    if not (0 <= row < occ.shape[0] and 0 <= col < occ.shape[1]):
        raise InputError(f"agent cell ({row}, {col}) lies outside the map {map_path} of shape {occ.shape}")
    explored, obstacle = masks(occ)
    config = RVGConfig(cell_m=cell_m)
    rvg = extract_rvg(explored, obstacle, (row, col), config)
    if rvg.agent_rc is None:  # an empty graph would look like a map without free space
        what = {0: "unexplored (0)", 1: "free (1)", 2: "an obstacle (2)"}[int(occ[row, col])]
        raise InputError(f"agent cell ({row}, {col}) of {map_path} is {what}, and the RVG's free space holds no "
                         f"cell within agent_snap_m = {config.agent_snap_m} m of it: no graph around the agent; "
                         "give a cell in or next to the free space (1)")
    picture = None
    if out is not None:
        from voronav.viz.rvg_plot import save_rvg_picture  # matplotlib only when a picture is asked for

        picture = str(save_rvg_picture(out, rvg, explored, obstacle, title=f"RVG of {Path(map_path).name}"))
    return {"map": str(map_path), "shape": list(occ.shape), "cell_m": cell_m, **rvg_to_dict(rvg),
            "picture": picture}
