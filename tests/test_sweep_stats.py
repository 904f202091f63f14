"""Sweep statistics: the Wilson interval against published values, the 95 % ellipse, the summary."""
import math

import numpy as np
import pandas as pd
import pytest

from sim.sweep.stats import ellipse_95, summarize, wilson_interval
from sim.sweep.worker import summary_row

# Newcombe, "Two-sided confidence intervals for the single proportion: comparison of seven methods",
# Statistics in Medicine 17 (1998) 857-872, Table II, method 3 (Wilson score interval without continuity correction).
NEWCOMBE = [((81, 263), (0.2553, 0.3662)), ((15, 148), (0.0624, 0.1605)), ((0, 20), (0.0000, 0.1611)),
            ((1, 29), (0.0061, 0.1718))]


@pytest.mark.parametrize("counts, expected", NEWCOMBE)
def test_wilson_matches_published_values(counts, expected):
    lo, hi = wilson_interval(*counts)
    assert lo == pytest.approx(expected[0], abs=5e-5) and hi == pytest.approx(expected[1], abs=5e-5)


def test_wilson_bounds_solve_the_score_equation():
    k, n, z = 7, 19, 1.959963984540054
    for p0 in wilson_interval(k, n):
        assert abs(k / n - p0) == pytest.approx(z * math.sqrt(p0 * (1 - p0) / n), rel=1e-9)
    assert wilson_interval(10, 10)[1] == 1.0 and wilson_interval(0, 10)[0] == 0.0
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_ellipse_of_an_axis_aligned_cloud():
    rng = np.random.default_rng(1)
    x, y = rng.normal(40.0, 6.0, 20000), rng.normal(0.0, 1.0, 20000)
    e = ellipse_95(x, y)
    assert e["semi_major_m"] == pytest.approx(6.0 * math.sqrt(5.991), rel=0.03)
    assert e["semi_minor_m"] == pytest.approx(1.0 * math.sqrt(5.991), rel=0.03)
    assert min(abs(e["angle_deg"]), 180 - abs(e["angle_deg"])) < 2.0
    inside = ((x - 40) / e["semi_major_m"]) ** 2 + (y / e["semi_minor_m"]) ** 2 <= 1
    assert inside.mean() == pytest.approx(0.95, abs=0.01)
    assert ellipse_95(x[:2], y[:2]) is None


def _summary(outcome, *, x=None, nav=None):
    s = {"outcome": outcome, "touchdown": None if x is None else {"x_m": x, "y_m": 0.5, "sink_rate_mps": 0.8,
                                                                   "airspeed_mps": 15, "pitch_deg": 5, "roll_deg": 0,
                                                                   "time_s": 30},
         "stop": None, "sim_time_s": 40.0, "scenario": {"guidance": {"aim_point_m": 30.0}}, "limits": {}}
    if nav is not None:
        s["navigation"] = nav
    return s


def test_summary_counts_and_detection_range_only_when_reported():
    rows = [summary_row(_summary("landed", x=40.0)), summary_row(_summary("landed", x=44.0)),
            summary_row(_summary("go_around"))]
    for r in rows:
        r.update(failed=False, wall_time_s=1.0)
    s = summarize(pd.DataFrame(rows))
    assert s["outcomes"] == {"go_around": 1, "landed": 2} and s["success"]["count"] == 2
    assert s["touchdown"]["x_m"]["mean"] == 42.0 and s["touchdown"]["from_aim_point_m"]["mean"] == 12.0
    assert s["detection"] is None
    nav_rows = [summary_row(_summary("landed", x=40.0, nav={"first_detection_range_m": r, "fixes": 10}))
                for r in (180.0, 220.0)]
    for r in nav_rows:
        r.update(failed=False, wall_time_s=1.0)
    s = summarize(pd.DataFrame(nav_rows))
    assert s["detection"]["first_detection_range_m"]["mean"] == 200.0
    assert "nav_fixes" in nav_rows[0]
