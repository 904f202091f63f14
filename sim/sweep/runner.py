"""A sweep's directory, its resume logic and the one writer of its rows.

    DIR/sweep.json        what the sweep is (scenario, --set, --vary, seed): a rerun must match it
    DIR/rows/<id>.json    one finished run's row, written atomically by the dispatcher: a run is
                          finished exactly when this file exists, so a resumed sweep skips it and
                          an interrupted one (Ctrl-C, SIGTERM, SIGKILL) loses none and duplicates none
    DIR/runs/<id>/        the run's outcome.json, step log (steps/) and telemetry
    DIR/results.parquet   the table of every recorded row, compiled from rows/ (kept current while the
                          sweep runs and rewritten when it ends or is interrupted)
    DIR/summary.json      statistics of the table; DIR/report.html its plots
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import shlex
import signal
import sys
import time
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from sim.params import ParamError
from sim.scenario import load_scenario
from sim.sweep.backends import PoolOptions, SweepError, run_inline, run_local, run_ray
from sim.sweep.dist import PlannedRun, Vary, parse_vary, plan_run
from sim.sweep.worker import RunTask, WorkerSpec

SPEC_FILE = "sweep.json"
TABLE_FILE = "results.parquet"
TABLE_REFRESH_S = 5.0   # results.parquet is rewritten at most this often while a sweep runs
FIXED_COLUMNS = ("run", "run_id", "seed", "outcome", "failed", "error")


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep flies.  ``runs`` is not part of its identity: a rerun with more runs extends it."""

    scenario_path: str | None
    base_overrides: tuple[str, ...]
    varies: tuple[Vary, ...]
    seed: int
    runs: int

    def identity(self) -> dict:
        text = None
        if self.scenario_path is not None:
            text = Path(self.scenario_path).read_text(encoding="utf-8")
        return {"scenario": None if self.scenario_path is None else str(self.scenario_path),
                "scenario_sha1": None if text is None else hashlib.sha1(text.encode()).hexdigest(),
                "set": list(self.base_overrides), "vary": [v.text() for v in self.varies], "seed": self.seed}

    def plan(self, index: int) -> PlannedRun:
        return plan_run(sweep_seed=self.seed, index=index, varies=self.varies)


def make_spec(*, scenario_path: str | None, base_overrides: tuple[str, ...], vary_texts: tuple[str, ...], seed: int,
              runs: int) -> SweepSpec:
    """Validate everything a sweep needs before any run starts (ParamError on a bad key, value or dist)."""
    if runs < 1:
        raise ParamError(f"--runs {runs}: a sweep needs at least one run")
    load_scenario(scenario_path, overrides=base_overrides)
    varies = tuple(parse_vary(t, scenario_path=scenario_path, base_overrides=base_overrides) for t in vary_texts)
    keys = [v.key for v in varies]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise ParamError(f"--vary {dup}: given twice; vary each key once")
    return SweepSpec(scenario_path=None if scenario_path is None else str(scenario_path),
                     base_overrides=tuple(base_overrides), varies=varies, seed=seed, runs=runs)


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _json_value(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


class SweepStore:
    """The sweep directory: the spec, the recorded rows, the compiled table."""

    def __init__(self, out_dir: Path, spec: SweepSpec):
        self.dir = Path(out_dir)
        self.spec = spec
        self.rows_dir = self.dir / "rows"
        self.runs_dir = self.dir / "runs"
        spec_path = self.dir / SPEC_FILE
        identity = spec.identity()
        if spec_path.exists():
            old = json.loads(spec_path.read_text(encoding="utf-8"))
            if old != identity:
                changed = sorted(k for k in identity if old.get(k) != identity[k])
                raise SweepError(f"{self.dir} holds another sweep (its {', '.join(changed)} differ); "
                                 f"rerun with the same scenario, --set, --vary and --seed to resume it, "
                                 f"or pass another --out")
        elif self.dir.exists() and any(self.dir.iterdir()):
            raise SweepError(f"output directory {str(self.dir)!r} exists, is not empty and holds no sweep; "
                             f"pass another --out")
        try:
            self.rows_dir.mkdir(parents=True, exist_ok=True)
            self.runs_dir.mkdir(exist_ok=True)
            if not spec_path.exists():
                _write_atomic(spec_path, json.dumps(identity, indent=2) + "\n")
        except OSError as exc:
            raise SweepError(f"cannot write to {str(self.dir)!r} ({exc.strerror}); pass a writable --out") from None
        self._last_table_s = 0.0

    def finished(self) -> set[int]:
        return {int(p.stem) for p in self.rows_dir.glob("*.json") if p.stem.isdigit()}

    def record(self, row: dict, planned: PlannedRun) -> None:
        full = dict(row)
        for key, value in planned.values:
            full[key] = value
        full["overrides"] = " ".join(f"--set {shlex.quote(o)}" for o in planned.overrides)
        _write_atomic(self.rows_dir / f"{planned.run_id}.json",
                      json.dumps({k: _json_value(v) for k, v in full.items()}, sort_keys=True))

    def table(self) -> pd.DataFrame:
        rows = [json.loads(p.read_text(encoding="utf-8")) for p in sorted(self.rows_dir.glob("*.json"))]
        return rows_to_table(rows, varies=self.spec.varies)

    def write_table(self, *, force: bool = False) -> pd.DataFrame | None:
        now = time.monotonic()
        if not force and now - self._last_table_s < TABLE_REFRESH_S:
            return None
        table = self.table()
        tmp = self.dir / f".{TABLE_FILE}.tmp"
        table.to_parquet(tmp, index=False)
        os.replace(tmp, self.dir / TABLE_FILE)
        self._last_table_s = now
        return table


def rows_to_table(rows: list[dict], *, varies: tuple[Vary, ...]) -> pd.DataFrame:
    """Rows (dicts) as a table with stable columns: ids, drawn values, outcome, then the rest sorted."""
    table = pd.DataFrame(rows)
    vary_cols = [v.key for v in varies]
    for col in (*FIXED_COLUMNS, *vary_cols, "overrides", "wall_time_s"):
        if col not in table.columns:
            table[col] = None
    rest = sorted(c for c in table.columns if c not in (*FIXED_COLUMNS, *vary_cols, "overrides"))
    table = table[[*FIXED_COLUMNS, *vary_cols, "overrides", *rest]]
    if len(table):
        table = table.sort_values("run", kind="stable").reset_index(drop=True)
        table["run"] = table["run"].astype("int64")
        table["seed"] = table["seed"].astype("int64")
        table["failed"] = table["failed"].astype(bool)
        table["error"] = table["error"].astype(object).where(table["error"].notna(), None)
        for c in rest:
            if c != "wall_time_s" and table[c].dtype == object and table[c].map(
                    lambda v: v is None or isinstance(v, (int, float))).all():
                table[c] = pd.to_numeric(table[c], errors="coerce").astype("float64")
    return table


class Progress:
    """Plain stderr lines: runs done, failures so far, estimated time left (at most one line a second)."""

    def __init__(self, *, total: int, already: int, stream=None, every_s: float = 1.0):
        self.total, self.done, self.failed = total, already, 0
        self.started_s, self.new = time.perf_counter(), 0
        self.stream = stream if stream is not None else sys.stderr
        self.every_s, self._last_s = every_s, -math.inf

    def update(self, row: dict, *, final: bool = False) -> None:
        if row is not None:
            self.done += 1
            self.new += 1
            self.failed += bool(row.get("failed"))
        now = time.perf_counter()
        if not final and now - self._last_s < self.every_s and self.done < self.total:
            return
        self._last_s = now
        elapsed = now - self.started_s
        left = self.total - self.done
        eta = f"{elapsed / self.new * left:.0f} s" if self.new else "?"
        print(f"sweep: {self.done}/{self.total} runs done, {self.failed} failed, {elapsed:.0f} s elapsed, "
              f"about {eta} left", file=self.stream, flush=True)


@contextmanager
def _sigterm_as_interrupt():
    """SIGTERM ends the sweep like Ctrl-C: recorded rows stay, runs in flight are dropped."""
    def handler(_signum, _frame):
        raise KeyboardInterrupt

    try:
        old = signal.signal(signal.SIGTERM, handler)
    except ValueError:   # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


@dataclass
class SweepRun:
    """The result of :func:`run_sweep`: the table and what this call added to it."""

    table: pd.DataFrame
    store: SweepStore
    flown: int = 0
    skipped: int = 0
    interrupted: bool = False
    rows: list = field(default_factory=list)


def run_sweep(spec: SweepSpec, *, out_dir: Path, workers: int = 2, backend: str = "local", address: str | None = None,
              wall_limit_s: float | None = None, kill_after_s: float = 30.0, progress: bool = True,
              fly: str = "sim.sweep.worker:fly_scenario", on_row: Callable[[dict], None] | None = None) -> SweepRun:
    """Fly every run of ``spec`` not yet recorded in ``out_dir``; record each row as it arrives.

    KeyboardInterrupt (Ctrl-C or SIGTERM) stops it: the table is rewritten from the recorded rows and
    the result has ``interrupted`` set."""
    if workers < 1:
        raise ParamError(f"--workers {workers}: need at least one worker")
    if wall_limit_s is not None and not wall_limit_s > 0:
        raise ParamError(f"--timeout-s {wall_limit_s}: the per-run wall-time limit must be positive")
    if backend not in ("local", "ray", "inline"):
        raise ParamError(f"--backend {backend!r}: choose local or ray")
    store = SweepStore(out_dir, spec)
    done = store.finished()
    planned = {i: spec.plan(i) for i in range(spec.runs) if i not in done}
    tasks = [RunTask(index=p.index, run_id=p.run_id, seed=p.seed, overrides=p.overrides) for p in planned.values()]
    worker_spec = WorkerSpec(scenario_path=spec.scenario_path, base_overrides=spec.base_overrides,
                             runs_dir=str(store.runs_dir), wall_limit_s=wall_limit_s, fly=fly)
    options = PoolOptions(workers=workers, kill_after_s=kill_after_s)
    already = len([i for i in done if i < spec.runs])
    meter = Progress(total=spec.runs, already=already) if progress else None
    result = SweepRun(table=pd.DataFrame(), store=store, skipped=already)

    def record(row: dict) -> None:
        store.record(row, planned[row["run"]])
        result.flown += 1
        result.rows.append(row)
        if meter is not None:
            meter.update(row)
        if on_row is not None:
            on_row(row)
        store.write_table()

    try:
        with _sigterm_as_interrupt():
            if tasks and backend == "inline":
                run_inline(tasks, spec=worker_spec, on_row=record)
            elif tasks and backend == "local":
                run_local(tasks, spec=worker_spec, options=options, on_row=record)
            elif tasks:
                run_ray(tasks, spec=worker_spec, options=options, on_row=record, address=address)
    except KeyboardInterrupt:
        result.interrupted = True
    if meter is not None and tasks and meter.done < meter.total:
        meter.update(None, final=True)
    result.table = store.write_table(force=True)
    return result
