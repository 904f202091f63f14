"""Tuning: a deliberately bad flare height (18 m: every run goes around) is tuned back, and the tuned value
lands where a hand sweep of the same runs puts the optimum.  Short approaches (250 m out, 28 m up); the
objective is deterministic (every trial flies the same dispersed runs), so is the test."""
import tomllib

import numpy as np

from sim.sweep.runner import make_spec, run_sweep
from sim.sweep.tune import TuneOptions, score, tune

from tests.test_sweep import NOMINAL, ROOT

KEY = "guidance.flare_height_m"
BASE = ("initial.distance_m=250", "initial.altitude_m=28", f"{KEY}=18.0")   # the bad value
VARY = ("initial.altitude_m=uniform:24:32",)
GRID = (0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 18.0)
RUNS, SEED = 2, 3


def test_tuned_flare_height_lands_at_the_hand_sweep_optimum(tmp_path):
    # the hand sweep: J of the same runs on a coarse grid
    hand = []
    for value in GRID:
        spec = make_spec(scenario_path=str(ROOT / NOMINAL), base_overrides=(*BASE, f"{KEY}={value}"), vary_texts=VARY,
                         seed=SEED, runs=RUNS)
        hand.append(score(run_sweep(spec, out_dir=tmp_path / f"hand-{value}", workers=1, backend="inline",
                                    progress=False).table)[0])
    best_i = int(np.argmin(hand))
    assert hand[-1] > 1.0                 # the bad value fails every run
    assert 0 < best_i < len(GRID) - 1     # an interior optimum: the check below is not an edge case
    lo, hi = GRID[best_i - 1], GRID[best_i + 1]

    options = TuneOptions(scenario=str(ROOT / NOMINAL), params=(f"{KEY}=0.5:18:log",), trials=10,
                          runs_per_trial=RUNS, vary=VARY, overrides=BASE, seed=SEED, workers=1)
    result = tune(options, out_dir=tmp_path / "tune")
    tuned = result.best_params[KEY]
    assert lo <= tuned <= hi, (tuned, dict(zip(GRID, hand)))
    assert result.best_value <= hand[best_i] + 0.02 and result.best_value < 1.0
    best = tomllib.loads((tmp_path / "tune" / "best.toml").read_text())
    assert best["guidance"]["flare_height_m"] == tuned
    html = (tmp_path / "tune" / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 2
    # the study resumes from study.db: asking for 12 trials runs 2 more, not 12
    again = tune(TuneOptions(**{**options.__dict__, "trials": 12}), out_dir=tmp_path / "tune")
    assert again.completed == 12
    assert not any((tmp_path / "tune" / "trials" / "0000").glob("runs/*"))   # run logs dropped, rows kept
    assert len(list((tmp_path / "tune" / "trials" / "0000" / "rows").glob("*.json"))) == RUNS
