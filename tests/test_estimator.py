"""The navigation filter: consistency with known noise, gating, dropouts, GPS-denied start, late fixes."""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import chi2

from guidance.estimator import EstimatorError, MarkerNavEstimator
from guidance.estimator_params import EstimatorParams
from tests.nav_helpers import CONTROL_HZ, glide_truth, make_state, matched_params, run_filter
from sim.params import check_defaults, describe
from sim.sensors import PositionPrior, SyntheticVisionFix

SENSORS, PARAMS = matched_params()
TRUTH = glide_truth(duration_s=22.0, gravity_mps2=PARAMS.gravity_mps2)   # vision from t = 6 s (300 m range)
SEEDS = range(8)


def _denied(sensors=SENSORS, error_m=30.0):
    return replace(sensors, gps=replace(sensors.gps, denied=True, denied_initial_error_m=error_m,
                                        denied_initial_sigma_m=30.0))


def _two_sided(n_samples, *, dof=3, p=0.95):
    """Two-sided bound on the mean of n_samples independent chi2(dof) values."""
    lo, hi = chi2.ppf([(1 - p) / 2, (1 + p) / 2], dof * n_samples)
    return lo / n_samples, hi / n_samples


def _truth_for(seed):
    """The glide in a wind drawn from the filter's own wind prior, so that the runs sample the prior."""
    w = np.random.default_rng(1000 + seed).normal(0.0, PARAMS.wind_sigma_mps, 2)
    return glide_truth(duration_s=22.0, gravity_mps2=PARAMS.gravity_mps2, wind=(w[0], w[1], 0.0))


@pytest.fixture(scope="module")
def monte_carlo():
    return [run_filter(states=_truth_for(seed), sensors=SENSORS, params=PARAMS, seed=seed) for seed in SEEDS]


def test_params_documented():
    check_defaults(EstimatorParams)
    assert all(doc for *_rest, doc in describe(EstimatorParams))
    with pytest.raises(ValueError, match="must exceed sensors.vision.latency_s"):
        MarkerNavEstimator(sensors=SENSORS, params=EstimatorParams(history_s=0.05))


def test_position_nees_is_consistent_with_known_noise(monte_carlo):
    """8 runs x 22 s with the filter's own noise models: NEES of position within its chi-square bounds.

    The time average uses one sample per second (the error is correlated over
    a fraction of a second, so these are close to independent).
    """
    nees = np.array([r.nees for r in monte_carlo])               # (runs, ticks)
    decimated = nees[:, ::CONTROL_HZ].ravel()
    lo, hi = _two_sided(len(decimated))
    assert lo <= decimated.mean() <= hi, (decimated.mean(), lo, hi)
    assert np.mean(nees < chi2.ppf(0.95, 3)) >= 0.90
    # Ensemble average at each second across the runs: inside the 99 % band nearly always.
    lo_e, hi_e = _two_sided(len(SEEDS), p=0.99)
    per_time = nees[:, ::CONTROL_HZ].mean(axis=0)
    assert np.mean((per_time >= lo_e) & (per_time <= hi_e)) >= 0.9
    # And the estimate is good: centimetres once vision is in.
    err = np.array([np.linalg.norm(r.err_m[-1]) for r in monte_carlo])
    assert err.max() < 0.3


def _ground_ray_lever(state):
    """d p_fix / d (roll, pitch, yaw) of a ground-ray fix at range r from the markers on a 6 deg glide: an attitude
    error turns the rays about the markers, so the fix moves by the rotation's cross product with the line of
    sight, (-r cos g, 0, -r sin g) from marker to camera (x along the runway, z down): the pitch moves it mostly
    in height (r cos g) and a little along (-r sin g), the yaw across (r), the roll across by the height
    (r sin g).  (Of the size estimate_pose gives: 2 markers at 300 m, pitch column (-35, 0, 310) m/rad.)"""
    r = float(np.linalg.norm(state.p_runway_m)) + 40.0
    g = math.radians(6.0)
    return np.array([[0.0, -r * math.sin(g), 0.0], [r * math.sin(g), 0.0, r], [0.0, r * math.cos(g), 0.0]])


def test_ground_ray_fixes_with_the_attitude_bias_are_consistent_as_a_state_not_as_fix_noise():
    """Fixes that all carry the attitude sensor's one bias through their lever arm J (2-3 marker ground-ray
    fixes: 1 deg of heading bias is 5 m across the runway at 300 m, 0.3 deg of pitch 1.6 m in height).
    With J the filter's attitude-bias state takes it and the position NEES stays within its chi-square bounds; the same bias added to each fix's
    covariance as if independent (J Sigma_bias J^T, no J) averages one error over many fixes and the filter
    becomes overconfident: its NEES leaves the bound."""
    att = SENSORS.attitude
    var_bias = np.array([att.roll_pitch_bias_sigma_rad, att.roll_pitch_bias_sigma_rad, att.yaw_bias_sigma_rad]) ** 2

    def as_noise(fix):
        J = np.asarray(fix.J_p_attitude_m_per_rad)
        return replace(fix, cov_runway_m2=np.asarray(fix.cov_runway_m2) + J @ np.diag(var_bias) @ J.T,
                       J_p_attitude_m_per_rad=np.zeros((3, 3)))

    def mean_nees(fix_filter):
        runs = [run_filter(states=_truth_for(seed), sensors=SENSORS, params=PARAMS, seed=seed,
                           ground_ray_lever=_ground_ray_lever, fix_filter=fix_filter) for seed in SEEDS]
        return np.array([r.nees for r in runs])[:, ::CONTROL_HZ].ravel(), runs

    nees, runs = mean_nees(None)
    lo, hi = _two_sided(len(nees))
    assert lo <= nees.mean() <= hi, (nees.mean(), lo, hi)
    nis = np.array([i.nis for r in runs for i in r.estimator.innovations if i.sensor == "vision"])
    lo_n, hi_n = _two_sided(len(nis), p=0.99)
    assert len(nis) > 500 and lo_n <= nis.mean() <= hi_n, (len(nis), nis.mean(), lo_n, hi_n)
    noise_nees, _ = mean_nees(as_noise)
    assert noise_nees.mean() > hi, (noise_nees.mean(), hi)


@pytest.mark.parametrize("sensor, dof", [("vision", 3), ("gps", 3), ("baro", 1), ("airspeed", 1)])
def test_nis_of_every_sensor_is_consistent(monte_carlo, sensor, dof):
    nis = np.array([i.nis for r in monte_carlo for i in r.estimator.innovations if i.sensor == sensor])
    assert len(nis) > 50
    lo, hi = _two_sided(len(nis), dof=dof, p=0.99)      # innovations of a consistent filter are white
    assert lo <= nis.mean() <= hi, (sensor, nis.mean(), lo, hi)


def test_late_fixes_are_applied_at_their_capture_time_exactly():
    """A filter fed fixes 0.1 s late ends where one fed the same fixes on time ends."""
    late = run_filter(states=TRUTH[:900], sensors=SENSORS, params=PARAMS, seed=3)
    t_end = TRUTH[899].t_s
    on_time_sensors = replace(SENSORS, vision=replace(SENSORS.vision, latency_s=0.0))
    # Those captured in the last 0.1 s have not reached the late filter yet; leave them out of the on-time one.
    on_time = run_filter(states=TRUTH[:900], sensors=on_time_sensors, params=PARAMS, seed=3,
                         fix_filter=lambda f: f if f.t_s <= t_end - 0.1 + 1e-9 else None)
    assert np.allclose(late.estimator.x, on_time.estimator.x, atol=1e-9)
    assert np.allclose(late.estimator.P, on_time.estimator.P, atol=1e-12)
    delays = {round(i.delay_s, 6) for i in late.estimator.innovations if i.sensor == "vision"}
    assert delays == {0.1}


def test_outlier_fix_is_rejected_and_recorded_and_valid_ones_accepted():
    t_bad = 12.0

    def corrupt(fix):
        if abs(fix.t_s - t_bad) < 1e-9:
            return replace(fix, p_body_runway_m=fix.p_body_runway_m + np.array([30.0, 0.0, 0.0]))
        return fix

    run = run_filter(states=TRUTH[:800], sensors=SENSORS, params=PARAMS, seed=1, fix_filter=corrupt)
    est = run.estimator
    (bad,) = [r for r in est.rejections if r.sensor == "vision"]
    assert bad.t_s == pytest.approx(t_bad) and bad.reason == "gate"
    assert bad.nis > 50 * bad.threshold and bad.threshold == pytest.approx(chi2.ppf(0.999, 3))
    vision = [i for i in est.innovations if i.sensor == "vision"]
    assert sum(not i.accepted for i in vision) == 1
    assert sum(i.accepted for i in vision) == len(vision) - 1 > 100
    assert np.linalg.norm(run.err_m[int(t_bad * CONTROL_HZ) + 12]) < 0.5   # not dragged by the outlier


def test_through_a_fix_dropout_the_filter_predicts_and_recovers():
    """GPS denied, vision the only position source; fixes missing from 12 s to 15 s."""
    gap = (12.0, 15.0)
    run = run_filter(states=TRUTH, sensors=_denied(), params=PARAMS, seed=2,
                     fix_filter=lambda f: None if gap[0] <= f.t_s < gap[1] else f)
    i0, i1 = (int(round((t + SENSORS.vision.latency_s) * CONTROL_HZ)) for t in gap)
    trace = np.trace(run.P_m2[:, :2, :2], axis1=1, axis2=2)     # horizontal (the baro holds the height)
    assert np.all(np.diff(trace[i0 + 1:i1]) > 0)                # only predicts: the covariance grows
    assert trace[i1 - 1] > 4 * trace[i0 - 1]
    err = np.linalg.norm(run.err_m, axis=1)
    assert err[i0:i1].max() < 3.0 * np.sqrt(trace[i0:i1].max())  # predicting, not diverging
    assert err[i1 + 2 * CONTROL_HZ] < 0.5 * err[i1 - 1] or err[i1 + 2 * CONTROL_HZ] < 0.1
    assert np.trace(run.P_m2[i1 + CONTROL_HZ, :2, :2]) < 0.5 * trace[i1 - 1]
    assert not any(r.sensor == "vision" for r in run.estimator.rejections)


def test_gps_denied_start_with_30_m_error_converges_once_fixes_arrive():
    run = run_filter(states=TRUTH, sensors=_denied(error_m=30.0), params=PARAMS, seed=4)
    err = np.linalg.norm(run.err_m[:, :2], axis=1)
    assert err[0] == pytest.approx(30.0, abs=0.5)
    first_fix = min(i.t_s for i in run.estimator.innovations if i.sensor == "vision")
    assert 5.0 < first_fix < 7.0
    assert err[int((first_fix - 0.1) * CONTROL_HZ)] > 10.0       # dead reckoning until the first fix
    # Within the fixes' own sigma (1.4 m per axis at 300 m range, falling as the range does).
    assert err[int((first_fix + 1.0) * CONTROL_HZ):].max() < 1.5
    settled = int((first_fix + 3.0) * CONTROL_HZ)
    assert err[settled:].max() < 0.75
    assert err[-CONTROL_HZ:].max() < 0.3
    assert not any(r.sensor == "vision" for r in run.estimator.rejections)
    nees = run.nees[settled::CONTROL_HZ]
    lo, hi = _two_sided(len(nees), p=0.99)
    assert lo <= nees.mean() <= hi


def test_old_measurements_are_dropped_and_recorded_and_misuse_is_explained():
    est = MarkerNavEstimator(sensors=SENSORS, params=PARAMS)
    with pytest.raises(EstimatorError, match="call initialise"):
        est.update(t_s=0.0, weight_on_wheels=False)
    run = run_filter(states=TRUTH[:400], sensors=SENSORS, params=PARAMS, seed=0)
    est, state = run.estimator, TRUTH[399]
    fix = SyntheticVisionFix(params=SENSORS.vision, mount_body_m=np.zeros(3), rng=np.random.default_rng(0))
    old = replace(fix.measure(replace(state, p_runway_m=np.array([-100.0, 0.0, -10.0]))), t_s=state.t_s - 1.0)
    est.update(t_s=state.t_s + 1 / 60, fixes=(old,), weight_on_wheels=False)
    assert est.rejections[-1].reason == "older_than_history" and est.rejections[-1].sensor == "vision"
    future = replace(old, t_s=state.t_s + 1.0)
    with pytest.raises(EstimatorError, match="later than the filter time"):
        est.update(t_s=state.t_s + 2 / 60, fixes=(future,), weight_on_wheels=False)
    with pytest.raises(EstimatorError, match="increasing times"):
        est.update(t_s=0.0, weight_on_wheels=False)


def test_estimate_fields_and_extrapolation():
    run = run_filter(states=TRUTH[:300], sensors=SENSORS, params=PARAMS, seed=0)
    est = run.estimator
    nav = est.estimate()
    ahead = est.estimate(t_s=nav.t_s + 0.5)
    assert ahead.t_s == pytest.approx(nav.t_s + 0.5)
    assert np.trace(ahead.cov_p_runway_m2) > np.trace(nav.cov_p_runway_m2)
    assert est.estimate().t_s == nav.t_s                         # asking ahead changed nothing
    # Asking ahead is the prediction the filter makes when no measurement comes.
    predicted = est.update(t_s=nav.t_s + 0.5, weight_on_wheels=False)
    assert ahead.p_runway_m == pytest.approx(predicted.p_runway_m, abs=1e-12)
    assert ahead.cov_p_runway_m2 == pytest.approx(predicted.cov_p_runway_m2, abs=1e-12)
    assert np.linalg.norm(ahead.p_runway_m - nav.p_runway_m - 0.5 * nav.v_runway_mps) < 0.1
    state = TRUTH[299]
    assert nav.source == "vision" and not nav.weight_on_wheels
    assert nav.alt_agl_m == pytest.approx(-nav.p_runway_m[2])
    assert nav.roll_rad == pytest.approx(state.roll_rad, abs=0.03)
    assert nav.airspeed_mps == pytest.approx(state.airspeed_mps, abs=1.5)
    with pytest.raises(EstimatorError, match="before the filter time"):
        est.estimate(t_s=0.0)


def test_initialise_needs_samples_of_one_tick():
    run = run_filter(states=TRUTH[:2], sensors=SENSORS, params=PARAMS, seed=0)
    imu = run.estimator._imu
    est = MarkerNavEstimator(sensors=SENSORS, params=PARAMS)
    prior = PositionPrior(t_s=imu.t_s + 1.0, p_runway_m=np.zeros(3), cov_runway_m2=np.eye(3), source="prior")
    with pytest.raises(EstimatorError, match="same tick"):
        est.initialise(prior=prior, imu=imu, airspeed=run.estimator._airspeed)
    assert math.isfinite(run.nees[-1])


def _braking_then_standing(*, v0_mps=8.0, decel_mps2=2.0, stand_s=8.0):
    """On the wheels: a steady braked deceleration to a stop, then standing (one state per control tick)."""
    dt = 1.0 / CONTROL_HZ
    p, v = np.array([300.0, 0.0, 0.0]), np.array([v0_mps, 0.0, 0.0])
    states = []
    n_brake = int(round(v0_mps / decel_mps2 * CONTROL_HZ))
    for k in range(n_brake + int(stand_s * CONTROL_HZ)):
        a = np.array([-decel_mps2, 0.0, 0.0]) if k < n_brake else np.zeros(3)
        states.append(make_state(tick=2 * k, p=p.copy(), v=v.copy(), a=a, wind=np.zeros(3),
                                 gravity_mps2=PARAMS.gravity_mps2, alpha_rad=0.0, on_ground=True))
        p = p + v * dt + 0.5 * a * dt ** 2
        v = v + a * dt
    return states


def test_zero_velocity_update_at_a_stop_and_never_while_braking():
    # Braking at a steady 2 m/s^2 looks as steady to the IMU as standing; only the specific force's
    # direction (gravity alone at the measured attitude, or not) tells them apart.
    states = _braking_then_standing()
    run = run_filter(states=states, sensors=_denied(error_m=0.0), params=PARAMS, seed=3, vision=False)
    est = run.estimator
    speed_at = {round(s.t_s, 6): float(np.linalg.norm(s.v_runway_mps)) for s in states}
    zupt = [i for i in est.innovations if i.sensor == "zupt"]
    assert zupt, "a standing aircraft got no zero-velocity update"
    assert max(speed_at[round(i.t_s, 6)] for i in zupt) < 1e-9
    t_stop = min(t for t, s in speed_at.items() if s < 1e-9)
    assert min(i.t_s for i in zupt) < t_stop + 1.0     # within the stationarity window and a little
    final = est.estimate()
    assert float(np.linalg.norm(final.v_runway_mps)) < 0.05
