"""Truth-state loop speed (no camera): simulated seconds per second, per stage, and JSBSim alone.

    .venv/bin/python bench/bench_loop.py [SCENARIO] [--runs N]

Prints rates against both wall time and this process's CPU time: on a shared
machine the wall figure moves with the load, the CPU figure much less.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from sim.heap import policy_line, retain_freed_memory  # noqa: E402
from sim.loop import Simulation, StopFlag  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402


def _per_call_us(fn, n: int = 3000) -> float:
    t0 = time.process_time()
    for _ in range(n):
        fn()
    return (time.process_time() - t0) / n * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", type=Path, default=ROOT / "scenarios" / "nominal.toml")
    ap.add_argument("--runs", type=int, default=5, help="measured runs after the first (default 5)")
    args = ap.parse_args()
    print(policy_line(retain_freed_memory()))
    path = args.scenario
    sc = load_scenario(path)
    wall_rates, cpu_rates = [], []
    # The first run of a process also pays one-time initialisation (pyarrow's first Parquet write, lazy
    # imports, JSBSim's XML parsing caches); it is reported on its own, and the rate is the median of
    # the runs after it, what a sweep worker or a long session sees.
    for _ in range(1 + args.runs):
        with tempfile.TemporaryDirectory() as d:
            sim = Simulation(sc, out_dir=Path(d))
            w0, c0 = time.perf_counter(), time.process_time()
            s = sim.run(stop=StopFlag()).summary
            wall_rates.append(s["sim_time_s"] / (time.perf_counter() - w0))
            cpu_rates.append(s["sim_time_s"] / (time.process_time() - c0))
    first_wall, first_cpu = wall_rates.pop(0), cpu_rates.pop(0)
    with tempfile.TemporaryDirectory() as d:
        sim = Simulation(sc, out_dir=Path(d))
        ac, nav_block, guidance = sim.aircraft, sim.navigation, sim.guidance
        state = ac.state(tick=0, t_s=0.0)
        nav = nav_block.update(state)
        cmd = guidance.update(nav)
        stages = {
            "aircraft.state": _per_call_us(lambda: ac.state(tick=0, t_s=0.0)),
            "navigation": _per_call_us(lambda: nav_block.update(state)),
            "guidance": _per_call_us(lambda: guidance.update(nav)),
            "aircraft.apply": _per_call_us(lambda: ac.apply(cmd)),
            "log row": _per_call_us(lambda: sim._row(state=state, nav=nav, cmd=cmd)),
            f"JSBSim x{sim.control_period}": _per_call_us(lambda: ac.step(sim.control_period)),
        }
        sim.log.close()
    jsbsim_alone = 1.0 / (stages[f"JSBSim x{sim.control_period}"] * 1e-6 * sc.sim.control_rate_hz)
    print(f"scenario {path.name}: {s['sim_time_s']:.1f} s simulated, outcome {s['outcome']}")
    print(f"closed loop (truth navigation, {sc.sim.control_rate_hz} Hz control, {sc.sim.rate_hz} Hz JSBSim, "
          f"Parquet log), simulated s per s:")
    print(f"  wall time: median {np.median(wall_rates):.0f} x real time  (runs {', '.join(f'{r:.0f}' for r in wall_rates)})")
    print(f"  CPU time:  median {np.median(cpu_rates):.0f} x real time  (runs {', '.join(f'{r:.0f}' for r in cpu_rates)})")
    print(f"  first run of the process (one-time initialisation included): {first_wall:.0f} x wall, "
          f"{first_cpu:.0f} x CPU")
    print("per control tick, CPU microseconds:")
    for name, us in stages.items():
        print(f"  {name:16s} {us:7.1f}")
    print(f"JSBSim alone: {jsbsim_alone:.0f} x real time; loop / JSBSim-alone (CPU): "
          f"{np.median(cpu_rates) / jsbsim_alone:.3f}; target: at least 200 x real time")


if __name__ == "__main__":
    main()
