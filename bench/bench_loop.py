"""Truth-state loop speed (no camera): simulated seconds per wall second, and JSBSim alone for comparison.

    .venv/bin/python bench/bench_loop.py [SCENARIO]
"""
from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from aircraft.adapter import JSBSimAircraft  # noqa: E402
from sim.loop import run_scenario  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402


def main() -> None:
    path = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "scenarios" / "nominal.toml"
    sc = load_scenario(path)
    rates = []
    for i in range(3):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            s = run_scenario(sc, out_dir=Path(d) / "run").summary
            wall = time.perf_counter() - t0
        rates.append(s["sim_time_s"] / wall)
    ac = JSBSimAircraft(aircraft=sc.aircraft, runway=sc.runway, rate_hz=sc.sim.rate_hz)
    ac.reset(initial=sc.initial, wind=sc.wind, flaps_norm=1.0, glide_slope_deg=6.0, throttle_norm=0.45,
             rng=np.random.default_rng(0))
    n = 20 * sc.sim.rate_hz
    t0 = time.perf_counter()
    ac.step(n)
    jsbsim_rate = 20.0 / (time.perf_counter() - t0)
    print(f"scenario {path.name}: {s['sim_time_s']:.1f} s simulated, outcome {s['outcome']}")
    print(f"closed loop (truth navigation, {sc.sim.control_rate_hz} Hz control, {sc.sim.rate_hz} Hz JSBSim, "
          f"Parquet log): median {np.median(rates):.0f} x real time (runs: {', '.join(f'{r:.0f}' for r in rates)})")
    print(f"JSBSim alone, same model: {jsbsim_rate:.0f} x real time")
    print(f"loop / JSBSim-alone ratio: {np.median(rates) / jsbsim_rate:.3f}  (target: at least 200 x real time)")


if __name__ == "__main__":
    main()
