"""Tables of RESULTS.jsonl files, laid out like the paper's Table 1 / Table 4, and paired
comparisons of two runs.

One row per (agent, run): N episodes, Success, SPL, SCA, SEA (percent, means over
episodes), DTG (mean metres to the nearest goal view point at the end, over episodes where
the goal was reachable), each with a seeded bootstrap interval over episodes
(:mod:`voronav.eval.stats`), and mean steps; then where the steps go (look-around, travel,
approach, recovery), Success per goal category, and the failure breakdown (percent of
episodes per failure class, appendix B.2; "error" is an episode that raised). Fields newer
than a results file (the step breakdown, ``llm_fallbacks``, ``benchmark``) show as "-".
Results with the same key in several files or lines count once (the last).

Multi-floor homes: where some record of the table carries the floor fields
(``cross_floor`` and the others of :data:`voronav.eval.results.FLOOR_FIELDS`), the table
gains Success and SPL of the same-floor and the cross-floor episodes apart (the nearest
goal on the start's floor, or on another; episodes of single-floor homes count as
same-floor, so the two add up to the row), with their intervals and the number of
cross-floor episodes; paired comparisons split the same way. The failure breakdown then
gains a reading of the taxonomy for such homes, "stairs": the share of episodes that
failed cross-floor without the agent ever reaching the goal's floor
(:func:`voronav.eval.metrics.missed_goal_floor`; an episode that raised counts as an error
only). It is derived from the floor fields, not stored: such an episode keeps its class in
the records (mostly "exploration") and in the other columns, which still add up to 100,
while "stairs" says how many of them were lost on the way between floors. Tables of
single-floor results have none of these columns.

Rows of a privileged scorer (records with ``privileged: true`` or ``scorer_kind``
"privileged": an analysis-only scorer that reads ground truth, ``--llm oracle``) are
marked and listed apart, after the others, so nothing ranks them with methods that could
be deployed; rows of a trained scorer are marked as trained.
"""

from __future__ import annotations

import collections
import csv
import os
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from voronav.errors import InputError
from voronav.eval.metrics import missed_goal_floor
from voronav.eval.results import FAILURE_CLASSES, latest_by_key, read_results
from voronav.eval.run_settings import settings_apart
from voronav.eval.stats import (
    CONFIDENCE,
    N_RESAMPLES,
    SEED,
    Estimate,
    difference_interval,
    mean_interval,
)
from voronav.sim.categories import GOAL_CATEGORIES

FAILURE_COLUMNS = ("success", *(c for c in FAILURE_CLASSES if c))  # "" is success
RATES = ("success", "spl", "sca", "sea")  # per-episode values in [0, 1], shown in percent
METRICS = (*RATES, "dtg")  # the means that get an interval; DTG in metres
STEP_PHASES = ("lookaround", "travel", "approach", "recovery")  # record fields steps_<phase>
SCORER_KINDS = ("zero-shot", "trained", "privileged", "none", "custom")  # record field scorer_kind
FLOOR_GROUPS = ("same", "cross")  # episodes whose nearest goal is on the start's floor / on another
FLOOR_METRICS = ("success", "spl")  # the rates shown per FLOOR_GROUPS entry
METRIC_NAMES = {"success": "Success", "spl": "SPL", "sca": "SCA", "sea": "SEA", "dtg": "DTG (m)"}  # in the tables


class MixedRunsWarning(UserWarning):
    """The results hold several runs of one agent, whose rows are not comparable episode for episode."""


def has_floors(records: Iterable[dict]) -> bool:
    """Whether some record is of an episode in a multi-floor home (it carries ``cross_floor``):
    what makes the report split by floor."""
    return any("cross_floor" in r for r in records)


def floor_group(record: dict) -> str:
    """The FLOOR_GROUPS entry of one episode: "cross" where its nearest goal is on another floor
    than the start, else "same", episodes of single-floor homes (no ``cross_floor``) included."""
    return "cross" if record.get("cross_floor") else "same"


def stairs_failure(record: dict) -> bool:
    """:func:`voronav.eval.metrics.missed_goal_floor` of one record: False for a single-floor
    home's, and for an episode that raised (its failure is the error: where it stopped tells
    nothing about the agent on the stairs)."""
    return ("cross_floor" in record and record["failure"] != "error"
            and missed_goal_floor(bool(record["success"]), record["cross_floor"], record["goal_floor"],
                                  record["floors_visited"]))


@dataclass(frozen=True)
class FloorGroup:
    """One FLOOR_GROUPS part of a row's episodes (or of a comparison's pairs): ``n`` episodes and
    FLOOR_METRICS entry -> its mean (in a comparison, mean difference B - A) with its
    bootstrap interval, rates as fractions; no entry where ``n`` is 0."""

    n: int
    estimates: dict[str, Estimate]


@dataclass(frozen=True)
class RunSummary:
    """Means of one (agent, run). Rates are in [0, 1]; ``dtg`` metres (None when no episode
    had a finite DTG); ``per_category``: category -> (episodes, success rate);
    ``failures``: FAILURE_COLUMNS entry -> share of episodes.

    ``intervals``: METRICS entry -> (lo, hi) bootstrap interval of its mean at level
    ``confidence``, in the mean's units (no ``dtg`` entry when ``dtg`` is None).
    ``benchmark``: the records' benchmark name(s), None when they carry none.
    ``phase_steps``: STEP_PHASES entry -> mean steps per episode and ``phase_shares`` ->
    share of all the row's steps; ``llm_fallbacks``: mean fallbacks per episode and
    ``fallback_share``: share of episodes with at least one; ``false_targets``: mean false
    target candidates the agent set out for per episode. Each is None unless every episode
    of the row carries the field (files older than it).

    ``by_floor``: FLOOR_GROUPS entry -> :class:`FloorGroup` of the row's episodes, and
    ``fail_stairs``: share of episodes that failed on the stairs (:func:`stairs_failure`);
    both None for a row with no episode in a multi-floor home."""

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
    intervals: dict[str, tuple[float, float]]
    confidence: float = CONFIDENCE
    benchmark: str | None = None
    phase_steps: dict[str, float] | None = None
    phase_shares: dict[str, float] | None = None
    llm_fallbacks: float | None = None
    fallback_share: float | None = None
    scorer_kind: str | None = None
    scorer: str | None = None
    privileged: bool = False
    false_targets: float | None = None  # mean false target candidates chased per episode
    source: str | None = None  # the results file(s) the run came from (:func:`run_sources`)
    identity: dict | None = None  # what the run id stands for, from the runs file (voronav.eval.run_settings)
    by_floor: dict[str, FloorGroup] | None = None
    fail_stairs: float | None = None

    @property
    def kind_label(self) -> str:
        """How the row's scorer is marked: "privileged" / "trained" / "" (any other row)."""
        if self.privileged:
            return "privileged"
        return "trained" if self.scorer_kind == "trained" else ""

    def estimate(self, metric: str) -> Estimate | None:
        """The METRICS entry's mean with its interval (None for a missing DTG)."""
        mean = getattr(self, metric)
        return None if mean is None else Estimate(mean, *self.intervals[metric])

    def floor_estimate(self, group: str, metric: str) -> Estimate | None:
        """The FLOOR_METRICS entry's mean with its interval over the FLOOR_GROUPS entry's
        episodes (None for a row without floors, or a group without episodes)."""
        return None if self.by_floor is None else self.by_floor[group].estimates.get(metric)


def load_results_and_sources(paths: Iterable[str | os.PathLike]) -> tuple[list[dict], dict[str, str]]:
    """:func:`load_results` and :func:`run_sources` of ``paths``, each file read once."""
    paths = list(dict.fromkeys(Path(p) for p in paths))
    files = [(p, read_results(p)) for p in paths]
    records = latest_by_key(r for _, rs in files for r in rs)
    if not records:
        raise InputError(f"no episode results in {', '.join(map(str, paths))}")
    return records, _source_names([(p, (r["run"] for r in rs)) for p, rs in files])


def load_results(paths: Iterable[str | os.PathLike]) -> list[dict]:
    """Episode results of all ``paths`` (one record per result key, the last seen);
    ResultsFileError naming file and line on a bad line, InputError when there are none."""
    return load_results_and_sources(paths)[0]


def run_sources(paths: Iterable[str | os.PathLike]) -> dict[str, str]:
    """Run id -> the results file(s) holding its records, by name: each file's name less a
    ``.jsonl`` suffix and less the part before a "_" that every file's name shares
    (``plus-none`` for ``hard_plus-none.jsonl`` among ``hard_*.jsonl``); several files
    joined by ", ". What tells apart the rows of an agent's ablations, whose records carry
    only the agent's name and a run id."""
    return load_results_and_sources(paths)[1]


def _source_names(files: Sequence[tuple[Path, Iterable[str]]]) -> dict[str, str]:
    """:func:`run_sources` of (path, run ids of its records) pairs."""
    stems = [p.name.removesuffix(".jsonl") for p, _ in files]
    shared = os.path.commonprefix(stems) if len(stems) > 1 else ""
    shared = shared[: shared.rfind("_") + 1]
    names: dict[str, list[str]] = {}
    for (_, runs), stem in zip(files, stems):
        for run in dict.fromkeys(runs):
            names.setdefault(run, []).append(stem[len(shared):] or stem)
    return {run: ", ".join(dict.fromkeys(n)) for run, n in names.items()}


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else 0.0


def metric_values(records: Sequence[dict], metric: str) -> np.ndarray:
    """(n,) float per-episode values of a METRICS entry, in record order; for ``dtg`` only
    the episodes whose goal was reachable at the end (the others have no distance)."""
    return np.array([r[metric] for r in records if r[metric] is not None], dtype=float)


def group_rows(records: Iterable[dict]) -> dict[tuple[str, str], list[dict]]:
    """(agent, run) -> its records, in order of first appearance: the report's rows."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in records:
        groups.setdefault((r["agent"], r["run"]), []).append(r)
    return groups


def _warn_mixed_runs(rows: Iterable[tuple[str, str]]) -> None:
    runs: dict[str, list[str]] = {}
    for agent, run in rows:
        runs.setdefault(agent, []).append(run)
    mixed = {agent: rs for agent, rs in runs.items() if len(rs) > 1}
    if mixed:
        which = "; ".join(f"{agent}: {', '.join(rs)}" for agent, rs in mixed.items())
        warnings.warn(f"rows come from different runs of the same agent ({which}): different settings, houses or "
                      "episodes, so they are not comparable episode for episode", MixedRunsWarning, stacklevel=3)


def _scorer_fields(run: str, records: Sequence[dict]) -> tuple[str | None, str | None, bool]:
    """(scorer_kind, scorer, privileged) of one row's records; InputError naming the run and
    the value for a scorer_kind outside SCORER_KINDS ("" or absent: an agent without a scorer)."""
    kinds = sorted({r["scorer_kind"] for r in records if r.get("scorer_kind") not in (None, "")})
    bad = [k for k in kinds if k not in SCORER_KINDS]
    if bad:
        raise InputError(f"run {run}: field 'scorer_kind' should be one of {list(SCORER_KINDS)}, got {bad[0]!r}")
    scorers = sorted({str(r["scorer"]) for r in records if r.get("scorer")})
    privileged = any(r.get("privileged") is True for r in records) or "privileged" in kinds
    return ", ".join(kinds) or None, ", ".join(scorers) or None, privileged


def _estimates(records: Sequence[dict], metrics: Sequence[str], *, confidence: float, n_resamples: int,
               seed: int) -> dict[str, Estimate]:
    """``metrics`` entry -> its mean over ``records`` with its bootstrap interval; none for a
    metric without values (no episode, or DTG where no goal was reachable)."""
    out = {}
    for metric in metrics:
        values = metric_values(records, metric)
        if len(values):
            out[metric] = mean_interval(values, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return out


def _floor_groups(items: Sequence, estimate: Callable[[list], dict[str, Estimate]],
                  group_of: Callable[[object], str] = floor_group) -> dict[str, FloorGroup]:
    """FLOOR_GROUPS entry -> :class:`FloorGroup` of the ``items`` (records, or a comparison's
    pairs) that ``group_of`` puts in it; ``estimate(part)``: FLOOR_METRICS entry -> estimate
    over those items."""
    parts = {group: [x for x in items if group_of(x) == group] for group in FLOOR_GROUPS}
    return {group: FloorGroup(len(part), estimate(part) if part else {}) for group, part in parts.items()}


def summarize(records: Sequence[dict], *, sources: Mapping[str, str] | None = None,
              identities: Mapping[str, dict] | None = None, confidence: float = CONFIDENCE,
              n_resamples: int = N_RESAMPLES, seed: int = SEED) -> list[RunSummary]:
    """One summary per (agent, run), in order of first appearance, privileged rows after all
    the others, with bootstrap intervals (``n_resamples`` resamples from generator ``seed``,
    so the same records give the same intervals). ``sources``: run id -> where its records
    came from (:func:`run_sources`), kept as the rows' ``source``; ``identities``: run id ->
    what it stands for (:func:`voronav.eval.run_settings.run_identities`), kept as the rows'
    ``identity``. A MixedRunsWarning when an agent has rows from several runs."""
    groups = group_rows(records)
    _warn_mixed_runs(groups)
    bootstrap = {"confidence": confidence, "n_resamples": n_resamples, "seed": seed}
    out = []
    for (agent, run), rs in groups.items():
        scorer_kind, scorer, privileged = _scorer_fields(run, rs)
        estimates = _estimates(rs, METRICS, **bootstrap)
        means = {m: est.value for m, est in estimates.items()}
        intervals = {m: (est.lo, est.hi) for m, est in estimates.items()}
        floors = has_floors(rs)
        per_category = {}
        for cat in sorted({r["object_category"] for r in rs}, key=_category_order):
            hits = [r["success"] for r in rs if r["object_category"] == cat]
            per_category[cat] = (len(hits), _mean(hits))
        failures = {c: _mean([(r["failure"] or "success") == c for r in rs]) for c in FAILURE_COLUMNS}
        benchmarks = sorted({r["benchmark"] for r in rs if r.get("benchmark")})
        steps = np.array([r["steps"] for r in rs], dtype=float)
        phase_steps = phase_shares = None
        if all(f"steps_{p}" in r for r in rs for p in STEP_PHASES):
            phase = {p: np.array([r[f"steps_{p}"] for r in rs], dtype=float) for p in STEP_PHASES}
            phase_steps = {p: float(v.mean()) for p, v in phase.items()}
            # Share of all the row's steps, not a mean of per-episode shares: long episodes
            # weigh by their length, as they do in the time the agent spends.
            phase_shares = {p: float(v.sum() / steps.sum()) if steps.sum() else 0.0 for p, v in phase.items()}
        fallbacks = None
        if all("llm_fallbacks" in r for r in rs):
            fallbacks = np.array([r["llm_fallbacks"] for r in rs], dtype=float)
        out.append(RunSummary(
            agent, run, len(rs), success=means["success"], spl=means["spl"], sca=means["sca"], sea=means["sea"],
            dtg=means.get("dtg"), steps=float(steps.mean()), per_category=per_category, failures=failures,
            intervals=intervals, confidence=confidence, benchmark=", ".join(benchmarks) or None,
            phase_steps=phase_steps, phase_shares=phase_shares,
            llm_fallbacks=None if fallbacks is None else float(fallbacks.mean()),
            fallback_share=None if fallbacks is None else float(np.mean(fallbacks > 0)),
            scorer_kind=scorer_kind, scorer=scorer, privileged=privileged,
            false_targets=float(np.mean([r["false_targets"] for r in rs])) if all("false_targets" in r for r in rs)
            else None,
            source=(sources or {}).get(run), identity=(identities or {}).get(run),
            by_floor=_floor_groups(rs, lambda part: _estimates(part, FLOOR_METRICS, **bootstrap)) if floors else None,
            fail_stairs=_mean([stairs_failure(r) for r in rs]) if floors else None,
        ))
    # A stable sort: privileged rows keep their order among themselves, after the others.
    return sorted(out, key=lambda s: s.privileged)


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


def _level(confidence: float) -> str:
    """``0.95`` -> ``"95"``: the interval's name in headers and JSON keys (``ci95``)."""
    return f"{100 * confidence:g}"


def _dtg_text(x: float) -> str:
    return f"{x:.2f}"


def _interval_text(est: Estimate | None, fmt) -> str:
    return "n/a" if est is None else f"{fmt(est.value)} [{fmt(est.lo)}, {fmt(est.hi)}]"


def row_labels(summaries: Sequence[RunSummary], *, with_run: bool = True) -> list[str]:
    """The rows' names: the agent; where an agent has several rows, what tells them apart in
    parentheses: the results file each came from where those differ, else the settings in
    which the runs of one file differ (where their runs files tell), else with ``with_run``
    the run id (tables with a Run column pass False); then the scorer's mark in brackets
    where it has one. ``voronav [privileged]``, ``voronav-plus (plus-none)``,
    ``voronav-plus (agent.plus.unexplored_gain=false)``."""
    groups: dict[tuple[str, str | None], list[int]] = {}
    for i, s in enumerate(summaries):
        groups.setdefault((s.agent, s.source), []).append(i)
    agents = [s.agent for s in summaries]
    sources_of = collections.Counter(agent for agent, _ in groups)
    apart: list[str | None] = [None] * len(summaries)
    for (agent, source), rows in groups.items():
        if agents.count(agent) == 1:
            continue
        if source and len(rows) == 1:
            apart[rows[0]] = source
            continue
        known = [summaries[i].identity for i in rows]
        told = settings_apart(known) if all(known) else [""] * len(rows)
        # The file too where the agent's other rows are named by theirs.
        lead = f"{source}: " if source and sources_of[agent] > 1 else ""
        for i, text in zip(rows, told):
            apart[i] = f"{lead}{text}" if text else (summaries[i].run if with_run else None)
    return [s.agent + (f" ({a})" if a else "") + (f" [{s.kind_label}]" if s.kind_label else "")
            for s, a in zip(summaries, apart)]


def scorer_text(s: RunSummary) -> str:
    """The row's scorer for the Scorer column: kind and backend, "-" when the records carry
    neither; a privileged row says it is not ranked."""
    kind = "privileged" if s.privileged else s.scorer_kind
    text = ": ".join(x for x in (kind, s.scorer) if x) or "-"
    return f"{text} (analysis only, not ranked)" if s.privileged else text


FLOORS_NOTE = ("Same / cross: the episodes whose nearest goal is on the start's floor / on another floor of a "
               "multi-floor home (single-floor homes' episodes count as same-floor); N cross: how many are "
               "cross-floor.")
STAIRS_NOTE = ("Stairs: episodes that failed with the goal on another floor and never reached that floor (counted "
               "in their class too, so the other columns still add up to 100; errors aside).")


def _floor_columns(s: RunSummary) -> list[str]:
    """The main table's floor cells of a row ("-" for a row without floors): Success and SPL
    of the same-floor episodes, the number of cross-floor ones, their Success and SPL."""
    if s.by_floor is None:
        return ["-"] * (2 * len(FLOOR_METRICS) + 1)
    cells = {g: [_interval_text(s.floor_estimate(g, m), _pct) for m in FLOOR_METRICS] for g in FLOOR_GROUPS}
    return [*cells["same"], str(s.by_floor["cross"].n), *cells["cross"]]


def _floor_headers() -> list[str]:
    """Headers of :func:`_floor_columns`: ``Success same``, ``SPL same``, ``N cross``, ..."""
    names = {g: [f"{METRIC_NAMES[m]} {g}" for m in FLOOR_METRICS] for g in FLOOR_GROUPS}
    return [*names["same"], "N cross", *names["cross"]]


PRIVILEGED_NOTE = ("Rows marked [privileged] use a privileged, analysis-only scorer (it reads ground truth a "
                   "deployed agent cannot have): they are listed apart, after the others, and never ranked with them.")


def markdown_report(summaries: Sequence[RunSummary]) -> str:
    """Markdown tables: main metrics with their intervals, where the steps go (when some row
    has the step breakdown), Success by category, failure breakdown. The Benchmark, Scorer
    and LLM fallback columns appear when some row has them; privileged rows come last,
    marked, with a note under the main table. Where some row has episodes in multi-floor
    homes, the main table gains the same-floor / cross-floor columns and the failure
    breakdown the Stairs reading, each with a note."""
    with_benchmark = any(s.benchmark for s in summaries)
    with_floors = any(s.by_floor is not None for s in summaries)
    with_scorer = any(s.scorer_kind or s.scorer or s.privileged for s in summaries)
    with_fallbacks = any(s.llm_fallbacks is not None for s in summaries)
    lead = ["Agent", "Run", *(["Benchmark"] if with_benchmark else []), *(["Scorer"] if with_scorer else [])]
    names = row_labels(summaries, with_run=False)
    rows = []
    for name, s in zip(names, summaries):
        row = [name, s.run, *([s.benchmark or "-"] if with_benchmark else []),
               *([scorer_text(s)] if with_scorer else []), str(s.n),
               *(_interval_text(s.estimate(m), _pct) for m in RATES), _interval_text(s.estimate("dtg"), _dtg_text),
               f"{s.steps:.1f}"]
        if with_fallbacks:
            row += ["-", "-"] if s.llm_fallbacks is None else [f"{s.llm_fallbacks:.2f}", _pct(s.fallback_share)]
        if with_floors:
            row += _floor_columns(s)
        rows.append(row)
    main = _table([*lead, "N", *(METRIC_NAMES[m] for m in METRICS), "Steps",
                   *(["LLM fallbacks", "Episodes with fallbacks"] if with_fallbacks else []),
                   *(_floor_headers() if with_floors else [])],
                  rows, numeric_from=len(lead))
    levels = sorted({_level(s.confidence) for s in summaries})
    text = (f"## Results (percent, {' / '.join(levels)} % bootstrap interval over episodes in brackets; "
            f"DTG in metres)\n\n{main}\n")
    if with_floors:
        text += f"{FLOORS_NOTE}\n\n"
    if any(s.privileged for s in summaries):
        text += f"{PRIVILEGED_NOTE}\n\n"
    if any(s.phase_steps is not None for s in summaries):
        steps = _table(
            ["Agent", "Run", "Steps", *(p.capitalize() for p in STEP_PHASES)],
            [[name, s.run, f"{s.steps:.1f}",
              *("-" if s.phase_steps is None else f"{s.phase_steps[p]:.1f} ({_pct(s.phase_shares[p])})"
                for p in STEP_PHASES)] for name, s in zip(names, summaries)],
            numeric_from=2,
        )
        text += f"## Where the steps go (mean steps per episode, percent of all steps in brackets)\n\n{steps}\n"
    cats = _categories(summaries)
    per_cat = _table(
        ["Agent", "Run", *cats],
        [[name, s.run, *(f"{_pct(s.per_category[c][1])} ({s.per_category[c][0]})" if c in s.per_category else "-"
                        for c in cats)] for name, s in zip(names, summaries)],
        numeric_from=2,
    )
    fails = _table(
        ["Agent", "Run", *(c.capitalize() for c in FAILURE_COLUMNS), *(["Stairs"] if with_floors else []),
         "False targets / ep"],
        [[name, s.run, *(_pct(s.failures[c]) for c in FAILURE_COLUMNS),
          *([("-" if s.fail_stairs is None else _pct(s.fail_stairs))] if with_floors else []),
          "-" if s.false_targets is None else f"{s.false_targets:.2f}"] for name, s in zip(names, summaries)],
        numeric_from=2,
    )
    return (f"{text}## Success by category (percent, episodes in brackets)\n\n{per_cat}\n"
            f"## Failures (percent of episodes)\n\n{fails}" + (f"\n{STAIRS_NOTE}\n" if with_floors else ""))


def _shown(est: Estimate | None, metric: str) -> Estimate | None:
    """``est`` of a METRICS entry in the units the tables show: percent for rates, metres for DTG."""
    return est.scaled(100) if est is not None and metric in RATES else est


def _json_estimate(est: Estimate | None, metric: str, confidence: float, key: str = "mean") -> dict | None:
    """``{key: value, "ci95": [lo, hi]}`` of a METRICS entry's estimate in the units the tables
    show (the interval's key names ``confidence``); None for no estimate."""
    est = _shown(est, metric)
    return None if est is None else {key: est.value, f"ci{_level(confidence)}": [est.lo, est.hi]}


def _json_floors(groups: Mapping[str, FloorGroup] | None, confidence: float, key: str = "mean") -> dict | None:
    """FLOOR_GROUPS entry -> ``{"n": episodes, <FLOOR_METRICS entry>: _json_estimate}``; None for None."""
    if groups is None:
        return None
    return {g: {"n": fg.n, **{m: _json_estimate(fg.estimates.get(m), m, confidence, key) for m in FLOOR_METRICS}}
            for g, fg in groups.items()}


def json_rows(summaries: Sequence[RunSummary]) -> list[dict]:
    """One JSON-ready dict per row: ``agent``, ``run``, ``benchmark``, ``n``, ``steps`` and,
    per METRICS entry, ``{"mean": m, "ci95": [lo, hi]}`` (rates in percent, DTG in metres;
    None for a missing DTG; the key names the confidence level); ``steps_breakdown``:
    phase -> ``{"mean": steps, "share": percent}`` and ``llm_fallbacks``:
    ``{"mean": m, "episodes": percent with any}``, None where the records lack them;
    ``per_category``: category -> ``{"n": episodes, "success": percent}``; ``failures``:
    FAILURE_COLUMNS entry -> percent of episodes; ``scorer_kind``, ``scorer`` (None where
    the records carry none), ``privileged`` (such rows come last and are not ranked) and
    ``source`` (the results file(s) of the run; None where not given). Where some row has
    episodes in multi-floor homes, every row also has ``by_floor``: FLOOR_GROUPS entry ->
    ``{"n": episodes, "success": ..., "spl": ...}`` (as the overall ones; None where an
    entry has no episode) and ``fail_stairs``: percent of episodes that failed on the
    stairs, both None for a row without floors."""
    with_floors = any(s.by_floor is not None for s in summaries)
    rows = []
    for s in summaries:
        row = {"agent": s.agent, "run": s.run, "benchmark": s.benchmark, "n": s.n, "steps": s.steps,
               "scorer_kind": s.scorer_kind, "scorer": s.scorer, "privileged": s.privileged, "source": s.source}
        for metric in METRICS:
            row[metric] = _json_estimate(s.estimate(metric), metric, s.confidence)
        row["steps_breakdown"] = None if s.phase_steps is None else {
            p: {"mean": s.phase_steps[p], "share": 100 * s.phase_shares[p]} for p in STEP_PHASES}
        row["llm_fallbacks"] = None if s.llm_fallbacks is None else {
            "mean": s.llm_fallbacks, "episodes": 100 * s.fallback_share}
        row["per_category"] = {c: {"n": n, "success": 100 * rate} for c, (n, rate) in s.per_category.items()}
        row["failures"] = {c: 100 * s.failures[c] for c in FAILURE_COLUMNS}
        if with_floors:
            row["by_floor"] = _json_floors(s.by_floor, s.confidence)
            row["fail_stairs"] = None if s.fail_stairs is None else 100 * s.fail_stairs
        rows.append(row)
    return rows


def write_csv(summaries: Sequence[RunSummary], path: str | os.PathLike) -> Path:
    """The report's numbers as one CSV row per (agent, run): rates as fractions in [0, 1],
    first the columns of older reports (agent, run, n, the means, steps), then
    ``benchmark``, each metric's interval as ``<metric>_lo`` / ``<metric>_hi``,
    ``steps_<phase>`` mean steps and ``share_<phase>`` fractions of all steps,
    ``llm_fallbacks`` (mean) and ``llm_fallback_episodes`` (share), ``success_<category>`` /
    ``n_<category>`` per category, ``failure_<class>`` shares, then ``scorer_kind``,
    ``scorer``, ``privileged`` (1 for a privileged row, listed last) and ``source``; where
    some row has episodes in multi-floor homes, then per FLOOR_GROUPS entry ``n_<group>_floor``
    and ``<metric>_<group>_floor`` with ``_lo`` / ``_hi`` for Success and SPL, and
    ``fail_stairs`` (share of episodes). Empty cells where a row has no value."""
    cats = _categories(summaries)
    with_floors = any(s.by_floor is not None for s in summaries)
    names = [("dtg_m" if m == "dtg" else m) for m in METRICS]
    header = ["agent", "run", "n", *names, "steps", "benchmark", *(f"{m}_{k}" for m in names for k in ("lo", "hi")),
              *(f"{k}_{p}" for k in ("steps", "share") for p in STEP_PHASES), "llm_fallbacks", "llm_fallback_episodes",
              *(f"{k}_{c}" for c in cats for k in ("n", "success")), *(f"failure_{c}" for c in FAILURE_COLUMNS),
              "scorer_kind", "scorer", "privileged", "source"]
    if with_floors:
        header += [*(name for g in FLOOR_GROUPS for name in (
            f"n_{g}_floor", *(f"{m}_{g}_floor{k}" for m in FLOOR_METRICS for k in ("", "_lo", "_hi")))), "fail_stairs"]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for s in summaries:
            estimates = [s.estimate(m) for m in METRICS]
            means = ["" if e is None else e.value for e in estimates]
            intervals = [x for e in estimates for x in (("", "") if e is None else (e.lo, e.hi))]
            phases = [""] * (2 * len(STEP_PHASES)) if s.phase_steps is None else \
                [*(s.phase_steps[p] for p in STEP_PHASES), *(s.phase_shares[p] for p in STEP_PHASES)]
            fallbacks = ["", ""] if s.llm_fallbacks is None else [s.llm_fallbacks, s.fallback_share]
            per_cat = []
            for c in cats:
                n, rate = s.per_category.get(c, (0, None))
                per_cat += [n, "" if rate is None else rate]
            floors = []
            if with_floors:
                for g in FLOOR_GROUPS:
                    floors.append("" if s.by_floor is None else s.by_floor[g].n)
                    for m in FLOOR_METRICS:
                        e = s.floor_estimate(g, m)
                        floors += ["", "", ""] if e is None else [e.value, e.lo, e.hi]
                floors.append("" if s.fail_stairs is None else s.fail_stairs)
            w.writerow([s.agent, s.run, s.n, *means, s.steps, s.benchmark or "", *intervals, *phases, *fallbacks,
                        *per_cat, *(s.failures[c] for c in FAILURE_COLUMNS), s.scorer_kind or "", s.scorer or "",
                        int(s.privileged), s.source or "", *floors])
    return path


@dataclass(frozen=True)
class Side:
    """One side of a comparison: the file, and the agent and run taken from it."""

    path: str
    agent: str
    run: str
    n: int  # episodes of that run in the file


@dataclass(frozen=True)
class Comparison:
    """B - A on the episodes both runs hold (same scene, episode id and episode content).

    ``only_a`` / ``only_b``: episodes of one side left out; ``differing``: ids both sides
    hold whose episodes differ (another episode file or sampling seed), also left out.
    ``diffs``: METRICS entry -> mean per-episode difference B - A with its paired
    bootstrap interval (rates as fractions, DTG in metres over the ``n_dtg`` pairs where
    both ends had a distance; no ``dtg`` entry when there is none). ``wins_a`` /
    ``wins_b`` / ``ties``: episodes by SPL. ``by_floor``: where some pair is of a
    multi-floor home, FLOOR_GROUPS entry -> :class:`FloorGroup` of the pairs in it, the
    differences of Success and SPL; else None."""

    a: Side
    b: Side
    n: int
    only_a: int
    only_b: int
    differing: int
    diffs: dict[str, Estimate]
    n_dtg: int
    wins_a: int
    wins_b: int
    ties: int
    confidence: float = CONFIDENCE
    by_floor: dict[str, FloorGroup] | None = None


def select_run(records: Sequence[dict], path: str | os.PathLike, run: str | None, flag: str) -> list[dict]:
    """The records of one run of a file: ``run`` if given, else the file's only run.
    InputError naming the file and its runs when ``run`` is not there, or when the file
    holds several and none was picked (``flag``: the option that picks one)."""
    groups = group_rows(records)
    runs = ", ".join(f"{r} ({agent}, {len(rs)} episodes)" for (agent, r), rs in groups.items())
    if run is None:
        if len(groups) > 1:
            raise InputError(f"{path} holds {len(groups)} runs: {runs}; pick one with {flag} RUN")
        return next(iter(groups.values()))
    picked = [r for r in records if r["run"] == run]
    if not picked:
        raise InputError(f"{path} holds no run {run!r}; its runs: {runs}")
    return picked


def compare(a: Sequence[dict], b: Sequence[dict], *, path_a: str = "A", path_b: str = "B",
            confidence: float = CONFIDENCE, n_resamples: int = N_RESAMPLES, seed: int = SEED) -> Comparison:
    """Paired comparison of two runs' records (each one run, as :func:`select_run` gives).

    Episodes pair by (scene_id, episode_id) when their episode digests agree too: the same
    id with another digest is another episode (ids repeat across episode files and
    sampling seeds), so such pairs are left out and counted. InputError when no episode
    pairs."""
    by_id_a = {(r["scene_id"], r["episode_id"]): r for r in a}
    by_id_b = {(r["scene_id"], r["episode_id"]): r for r in b}
    common = [k for k in by_id_a if k in by_id_b]
    pairs = [(by_id_a[k], by_id_b[k]) for k in common if by_id_a[k]["episode_digest"] == by_id_b[k]["episode_digest"]]
    sides = [Side(str(path), rs[0]["agent"], rs[0]["run"], len(rs)) for path, rs in ((path_a, a), (path_b, b))]
    if not pairs:
        why = f": the {len(common)} ids they share are different episodes" if common else ""
        raise InputError(f"{path_a} (run {sides[0].run}) and {path_b} (run {sides[1].run}) hold no episode in "
                         f"common{why}")
    bootstrap = {"confidence": confidence, "n_resamples": n_resamples, "seed": seed}
    diffs = _paired_differences(pairs, METRICS, **bootstrap)
    # Both sides of a pair are one episode (their digests agree), so A's record tells its floors.
    by_floor = _floor_groups(pairs, lambda part: _paired_differences(part, FLOOR_METRICS, **bootstrap),
                             group_of=lambda pair: floor_group(pair[0])) if has_floors(ra for ra, _ in pairs) else None
    spl = np.array([(ra["spl"], rb["spl"]) for ra, rb in pairs], dtype=float)
    # SPL is computed by the same formula on both sides; differences below 1e-9 are rounding.
    delta = np.where(np.abs(spl[:, 1] - spl[:, 0]) <= 1e-9, 0.0, spl[:, 1] - spl[:, 0])
    n_dtg = sum(ra["dtg"] is not None and rb["dtg"] is not None for ra, rb in pairs)
    return Comparison(sides[0], sides[1], len(pairs), only_a=len(by_id_a) - len(common),
                      only_b=len(by_id_b) - len(common), differing=len(common) - len(pairs), diffs=diffs, n_dtg=n_dtg,
                      wins_a=int(np.sum(delta < 0)), wins_b=int(np.sum(delta > 0)), ties=int(np.sum(delta == 0)),
                      confidence=confidence, by_floor=by_floor)


def _paired_differences(pairs: Sequence[tuple[dict, dict]], metrics: Sequence[str], *, confidence: float,
                        n_resamples: int, seed: int) -> dict[str, Estimate]:
    """``metrics`` entry -> mean difference B - A over the (A, B) record ``pairs`` where both
    have a value, with its paired bootstrap interval; none for a metric without such a pair."""
    out = {}
    for metric in metrics:
        both = [(ra[metric], rb[metric]) for ra, rb in pairs if ra[metric] is not None and rb[metric] is not None]
        if both:
            va, vb = np.array(both, dtype=float).T
            out[metric] = difference_interval(va, vb, confidence=confidence, n_resamples=n_resamples, seed=seed)
    return out


def compare_json(c: Comparison) -> dict:
    """The comparison as one JSON-ready dict: ``n``, ``left_out`` (``a``, ``b``,
    ``differing``), ``a`` / ``b`` (file, agent, run, episodes), per METRICS entry
    ``{"diff": d, "ci95": [lo, hi]}`` (rates in percent points, DTG in metres with its own
    ``n``; None without pairs), ``wins`` (``a``, ``b``, ``ties`` by SPL); where some pair is
    of a multi-floor home, ``by_floor``: FLOOR_GROUPS entry -> ``{"n": pairs, "success":
    ..., "spl": ...}`` with the differences as above (None where the entry has no pair)."""
    out = {"n": c.n, "left_out": {"a": c.only_a, "b": c.only_b, "differing": c.differing},
           "a": asdict(c.a), "b": asdict(c.b)}
    for metric in METRICS:
        out[metric] = _json_estimate(c.diffs.get(metric), metric, c.confidence, key="diff")
    if out["dtg"] is not None:
        out["dtg"]["n"] = c.n_dtg
    out["wins"] = {"a": c.wins_a, "b": c.wins_b, "ties": c.ties}
    if c.by_floor is not None:
        out["by_floor"] = _json_floors(c.by_floor, c.confidence, key="diff")
    return out


def compare_text(c: Comparison) -> str:
    """The comparison for reading: both sides, what was left out, a Markdown table of the
    differences B - A with their intervals (in multi-floor homes also of Success and SPL on
    the same-floor and the cross-floor episodes apart), and SPL wins."""
    lines = [f"A: {c.a.path}: {c.a.agent}, run {c.a.run}, {c.a.n} episodes",
             f"B: {c.b.path}: {c.b.agent}, run {c.b.run}, {c.b.n} episodes",
             f"{c.n} episodes in both; left out: {c.only_a} only in A, {c.only_b} only in B"
             + (f", {c.differing} with the same id but a different episode" if c.differing else ""), ""]
    rows = []
    lines_of = [(METRIC_NAMES[m], m, c.diffs.get(m)) for m in METRICS]
    for g, fg in (c.by_floor or {}).items():
        lines_of += [(f"{METRIC_NAMES[m]}, {g}-floor ({fg.n} episodes)", m, fg.estimates.get(m)) for m in FLOOR_METRICS]
    for name, metric, est in lines_of:
        est = _shown(est, metric)
        if est is not None:
            spec = "+.1f" if metric in RATES else "+.2f"
            note = f" ({c.n_dtg} episodes with a distance at both ends)" if metric == "dtg" and c.n_dtg < c.n else ""
            rows.append([name, format(est.value, spec), f"[{est.lo:{spec}}, {est.hi:{spec}}]{note}"])
    table = _table(["Metric", "B - A", f"{_level(c.confidence)} % paired interval"], rows, numeric_from=1)
    return ("\n".join(lines) + "\nMean per-episode difference B - A (percent points; DTG in metres, lower is "
            f"better), paired bootstrap over episodes:\n\n{table}\n"
            f"SPL per episode: B better in {c.wins_b}, A better in {c.wins_a}, tied in {c.ties}\n")
