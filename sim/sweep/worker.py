"""What a sweep worker (a process of the local pool or a Ray actor) does with one run.

A worker builds one :class:`WorkerContext` when it starts and keeps it for
every run it flies: the imports (JSBSim, the loop) are paid once per worker,
and the context is the place for anything else worth building once per worker
(the camera renderer, once the loop can take one in; see the sweep README).

A run that raises, or that is still flying when the per-run wall-time limit
passes, becomes a failed row; it never ends the worker.
"""
from __future__ import annotations

import importlib
import math
import shutil
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from sim.heap import retain_freed_memory
from sim.loop import StopFlag

FAILED_ERROR = "error"          # outcome of a run that raised or whose worker died
FAILED_WALL_LIMIT = "wall_limit"  # outcome of a run stopped by the per-run wall-time limit
TOUCHDOWN_FIELDS = ("x_m", "y_m", "sink_rate_mps", "airspeed_mps", "pitch_deg", "roll_deg", "time_s")


@dataclass(frozen=True)
class WorkerSpec:
    """Everything a worker needs to build its context (picklable: it crosses to spawned processes and Ray)."""

    scenario_path: str | None
    base_overrides: tuple[str, ...]
    runs_dir: str                 # run i writes runs_dir/<id>/
    wall_limit_s: float | None    # per-run wall-time limit, None = no limit
    fly: str = "sim.sweep.worker:fly_scenario"   # module:function that flies one run (tests inject faults here)


@dataclass(frozen=True)
class RunTask:
    index: int
    run_id: str
    seed: int
    overrides: tuple[str, ...]    # the drawn KEY=VALUE overrides


class WallClockLimit(StopFlag):
    """A stop flag that turns true when the run's wall-time limit has passed (checked every control tick)."""

    def __init__(self, *, deadline_s: float | None) -> None:
        super().__init__()
        self.deadline_s = deadline_s

    def __bool__(self) -> bool:
        if self.signal_name is None and self.deadline_s is not None and time.perf_counter() > self.deadline_s:
            self.signal_name = "wall_time_limit"
        return self.signal_name is not None


def fly_scenario(*, scenario, out_dir: Path, stop: StopFlag, renderer_pool=None) -> dict:
    """Fly one scenario headless and return its outcome.json summary (the camera from ``renderer_pool``)."""
    from sim.loop import Simulation, prepare_out_dir

    sim = Simulation(scenario, out_dir=prepare_out_dir(out_dir), renderer_pool=renderer_pool)
    return sim.run(stop=stop).summary


def _resolve(ref: str):
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


def _flatten_numbers(prefix: str, data: dict) -> dict:
    out = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_flatten_numbers(f"{prefix}{key}_", value))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out[f"{prefix}{key}"] = float(value)
    return out


def summary_row(summary: dict) -> dict:
    """The table columns taken from one run's outcome.json: outcome, touchdown, stop, times, limits and
    every number of the ``navigation`` section (absent today) as ``nav_*``."""
    td, stop = summary.get("touchdown"), summary.get("stop")
    row = {"outcome": summary["outcome"]}
    for name in TOUCHDOWN_FIELDS:
        row[f"td_{name}"] = math.nan if td is None else float(td[name])
    row["stop_x_m"] = math.nan if stop is None else float(stop["x_m"])
    row["stop_y_m"] = math.nan if stop is None else float(stop["y_m"])
    row["sim_time_s"] = float(summary["sim_time_s"])
    scenario = summary.get("scenario", {})
    row["aim_point_m"] = float(scenario.get("guidance", {}).get("aim_point_m", math.nan))
    limits = summary.get("limits", {})
    for name in ("box_start_m", "box_end_m", "lateral_m", "limit_sink_mps"):
        row[f"limit_{name}"] = float(limits.get(name, math.nan))
    nav = summary.get("navigation")
    if isinstance(nav, dict):
        row.update(_flatten_numbers("nav_", nav))
    return row


class WorkerContext:
    """One per worker: resolves the fly function once and flies runs into ``runs_dir/<id>/``."""

    def __init__(self, spec: WorkerSpec) -> None:
        retain_freed_memory()      # one per worker process (spawned or a Ray actor): sim/heap.py
        self.spec = spec
        self.fly = _resolve(spec.fly)
        self.runs_flown = 0
        self.renderer_pool = None   # built on the first run that flies a camera; one per worker process

    def run(self, task: RunTask) -> dict:
        """Fly one run and return its row; every exception becomes a failed row."""
        from sim.scenario import load_scenario

        wall0 = time.perf_counter()
        deadline = None if self.spec.wall_limit_s is None else wall0 + self.spec.wall_limit_s
        out_dir = Path(self.spec.runs_dir) / task.run_id
        row = {"run": task.index, "run_id": task.run_id, "seed": task.seed, "failed": False, "error": None}
        try:
            if out_dir.exists():  # left by an interrupted attempt: its row was never recorded
                shutil.rmtree(out_dir)
            scenario = load_scenario(self.spec.scenario_path, overrides=(*self.spec.base_overrides, *task.overrides),
                                     seed=task.seed)
            stop = WallClockLimit(deadline_s=deadline)
            if self.fly is fly_scenario:
                if self.renderer_pool is None:
                    from sim.camera.pool import RendererPool
                    self.renderer_pool = RendererPool()
                summary = self.fly(scenario=scenario, out_dir=out_dir, stop=stop, renderer_pool=self.renderer_pool)
            else:
                summary = self.fly(scenario=scenario, out_dir=out_dir, stop=stop)
            row.update(summary_row(summary))
            if stop.signal_name == "wall_time_limit":
                row.update(outcome=FAILED_WALL_LIMIT, failed=True,
                           error=f"exceeded the per-run wall-time limit of {self.spec.wall_limit_s:g} s "
                                 f"after {row['sim_time_s']:.1f} s simulated; raise --timeout-s")
        except Exception as exc:  # noqa: BLE001 - a failing run is a row, never the end of the sweep
            last = traceback.extract_tb(exc.__traceback__)[-1:]
            where = f" at {Path(last[0].filename).name}:{last[0].lineno}" if last else ""
            row.update(outcome=FAILED_ERROR, failed=True, error=f"{type(exc).__name__}: {exc}{where}")
        row["wall_time_s"] = time.perf_counter() - wall0
        self.runs_flown += 1
        return row

    def close(self) -> None:
        """Release what the context holds (nothing beyond the imports today)."""
