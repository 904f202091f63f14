"""Sensor models: noise, biases and their drift measured over many samples; rates, outages, determinism."""
import math
from dataclasses import replace

import numpy as np
import pytest

from tests.nav_helpers import CLOCK, CONTROL_HZ, make_state
from sim.params import ParamError, build, check_defaults, describe
from sim.scenario import load_scenario
from sim.sensor_params import GpsParams, ImuParams, SensorParams, VisionParams
from sim.sensors import (AirspeedSensor, Barometer, FixDelayLine, Gps, Imu, SensorSuite, SyntheticVisionFix)

G = 9.80665


def _state(tick=0, p=(-300.0, 1.0, -30.0), v=(17.0, 0.0, 1.8), on_ground=False):
    return make_state(tick=tick, p=np.array(p), v=np.array(v), a=np.zeros(3), wind=np.zeros(3), gravity_mps2=G,
                      on_ground=on_ground)


def _states(n_ticks, **kw):
    """States on consecutive 60 Hz control ticks (the position does not matter for the noise statistics)."""
    step = CLOCK.base_rate_hz // CONTROL_HZ
    base = _state(**kw)
    return [replace(base, tick=k * step, t_s=CLOCK.time_s(k * step)) for k in range(n_ticks)]


def test_defaults_respect_their_ranges_and_every_key_is_documented():
    check_defaults(SensorParams)
    rows = describe(SensorParams)
    assert len(rows) >= 30
    for key, _tp, unit, _allowed, _default, doc in rows:
        assert doc, key
    assert load_scenario(None).sensors == SensorParams()


def test_scenario_sensors_table_is_validated(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("[sensors.gps]\ndenied = true\noutage_below_height_m = 15\n[sensors.vision]\nlatency_s = 0.05\n")
    sc = load_scenario(path)
    assert sc.sensors.gps.denied and sc.sensors.gps.outage_below_height_m == 15.0
    assert sc.sensors.vision.latency_s == 0.05
    with pytest.raises(ParamError, match="sensors.gps.outage_end_s"):
        build(GpsParams, {"outage_start_s": 10.0, "outage_end_s": 5.0}, prefix="sensors.gps.")
    with pytest.raises(ParamError, match="sensors.imu.accel_bias_sigma_mps2.*out of range"):
        load_scenario(None, overrides=("sensors.imu.accel_bias_sigma_mps2=-1",))


def test_imu_white_noise_and_random_walk_bias_match_their_parameters():
    params = ImuParams(accel_bias_walk_mps2_per_rts=0.01, gyro_bias_walk_radps_per_rts=0.002)
    imu = Imu(params=params, attitude=SensorParams().attitude, clock=CLOCK, control_rate_hz=CONTROL_HZ,
              rng=np.random.default_rng(5))
    noise_a, noise_g, bias_a, bias_g = [], [], [], []
    for state in _states(20000):
        b_a, b_g = imu.accel_bias_mps2.copy(), imu.gyro_bias_radps.copy()
        s = imu.measure(state)
        noise_a.append(s.accel_body_mps2 - state.accel_body_mps2 - b_a)
        noise_g.append(s.omega_body_radps - state.omega_body_radps - b_g)
        bias_a.append(b_a)
        bias_g.append(b_g)
    dt = 1.0 / params.rate_hz
    # sigma_d = N / sqrt(dt) per sample.
    assert np.std(noise_a, axis=0) == pytest.approx(np.full(3, params.accel_noise_density_mps2_per_rthz
                                                            / math.sqrt(dt)), rel=0.03)
    assert np.std(noise_g, axis=0) == pytest.approx(np.full(3, params.gyro_noise_density_radps_per_rthz
                                                            / math.sqrt(dt)), rel=0.03)
    # Random walk: per-sample increments of sigma_rw sqrt(dt).
    assert np.std(np.diff(bias_a, axis=0), axis=0) == pytest.approx(
        np.full(3, params.accel_bias_walk_mps2_per_rts * math.sqrt(dt)), rel=0.03)
    assert np.std(np.diff(bias_g, axis=0), axis=0) == pytest.approx(
        np.full(3, params.gyro_bias_walk_radps_per_rts * math.sqrt(dt)), rel=0.03)


def test_turn_on_biases_and_attitude_errors_match_their_parameters():
    p = SensorParams()
    rng = np.random.default_rng(6)
    imus = [Imu(params=p.imu, attitude=p.attitude, clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=child)
            for child in rng.spawn(3000)]
    assert np.std([i.accel_bias_mps2 for i in imus], axis=0) == pytest.approx(
        np.full(3, p.imu.accel_bias_sigma_mps2), rel=0.06)
    assert np.std([i.gyro_bias_radps for i in imus], axis=0) == pytest.approx(
        np.full(3, p.imu.gyro_bias_sigma_radps), rel=0.06)
    a = p.attitude
    assert np.std([i.attitude_bias_rad for i in imus], axis=0) == pytest.approx(
        [a.roll_pitch_bias_sigma_rad, a.roll_pitch_bias_sigma_rad, a.yaw_bias_sigma_rad], rel=0.06)
    # Attitude white noise around one unit's constant bias.
    imu = imus[0]
    errs = []
    for st in _states(5000):
        s = imu.measure(st)
        errs.append([s.roll_rad - st.roll_rad, s.pitch_rad - st.pitch_rad, s.yaw_runway_rad - st.yaw_runway_rad])
    assert np.mean(errs, axis=0) == pytest.approx(imu.attitude_bias_rad, abs=3e-4)
    assert np.std(errs, axis=0) == pytest.approx([a.roll_pitch_noise_rad, a.roll_pitch_noise_rad, a.yaw_noise_rad],
                                                 rel=0.05)


def test_baro_noise_offset_drift_and_airspeed_noise():
    p = SensorParams()
    baro_p = replace(p.baro, bias_walk_m_per_rts=0.2)
    baro = Barometer(params=baro_p, clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=np.random.default_rng(7))
    air = AirspeedSensor(params=p.airspeed, clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=np.random.default_rng(8))
    noise, biases, air_err = [], [], []
    for st in _states(60000):
        b = baro.bias_m
        s = baro.measure(st)
        if s is not None:
            noise.append(s.height_m - (-st.p_runway_m[2]) - b)
            biases.append(b)
        a = air.measure(st)
        if a is not None:
            air_err.append(a.airspeed_mps - st.airspeed_mps)
    assert np.std(noise) == pytest.approx(baro_p.noise_m, rel=0.03)
    assert np.std(np.diff(biases)) == pytest.approx(baro_p.bias_walk_m_per_rts * math.sqrt(1 / baro_p.rate_hz), rel=0.03)
    assert np.std(air_err) == pytest.approx(p.airspeed.noise_mps, rel=0.03)
    assert abs(np.mean(air_err)) < 0.01
    offsets = [Barometer(params=p.baro, clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=c).bias_m
               for c in np.random.default_rng(9).spawn(3000)]
    assert np.std(offsets) == pytest.approx(p.baro.bias_sigma_m, rel=0.06)


def test_gps_bias_is_a_gauss_markov_process_of_the_given_sigma_and_time_constant():
    params = GpsParams(rate_hz=60, bias_time_constant_s=1.0, bias_horizontal_m=3.0, bias_vertical_m=5.0)
    gps = Gps(params=params, clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=np.random.default_rng(10))
    noise, bias = [], []
    for st in _states(60000):           # 1000 s: 1000 correlation times
        b = gps.bias_m.copy()
        fix = gps.measure(st)
        if fix is not None:
            noise.append(fix.p_runway_m - st.p_runway_m - b)
            bias.append(b)
    bias, noise = np.array(bias), np.array(noise)
    assert np.std(bias, axis=0) == pytest.approx([3.0, 3.0, 5.0], rel=0.1)
    assert np.std(noise, axis=0) == pytest.approx([params.noise_horizontal_m, params.noise_horizontal_m,
                                                   params.noise_vertical_m], rel=0.03)
    phi = math.exp(-1.0 / (params.rate_hz * params.bias_time_constant_s))
    lag1 = [np.corrcoef(bias[:-1, i], bias[1:, i])[0, 1] for i in range(3)]
    assert lag1 == pytest.approx([phi] * 3, abs=0.01)
    # With the default 1100 s time constant the bias barely moves over an approach...
    slow = Gps(params=GpsParams(), clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=np.random.default_rng(11))
    b0 = slow.bias_m.copy()
    for st in _states(60 * 40):
        slow.measure(st)
    assert np.linalg.norm(slow.bias_m - b0) < 1.5
    # ...and is a few metres, drawn from its stationary distribution.
    starts = [Gps(params=GpsParams(), clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=c).bias_m
              for c in np.random.default_rng(12).spawn(3000)]
    assert np.std(starts, axis=0) == pytest.approx([2.1, 2.1, 4.0], rel=0.06)


def test_gps_outages_and_denied_runs_return_none():
    interval = Gps(params=GpsParams(outage_start_s=1.0, outage_end_s=2.0), clock=CLOCK, control_rate_hz=CONTROL_HZ,
                   rng=np.random.default_rng(1))
    fixes = {round(st.t_s, 3): interval.measure(st) for st in _states(180)}
    due = {t: f for t, f in fixes.items() if abs(t * 5 - round(t * 5)) < 1e-9}
    assert all(f is None for t, f in due.items() if 1.0 <= t < 2.0)
    assert all(f is not None and f.t_s == pytest.approx(t) for t, f in due.items() if not 1.0 <= t < 2.0)
    low = Gps(params=GpsParams(outage_below_height_m=20.0), clock=CLOCK, control_rate_hz=CONTROL_HZ,
              rng=np.random.default_rng(2))
    assert low.measure(_state(p=(-100.0, 0.0, -30.0))) is not None
    assert low.measure(_state(p=(-100.0, 0.0, -10.0))) is None
    denied = Gps(params=GpsParams(denied=True), clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=np.random.default_rng(3))
    assert all(denied.measure(st) is None for st in _states(120))


def test_initial_prior_gps_and_denied():
    p = SensorParams()
    st = _state()
    with_gps = SensorSuite(params=p, clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=np.random.default_rng(4))
    prior = with_gps.initial_prior(st)
    assert prior.source == "gps" and np.linalg.norm(prior.p_runway_m - st.p_runway_m) < 20.0
    assert np.sqrt(prior.cov_runway_m2[0, 0]) == pytest.approx(math.hypot(2.1, 0.3))
    denied = replace(p, gps=replace(p.gps, denied=True, denied_initial_error_m=30.0))
    suite = SensorSuite(params=denied, clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=np.random.default_rng(4))
    prior = suite.initial_prior(st)
    assert prior.source == "prior"
    assert np.linalg.norm((prior.p_runway_m - st.p_runway_m)[:2]) == pytest.approx(30.0)
    assert np.sqrt(prior.cov_runway_m2[1, 1]) == pytest.approx(30.0)
    assert suite.measure(st).gps is None


def test_rates_are_honoured_and_bad_rates_rejected():
    suite = SensorSuite(params=SensorParams(), clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=np.random.default_rng(0))
    counts = {"imu": 0, "baro": 0, "airspeed": 0, "gps": 0}
    for st in _states(120):       # 2 s
        r = suite.measure(st)
        assert r.t_s == st.t_s
        for name in counts:
            m = getattr(r, name)
            if m is not None:
                counts[name] += 1
                assert m.t_s == st.t_s
    assert counts == {"imu": 120, "baro": 40, "airspeed": 40, "gps": 10}
    bad = SensorParams(baro=replace(SensorParams().baro, rate_hz=7))
    with pytest.raises(ParamError, match="sensors.baro.rate_hz: 7 Hz does not divide the 60 Hz control rate"):
        SensorSuite(params=bad, clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=np.random.default_rng(0))


def test_seeded_determinism_and_independent_streams():
    def run(seed, params=SensorParams()):
        suite = SensorSuite(params=params, clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=np.random.default_rng(seed))
        return [suite.measure(st) for st in _states(60)]

    a, b, c = run(3), run(3), run(4)
    assert [r.imu.accel_body_mps2.tolist() for r in a] == [r.imu.accel_body_mps2.tolist() for r in b]
    assert [r.gps.p_runway_m.tolist() for r in a if r.gps] == [r.gps.p_runway_m.tolist() for r in b if r.gps]
    assert a[0].imu.accel_body_mps2.tolist() != c[0].imu.accel_body_mps2.tolist()
    # Another GPS rate leaves the IMU's noise as it was.
    other = run(3, SensorParams(gps=replace(SensorParams().gps, rate_hz=10)))
    assert [r.imu.accel_body_mps2.tolist() for r in a] == [r.imu.accel_body_mps2.tolist() for r in other]


def test_synthetic_vision_fix_sigma_grows_with_range_and_stops_beyond_max_range():
    vp = VisionParams()
    cam = SyntheticVisionFix(params=vp, mount_body_m=np.array([0.3, 0.0, 0.05]), rng=np.random.default_rng(1))
    assert cam.measure(_state(p=(-400.0, 0.0, -40.0))) is None
    near, far = _state(p=(-50.0, 0.0, -5.0)), _state(p=(-250.0, 0.0, -26.0))
    for st in (near, far):
        r = float(np.linalg.norm(st.p_runway_m))
        errs = np.array([cam.measure(st).p_body_runway_m - st.p_runway_m for _ in range(4000)])
        fix = cam.measure(st)
        assert fix.t_s == st.t_s and fix.method == "synthetic"
        assert np.sqrt(fix.cov_runway_m2[0, 0]) == pytest.approx(vp.synthetic_sigma_m + vp.synthetic_sigma_per_m * r)
        assert np.std(errs, axis=0) == pytest.approx(np.full(3, np.sqrt(fix.cov_runway_m2[0, 0])), rel=0.05)
        assert fix.p_cam_runway_m - fix.p_body_runway_m == pytest.approx(st.R_body_to_runway @ [0.3, 0.0, 0.05])


def test_delay_line_hands_fixes_over_after_the_latency():
    cam = SyntheticVisionFix(params=VisionParams(), mount_body_m=np.zeros(3), rng=np.random.default_rng(1))
    line = FixDelayLine(latency_s=0.1)
    line.push(cam.measure(_state(tick=0, p=(-50.0, 0.0, -5.0))))
    line.push(None)
    assert line.pop_due(0.05) == ()
    (fix,) = line.pop_due(0.1)
    assert fix.t_s == 0.0
    assert line.pop_due(1.0) == ()
