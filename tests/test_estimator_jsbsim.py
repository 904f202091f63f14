"""The estimator beside the real aircraft: JSBSim and the autoland law fly the nominal approach on the TRUE state;
the sensors and the estimator run in parallel from the same true states, with synthetic vision fixes
(sigma growing with range, none beyond 300 m) delivered 0.1 s late.  Guidance never sees the estimate.
"""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

from aircraft.adapter import JSBSimAircraft
from guidance.autoland import AutolandGuidance, Phase
from guidance.estimator import MarkerNavEstimator
from guidance.estimator_params import EstimatorParams
from guidance.navigation import TruthNavigation
from sim.clock import Clock
from sim.scenario import load_scenario
from sim.sensors import FixDelayLine, SensorSuite, SyntheticVisionFix

ROOT = Path(__file__).resolve().parents[1]


def _fly(sensors_override=None):
    sc = load_scenario(ROOT / "scenarios" / "nominal.toml")
    sensors = sc.sensors if sensors_override is None else sensors_override(sc.sensors)
    clock = Clock(base_rate_hz=sc.sim.rate_hz)
    period = clock.period_ticks(rate_hz=sc.sim.control_rate_hz, name="sim.control_rate_hz")
    camera_period = clock.period_ticks(rate_hz=sc.camera.rate_hz, name="camera.rate_hz")
    rng_aircraft, rng_sensors, rng_vision = np.random.default_rng(sc.seed).spawn(3)
    g = sc.guidance
    aircraft = JSBSimAircraft(aircraft=sc.aircraft, runway=sc.runway, rate_hz=sc.sim.rate_hz)
    aircraft.reset(initial=sc.initial, wind=sc.wind, flaps_norm=g.flaps_norm, glide_slope_deg=g.glide_slope_deg,
                   throttle_norm=g.throttle_trim_norm, rng=rng_aircraft)
    gear = aircraft.gear_positions_body_m
    guidance = AutolandGuidance(params=g, dt_s=period / clock.base_rate_hz,
                                main_gear_body_m=gear[gear[:, 0] <= np.median(gear[:, 0])])
    truth = TruthNavigation()
    suite = SensorSuite(params=sensors, clock=clock, control_rate_hz=sc.sim.control_rate_hz, rng=rng_sensors)
    mount = np.array([sc.camera.mount_x_m, sc.camera.mount_y_m, sc.camera.mount_z_m])
    camera = SyntheticVisionFix(params=sensors.vision, mount_body_m=mount, rng=rng_vision)
    delay = FixDelayLine(latency_s=sensors.vision.latency_s)
    est = MarkerNavEstimator(sensors=sensors, params=EstimatorParams())
    rows = []
    tick = 0
    while tick <= clock.ticks(sc.sim.max_time_s):
        state = aircraft.state(tick=tick, t_s=clock.time_s(tick))
        r = suite.measure(state)
        if tick == 0:
            est.initialise(prior=suite.initial_prior(state), imu=r.imu, airspeed=r.airspeed)
        if tick % camera_period == 0:
            delay.push(camera.measure(state))
        nav = est.update(t_s=state.t_s, imu=r.imu, gps=r.gps, baro=r.baro, airspeed=r.airspeed,
                         fixes=delay.pop_due(state.t_s), weight_on_wheels=r.weight_on_wheels)
        aircraft.apply(guidance.update(truth.update(state)))
        e = np.asarray(nav.p_runway_m) - state.p_runway_m
        P = np.asarray(nav.cov_p_runway_m2)
        rows.append((state.alt_agl_m, state.any_weight_on_wheels, e, P, float(e @ np.linalg.solve(P, e)),
                     state.t_s, float(np.hypot(*state.v_runway_mps[:2]))))
        if guidance.finished or state.structure_contact:
            break
        aircraft.step(period)
        tick += period
    return guidance, est, rows


def _at_height(rows, h_m):
    return next(row for row in rows if row[0] <= h_m)


@pytest.mark.parametrize("mode", ["gps", "gps_denied"])
def test_estimate_along_a_real_landing(mode):
    override = None if mode == "gps" else (lambda s: replace(s, gps=replace(s.gps, denied=True)))
    guidance, est, rows = _fly(override)
    assert guidance.phase is Phase.STOPPED
    h50, h10 = _at_height(rows, 50.0), _at_height(rows, 10.0)
    touchdown = next(row for row in rows if row[1])
    # At 50 m the threshold is 500 m away, beyond the fixes' 300 m: GPS (or, denied, dead reckoning from the
    # 30 m prior) is all there is, and the error must lie inside the reported covariance.
    assert h50[4] < chi2.ppf(0.999, 3)
    if mode == "gps":
        assert np.linalg.norm(h50[2]) < 4.0
    # With the fixes in: decimetres at 10 m and at touchdown.
    assert np.linalg.norm(h10[2]) < 0.5
    assert np.linalg.norm(touchdown[2]) < 0.5
    assert abs(touchdown[2][2]) < 0.2
    # Consistency is claimed for the flight: on the wheels the ground constraints (no sideways or vertical
    # velocity, zero velocity when standing) are deliberately tight pseudo-measurements, and the markers are
    # behind the aircraft, so the rollout is left out.
    n_air = next(i for i, row in enumerate(rows) if row[1])
    nees = np.array([row[4] for row in rows[:n_air]])
    if mode == "gps_denied":
        # Before the first fix the error is the prior's fixed 30 m (by construction, not a draw from it).
        first_fix_s = min(i.t_s for i in est.innovations if i.sensor == "vision")
        nees = nees[int(round(first_fix_s * 60)):]
    assert np.mean(nees < chi2.ppf(0.95, 3)) >= 0.90
    decimated = nees[::60]                       # one a second
    lo, hi = chi2.ppf([0.005, 0.995], 3 * len(decimated)) / len(decimated)
    assert lo <= decimated.mean() <= hi, (decimated.mean(), lo, hi)
    vision = np.array([i.nis for i in est.innovations if i.sensor == "vision"])
    assert len(vision) > 400
    lo, hi = chi2.ppf([0.025, 0.975], 3 * len(vision)) / len(vision)
    assert lo <= vision.mean() <= hi
    assert sum(r.sensor == "vision" for r in est.rejections) <= 2
    # The rollout: the estimate keeps up with the aircraft to the stop (a zero-velocity update taken for a
    # steady braked deceleration once froze it mid-rollout); no zero-velocity update while it moves.
    assert max(np.linalg.norm(row[2][:2]) for row in rows[n_air:]) < 0.5
    speed_at = {round(row[5], 6): row[6] for row in rows}
    assert all(speed_at[round(i.t_s, 6)] < 0.05 for i in est.innovations if i.sensor == "zupt")
