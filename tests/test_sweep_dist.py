"""--vary parsing and validation, and the sweep plan: run i's seed and draws come from the sweep seed alone."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sim.params import ParamError
from sim.sweep.dist import Choice, Normal, Uniform, parse_vary, plan_run, toml_literal
from sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = ROOT / "scenarios" / "nominal.toml"


def test_distributions_parse_with_their_types():
    assert parse_vary("wind.speed_mps=uniform:0:6", scenario_path=NOMINAL).dist == Uniform(0.0, 6.0)
    assert parse_vary("initial.lateral_offset_m=normal:0:5", scenario_path=NOMINAL).dist == Normal(0.0, 5.0)
    assert parse_vary("wind.turbulence=choice:none,light,moderate", scenario_path=NOMINAL).dist == \
        Choice(("none", "light", "moderate"))
    assert parse_vary("runway.markers=choice:4,6,8", scenario_path=NOMINAL).dist == Choice((4, 6, 8))


@pytest.mark.parametrize("spec, words", [
    ("wind.speedd_mps=uniform:0:6", "unknown key"),
    ("wind=uniform:0:6", "is a table"),
    ("wind.speed_mps=uniform:6:0", "LO < HI"),
    ("wind.speed_mps=uniform:0", "two numbers"),
    ("wind.speed_mps=uniform:0:x", "not a number"),
    ("wind.speed_mps=uniform:0:99", "out of range"),
    ("wind.speed_mps=normal:0:-1", "positive STD"),
    ("wind.speed_mps=beta:1:2", "unknown distribution"),
    ("wind.turbulence=choice:none,stormy", "not allowed"),
    ("runway.markers=uniform:4:8", "choice"),
    ("wind.speed_mps", "KEY=DIST"),
])
def test_bad_vary_is_a_param_error_that_says_what_to_do(spec, words):
    with pytest.raises(ParamError, match=words):
        parse_vary(spec, scenario_path=NOMINAL)


def test_normal_draws_stay_inside_the_keys_range():
    v = parse_vary("wind.speed_mps=normal:0:5", scenario_path=NOMINAL)  # allowed 0 .. 30
    draws = [plan_run(sweep_seed=7, index=i, varies=(v,)).values[0][1] for i in range(200)]
    assert min(draws) >= 0.0 and max(draws) <= 30.0
    assert 2.0 < np.mean(draws) < 6.0   # a half-normal of sigma 5 has mean 4.0


def test_run_i_depends_on_the_sweep_seed_and_i_only():
    varies = (parse_vary("wind.speed_mps=uniform:0:6", scenario_path=NOMINAL),
              parse_vary("wind.turbulence=choice:none,light", scenario_path=NOMINAL))
    a = plan_run(sweep_seed=5, index=3, varies=varies)
    assert a == plan_run(sweep_seed=5, index=3, varies=varies)
    assert a != plan_run(sweep_seed=5, index=4, varies=varies)
    assert a != plan_run(sweep_seed=6, index=3, varies=varies)
    seeds = {plan_run(sweep_seed=5, index=i, varies=varies).seed for i in range(100)}
    assert len(seeds) == 100
    # the drawn overrides load back to exactly the drawn values
    sc = load_scenario(NOMINAL, overrides=a.overrides, seed=a.seed)
    assert sc.wind.speed_mps == a.values[0][1] and sc.wind.turbulence == a.values[1][1] and sc.seed == a.seed


def test_toml_literal_round_trips():
    from sim.scenario import _parse_value

    for value in (0.1 + 0.2, -3.0, 1e-7, 7, True, "light"):
        parsed = _parse_value(toml_literal(value))
        assert parsed == value and type(parsed) is type(value)


def test_cli_bad_dist_is_one_line_exit_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "sim.cli", "sweep", "scenarios/nominal.toml", "--runs", "2",
                           "--vary", "wind.speed_mps=uniform:0:99", "--out", str(tmp_path / "s")],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.startswith("autoland: error: --vary wind.speed_mps=uniform:0:99") and \
        proc.stderr.count("\n") == 1, proc.stderr
    assert not (tmp_path / "s").exists()
