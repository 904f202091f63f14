"""Where a sweep's runs execute: a local pool of spawned worker processes, or Ray actors.

Both backends give every worker one :class:`~sim.sweep.worker.WorkerContext`
for its lifetime, hand each worker one run at a time and pass every finished
row to ``on_row`` as soon as it arrives (the caller records it).  A worker that
dies, or that is still busy ``kill_after_s`` past its run's wall-time limit
(a hang outside the control loop, where the cooperative limit cannot act), is
killed and replaced, and its run recorded as a failed row.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import wait as wait_connections
from pathlib import Path

from sim.sweep.worker import FAILED_ERROR, FAILED_WALL_LIMIT, RunTask, WorkerContext, WorkerSpec

POLL_S = 0.25  # how often the dispatcher looks at deadlines when nothing arrives


class SweepError(RuntimeError):
    """A sweep cannot start or go on; the message says what to do."""


@dataclass(frozen=True)
class PoolOptions:
    """How many workers, and when a worker stuck on one run is killed."""

    workers: int
    kill_after_s: float = 30.0   # grace past the per-run wall-time limit before the worker is killed


def failed_row(task: RunTask, *, outcome: str, error: str, wall_s: float) -> dict:
    return {"run": task.index, "run_id": task.run_id, "seed": task.seed, "failed": True, "error": error,
            "outcome": outcome, "wall_time_s": wall_s}


def _hard_limit_s(spec: WorkerSpec, options: PoolOptions) -> float | None:
    return None if spec.wall_limit_s is None else spec.wall_limit_s + options.kill_after_s


def _worker_main(conn, spec: WorkerSpec) -> None:
    """Body of a local worker process: one context, then one run per message until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the dispatcher's to handle
    ctx = WorkerContext(spec)
    try:
        while True:
            try:
                task = conn.recv()
            except EOFError:   # the dispatcher is gone
                return
            if task is None:
                return
            conn.send(ctx.run(task))
    finally:
        ctx.close()


class _LocalWorker:
    def __init__(self, mpctx, spec: WorkerSpec, number: int):
        self.conn, child = mpctx.Pipe(duplex=True)
        self.process = mpctx.Process(target=_worker_main, args=(child, spec), name=f"sweep-worker-{number}",
                                     daemon=True)
        self.process.start()
        child.close()
        self.task: RunTask | None = None
        self.started_s = 0.0

    def give(self, task: RunTask) -> None:
        self.task, self.started_s = task, time.perf_counter()
        self.conn.send(task)

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(timeout=10)
        self.conn.close()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (BrokenPipeError, OSError):
            pass
        self.process.join(timeout=10)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout=10)
        self.conn.close()


def run_local(tasks: list[RunTask], *, spec: WorkerSpec, options: PoolOptions,
              on_row: Callable[[dict], None]) -> None:
    """Fly ``tasks`` on ``options.workers`` spawned processes; returns when every task has a row.

    On KeyboardInterrupt the workers are killed (runs in flight are lost, not recorded) and it re-raises."""
    mpctx = mp.get_context("spawn")
    queue = deque(tasks)
    hard_limit = _hard_limit_s(spec, options)
    workers = [_LocalWorker(mpctx, spec, n) for n in range(min(options.workers, len(tasks)))]
    spawned = len(workers)
    try:
        for w in workers:
            if queue:
                w.give(queue.popleft())
        while any(w.task is not None for w in workers):
            busy = [w for w in workers if w.task is not None]
            ready = wait_connections([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=POLL_S)
            now = time.perf_counter()
            for i, w in enumerate(workers):
                if w.task is None:
                    continue
                row = None
                if w.conn in ready:
                    try:
                        row = w.conn.recv()
                    except (EOFError, OSError):
                        row = None
                if row is not None:
                    w.task = None
                    on_row(row)
                elif w.process.sentinel in ready or w.conn in ready or not w.process.is_alive():
                    w.process.join(timeout=10)
                    code = w.process.exitcode
                    on_row(failed_row(w.task, outcome=FAILED_ERROR, wall_s=now - w.started_s,
                                      error=f"worker process died (exit code {code}) during the run; "
                                            f"the run was recorded as failed"))
                    w.kill()
                    workers[i] = w = _LocalWorker(mpctx, spec, spawned)
                    spawned += 1
                elif hard_limit is not None and now - w.started_s > hard_limit:
                    on_row(failed_row(w.task, outcome=FAILED_WALL_LIMIT, wall_s=now - w.started_s,
                                      error=f"still running {now - w.started_s:.0f} s after the start, past the "
                                            f"per-run wall-time limit of {spec.wall_limit_s:g} s: the worker "
                                            f"was killed; raise --timeout-s"))
                    w.kill()
                    workers[i] = w = _LocalWorker(mpctx, spec, spawned)
                    spawned += 1
                if w.task is None and queue:
                    w.give(queue.popleft())
    except BaseException:
        for w in workers:
            w.kill()
        raise
    for w in workers:
        w.stop()


def run_inline(tasks: list[RunTask], *, spec: WorkerSpec, on_row: Callable[[dict], None]) -> None:
    """Fly ``tasks`` one after the other in this process (one context; the cooperative wall-time limit
    applies, a hang outside the control loop cannot be killed).  Saves the pool's start-up where a
    caller flies many small batches, as the tuner does with one worker."""
    ctx = WorkerContext(spec)
    try:
        for task in tasks:
            on_row(ctx.run(task))
    finally:
        ctx.close()


def _package_root() -> str:
    return str(Path(__file__).resolve().parents[2])


def run_ray(tasks: list[RunTask], *, spec: WorkerSpec, options: PoolOptions, on_row: Callable[[dict], None],
            address: str | None) -> None:
    """Fly ``tasks`` on ``options.workers`` Ray actors, each owning a WorkerContext.

    ``address`` None starts a private local Ray instance on 127.0.0.1 (no dashboard) for the sweep;
    otherwise it is passed to ``ray.init`` (e.g. ``auto`` or ``HOST:6379``) and the cluster's nodes must
    be able to import this package."""
    try:
        import ray
    except ImportError:
        raise SweepError("--backend ray needs Ray: pip install -e '.[cluster]' (or pip install 'ray>=2.9')") from None

    runtime_env = {"env_vars": {"PYTHONPATH": os.pathsep.join(
        p for p in (_package_root(), os.environ.get("PYTHONPATH", "")) if p)}}
    started_here = not ray.is_initialized()
    if started_here:
        try:
            if address is None:
                ray.init(address="local", num_cpus=options.workers, include_dashboard=False,
                         _node_ip_address="127.0.0.1", runtime_env=runtime_env, log_to_driver=False,
                         configure_logging=False)
            else:
                ray.init(address=address, runtime_env=runtime_env, log_to_driver=False, configure_logging=False)
        except (ConnectionError, ValueError, RuntimeError) as exc:
            raise SweepError(f"cannot start or reach Ray at {address or 'a new local instance'} "
                             f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__}); "
                             f"check --address (e.g. HOST:6379 of 'ray start --head')") from None

    @ray.remote(num_cpus=1)
    class SweepActor:
        def __init__(self, worker_spec: WorkerSpec):
            self.ctx = WorkerContext(worker_spec)

        def run(self, task: RunTask) -> dict:
            return self.ctx.run(task)

    queue = deque(tasks)
    hard_limit = _hard_limit_s(spec, options)
    actors = [SweepActor.remote(spec) for _ in range(min(options.workers, len(tasks)))]
    in_flight: dict = {}  # ObjectRef -> (actor index, task, start time)
    try:
        for n, actor in enumerate(actors):
            if queue:
                task = queue.popleft()
                in_flight[actor.run.remote(task)] = (n, task, time.perf_counter())
        while in_flight:
            done, _ = ray.wait(list(in_flight), num_returns=1, timeout=POLL_S)
            now = time.perf_counter()
            freed = []
            for ref in done:
                n, task, t0 = in_flight.pop(ref)
                try:
                    on_row(ray.get(ref, timeout=60))
                except ray.exceptions.RayError as exc:
                    on_row(failed_row(task, outcome=FAILED_ERROR, wall_s=now - t0,
                                      error=f"Ray worker failed during the run ({type(exc).__name__}); "
                                            f"the run was recorded as failed"))
                    actors[n] = SweepActor.remote(spec)
                freed.append(n)
            if hard_limit is not None:
                for ref, (n, task, t0) in list(in_flight.items()):
                    if now - t0 > hard_limit:
                        del in_flight[ref]
                        ray.kill(actors[n])
                        on_row(failed_row(task, outcome=FAILED_WALL_LIMIT, wall_s=now - t0,
                                          error=f"still running {now - t0:.0f} s after the start, past the per-run "
                                                f"wall-time limit of {spec.wall_limit_s:g} s: the actor was "
                                                f"killed; raise --timeout-s"))
                        actors[n] = SweepActor.remote(spec)
                        freed.append(n)
            for n in freed:
                if queue:
                    task = queue.popleft()
                    in_flight[actors[n].run.remote(task)] = (n, task, time.perf_counter())
    finally:
        for actor in actors:
            ray.kill(actor)
        if started_here:
            ray.shutdown()
