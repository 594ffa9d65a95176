"""Backends that run houses' episodes and stream their results back: in this process, in
worker processes, or as Ray actors.

Each backend takes a picklable ``runner`` (:class:`voronav.eval.runner.EpisodeRunner`: it
offers ``make_agent()`` and ``run_house(house, episodes, agent)``, which yields one result
dict per episode) and a list of (house, episodes) chunks, and returns an iterator over the
results in completion order. A worker builds one agent and, per chunk, one env, so a
house's scene mesh and navigable grid are built once per chunk (worker processes take one
episode at a time, :func:`run_processes`). Closing the iterator (or an interrupt while
waiting on it) stops the workers; results already yielded are kept.

Ray is an optional dependency (``pip install 'voronav[ray]'``), imported only by
:func:`run_ray`. The Ray workers must be able to import voronav (and any agent factory
given as MODULE:ATTR): on a cluster, install the package on every node.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import queue
import signal
import traceback
import warnings
from collections.abc import Iterator, Sequence
from typing import Any

from voronav.errors import InputError

Chunk = tuple[Any, Sequence[Any]]  # (House, episodes of that house)
_POLL_S = 0.5  # how often the parent checks that its workers are alive while waiting
# What sizes the thread pools of the numerical libraries a worker loads, read as each loads:
# OpenMP (torch, scikit-learn), OpenBLAS (numpy, scipy), MKL.
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


class WorkerError(RuntimeError):
    """Workers could not build the agent, or died before finishing their episodes."""


def run_in_process(runner, chunks: Sequence[Chunk]) -> Iterator[dict]:
    """Results of all chunks, run one after the other in this process with one agent."""
    if not chunks:
        return
    agent = runner.make_agent()
    for house, episodes in chunks:
        yield from runner.run_house(house, episodes, agent)


def _worker_main(runner, tasks, results) -> None:
    """Worker process: build the agent, then run chunks from ``tasks`` until a None arrives,
    putting ("result", record) per episode on ``results``; ("fatal", text) if the agent
    cannot be built."""
    # The parent handles Ctrl-C and stops the workers; they should not print tracebacks.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        agent = runner.make_agent()
    except Exception:
        results.put(("fatal", traceback.format_exc()))
        return
    parent = multiprocessing.parent_process()
    while (task := tasks.get()) is not None:
        house, episodes = task
        for record in runner.run_house(house, episodes, agent):
            if not parent.is_alive():  # the parent was killed: nobody will write the results
                return
            results.put(("result", record))


@contextlib.contextmanager
def _threads_per_worker(workers: int) -> Iterator[None]:
    """Within it, processes started size their libraries' thread pools to their share of this
    process's CPUs, unless the variables are set already (a forkserver keeps those it started
    with). A pool per CPU in every worker makes the workers' pools fight over the CPUs, and
    their idle threads spin on them."""
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    added = [name for name in _THREAD_VARIABLES if name not in os.environ]
    os.environ.update({name: str(max(1, cpus // workers)) for name in added})
    try:
        yield
    finally:
        for name in added:
            del os.environ[name]


def _episode_chunks(chunks: Sequence[Chunk]) -> list[Chunk]:
    """One chunk per episode, in the given order (a house's episodes stay next to each other).
    Whole houses as chunks let one long house run alone at the end while the other workers
    wait: on the small benchmark one house held 19.6 s of its 45 s of episodes. Each episode
    then builds its house's env again, 0.05 s (CPU) per house of the large benchmark, while
    the idle tail shrinks to the last episode (docs/performance.md, "Parallel evaluation")."""
    return [(house, [episode]) for house, episodes in chunks for episode in episodes]


def run_processes(runner, chunks: Sequence[Chunk], workers: int, *, start_method: str = "spawn") -> Iterator[dict]:
    """Results of all chunks from ``workers`` processes (``start_method`` "spawn" or
    "forkserver": no fork, so no native library state is copied into the workers), each
    episode a task of its own, taken by whichever worker is free.
    Raises WorkerError when the agent cannot be built or the workers die with episodes left."""
    if not chunks:
        return
    chunks = _episode_chunks(chunks)
    ctx = multiprocessing.get_context(start_method)
    tasks, results = ctx.Queue(), ctx.Queue()
    for chunk in chunks:
        tasks.put(chunk)
    n = min(workers, len(chunks))
    for _ in range(n):
        tasks.put(None)
    procs = [ctx.Process(target=_worker_main, args=(runner, tasks, results), daemon=True) for _ in range(n)]
    expected = sum(len(eps) for _, eps in chunks)
    received = 0
    try:
        with _threads_per_worker(n):
            for p in procs:
                p.start()
        while received < expected:
            try:
                kind, payload = results.get(timeout=_POLL_S)
            except queue.Empty:
                if any(p.is_alive() for p in procs):
                    continue
                try:  # the last results may still be in the pipe after the workers exited
                    kind, payload = results.get(timeout=_POLL_S)
                except queue.Empty:
                    codes = sorted({p.exitcode for p in procs})
                    raise WorkerError(
                        f"all {n} worker processes exited (exit codes {codes}) with {expected - received} of "
                        f"{expected} episodes not finished; re-run the same command to resume"
                    ) from None
            if kind == "fatal":
                raise WorkerError(f"a worker process could not build the agent:\n{payload}")
            received += 1
            yield payload
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            if p.pid is not None:
                p.join()
        tasks.close()
        results.close()
        tasks.cancel_join_thread()
        results.cancel_join_thread()


class _RayWorker:
    """A Ray actor: one agent, then one house chunk per call."""

    def __init__(self, runner):
        self.runner = runner
        self.agent = runner.make_agent()

    def run(self, house, episodes) -> list[dict]:
        return list(self.runner.run_house(house, episodes, self.agent))


_RAY_TRIES = 3  # runs of one chunk on fresh actors before a worker that keeps dying stops the run


def run_ray(runner, chunks: Sequence[Chunk], address: str, workers: int | None = None) -> Iterator[dict]:
    """Results of all chunks from Ray actors, one house chunk per task, each chunk's results
    when it finishes. ``address``: "local" starts a Ray instance on this machine, anything
    else is passed to ``ray.init(address=...)`` (e.g. "auto" or "ray://head:10001").
    ``workers``: number of actors (default: one per CPU of the cluster).

    An actor that dies (its process killed, its node lost) loses the results of the chunk it
    was running, since a chunk's results come back together: that chunk is run again on a
    fresh actor, up to ``_RAY_TRIES`` times in all. Raises WorkerError when an actor cannot
    build the agent, a chunk raises, or a chunk's actors keep dying."""
    try:
        import ray
    except ImportError:
        raise InputError(
            "--ray needs the optional dependency ray, which is not installed: pip install 'voronav[ray]'"
        ) from None
    if not chunks:
        return
    started_here = not ray.is_initialized()
    if started_here:
        if address == "local":
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=True)
        else:
            ray.init(address=address, log_to_driver=True)
    n = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
    n = min(n, len(chunks))
    actor_class = ray.remote(num_cpus=1)(_RayWorker)
    actors = [actor_class.remote(runner) for _ in range(n)]
    todo = [(chunk, 1) for chunk in chunks]  # (chunk, which try this is)
    running = {}  # object ref -> (actor, chunk, try)

    def submit(actor) -> None:
        (house, episodes), tries = todo.pop(0)
        running[actor.run.remote(house, episodes)] = (actor, (house, episodes), tries)

    try:
        for actor in actors:
            if todo:
                submit(actor)
        while running:
            (ref,), _ = ray.wait(list(running), num_returns=1)
            actor, chunk, tries = running.pop(ref)
            try:
                records = ray.get(ref)
            except ray.exceptions.RayActorError as exc:
                if exc.actor_init_failed:
                    raise WorkerError(f"a Ray worker could not build the agent: {exc}") from None
                if tries >= _RAY_TRIES:
                    raise WorkerError(f"Ray workers died {tries} times running house {chunk[0].id!r}: {exc}") from None
                warnings.warn(f"a Ray worker died running house {chunk[0].id!r}; running its "
                              f"{len(chunk[1])} episode(s) again on a new worker")
                actors.remove(actor)
                actor = actor_class.remote(runner)
                actors.append(actor)
                todo.insert(0, (chunk, tries + 1))
                records = []
            except ray.exceptions.RayTaskError as exc:
                raise WorkerError(f"a Ray worker failed: {exc}") from None
            if todo:
                submit(actor)
            yield from records
    finally:
        for actor in actors:
            ray.kill(actor)
        if started_here:
            ray.shutdown()
