"""Sweep throughput: the same sweep on 1 and on 2 local worker processes, and the speed-up ratio.

    .venv/bin/python bench/bench_sweep.py [--runs N] [--scenario PATH]

Each configuration flies the same N runs (nominal approach, lateral offset and light/no turbulence
drawn from seed 1) into a fresh directory; the time is the whole sweep as the user sees it (worker
start-up included, report excluded).  The machine may be shared: the 1-minute load average before
and after each configuration and the CPU seconds the workers used are printed beside the wall times.
"""
from __future__ import annotations

import argparse
import os
import resource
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


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "nominal.toml"))
    args = ap.parse_args()
    spec = make_spec(scenario_path=args.scenario, base_overrides=(), seed=1, runs=args.runs,
                     vary_texts=("initial.lateral_offset_m=uniform:-10:10", "wind.turbulence=choice:none,light"))
    print(f"{args.runs} runs of {Path(args.scenario).name}, {os.cpu_count()} CPUs")
    walls = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as d:
            load0, cpu0 = os.getloadavg()[0], _children_cpu_s()
            t0 = time.perf_counter()
            result = run_sweep(spec, out_dir=Path(d) / "s", workers=workers, progress=False)
            wall = time.perf_counter() - t0
            cpu, load1 = _children_cpu_s() - cpu0, os.getloadavg()[0]
            assert len(result.table) == args.runs and not result.table["failed"].any()
            walls[workers] = wall
            print(f"workers {workers}: {wall:6.2f} s wall, {args.runs / wall:5.2f} runs/s, workers' CPU {cpu:6.2f} s, "
                  f"load average {load0:.2f} -> {load1:.2f}")
    print(f"speed-up 2 workers / 1 worker: {walls[1] / walls[2]:.2f}x")


if __name__ == "__main__":
    main()
