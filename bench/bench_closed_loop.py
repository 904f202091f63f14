"""The whole closed loop on vision navigation: simulated seconds per wall second, and where the time goes.

    PYOPENGL_PLATFORM=egl .venv/bin/python bench/bench_closed_loop.py [--seconds S] [--repeat N]

Runs scenarios/vision/nominal.toml with the camera at 20 Hz at 640x480 and at 1280x960 (rendering,
imaging conditions, detection, pose, filter, guidance and logging all included) and prints, per
resolution, the speed against real time and the wall milliseconds per camera frame spent in each
stage.  Targets (issue 5): at least 5x real time at 640x480, 2x at 1280x960.

Vision runs one camera frame behind, while Mesa's threads rasterise the next frame (``Simulation.pipelined``,
sim/loop.py): ``camera`` is then the submission and the read-back (the wait for the rasteriser
included), ``vision`` the previous frame's detection and fix.
"""
from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sim.heap import policy_line, retain_freed_memory  # noqa: E402
from sim.loop import Simulation, StopFlag  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402

TARGETS = {(640, 480): 5.0, (1280, 960): 2.0}


def _run(*, width: int, height: int, seconds: float):
    """One timed run: (summary, wall s, CPU s, per-stage wall s)."""
    sc = load_scenario(ROOT / "scenarios" / "vision" / "nominal.toml",
                       overrides=(f"camera.width={width}", f"camera.height={height}", "camera.rate_hz=20",
                                  f"sim.max_time_s={seconds}"))
    with tempfile.TemporaryDirectory() as d:
        sim = Simulation(sc, out_dir=Path(d), time_stages=True)
        w0, c0 = time.perf_counter(), time.process_time()
        s = sim.run(stop=StopFlag()).summary
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    return s, wall, cpu, sim.timer.seconds


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated time limit per run")
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs per resolution, alternated between the resolutions; with more than one the median "
                         "and the range are printed too (the host's noise is +-10-20 %%)")
    args = ap.parse_args()
    print(policy_line(retain_freed_memory()))
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    rates: dict[tuple[int, int], list[float]] = {size: [] for size in TARGETS}
    for _ in range(max(args.repeat, 1)):
        for (w, h), target in TARGETS.items():
            s, wall, cpu, stages = _run(width=w, height=h, seconds=args.seconds)
            rate = s["sim_time_s"] / wall
            rates[(w, h)].append(rate)
            frames = max(s["camera"]["frames"], 1)
            print(f"{w}x{h}: {s['sim_time_s']:.1f} s simulated in {wall:.1f} s wall ({cpu:.1f} s CPU): "
                  f"{rate:.2f} x real time (target {target:g} x, ratio {rate / target:.2f}); outcome {s['outcome']}")
            for name, sec in sorted(stages.items(), key=lambda kv: -kv[1]):
                print(f"    {name:11s} {1e3 * sec / frames:7.2f} ms per camera frame  ({100 * sec / wall:4.1f} %)")
    if args.repeat > 1:
        for (w, h), target in TARGETS.items():
            r = sorted(rates[(w, h)])
            print(f"{w}x{h} over {len(r)} runs: median {statistics.median(r):.2f} x real time (range {r[0]:.2f}-"
                  f"{r[-1]:.2f}; target {target:g} x, median ratio {statistics.median(r) / target:.2f}; "
                  f"{sum(v >= target for v in r)} of {len(r)} runs at or above it)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
