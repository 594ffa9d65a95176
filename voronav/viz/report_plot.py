"""The picture of ``voronav report --plot``: how sure the numbers are, and where they come from.

Left panel: Success and SPL per row (agent, run) with their bootstrap intervals as error
bars. Right panel: Success (solid) and SPL (dashed) against the start's geodesic distance
to the goal, one colour per row, over distance bins shared by all rows (quantiles of all
episodes' distances, so each bin holds about as many episodes; points at the bins' mean
distance). Drawn on a bare Figure (no pyplot, so no GUI backend; PNGs go through Agg).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from voronav.eval.report import RunSummary, group_rows, row_labels

N_BINS = 5


def distance_bins(distances: np.ndarray, n_bins: int = N_BINS) -> np.ndarray:
    """(k + 1,) increasing bin edges in metres, k <= n_bins, at quantiles of ``distances``
    ((n,) metres); repeated quantiles (many equal distances) merge their bins."""
    return np.unique(np.quantile(distances, np.linspace(0, 1, n_bins + 1)))


def binned_means(distances: np.ndarray, values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """(max(len(edges) - 1, 1),) mean of ``values`` ((n,)) over the episodes whose
    ``distances`` ((n,) metres) fall in each bin of ``edges`` (the last bin includes its
    upper edge; a single edge, all distances equal, is one bin); NaN for an empty bin, so
    a line breaks there."""
    idx = np.searchsorted(edges[1:-1], distances, side="right")
    return np.array([values[idx == i].mean() if np.any(idx == i) else np.nan for i in range(max(len(edges) - 1, 1))])


def report_figure(summaries: Sequence[RunSummary], records: Sequence[dict], *, n_bins: int = N_BINS) -> Figure:
    """The two-panel figure for ``summaries`` (as :func:`voronav.eval.report.summarize`
    gives for ``records``, the same episodes)."""
    fig = Figure(figsize=(12, 4.8), layout="constrained")
    bars, lines = fig.subplots(1, 2)
    labels = row_labels(summaries)
    colours = [f"C{i % 10}" for i in range(len(summaries))]

    x = np.arange(len(summaries))
    width = 0.38
    for offset, metric, hatch in ((-width / 2, "success", None), (width / 2, "spl", "//")):
        est = [s.estimate(metric).scaled(100) for s in summaries]
        means = np.array([e.value for e in est])
        err = np.array([[e.value - e.lo for e in est], [e.hi - e.value for e in est]])
        bars.bar(x + offset, means, width, yerr=err, capsize=3, color=colours, hatch=hatch, edgecolor="black",
                 linewidth=0.6)
    level = f"{100 * summaries[0].confidence:g}" if summaries else "95"
    bars.set_xticks(x, labels, rotation=30, ha="right")
    bars.set_ylabel("percent")
    bars.set_ylim(0, 105)
    bars.set_title(f"Success (plain) and SPL (hatched), {level} % bootstrap intervals")

    groups = group_rows(records)
    every = np.array([r["geodesic_distance"] for r in records], dtype=float)
    edges = distance_bins(every, n_bins)
    centres = binned_means(every, every, edges)  # every row's points at the bin's mean distance
    for s, label, colour in zip(summaries, labels, colours):
        rs = groups[(s.agent, s.run)]
        dist = np.array([r["geodesic_distance"] for r in rs], dtype=float)
        for metric, style in (("success", "-"), ("spl", "--")):
            values = 100 * np.array([r[metric] for r in rs], dtype=float)
            lines.plot(centres, binned_means(dist, values, edges), style, marker="o", ms=4, color=colour,
                       label=label if metric == "success" else None)
    lines.set_xlabel(f"start geodesic distance to the goal (m), {len(centres)} bins of about equal episode count")
    lines.set_ylabel("percent")
    lines.set_ylim(0, 105)
    lines.set_title("Success (solid) and SPL (dashed) against start distance")
    style_keys = [Line2D([], [], color="grey", ls=ls, label=name) for ls, name in (("-", "Success"), ("--", "SPL"))]
    lines.legend(handles=[*lines.get_legend_handles_labels()[0], *style_keys], fontsize="small", loc="lower left")
    return fig


def save_report_plot(path: str | Path, summaries: Sequence[RunSummary], records: Sequence[dict], *,
                     n_bins: int = N_BINS, dpi: int = 120) -> Path:
    """Write :func:`report_figure` to ``path`` (PNG); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    report_figure(summaries, records, n_bins=n_bins).savefig(path, dpi=dpi)
    return path
