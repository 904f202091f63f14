"""Consistency and cost of the navigation filter, the numbers quoted in guidance/README.md.

    .venv/bin/python bench/bench_estimator.py [N_SEEDS]

1. Synthetic glide (the filter's own noise models), N_SEEDS runs of 22 s:
   position NEES (time average, one sample a second) and the NIS of every sensor.
2. JSBSim nominal approach flown on the true state, estimator in parallel
   (GPS, and GPS-denied with a 30 m initial error): position error at 50 m and
   10 m height and at touchdown, NEES, vision NIS, wall time per update.
"""
from __future__ import annotations

import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.stats import chi2

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from tests.nav_helpers import glide_truth, matched_params, run_filter  # noqa: E402
from test_estimator_jsbsim import _at_height, _fly  # noqa: E402


def band(n: int, *, dof: int, p: float = 0.95) -> str:
    lo, hi = chi2.ppf([(1 - p) / 2, (1 + p) / 2], dof * n) / n
    return f"[{lo:.2f}, {hi:.2f}]"


def main(n_seeds: int) -> None:
    sensors, params = matched_params()
    runs = []
    t0 = time.perf_counter()
    for seed in range(n_seeds):
        w = np.random.default_rng(1000 + seed).normal(0.0, params.wind_sigma_mps, 2)
        truth = glide_truth(duration_s=22.0, gravity_mps2=params.gravity_mps2, wind=(w[0], w[1], 0.0))
        runs.append(run_filter(states=truth, sensors=sensors, params=params, seed=seed))
    ticks = sum(len(r.nees) for r in runs)
    wall = time.perf_counter() - t0
    nees = np.concatenate([r.nees[::60] for r in runs])
    print(f"synthetic glide, {n_seeds} runs x 22 s ({wall / ticks * 1e6:.0f} us per tick incl. sensors)")
    print(f"  position NEES, 1 Hz samples: mean {nees.mean():.2f} (95% band {band(len(nees), dof=3)}, n={len(nees)}); "
          f"per-tick below chi2(3) 95%: {np.mean(np.concatenate([r.nees for r in runs]) < chi2.ppf(0.95, 3)):.3f}")
    for sensor, dof in (("vision", 3), ("gps", 3), ("baro", 1), ("airspeed", 1)):
        nis = np.array([i.nis for r in runs for i in r.estimator.innovations if i.sensor == sensor])
        print(f"  NIS {sensor:8s}: mean {nis.mean():.3f} (dof {dof}, 95% band {band(len(nis), dof=dof)}, n={len(nis)})")
    for mode in ("gps", "gps_denied"):
        override = None if mode == "gps" else (lambda s: replace(s, gps=replace(s.gps, denied=True)))
        t0 = time.perf_counter()
        guidance, est, rows = _fly(override)
        wall = time.perf_counter() - t0
        td = next(row for row in rows if row[1])
        print(f"JSBSim nominal, {mode}: {guidance.phase.value}, {len(rows)} ticks, {wall:.2f} s wall (with JSBSim)")
        for name, row in (("50 m", _at_height(rows, 50.0)), ("10 m", _at_height(rows, 10.0)), ("touchdown", td)):
            sig = np.sqrt(np.diag(row[3]))
            print(f"  {name:9s}: error {np.round(row[2], 3)} m, |e| {np.linalg.norm(row[2]):.3f} m, "
                  f"sigma {np.round(sig, 3)} m")
        nees = np.array([row[4] for row in rows])
        if mode == "gps_denied":
            nees = nees[int(round(min(i.t_s for i in est.innovations if i.sensor == "vision") * 60)):]
        d = nees[::60]
        vis = np.array([i.nis for i in est.innovations if i.sensor == "vision"])
        print(f"  NEES 1 Hz mean {d.mean():.2f} (99% band {band(len(d), dof=3, p=0.99)}); per tick below 95%: "
              f"{np.mean(nees < chi2.ppf(0.95, 3)):.3f}; vision NIS mean {vis.mean():.2f} (n={len(vis)}); "
              f"rejections {[(r.sensor, r.reason) for r in est.rejections]}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 8)
