"""Is the navigation filter honest about its error?  Normalised estimate errors over the vision-navigated approach.

    PYOPENGL_PLATFORM=egl .venv/bin/python bench/bench_nav_consistency.py [SCENARIO ...]

Runs each scenario (default: every vision-navigated scenario under scenarios/vision and scenarios/faults, about
15 s each here) and reads its step log: on every tick of the approach phase with the vision source, the
estimate's error against the truth divided by the estimate's own 1-sigma on that axis,

    z_k = (p_est,k - p_true,k) / sigma_k        (runway frame: x along-track, y cross-track, z down)

For a consistent filter z is standard normal: mean z^2 = 1 and |z| > 2 on about 5 % of the ticks.  A mean z^2
well above 1 is an overconfident filter (errors it does not admit), well below 1 a pessimistic one.  The ticks
are correlated in time, so these are summaries of one run each, not independent samples.  Prints per scenario
the mean z^2 and the share of |z| > 2 per axis, then the median over the scenarios.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sim.loop import run_scenario  # noqa: E402
from sim.regression import scenario_files  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402

AXES = ("x", "y", "z")


def default_scenarios() -> list[Path]:
    """The vision-navigated scenarios under scenarios/vision and scenarios/faults."""
    files = scenario_files(ROOT / "scenarios" / "vision") + scenario_files(ROOT / "scenarios" / "faults")
    return [p for p in files if load_scenario(p).navigation.source == "vision"]


def consistency(steps) -> dict[str, tuple[float, float]] | None:
    """Per axis (mean z^2, share of |z| > 2) over the approach ticks navigated by vision; None if there are none."""
    v = steps[(steps.nav_source == "vision") & (steps.phase == "approach")]
    if not len(v):
        return None
    out = {}
    for a in AXES:
        z = ((v[f"nav_{a}_m"] - v[f"{a}_m"]) / v[f"nav_sigma_{a}_m"]).to_numpy()
        out[a] = (float(np.mean(z ** 2)), float(np.mean(np.abs(z) > 2.0)))
    return out


def main(argv=None) -> int:
    import pandas as pd
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenarios", nargs="*", type=Path)
    a = ap.parse_args(argv)
    files = a.scenarios or default_scenarios()
    print(f"{'scenario':42s} " + "   ".join(f"{ax}: mean z^2  |z|>2" for ax in AXES))
    rows = []
    for f in files:
        with tempfile.TemporaryDirectory() as d:
            run_scenario(load_scenario(f), out_dir=Path(d) / "run")
            c = consistency(pd.read_parquet(Path(d) / "run" / "steps"))
        name = str(f.resolve().relative_to(ROOT)) if f.resolve().is_relative_to(ROOT) else str(f)
        if c is None:
            print(f"{name:42s} no vision-navigated approach")
            continue
        rows.append(c)
        print(f"{name:42s} " + "   ".join(f"   {c[ax][0]:7.2f}  {c[ax][1]:5.2f}" for ax in AXES), flush=True)
    if rows:
        print(f"{'median over ' + str(len(rows)) + ' scenarios':42s} "
              + "   ".join(f"   {np.median([r[ax][0] for r in rows]):7.2f}  {np.median([r[ax][1] for r in rows]):5.2f}"
                         for ax in AXES))
        print("scenarios with mean z^2 > 4: " + ", ".join(f"{ax} {sum(r[ax][0] > 4 for r in rows)}" for ax in AXES)
              + f" of {len(rows)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
