"""Tables of RESULTS.jsonl files, laid out like the paper's Table 1 / Table 4.

One row per (agent, run): N episodes, Success, SPL, SCA, SEA (percent, means over
episodes), DTG (mean metres to the nearest goal view point at the end, over episodes where
the goal was reachable) and mean steps; then Success per goal category, then the failure
breakdown (percent of episodes per failure class, appendix B.2; "error" is an episode that
raised). Results with the same key in several files or lines count once (the last).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from voronav.errors import InputError
from voronav.eval.results import FAILURE_CLASSES, latest_by_key, read_results
from voronav.sim.categories import GOAL_CATEGORIES

FAILURE_COLUMNS = ("success", *(c for c in FAILURE_CLASSES if c))  # "" is success


@dataclass(frozen=True)
class RunSummary:
    """Means of one (agent, run). Rates are in [0, 1]; ``dtg`` metres (None when no episode
    had a finite DTG); ``per_category``: category -> (episodes, success rate);
    ``failures``: FAILURE_COLUMNS entry -> share of episodes."""

    agent: str
    run: str
    n: int
    success: float
    spl: float
    sca: float
    sea: float
    dtg: float | None
    steps: float
    per_category: dict[str, tuple[int, float]]
    failures: dict[str, float]


def load_results(paths: Iterable[str | os.PathLike]) -> list[dict]:
    """Episode results of all ``paths`` (one record per result key, the last seen);
    ResultsFileError naming file and line on a bad line, InputError when there are none."""
    paths = list(paths)
    records = latest_by_key(r for p in paths for r in read_results(p))
    if not records:
        raise InputError(f"no episode results in {', '.join(map(str, paths))}")
    return records


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else 0.0


def summarize(records: Sequence[dict]) -> list[RunSummary]:
    """One summary per (agent, run), in order of first appearance."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        groups.setdefault((r["agent"], r["run"]), []).append(r)
    out = []
    for (agent, run), rs in groups.items():
        dtgs = [r["dtg"] for r in rs if r["dtg"] is not None]
        per_category = {}
        for cat in sorted({r["object_category"] for r in rs}, key=_category_order):
            hits = [r["success"] for r in rs if r["object_category"] == cat]
            per_category[cat] = (len(hits), _mean(hits))
        failures = {c: _mean([(r["failure"] or "success") == c for r in rs]) for c in FAILURE_COLUMNS}
        out.append(RunSummary(
            agent, run, len(rs),
            success=_mean([r["success"] for r in rs]), spl=_mean([r["spl"] for r in rs]),
            sca=_mean([r["sca"] for r in rs]), sea=_mean([r["sea"] for r in rs]),
            dtg=_mean(dtgs) if dtgs else None, steps=_mean([r["steps"] for r in rs]),
            per_category=per_category, failures=failures,
        ))
    return out


def _category_order(category: str) -> tuple[int, str]:
    names = list(GOAL_CATEGORIES)
    return (names.index(category) if category in names else len(names), category)


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]], numeric_from: int) -> str:
    align = ["---" if i < numeric_from else "---:" for i in range(len(header))]
    lines = [header, align, *rows]
    return "".join("| " + " | ".join(line) + " |\n" for line in lines)


def _categories(summaries: Sequence[RunSummary]) -> list[str]:
    return sorted({c for s in summaries for c in s.per_category}, key=_category_order)


def markdown_report(summaries: Sequence[RunSummary]) -> str:
    """Three Markdown tables: main metrics, Success by category, failure breakdown."""
    main = _table(
        ["Agent", "Run", "N", "Success", "SPL", "SCA", "SEA", "DTG (m)", "Steps"],
        [[s.agent, s.run, str(s.n), _pct(s.success), _pct(s.spl), _pct(s.sca), _pct(s.sea),
          "n/a" if s.dtg is None else f"{s.dtg:.2f}", f"{s.steps:.1f}"] for s in summaries],
        numeric_from=2,
    )
    cats = _categories(summaries)
    per_cat = _table(
        ["Agent", "Run", *cats],
        [[s.agent, s.run, *(f"{_pct(s.per_category[c][1])} ({s.per_category[c][0]})" if c in s.per_category else "-"
                            for c in cats)] for s in summaries],
        numeric_from=2,
    )
    fails = _table(
        ["Agent", "Run", *(c.capitalize() for c in FAILURE_COLUMNS)],
        [[s.agent, s.run, *(_pct(s.failures[c]) for c in FAILURE_COLUMNS)] for s in summaries],
        numeric_from=2,
    )
    return (f"## Results (percent; DTG in metres)\n\n{main}\n"
            f"## Success by category (percent, episodes in brackets)\n\n{per_cat}\n"
            f"## Failures (percent of episodes)\n\n{fails}")


def write_csv(summaries: Sequence[RunSummary], path: str | os.PathLike) -> Path:
    """The report's numbers as one CSV row per (agent, run): rates as fractions in [0, 1],
    ``success_<category>`` / ``n_<category>`` per category, ``failure_<class>`` shares."""
    cats = _categories(summaries)
    header = ["agent", "run", "n", "success", "spl", "sca", "sea", "dtg_m", "steps",
              *(f"{k}_{c}" for c in cats for k in ("n", "success")), *(f"failure_{c}" for c in FAILURE_COLUMNS)]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for s in summaries:
            per_cat = []
            for c in cats:
                n, rate = s.per_category.get(c, (0, None))
                per_cat += [n, "" if rate is None else rate]
            w.writerow([s.agent, s.run, s.n, s.success, s.spl, s.sca, s.sea, "" if s.dtg is None else s.dtg,
                        s.steps, *per_cat, *(s.failures[c] for c in FAILURE_COLUMNS)])
    return path
