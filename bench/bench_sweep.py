"""Sweep throughput: the same sweep on 1 and on 2 local worker processes, and the speed-up ratio.

    .venv/bin/python bench/bench_sweep.py [--runs N] [--repeat R] [--scenario PATH]

Each configuration flies the same N runs (nominal approach, lateral offset and light/no turbulence
drawn from seed 1) into a fresh directory; the time is the whole sweep as the user sees it (worker
start-up included, report excluded).  The 1- and 2-worker sweeps alternate R times, so a change in
the machine's load hits both; every pair's ratio is printed, then the median ratio and the ratio of
the best times.

The machine is a shared virtual one (two busy processes do not always get two cores' worth of
work done), so single ratios scatter by about 0.2; the median of the alternating pairs is the figure.
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sim.sweep.runner import make_spec, run_sweep  # noqa: E402



def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed_sweep(spec, *, workers: int, runs: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        load0, cpu0 = os.getloadavg()[0], _children_cpu_s()
        t0 = time.perf_counter()
        result = run_sweep(spec, out_dir=Path(d) / "s", workers=workers, progress=False)
        wall = time.perf_counter() - t0
        cpu, load1 = _children_cpu_s() - cpu0, os.getloadavg()[0]
    if len(result.table) != runs or result.table["failed"].any():
        raise SystemExit(f"the {workers}-worker sweep did not fly all {runs} runs cleanly")
    print(f"  workers {workers}: {wall:6.2f} s wall, {runs / wall:5.2f} runs/s, workers' CPU {cpu:6.2f} s, "
          f"load average {load0:.2f} -> {load1:.2f}")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=32)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "nominal.toml"))
    args = ap.parse_args()
    spec = make_spec(scenario_path=args.scenario, base_overrides=(), seed=1, runs=args.runs,
                     vary_texts=("initial.lateral_offset_m=uniform:-10:10", "wind.turbulence=choice:none,light"))
    print(f"{args.runs} runs of {Path(args.scenario).name}, {os.cpu_count()} CPUs, {args.repeat} alternating repeats")
    walls: dict[int, list[float]] = {1: [], 2: []}
    ratios = []
    for k in range(args.repeat):
        print(f"repeat {k + 1}:")
        for workers in (1, 2):
            walls[workers].append(timed_sweep(spec, workers=workers, runs=args.runs))
        ratios.append(walls[1][-1] / walls[2][-1])
        print(f"  speed-up {ratios[-1]:.2f}x")
    print(f"speed-up 2 workers / 1 worker: median {statistics.median(ratios):.2f}x, "
          f"best times {min(walls[1]) / min(walls[2]):.2f}x")


if __name__ == "__main__":
    main()
