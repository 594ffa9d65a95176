"""The ``voronav`` command. Each subcommand parses its arguments here and calls one
function of the package that does the work; nothing below reads a global namespace."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import warnings
from pathlib import Path


# Exit status of every command (the README's "Exit status"); eval uses them all.
EXIT_OK = 0
EXIT_FAILED_EPISODES = 1  # eval: some or all episodes ended with an error (recorded)
EXIT_INPUT = 2  # bad input: settings, files, agent, no episodes
EXIT_STOPPED = 3  # eval stopped early: LLM endpoint unusable, workers lost, no progress (eval.stall_timeout_s)
EXIT_LOCKED = 4  # eval: another run is writing the results file
EXIT_INTERRUPTED = 130  # Ctrl-C


def _non_negative(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def _parse_rc(text: str) -> tuple[int, int]:
    try:
        row, col = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--agent expects ROW,COL (two integers), got {text!r}") from None
    return row, col


def _cmd_episodes(args: argparse.Namespace) -> int:
    from voronav.settings import load_settings
    from voronav.sim.episodes import sample_episodes, save_episodes
    from voronav.sim.sources import load_houses

    settings = load_settings(args.config, args.set)
    houses = load_houses(args.houses, settings.generator)
    dataset = sample_episodes(houses, args.per_house, args.seed, settings.episodes)
    save_episodes(dataset, args.out)
    print(f"wrote {len(dataset.episodes)} episodes from {len(houses)} houses to {args.out}")
    return 0


def _cmd_prior_fit(args: argparse.Namespace) -> int:
    from voronav.reasoning.cooccurrence import fit_prior
    from voronav.settings import load_settings
    from voronav.sim.sources import iter_houses

    settings = load_settings(args.config, args.set)
    prior = fit_prior(iter_houses(args.houses, settings.generator), near_m=args.near_m, source=str(args.houses))
    prior.save(args.out)
    print(f"wrote the co-occurrence prior of {prior.houses} houses (goal within {prior.near_m:g} m or in the same "
          f"room) to {args.out}")
    return 0


def _cmd_houses(args: argparse.Namespace) -> int:
    from voronav.settings import load_settings
    from voronav.sim.procthor_export import export_houses, house_summary

    settings = load_settings(args.config, args.set)

    def line(house) -> None:
        print(json.dumps(house_summary(house)), flush=True)

    summary = export_houses(args.houses, args.out, settings.generator, each=line if args.json else None)
    # With --json stdout holds only the houses' lines; the summary goes to stderr.
    print(summary.line() + (f"; wrote {args.out}" if args.out else ""), file=sys.stderr if args.json else sys.stdout)
    return 0


def _cmd_show(args: argparse.Namespace) -> int:
    from voronav.settings import load_settings
    from voronav.viz.house_plot import write_house_pictures

    settings = load_settings(args.config, args.set)
    paths = write_house_pictures(args.houses, Path(args.out), settings, episodes=args.episodes, limit=args.limit, seed=args.seed)
    for p in paths:
        print(p)
    return 0


def _cmd_rvg(args: argparse.Namespace) -> int:
    from voronav.graph.command import rvg_command

    result = rvg_command(args.map, args.agent, cell_m=args.cell_size, out=args.out)
    if args.json:
        print(json.dumps(result))
    else:
        n_expl = sum(1 for n in result["nodes"] if n["exploratory"])
        print(f"{len(result['nodes'])} nodes ({n_expl} exploratory), {len(result['edges'])} edges, "
              f"{len(result['exploratory_paths'])} exploratory paths")
        if args.out:
            print(f"picture: {args.out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from voronav.bench import run_bench
    from voronav.settings import load_settings

    settings = load_settings(args.config, args.set)
    result = run_bench(settings, houses=args.houses, repeats=args.repeats)
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key:>20}: {value}")
    if result.get("episode_identical") is False:  # the cheap frames changed the episode: a bug, not a timing
        print("voronav bench: the episode with env.full_frames=true differs from the one without "
              "(episode_identical false)", file=sys.stderr)
        return 1
    return 0


@contextlib.contextmanager
def _brief_warnings(command: str):
    """Within it, warnings print as one line each ("voronav eval: warning: ..."), without the source line."""

    def show(message, category, filename, lineno, file=None, line=None):
        print(f"voronav {command}: warning: {message}", file=file or sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        yield


def _cmd_eval(args: argparse.Namespace) -> int:
    from voronav.api import default_results_path, evaluate_task, load_task
    from voronav.errors import FatalError
    from voronav.eval.parallel import StalledError, WorkerError
    from voronav.eval.results import ResultsFileLocked
    from voronav.eval.runner import DEFAULT_AGENT

    overrides = list(args.set)
    for flag, field in ((args.llm, "backend"), (args.llm_base_url, "base_url"), (args.llm_cache, "cache_path")):
        if flag is not None:
            overrides.append(f"reasoning.{field}={json.dumps(flag)}")
    if args.save_video:
        overrides.append("agent.navigator.record_frames=true")
    task = load_task(benchmark=args.benchmark, houses=args.houses, episodes=args.episodes, per_house=args.per_house,
                     episode_seed=args.episode_seed, settings=args.config, overrides=overrides)
    agent = args.agent or DEFAULT_AGENT
    out = args.out or default_results_path(agent)
    on_episode = None
    if args.save_viz:
        from voronav.viz.episode_plot import EpisodeVisualizer

        on_episode = EpisodeVisualizer(args.save_viz, task.settings.agent.rvg, video=args.save_video)
    try:
        summary = evaluate_task(agent, task, out, limit=args.limit, seed=args.seed, workers=args.workers,
                                ray_address=args.ray, retry_errors=args.retry_errors, wait=args.wait,
                                progress=not args.quiet, on_episode=on_episode)
    except KeyboardInterrupt:
        print(f"voronav eval: interrupted; the finished episodes are in {out}, run the same command to resume",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    except StalledError as exc:
        print(f"voronav eval: error: {exc}; the finished episodes are in {out}: run the same command to resume "
              "(a larger eval.stall_timeout_s waits longer)", file=sys.stderr)
        return EXIT_STOPPED
    except (FatalError, WorkerError) as exc:
        print(f"voronav eval: error: {exc}; the finished episodes are in {out}: fix that and run the same command "
              "to resume", file=sys.stderr)
        return EXIT_STOPPED
    except ResultsFileLocked as exc:
        print(f"voronav eval: error: {exc}", file=sys.stderr)
        return EXIT_LOCKED
    print(f"{summary.total} episodes (run {summary.run}): {summary.completed} run now, {summary.skipped} already in "
          f"{summary.out}, {summary.errors} errors; Success {100 * summary.success:.1f}, SPL {100 * summary.spl:.1f}")
    return _eval_status(summary)


def _eval_status(summary) -> int:
    """Exit status of a finished evaluation (see the README's "Exit status"), with the reason
    on stderr when it is not 0."""
    if summary.total == 0:
        print("voronav eval: error: no episodes to run (--limit 0?)", file=sys.stderr)
        return EXIT_INPUT
    if summary.failed:
        what = "every episode" if summary.failed == summary.total else f"{summary.failed} of {summary.total} episodes"
        print(f"voronav eval: error: {what} ended with an error (first: {summary.first_error}); their records in "
              f"{summary.out} say why ('error'); --retry-errors runs them again", file=sys.stderr)
        return EXIT_FAILED_EPISODES
    return EXIT_OK


def _bootstrap_options(args: argparse.Namespace) -> dict:
    """--resamples / --seed as keyword arguments, only those given (the rest keep the library's defaults)."""
    return {k: v for k, v in (("n_resamples", args.resamples), ("seed", args.seed)) if v is not None}


def _cmd_report(args: argparse.Namespace) -> int:
    from voronav.errors import InputError
    from voronav.eval.report import (
        json_rows,
        load_results_and_sources,
        markdown_report,
        summarize,
        write_csv,
    )
    from voronav.eval.run_settings import run_identities

    if args.viz and not args.html:
        raise InputError("--viz names pictures for the page: it needs --html DIR")
    records, sources = load_results_and_sources(args.results)
    summaries = summarize(records, sources=sources, identities=run_identities(args.results),
                          **_bootstrap_options(args))
    if args.json:
        for row in json_rows(summaries):
            print(json.dumps(row))
    else:
        print(markdown_report(summaries), end="")
    # With --json, stdout holds only the JSON lines.
    notes = sys.stderr if args.json else sys.stdout
    if args.csv:
        write_csv(summaries, args.csv)
        print(f"\nwrote {args.csv}", file=notes)
    if args.plot:
        from voronav.viz.report_plot import save_report_plot

        save_report_plot(args.plot, summaries, records)
        print(f"\nwrote {args.plot}", file=notes)
    if args.html:
        from voronav.eval.html_report import write_html_report

        index = write_html_report(args.html, summaries, records, viz_dirs=args.viz, **_bootstrap_options(args))
        print(f"\nwrote {index} (open it in a browser; it needs no server)", file=notes)
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from voronav.eval.report import (
        compare,
        compare_json,
        compare_text,
        load_results,
        select_run,
    )

    a = select_run(load_results([args.a]), args.a, args.run_a, "--run-a")
    b = select_run(load_results([args.b]), args.b, args.run_b, "--run-b")
    result = compare(a, b, path_a=args.a, path_b=args.b, **_bootstrap_options(args))
    if args.json:
        print(json.dumps(compare_json(result)))
    else:
        print(compare_text(result), end="")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="voronav", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    def with_config(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
        p.add_argument("--config", help="YAML settings file (see `voronav config`)")
        p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                       help="override one setting, e.g. --set env.camera.width=160 (repeatable)")
        return p

    p = with_config(sub.add_parser("episodes", help="sample ObjectNav episodes (Habitat layout) from houses"))
    p.add_argument("houses", help="house .json, directory, split .jsonl.gz, or generated:N[:SEED]")
    p.add_argument("--per-house", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", required=True, help="output EPISODES.json.gz")
    p.set_defaults(func=_cmd_episodes)

    prior = sub.add_parser("prior", help="the co-occurrence prior of goals and objects (the 'prior' scorer)")
    p = with_config(prior.add_subparsers(dest="prior_command", required=True).add_parser(
        "fit", help="fit it on houses: how often each goal lies near, or in the room of, each object type"))
    p.add_argument("houses", help="house .json, directory, split .jsonl.gz, generated:N[:SEED] or generated-large:N[:SEED]")
    p.add_argument("--out", required=True, help="output PRIOR.json (use it with --llm prior --set reasoning.prior_path=...)")
    p.add_argument("--near-m", type=float, default=3.0, help="a goal this close to an object counts as near it (m)")
    p.set_defaults(func=_cmd_prior_fit)

    p = with_config(sub.add_parser("houses", help="write any house source as ProcTHOR house JSON, one house per line"))
    p.add_argument("houses", help="house .json, directory, split .jsonl.gz, generated:N[:SEED], generated-large:N[:SEED] "
                                  "or generated-multifloor:N[:SEED]")
    p.add_argument("--out", default=None, help="output HOUSES.jsonl.gz (default: only print the summary)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON line per house (id, floors, rooms, floor_area_m2, rooms_per_floor, stairs, ...) "
                        "instead of the summary, which goes to stderr")
    p.set_defaults(func=_cmd_houses)

    p = with_config(sub.add_parser("show", help="top-down picture of houses (every floor) and the first RGB/depth/semantic "
                                                "frames of a single-floor house"))
    p.add_argument("houses", help="house .json, directory, split .jsonl.gz, generated:N[:SEED], generated-large:N[:SEED] "
                                  "or generated-multifloor:N[:SEED]")
    p.add_argument("--out", default="out/show", help="output directory for PNGs")
    p.add_argument("--episodes", help="episode file to take the start and goals from (default: sample one)")
    p.add_argument("--limit", type=int, default=1, help="number of houses to draw")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=_cmd_show)

    p = sub.add_parser("rvg", help="extract the Reduced Voronoi Graph of an occupancy map .npy")
    p.add_argument("map", help="2D integer .npy: 0 unexplored, 1 free, 2 obstacle; row 0 at the top")
    p.add_argument("--agent", type=_parse_rc, required=True, metavar="ROW,COL")
    p.add_argument("--cell-size", type=float, default=0.05, help="metres per cell")
    p.add_argument("--out", help="write a PNG picture here")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_rvg)

    p = with_config(sub.add_parser("bench", help="median milliseconds per pipeline stage"))
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--houses", default=None, help="house source (default: the large benchmark's houses, generated-large:16:0)")
    p.add_argument("--repeats", type=int, default=30)
    p.set_defaults(func=_cmd_bench)

    p = with_config(sub.add_parser("eval", help="run an agent on ObjectNav episodes, append results to RESULTS.jsonl"))
    p.add_argument("--benchmark", default=None, metavar="NAME",
                   help="a named benchmark tier: small (the default without --houses/--episodes) or large; "
                        "it fixes houses, episodes and their settings (see voronav/eval/benchmarks.py)")
    p.add_argument("--houses", default=None,
                   help="house .json, directory, split .jsonl.gz, generated:N[:SEED] or generated-large:N[:SEED] "
                        "(default: the large benchmark, generated-large:16:0)")
    p.add_argument("--episodes", default=None, help="EPISODES.json.gz to run (default: sample --per-house per house)")
    p.add_argument("--per-house", type=int, default=None, help="episodes sampled per house without --episodes (default 2)")
    p.add_argument("--episode-seed", type=int, default=None,
                   help="seed of the episode sampling without --episodes (default 0)")
    p.add_argument("--agent", default=None,
                   help="agent name (default voronav), a voronav.agents entry point, or MODULE:ATTR of a factory "
                        "settings -> Agent (docs/agents.md)")
    p.add_argument("--limit", type=_non_negative, default=None, help="run only the first N episodes")
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default 1), or Ray actors with --ray (default: one per cluster CPU)")
    p.add_argument("--seed", type=int, default=0, help="run seed; each episode's agent seed derives from it")
    p.add_argument("--ray", default=None, metavar="ADDRESS", help="run on Ray: 'local' or a cluster address")
    p.add_argument("--retry-errors", action="store_true", help="run again episodes whose result is an error")
    p.add_argument("--wait", action="store_true",
                   help="when another run writes --out, wait for it to finish instead of exiting (status 4)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default=None, help="RESULTS.jsonl to append to (default: results/<agent>.jsonl)")
    p.add_argument("--llm", default=None, metavar="BACKEND",
                   help="semantic scorer: minilm (offline, zero-shot, default), openai:MODEL (key from "
                        "OPENAI_API_KEY), local[:PATH] (a GGUF model on this machine, the local-llm extra), none "
                        "(semantics off), prior (co-occurrence prior fitted on houses: trained), oracle (true goal "
                        "distances: privileged, analysis only), or MODULE:ATTR / a voronav.scorers entry point "
                        "(a factory settings -> SemanticScorer of your own)")
    p.add_argument("--llm-base-url", default=None, metavar="URL", help="OpenAI-compatible endpoint (vLLM, Ollama, ...)")
    p.add_argument("--llm-cache", default=None, metavar="PATH", help="SQLite response cache file")
    p.add_argument("--save-viz", default=None, metavar="DIR",
                   help="write a PNG per episode (agent map, RVG, trajectory, truth) and the decision log")
    p.add_argument("--save-video", action="store_true", help="with --save-viz: also an MP4 of the RGB frames")
    p.set_defaults(func=_cmd_eval)

    def with_bootstrap(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
        # Defaults stay None (see _bootstrap_options): voronav.eval.stats holds them, and
        # importing it here would load scipy.stats (0.6 s) for every command.
        p.add_argument("--resamples", type=int, default=None, help="bootstrap resamples per interval (default 9999)")
        p.add_argument("--seed", type=int, default=None,
                       help="seed of the bootstrap; same seed, same intervals (default 0)")
        return p

    p = with_bootstrap(sub.add_parser(  # argparse %-formats help: "%%" is a percent sign
        "report", help="Markdown tables (Success, SPL, SCA, SEA, DTG with 95 %% intervals, steps, failures), "
                       "optionally a CSV, a plot or a static HTML page"))
    p.add_argument("results", nargs="+", help="RESULTS.jsonl files")
    p.add_argument("--csv", default=None, help="also write the numbers to this CSV file")
    p.add_argument("--json", action="store_true", help="print one JSON object per row instead of the tables")
    p.add_argument("--plot", default=None, metavar="FILE.png",
                   help="also draw Success and SPL with intervals, and against start distance, to this PNG")
    p.add_argument("--html", default=None, metavar="DIR",
                   help="also write a static results page, DIR/index.html (tables, paired differences, a sortable "
                        "episode table, pictures side by side); opens from disk")
    p.add_argument("--viz", action="append", default=[], metavar="DIR",
                   help="with --html: a `voronav eval --save-viz` directory whose pictures the page links (repeatable)")
    p.set_defaults(func=_cmd_report)

    p = with_bootstrap(sub.add_parser(
        "compare", help="paired comparison B - A of two runs on the episodes both hold, with 95 %% intervals"))
    p.add_argument("a", help="RESULTS.jsonl of run A")
    p.add_argument("b", help="RESULTS.jsonl of run B")
    p.add_argument("--run-a", default=None, metavar="RUN", help="the run of A to take when A holds several")
    p.add_argument("--run-b", default=None, metavar="RUN", help="the run of B to take when B holds several")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cmd_compare)

    llm = sub.add_parser("llm", help="the language model of the local scorer backend")
    p = with_config(llm.add_subparsers(dest="llm_command", required=True).add_parser(
        "serve", help="serve a local GGUF model (llama.cpp's OpenAI-compatible server) on 127.0.0.1 until Ctrl-C"))
    p.add_argument("--model", default=None, metavar="PATH",
                   help="GGUF model file (default: Gemma 3 270M of the local-llm extra, the --llm local model)")
    p.add_argument("--port", type=_non_negative, default=0, help="TCP port (default: a free one)")
    p.add_argument("--log", default="~/.cache/voronav/llm-server.log", metavar="PATH",
                   help="the server's output (appended)")
    p.set_defaults(func=_cmd_llm_serve)

    p = with_config(sub.add_parser("config", help="print the effective settings as YAML"))
    p.set_defaults(func=_cmd_config)
    return parser


def _cmd_llm_serve(args: argparse.Namespace) -> int:
    import dataclasses
    import signal

    from voronav.errors import FatalError
    from voronav.reasoning.local_server import LocalServer
    from voronav.settings import load_settings

    reasoning = load_settings(args.config, args.set).reasoning
    reasoning = dataclasses.replace(reasoning, backend="local" + (f":{args.model}" if args.model else ""))
    server = LocalServer.for_config(reasoning, Path(args.log).expanduser(), port=args.port)
    try:
        server.start()
    except KeyboardInterrupt:
        server.stop()
        return EXIT_INTERRUPTED
    except FatalError as exc:
        print(f"voronav llm: error: {exc}", file=sys.stderr)
        return EXIT_STOPPED
    print(f"serving {server.model.path} as model {server.model.name!r} at {server.base_url} (log: {server.log_path}); "
          f"Ctrl-C stops it", flush=True)
    print(f"  voronav eval --llm {reasoning.backend} --llm-base-url {server.base_url} ...", flush=True)

    def terminated(signum, frame):  # a SIGTERM (a service manager, kill) stops it like Ctrl-C
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, terminated)
    try:
        code = server.process.wait()
    except KeyboardInterrupt:
        server.stop()
        return EXIT_OK
    server.stop()
    print(f"voronav llm: error: the server exited with status {code}: {server.log_tail()}", file=sys.stderr)
    return EXIT_STOPPED


def _cmd_config(args: argparse.Namespace) -> int:
    import yaml

    from voronav.config import to_dict
    from voronav.settings import load_settings

    print(yaml.safe_dump(to_dict(load_settings(args.config, args.set)), sort_keys=False), end="")
    return 0


def main(argv: list[str] | None = None) -> int:
    from voronav.config import ConfigError

    args = build_parser().parse_args(argv)
    try:
        # Warnings of any step (e.g. a house's skipped assets while loading) print as one line each.
        with _brief_warnings(args.command):
            return args.func(args)
    except (ConfigError, FileNotFoundError, ValueError, KeyError) as exc:
        # Input errors are the user's to fix: one clear line, no traceback.
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"voronav {args.command}: error: {message}", file=sys.stderr)
        return EXIT_INPUT


if __name__ == "__main__":
    sys.exit(main())
