"""``autoland sweep`` and ``autoland tune``: subcommands added to the main parser by :func:`add_commands`.

    autoland sweep SCENARIO --runs N [--vary KEY=DIST ...] [--set KEY=VALUE ...] [--workers K]
                   [--out DIR] [--seed S] [--backend local|ray] [--address ADDR] [--timeout-s T]
    autoland tune SCENARIO --param KEY=LO:HI ... --trials T --runs-per-trial M [--vary ...]
                  [--set ...] [--out DIR] [--seed S] [--workers K]

Errors the user can fix are one line on stderr with exit status 2; an interrupted sweep exits 130
after saving its table (rerun the same command to resume).
"""
from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

from sim.params import ParamError
from sim.sweep.backends import SweepError

EXIT_INTERRUPTED = 130


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario TOML file, e.g. scenarios/nominal.toml")
    p.add_argument("--vary", action="append", default=[], metavar="KEY=DIST",
                   help="draw a scenario key per run: uniform:LO:HI, normal:MEAN:STD or choice:A,B,... (repeatable)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="fixed override of a scenario key for every run (repeatable)")
    p.add_argument("--seed", type=int, default=1, help="sweep seed: every run's seed and draws come from it (default 1)")
    p.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    p.add_argument("--timeout-s", type=float, default=None,
                   help="per-run wall-time limit in seconds; a run past it is recorded as failed (default none)")


def add_commands(sub) -> None:
    """Add ``sweep`` and ``tune`` to the ``autoland`` subparsers; each sets ``args.handler``."""
    sweep = sub.add_parser("sweep", help="fly N dispersed runs of a scenario and report the statistics")
    _common(sweep)
    sweep.add_argument("--runs", type=int, required=True, help="number of runs")
    sweep.add_argument("--out", type=Path, default=None, help="sweep directory (default runs/sweep-NAME-seedS); "
                       "rerun with the same directory to resume")
    sweep.add_argument("--backend", choices=("local", "ray"), default="local",
                       help="local process pool (default) or Ray actors")
    sweep.add_argument("--address", default=None,
                       help="with --backend ray: the cluster to join (auto, HOST:6379); default a private local instance")
    sweep.set_defaults(handler=cmd_sweep)
    tune = sub.add_parser("tune", help="tune scenario keys (guidance gains) with Optuna")
    _common(tune)
    tune.add_argument("--param", dest="params", action="append", default=[], metavar="KEY=LO:HI",
                      help="a key to tune and its search range; KEY=LO:HI:log for a log scale (repeatable)")
    tune.add_argument("--trials", type=int, required=True, help="trials the study should have completed in all")
    tune.add_argument("--runs-per-trial", type=int, default=4, help="dispersed runs that score one trial (default 4)")
    tune.add_argument("--out", type=Path, default=None, help="tuning directory (default runs/tune-NAME-seedS); "
                      "DIR/study.db resumes and may be shared by several processes")
    tune.add_argument("--keep-runs", action="store_true", help="keep every trial's run logs (default: only the table)")
    tune.set_defaults(handler=cmd_tune)


def run_and_report(*, scenario: str, runs: int, vary: list[str], overrides: list[str], seed: int, workers: int,
                   out: Path, backend: str = "local", address: str | None = None, timeout_s: float | None = None,
                   progress: bool = True, fly: str = "sim.sweep.worker:fly_scenario", kill_after_s: float = 30.0,
                   report: bool = True):
    """Validate, fly the runs not yet recorded, write summary.json and report.html; returns (SweepRun, summary)."""
    from sim.sweep.report import write_sweep_report
    from sim.sweep.runner import make_spec, run_sweep
    from sim.sweep.stats import format_summary, summarize

    spec = make_spec(scenario_path=scenario, base_overrides=tuple(overrides), vary_texts=tuple(vary), seed=seed,
                     runs=runs)
    result = run_sweep(spec, out_dir=out, workers=workers, backend=backend, address=address, wall_limit_s=timeout_s,
                       progress=progress, fly=fly, kill_after_s=kill_after_s)
    summary = summarize(result.table)
    summary["sweep"] = {**spec.identity(), "runs": runs, "flown_now": result.flown, "resumed_skipped": result.skipped,
                        "interrupted": result.interrupted, "backend": backend}
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float) + "\n", encoding="utf-8")
    text = format_summary(summary)
    if report and not result.interrupted:
        write_sweep_report(out, table=result.table, summary=summary, text=text,
                           vary_keys=[v.key for v in spec.varies], title=f"Sweep of {scenario} ({len(result.table)} runs)")
    return result, summary, text


def _default_out(kind: str, scenario: str, seed: int) -> Path:
    return Path("runs") / f"{kind}-{Path(scenario).stem}-seed{seed}"


def cmd_sweep(args) -> int:
    out = args.out or _default_out("sweep", args.scenario, args.seed)
    t0 = time.perf_counter()
    result, _summary, text = run_and_report(scenario=args.scenario, runs=args.runs, vary=args.vary,
                                            overrides=args.overrides, seed=args.seed, workers=args.workers, out=out,
                                            backend=args.backend, address=args.address, timeout_s=args.timeout_s)
    print(text)
    print(f"flown now: {result.flown}, already recorded: {result.skipped}, wall {time.perf_counter() - t0:.1f} s")
    print(f"table: {out}/results.parquet; summary: {out}/summary.json")
    if result.interrupted:
        print(f"interrupted: {len(result.table)} runs recorded; rerun the same command to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(f"report: {out}/report.html")
    first = result.table.iloc[0] if len(result.table) else None
    if first is not None:
        sets = f" {first['overrides']}" if first["overrides"] else ""
        base = "".join(f" --set {shlex.quote(o)}" for o in args.overrides)
        print(f"fly run {first['run']} alone: autoland run {args.scenario} --seed {first['seed']}{base}{sets}")
    return 0


def cmd_tune(args) -> int:
    from sim.sweep.tune import TuneOptions, tune

    out = args.out or _default_out("tune", args.scenario, args.seed)
    options = TuneOptions(scenario=args.scenario, params=tuple(args.params), trials=args.trials,
                          runs_per_trial=args.runs_per_trial, vary=tuple(args.vary), overrides=tuple(args.overrides),
                          seed=args.seed, workers=args.workers, timeout_s=args.timeout_s, keep_runs=args.keep_runs)
    result = tune(options, out_dir=out)
    print(result.text)
    print(f"study: {out}/study.db; best: {out}/best.toml; report: {out}/report.html")
    return EXIT_INTERRUPTED if result.interrupted else 0


def handle(args) -> int:
    """Run the subcommand; errors the user can fix become one line and exit status 2."""
    try:
        return args.handler(args)
    except (ParamError, SweepError) as exc:
        print(f"autoland: error: {exc}", file=sys.stderr)
        return 2
