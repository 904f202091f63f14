"""CPU time the MAVLink telemetry writer costs in a closed-loop run, against the whole run.

    .venv/bin/python bench/bench_telemetry.py [SCENARIO]
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sim.heap import policy_line, retain_freed_memory  # noqa: E402
from sim.loop import run_scenario  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402
from sim.telemetry import TelemetryWriter  # noqa: E402

RUNS = 3


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "scenarios" / "nominal.toml"
    print(policy_line(retain_freed_memory()))
    sc = load_scenario(path)
    spent_s = [0.0]
    untimed = TelemetryWriter.on_control_tick

    def timed(self, **kwargs):
        t0 = time.process_time()
        untimed(self, **kwargs)
        spent_s[0] += time.process_time() - t0

    TelemetryWriter.on_control_tick = timed
    try:
        for i in range(RUNS):
            spent_s[0] = 0.0
            with tempfile.TemporaryDirectory() as d:
                t0 = time.process_time()
                s = run_scenario(sc, out_dir=Path(d) / "run").summary
                total_s = time.process_time() - t0
            tlog = s["telemetry"]["tlog"]
            print(f"run {i}: {s['sim_time_s']:.1f} s simulated, {tlog['packets']} packets ({tlog['bytes']} bytes); "
                  f"CPU {total_s:.3f} s in all, {spent_s[0]:.3f} s in TelemetryWriter.on_control_tick "
                  f"({100.0 * spent_s[0] / total_s:.0f} %, {1e6 * spent_s[0] / tlog['packets']:.0f} us per packet)")
    finally:
        TelemetryWriter.on_control_tick = untimed


if __name__ == "__main__":
    main()
