"""Backends that run houses' episodes and stream their results back: in this process, in
worker processes, or as Ray actors.

Each backend takes a picklable ``runner`` (:class:`voronav.eval.runner.EpisodeRunner`: it
offers ``make_agent()`` and ``run_house(house, episodes, agent)``, which yields one result
dict per episode) and a list of (house, episodes) chunks, and returns an iterator over the
results in completion order. A worker keeps one agent for all its chunks (forked worker
processes inherit the one their parent built, with the models it loads: an agent may offer
``load_models()``, which loads now what it would otherwise load at its first decision) and
builds one env per chunk; worker processes and Ray actors take one episode at a time.
Closing the iterator (or an interrupt while waiting on it) stops the workers; results
already yielded are kept.

Ray is an optional dependency (``pip install 'voronav[ray]'``), imported only by
:func:`run_ray`. The Ray workers must be able to import voronav (and any agent factory
given as MODULE:ATTR): on a cluster, install the package on every node.
"""

from __future__ import annotations

import collections
import contextlib
import multiprocessing
import os
import queue
import signal
import sys
import time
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


class StalledError(WorkerError):
    """No episode finished for ``eval.stall_timeout_s``; the message says what the run waited for."""


def run_in_process(runner, chunks: Sequence[Chunk]) -> Iterator[dict]:
    """Results of all chunks, run one after the other in this process with one agent."""
    if not chunks:
        return
    agent = runner.make_agent()
    for house, episodes in chunks:
        yield from runner.run_house(house, episodes, agent)


def _worker_main(runner, tasks, results, agent=None) -> None:
    """Worker process: build the agent (unless given one, as a forked worker is), then run
    chunks from ``tasks`` until a None arrives, putting ("result", record) per episode on
    ``results``; ("fatal", text) if the agent cannot be built."""
    # The parent handles Ctrl-C and stops the workers; they should not print tracebacks.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if agent is None:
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
    """One chunk per episode, the longest expected first: by geodesic distance from the start
    to the goal, longest first (ties in the given order). Whole houses as chunks let one long
    house run alone at the end while the other workers wait: on the small benchmark one house
    held 19.6 s of its 45 s of episodes. Each episode then builds its house's env again, 0.05 s
    (CPU) per house of the large benchmark, while the idle tail shrinks to the last episode;
    taking long episodes first (LPT scheduling) shrinks it further, since the geodesic
    distance ranks episodes' durations with Spearman 0.65 on the large tier and on the hard
    dev episodes (docs/performance.md, "Parallel evaluation")."""
    episodes = [(house, [episode]) for house, episodes in chunks for episode in episodes]
    return sorted(episodes, key=lambda chunk: -chunk[1][0].geodesic_distance)


def _build_agent(runner):
    """The agent forked workers inherit, with the models it would otherwise load at its first
    decision (``agent.load_models()``, where it has one) loaded here: each worker loading its
    own sentence model took 12-15 s of a busy 2-core machine (docs/performance.md). Loading
    reads weights and runs no computation, so it starts no OpenMP thread pool for the fork to
    break, and the libraries size their pools from the variables :func:`_threads_per_worker`
    set, as in a worker's own import. WorkerError, as from a spawned worker, when it fails."""
    try:
        agent = runner.make_agent()
        load = getattr(agent, "load_models", None)
        if callable(load):
            load()
        return agent
    except Exception:
        raise WorkerError(f"a worker process could not build the agent:\n{traceback.format_exc()}") from None


def default_start_method() -> str:
    """"fork" where the platform has it and this process has not loaded torch, else "spawn".
    Forked workers start at once: they share this process's imports and the agent it built,
    where a spawned worker imports voronav again (about 1 s of CPU) and builds its own. But
    torch's OpenMP threads, once started, do not survive a fork (GNU OpenMP is not fork-safe:
    the child's first parallel region can wait forever on threads that were not copied)."""
    return "fork" if "fork" in multiprocessing.get_all_start_methods() and "torch" not in sys.modules else "spawn"


def run_processes(runner, chunks: Sequence[Chunk], workers: int, *, start_method: str | None = None) -> Iterator[dict]:
    """Results of all chunks from ``workers`` processes, each episode a task of its own,
    taken by whichever worker is free. ``start_method``: "fork" (the agent is built once, here,
    and the workers inherit it), "spawn" or "forkserver" (each worker builds its own, and no
    native library state is copied into it); default :func:`default_start_method`. Forked
    workers also inherit the models the agent loads lazily (:func:`_build_agent`); spawned
    ones load them at their first decision. Raises WorkerError when the agent cannot be
    built or the workers die with episodes left, StalledError when no episode finishes for
    ``runner.settings.eval.stall_timeout_s``."""
    if not chunks:
        return
    chunks = _episode_chunks(chunks)
    start_method = start_method or default_start_method()
    ctx = multiprocessing.get_context(start_method)
    tasks, results = ctx.Queue(), ctx.Queue()
    for chunk in chunks:
        tasks.put(chunk)
    n = min(workers, len(chunks))
    for _ in range(n):
        tasks.put(None)
    procs = []
    expected = sum(len(eps) for _, eps in chunks)
    received = 0
    stall_s = runner.settings.eval.stall_timeout_s
    try:
        with _threads_per_worker(n):
            agent = _build_agent(runner) if start_method == "fork" else None
            procs = [ctx.Process(target=_worker_main, args=(runner, tasks, results, agent), daemon=True)
                     for _ in range(n)]
            for p in procs:
                p.start()
        progress = time.monotonic()
        while received < expected:
            try:
                kind, payload = results.get(timeout=_POLL_S)
            except queue.Empty:
                if any(p.is_alive() for p in procs):
                    if time.monotonic() - progress > stall_s:
                        alive = sum(p.is_alive() for p in procs)
                        raise StalledError(
                            f"no episode finished for {stall_s:g} s (eval.stall_timeout_s): waiting for {alive} "
                            f"worker process(es), {expected - received} of {expected} episodes not finished") from None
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
            progress = time.monotonic()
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
    """A Ray actor: one agent, then one chunk per call."""

    def __init__(self, runner):
        self.runner = runner
        self.agent = runner.make_agent()

    def run(self, house, episodes) -> list[dict]:
        return list(self.runner.run_house(house, episodes, self.agent))


_RAY_TRIES = 3  # runs of one episode on actors that die before a worker that keeps dying stops the run


def _describe_episode(chunk: Chunk) -> str:
    house, episodes = chunk
    return f"house {house.id!r} episode {episodes[0].episode_id!r}" if episodes else f"house {house.id!r}"


class _RayPool:
    """The actors of one run and the episodes they run: each actor takes one episode at a
    time, and only once it is placed and has built its agent, so no episode waits behind an
    actor that the cluster cannot place. Lost actors are replaced only while the cluster has
    a free CPU for the new one."""

    def __init__(self, ray, runner, size: int):
        self.ray, self.runner, self.size = ray, runner, size
        self.actor_class = ray.remote(num_cpus=1, max_restarts=0, max_task_retries=0)(_RayWorker)
        self.starting: dict[Any, Any] = {}  # ready ref -> actor, until placed with its agent built
        self.idle: list[Any] = []
        self.running: dict[Any, tuple[Any, Chunk, int]] = {}  # result ref -> (actor, chunk, which try)
        self.lost = 0

    def start(self, count: int) -> None:
        for _ in range(count):
            actor = self.actor_class.remote(self.runner)
            self.starting[actor.__ray_ready__.remote()] = actor

    def replace_lost(self) -> None:
        """Start actors for lost ones, as many as the cluster has free CPUs for right now."""
        missing = self.size - len(self.starting) - len(self.idle) - len(self.running)
        if missing > 0:
            self.start(min(missing, int(self.ray.available_resources().get("CPU", 0))))

    def drop(self, actor) -> None:
        self.lost += 1
        self.ray.kill(actor)

    def waiting_for(self, todo: int, timeout_s: float) -> str:
        """What the run is waiting for, in words (for the stall error)."""
        parts = [f"no episode finished and no Ray worker started for {timeout_s:g} s (eval.stall_timeout_s)"]
        if self.running:
            shown = ", ".join(_describe_episode(chunk) for _, chunk, _ in list(self.running.values())[:3])
            parts.append(f"waiting for {len(self.running)} episode(s) running on Ray workers ({shown})")
        if self.starting:
            cpus = self.ray.cluster_resources().get("CPU", 0)
            free = self.ray.available_resources().get("CPU", 0)
            parts.append(f"waiting for {len(self.starting)} Ray worker(s) to be placed and build the agent "
                         f"(each needs 1 CPU; the cluster has {free:g} of {cpus:g} CPUs free)")
        if not self.running and not self.starting:
            parts.append("no Ray worker is left and the cluster has no free CPU for a new one")
        parts.append(f"{todo} episode(s) not started; {self.lost} Ray worker(s) lost")
        return "; ".join(parts)

    def close(self) -> None:
        for actor in [*self.starting.values(), *self.idle, *(a for a, _, _ in self.running.values())]:
            self.ray.kill(actor)


def run_ray(runner, chunks: Sequence[Chunk], address: str, workers: int | None = None) -> Iterator[dict]:
    """Results of all chunks from Ray actors, one episode per task, each result as it
    finishes. ``address``: "local" starts a Ray instance on this machine, on the loopback
    interface only; anything else is passed to ``ray.init(address=...)`` (e.g. "auto" or
    "ray://head:10001"). ``workers``: number of actors (default: one per CPU of the cluster).

    An actor that dies (its process killed, its node lost) loses the episode it was running:
    that episode is run again, first in line, on the next actor that is free, up to
    ``_RAY_TRIES`` times in all. A new actor replaces a lost one only where the cluster has a
    free CPU; one that cannot be placed gets no episode and is killed at the end, so a run
    never waits on it. A run in which no episode finishes and no actor starts for
    ``runner.settings.eval.stall_timeout_s`` raises StalledError, naming what it waited for.
    Raises WorkerError when an actor cannot build the agent, an episode raises, or an
    episode's actors keep dying."""
    try:
        import ray
    except ImportError:
        raise InputError(
            "--ray needs the optional dependency ray, which is not installed: pip install 'voronav[ray]'"
        ) from None
    if not chunks:
        return
    chunks = _episode_chunks(chunks)
    started_here = not ray.is_initialized()
    if started_here:
        if address == "local":
            # A new instance (never one another run started on this machine), serving only this
            # process: nothing of it listens beyond loopback.
            ray.init(address="local", num_cpus=workers, include_dashboard=False, log_to_driver=True,
                     _node_ip_address="127.0.0.1")
        else:
            ray.init(address=address, log_to_driver=True)
    stall_s = runner.settings.eval.stall_timeout_s
    size = min(workers or max(1, int(ray.cluster_resources().get("CPU", 1))), len(chunks))
    pool = _RayPool(ray, runner, size)
    todo = collections.deque((chunk, 1) for chunk in chunks)  # (chunk, which try this is)
    try:
        pool.start(size)
        progress = time.monotonic()
        while todo or pool.running:
            while pool.idle and todo:
                actor = pool.idle.pop()
                (house, episodes), tries = todo.popleft()
                pool.running[actor.run.remote(house, episodes)] = (actor, (house, episodes), tries)
            waitable = [*pool.running, *pool.starting]
            if waitable:
                done, _ = ray.wait(waitable, num_returns=1, timeout=_POLL_S)
            else:  # every actor lost and no room for a new one yet
                time.sleep(_POLL_S)
                done = []
            if not done:
                if time.monotonic() - progress > stall_s:
                    raise StalledError(pool.waiting_for(len(todo), stall_s))
                pool.replace_lost()  # a node may have joined
                continue
            (ref,) = done
            if ref in pool.starting:
                actor = pool.starting.pop(ref)
                try:
                    ray.get(ref)
                except ray.exceptions.RayActorError as exc:
                    if exc.actor_init_failed:
                        raise WorkerError(f"a Ray worker could not build the agent: {exc}") from None
                    pool.drop(actor)  # lost before it was ready (its node went away)
                    continue
                except ray.exceptions.ActorUnschedulableError:
                    pool.drop(actor)
                    continue
                pool.idle.append(actor)
                progress = time.monotonic()
                continue
            actor, chunk, tries = pool.running.pop(ref)
            try:
                records = ray.get(ref)
            except (ray.exceptions.RayActorError, ray.exceptions.ObjectLostError) as exc:
                if tries >= _RAY_TRIES:
                    raise WorkerError(f"Ray workers died {tries} times running {_describe_episode(chunk)}: {exc}") from None
                pool.drop(actor)
                pool.replace_lost()
                todo.appendleft((chunk, tries + 1))
                where = "the next free Ray worker" if pool.idle or pool.running else "a new Ray worker"
                warnings.warn(f"a Ray worker was lost running {_describe_episode(chunk)}; running it again on {where}")
                continue
            except ray.exceptions.RayTaskError as exc:
                raise WorkerError(f"a Ray worker failed: {exc}") from None
            pool.idle.append(actor)
            progress = time.monotonic()
            yield from records
    finally:
        pool.close()
        if started_here:
            ray.shutdown()
