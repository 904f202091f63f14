"""The ``autoland`` command line.

    autoland run SCENARIO [--out DIR] [--seed N] [--set KEY=VALUE ...]
                 [--mavlink udpout:HOST:PORT [--mavlink-remote]] [--realtime]
    autoland run SCENARIO --video      # also DIR/camera.mp4, the onboard camera view
    autoland render SCENARIO --distance-m D [--out FILE.png]
    autoland check [SCENARIO ...] [--update]   # regression: envelopes and reference outcomes
    autoland describe            # every scenario key with unit, range and default
    autoland sweep SCENARIO --runs N [--vary KEY=DIST ...]   # see sim/sweep/cli.py
    autoland tune SCENARIO --param KEY=LO:HI ... --trials T  # see sim/sweep/cli.py

Errors the user can fix (a bad scenario, an unusable output directory, a
model that cannot load) are printed as one line on stderr with exit status 2.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from aircraft.adapter import AircraftError
from sim.camera.gl import RenderError
from sim.heap import retain_freed_memory
from sim.loop import OutputError
from sim.params import ParamError, describe
from sim.regression import CheckInterrupted


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="autoland", description="Headless vision-guided UAV landing simulation")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run one scenario and print its outcome")
    run.add_argument("scenario", help="scenario TOML file, e.g. scenarios/nominal.toml")
    run.add_argument("--out", type=Path, default=None, help="output directory (default: runs/NAME-seedN-TIME)")
    run.add_argument("--seed", type=int, default=None, help="override the scenario's seed")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario key, e.g. --set wind.speed_mps=6 (repeatable)")
    run.add_argument("--mavlink", metavar="URL", default=None,
                     help="also stream the MAVLink telemetry live, e.g. udpout:127.0.0.1:14550 (loopback only)")
    run.add_argument("--mavlink-remote", action="store_true", help="let --mavlink send to a host other than loopback")
    run.add_argument("--realtime", action="store_true", help="pace the run to the wall clock (for a live viewer)")
    run.add_argument("--video", action="store_true", help="render the camera every frame and write DIR/camera.mp4")
    render = sub.add_parser("render", help="write one camera frame seen from the approach path")
    render.add_argument("scenario", help="scenario TOML file")
    render.add_argument("--distance-m", type=float, required=True, help="distance before the threshold, m")
    render.add_argument("--out", type=Path, default=Path("frame.png"), help="PNG file to write (default frame.png)")
    render.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a scenario key (repeatable)")
    check = sub.add_parser("check", help="run scenarios against their envelopes and reference outcomes")
    check.add_argument("scenarios", nargs="*", type=Path,
                       help="scenario files (default: every scenario under scenarios/)")
    check.add_argument("--update", action="store_true", help="rewrite the reference outcomes on purpose")
    sub.add_parser("describe", help="list every scenario key with its unit, range and default")
    from sim.sweep.cli import add_commands as add_sweep_commands
    add_sweep_commands(sub)
    return parser


def _cmd_run(args) -> int:
    from sim.loop import run_scenario
    from sim.scenario import load_scenario
    from sim.telemetry import TelemetryOptions

    telemetry = TelemetryOptions(live_url=args.mavlink, realtime=args.realtime, allow_remote=args.mavlink_remote)
    scenario = load_scenario(args.scenario, overrides=tuple(args.overrides), seed=args.seed)
    out = args.out
    if out is None:
        out = Path("runs") / f"{Path(args.scenario).stem}-seed{scenario.seed}-{time.strftime('%Y%m%d-%H%M%S')}"
    result = run_scenario(scenario, out_dir=out, telemetry=telemetry, video=args.video)
    s = result.summary
    td = s["touchdown"]
    print(f"outcome: {s['outcome']}")
    if td is not None:
        print(f"touchdown: x {td['x_m']:.1f} m, y {td['y_m']:+.2f} m, sink {td['sink_rate_mps']:.2f} m/s, "
              f"airspeed {td['airspeed_mps']:.1f} m/s, pitch {td['pitch_deg']:.1f} deg at t {td['time_s']:.1f} s")
    if s["stop"] is not None:
        print(f"stop: x {s['stop']['x_m']:.1f} m, y {s['stop']['y_m']:+.2f} m")
    print(f"simulated {s['sim_time_s']:.1f} s in {s['wall_time_s']:.2f} s wall")
    print(f"logs: {result.out_dir}/outcome.json, {result.out_dir}/steps/ (pandas.read_parquet)")
    print(f"telemetry: {result.out_dir}/telemetry.tlog (MAVLink 2 tlog)")
    if s["camera"]["video"]:
        print(f"video: {result.out_dir}/{s['camera']['video']} ({s['camera']['frames']} frames)")
    return 0


def _cmd_render(args) -> int:
    from sim.camera.approach import render_approach_frame
    from sim.scenario import load_scenario

    scenario = load_scenario(args.scenario, overrides=tuple(args.overrides))
    if args.out.parent and not args.out.parent.exists():
        raise OutputError(f"directory {str(args.out.parent)!r} does not exist; create it or pass another --out")
    render_approach_frame(scenario, distance_m=args.distance_m, out_path=args.out)
    print(f"frame: {args.out} ({scenario.camera.width}x{scenario.camera.height}, {args.distance_m:.0f} m "
          f"before the threshold on the {scenario.guidance.glide_slope_deg:g} deg glide path)")
    return 0


def _cmd_check(args) -> int:
    from sim.regression import check_scenario, format_table, scenario_files

    paths = args.scenarios or scenario_files(Path("scenarios"))
    if not paths:
        raise ParamError("no scenario files given and none under scenarios/; pass SCENARIO files")
    results = []
    try:
        for p in paths:
            results.append(check_scenario(p, update=args.update))
    except CheckInterrupted:
        if results:
            print(format_table(results))
        raise
    print(format_table(results))
    failed = sum(not r.passed for r in results)
    print(f"{len(results) - failed} passed, {failed} failed")
    return 1 if failed else 0


def _cmd_describe(_args) -> int:
    from sim.scenario import Scenario

    for key, tp, unit, allowed, default, doc in describe(Scenario):
        print(f"{key:40s} {tp:14s} {unit:12s} {allowed:28s} default {default:12s} {doc}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    retain_freed_memory()      # every frame reuses the last one's memory (sim/heap.py)
    if getattr(args, "handler", None) is not None:  # sweep, tune: sim/sweep/cli.py
        from sim.sweep.cli import handle
        return handle(args)
    try:
        if args.command == "run":
            return _cmd_run(args)
        if args.command == "render":
            return _cmd_render(args)
        if args.command == "check":
            return _cmd_check(args)
        return _cmd_describe(args)
    except (ParamError, AircraftError, OutputError, RenderError, CheckInterrupted) as exc:
        print(f"autoland: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file operation failed during the run: disk full, output directory removed, ...
        where = f" ({exc.filename})" if exc.filename else ""
        print(f"autoland: error: a file could not be written or read: {exc.strerror or exc}{where}; free disk "
              f"space or pass another --out (complete step-log parts already written stay readable)", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
