"""Faults: the [faults] table, each fault's mechanics, and every shipped fault scenario's safety property.

The mechanics tests use synthetic frames and readings (no rendering), small renders, or
truth-navigation runs (no camera), so they are fast.  The scenario tests fly each
``scenarios/faults/*.toml`` at its own resolution and seed: the outcome must be inside its
envelope (a landing within the touchdown bounds, or a go-around), never a crash without a
go-around attempt, never an exception out of the loop.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from sim.camera.approach import approach_state
from sim.camera.scene import build_scene_geometry
from sim.fault_params import FaultParams
from sim.faults import CameraFaults, FaultInjector, SensorFaults
from sim.loop import Simulation, run_scenario
from sim.messages import CameraFrame, frozen_array
from sim.params import ParamError, check_defaults, describe
from sim.regression import check_envelope, check_scenario, load_envelope, scenario_files
from sim.scenario import Scenario, load_scenario
from sim.sensors import BaroSample, ImuSample, SensorReadings

ROOT = Path(__file__).resolve().parents[1]
FAULT_SCENARIOS = scenario_files(ROOT / "scenarios" / "faults")


def _frame(t_s: float, *, value: int = 100, shape=(48, 64, 3)) -> CameraFrame:
    img = np.full(shape, value, np.uint8)
    img[..., 0] = np.arange(shape[1], dtype=np.uint8)[None, :] * 3      # some colour and structure
    img.flags.writeable = False
    return CameraFrame(tick=int(round(t_s * 120)), t_s=t_s, image_rgb=img,
                       p_cam_runway_m=frozen_array(np.zeros(3), (3,)),
                       R_cam_to_runway=frozen_array(np.eye(3), (3, 3)))


def _state(t_s: float, *, height_m: float = 50.0):
    sc = load_scenario(None)
    st = approach_state(sc, distance_m=400.0)
    return dataclasses.replace(st, t_s=t_s, alt_agl_m=height_m)


def _faults(**kw) -> FaultParams:
    return dataclasses.replace(FaultParams(), **kw)


def _run_frames(cam: CameraFaults, n: int = 200, *, dt_s: float = 0.05, height=lambda t: 50.0):
    out = []
    for k in range(n):
        t = k * dt_s
        out.append((t, cam.process(_frame(t, value=k % 200), state=_state(t, height_m=height(t)))))
    return out


# --- the table ---------------------------------------------------------------------------------
def test_fault_params_are_documented_valid_and_off_by_default():
    check_defaults(FaultParams)
    rows = [r for r in describe(Scenario) if r[0].startswith("faults.")]
    assert len(rows) == len(dataclasses.fields(FaultParams)) >= 30
    assert all(r[5] for r in rows)                                 # every key has a doc
    p = FaultParams()
    assert not (p.camera_faults or p.scene_faults or p.sensor_faults or p.gps_loss)
    assert p.shear_below_height_m == 0.0 and p.flare_gust_height_m == 0.0


@pytest.mark.parametrize("override, match", [
    ("faults.camera_drop_probability=1.5", "faults.camera_drop_probability: 1.5 is out of range"),
    ("faults.objects=['red_car', 'pink_elephant']", "faults.objects: 'pink_elephant' is not allowed"),
    ("faults.missing_markers=[5]", "faults.missing_markers: marker 5 does not exist"),
    ("faults.moved_marker_offset_m=[1.0]", "faults.moved_marker_offset_m: expected"),
    ("faults.gps_loss_end_s=-1", "faults.gps_loss_end_s"),
    ("faults.accel_bias_step_axis='w'", "faults.accel_bias_step_axis"),
    ("faults.nonsense=1", "faults.nonsense: unknown key"),
])
def test_bad_fault_values_are_param_errors_naming_the_key(override, match):
    with pytest.raises(ParamError, match=match):
        load_scenario(None, overrides=(override,))


def test_gps_loss_and_a_sensor_outage_interval_together_are_refused():
    with pytest.raises(ParamError, match="use one of the two"):
        load_scenario(None, overrides=("faults.gps_loss_start_s=1", "faults.gps_loss_end_s=5",
                                       "sensors.gps.outage_start_s=2", "sensors.gps.outage_end_s=3"))


def test_faults_that_would_do_nothing_are_refused(tmp_path):
    """Sensor faults on truth navigation (no sensors flown), camera faults without a camera."""
    for override, match in (("faults.baro_drift_mps=0.1", "only vision navigation"),
                            ("faults.camera_drop_probability=0.1", "need a camera"),
                            ("faults.missing_markers=[0]", "need a camera")):
        sc = load_scenario(ROOT / "scenarios" / "nominal.toml", overrides=(override,))
        with pytest.raises(ParamError, match=match):
            Simulation(sc, out_dir=tmp_path)


def test_fault_stream_is_the_fourth_child_and_leaves_the_others_alone():
    a, b, c = np.random.default_rng(7).spawn(3)
    a4, b4, c4, d4 = np.random.default_rng(7).spawn(4)
    for x, y in ((a, a4), (b, b4), (c, c4)):
        assert x.random() == y.random()
    first = d4.random()
    assert all(first != g.random() for g in np.random.default_rng(7).spawn(3))


# --- camera ------------------------------------------------------------------------------------
def test_dropped_frames_never_reach_vision_at_about_the_set_rate():
    cam = CameraFaults(params=_faults(camera_drop_probability=0.3), rng=np.random.default_rng(1))
    out = _run_frames(cam, 2000)
    dropped = sum(f is None for _, f in out)
    assert cam.counts["dropped"] == dropped
    assert dropped == pytest.approx(600, abs=4 * math.sqrt(2000 * 0.3 * 0.7))
    assert all(f.t_s == t for t, f in out if f is not None)        # a delivered frame is the true new one


def test_frozen_frames_are_the_old_frame_with_its_old_capture_time():
    cam = CameraFaults(params=_faults(camera_freeze_probability=0.05, camera_freeze_duration_s=0.5),
                       rng=np.random.default_rng(2))
    out = _run_frames(cam, 600)
    stale = [(t, f) for t, f in out if f.t_s != t]
    assert cam.counts["freezes"] > 5 and len(stale) == cam.counts["stale_frames"]
    for t, f in stale:
        assert f.t_s < t                                              # never re-stamped
        k = int(round(f.t_s / 0.05))
        assert np.array_equal(f.image_rgb, _frame(f.t_s, value=k % 200).image_rgb)   # the image of its own time
    times = [f.t_s for _, f in out]
    assert all(b >= a for a, b in zip(times, times[1:]))          # stale, but never from before an earlier delivery


def test_black_burst_starts_below_its_height_and_lasts_its_duration():
    cam = CameraFaults(params=_faults(black_start_height_m=25.0, black_duration_s=0.975), rng=np.random.default_rng(3))
    out = _run_frames(cam, 200, height=lambda t: 60.0 - 5.0 * t)       # below 25 m from t = 7 s
    black = [t for t, f in out if not f.image_rgb.any()]
    assert black[0] == pytest.approx(7.05) and black[-1] == pytest.approx(8.0) and len(black) == 20
    assert cam.summary()["black_burst_start_s"] == pytest.approx(7.05)
    assert all(f.t_s == t for t, f in out)                           # black frames keep their true time


def test_lens_smear_blurs_and_desaturates_only_its_disc():
    p = _faults(smear_radius_frac=0.1, smear_center_u_frac=0.5, smear_center_v_frac=0.5, smear_blur_sigma_px=2.0,
                smear_desaturation=1.0)
    rng = np.random.default_rng(4)
    img = rng.integers(0, 256, (120, 160, 3), dtype=np.uint8)
    img[..., 0] = 250                                                 # strongly red everywhere
    img.flags.writeable = False
    frame = dataclasses.replace(_frame(0.0), image_rgb=img)
    out = CameraFaults(params=p, rng=np.random.default_rng(0)).process(frame, state=_state(0.0)).image_rgb
    centre, corner = out[55:65, 75:85].astype(float), out[:20, :20]
    assert np.array_equal(corner, img[:20, :20])                     # outside the disc: untouched
    spread = centre.max(axis=-1) - centre.min(axis=-1)
    assert spread.max() <= 2                                         # grey at the centre (desaturation 1)
    assert centre.std() < 0.5 * img[55:65, 75:85].astype(float).std()   # and blurred


def test_camera_fault_draws_do_not_depend_on_the_other_probability():
    a = CameraFaults(params=_faults(camera_drop_probability=0.2), rng=np.random.default_rng(9))
    b = CameraFaults(params=_faults(camera_drop_probability=0.2, camera_freeze_probability=0.1),
                     rng=np.random.default_rng(9))
    da = [f is None for _, f in _run_frames(a, 300)]
    db = [f is None for _, f in _run_frames(b, 300)]
    assert da == db


# --- sensors -----------------------------------------------------------------------------------
def _readings(t_s: float) -> SensorReadings:
    imu = ImuSample(t_s=t_s, accel_body_mps2=frozen_array([0.1, 0.0, -9.8], (3,)),
                    omega_body_radps=frozen_array(np.zeros(3), (3,)), roll_rad=0.0, pitch_rad=0.05,
                    yaw_runway_rad=3.1)
    return SensorReadings(t_s=t_s, imu=imu, baro=BaroSample(t_s=t_s, height_m=40.0), airspeed=None, gps=None,
                          weight_on_wheels=False)


def test_sensor_faults_step_and_drift_the_measured_values_only():
    f = SensorFaults(params=_faults(accel_bias_step_t_s=2.0, accel_bias_step_mps2=0.5, accel_bias_step_axis="y",
                                    baro_drift_start_s=1.0, baro_drift_mps=0.2, attitude_bias_step_t_s=3.0,
                                    attitude_bias_step_rad=(0.01, 0.02, 0.1)))
    before, after = f.process(_readings(1.5)), f.process(_readings(4.0))
    assert np.allclose(before.imu.accel_body_mps2, [0.1, 0.0, -9.8]) and before.imu.pitch_rad == 0.05
    assert before.baro.height_m == pytest.approx(40.1)
    assert np.allclose(after.imu.accel_body_mps2, [0.1, 0.5, -9.8])
    assert (after.imu.roll_rad, after.imu.pitch_rad) == pytest.approx((0.01, 0.07))
    assert after.imu.yaw_runway_rad == pytest.approx(3.2 - 2 * math.pi)   # wrapped
    assert after.baro.height_m == pytest.approx(40.6)
    assert after.t_s == after.imu.t_s == after.baro.t_s == 4.0            # capture times untouched


def test_gps_loss_is_the_sensor_models_own_outage_interval():
    sc = load_scenario(None, overrides=("navigation.source='vision'", "faults.gps_loss_start_s=3",
                                        "faults.gps_loss_end_s=9"))
    inj = FaultInjector(params=sc.faults, rng=np.random.default_rng(0), wind=sc.wind, camera_flown=True,
                        sensors_flown=True)
    g = inj.sensor_params(sc.sensors).gps
    assert (g.outage_start_s, g.outage_end_s) == (3.0, 9.0)
    none = FaultInjector(params=FaultParams(), rng=np.random.default_rng(0), wind=sc.wind, camera_flown=True,
                         sensors_flown=True)
    assert none.sensor_params(sc.sensors) is sc.sensors


# --- scene -------------------------------------------------------------------------------------
def test_scene_faults_are_geometry_and_leave_the_layout_alone():
    sc = load_scenario(None, overrides=("faults.objects=['red_car', 'blue_tarpaulin', 'yellow_sign']",
                                        "faults.missing_markers=[0]", "faults.moved_marker=2",
                                        "faults.moved_marker_offset_m=[3.0, -1.0]"))
    clean = build_scene_geometry(runway=sc.runway, imaging=sc.imaging, camera=sc.camera, rng=np.random.default_rng(0))
    geo = build_scene_geometry(runway=sc.runway, imaging=sc.imaging, camera=sc.camera, rng=np.random.default_rng(0),
                               faults=sc.faults)
    assert np.array_equal(geo.layout.positions_runway_m, clean.layout.positions_runway_m)
    names = [p.name for p in geo.static]
    assert {"distractor_red_car", "distractor_blue_tarpaulin", "distractor_yellow_sign"} <= set(names)
    car = next(p for p in geo.static if p.name == "distractor_red_car")
    c = car.positions_runway_m
    assert np.allclose(c[:, :2].mean(axis=0), [50.0, 16.0], atol=0.3)
    assert c[:, 2].min() == pytest.approx(0.10 - 1.45)                  # 1.45 m tall, standing on the ground
    markers = next(p for p in geo.static if p.name == "markers")
    n = markers.positions_runway_m.shape[0] // 97                      # one centre + 96 rim vertices a disc
    assert n == len(geo.layout.markers) - 1
    centres = markers.positions_runway_m[::97, :2]
    lay = {m.index: np.asarray(m.p_runway_m[:2]) for m in geo.layout.markers}
    assert not any(np.allclose(c, lay[0]) for c in centres)            # marker 0 not drawn
    assert any(np.allclose(c, lay[2] + [3.0, -1.0]) for c in centres)  # marker 2 drawn moved


def test_false_objects_show_in_their_paint_colour():
    """160x120 (small: the test checks the colour under the objects, which resolution does not change)."""
    from sim.camera.renderer import CameraRenderer

    sc = load_scenario(None, overrides=("camera.width=160", "camera.height=120",
                                        "faults.objects=['blue_tarpaulin']", "faults.blue_tarpaulin_x_m=30",
                                        "faults.blue_tarpaulin_y_m=0", "faults.blue_tarpaulin_size_m=[12.0, 8.0]"))
    state = approach_state(sc, distance_m=40.0)
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(1)) as r:
        img = r.render(state, conditions=()).image_rgb
        R, p = r.camera.pose_in_runway(R_body_to_runway=np.asarray(state.R_body_to_runway),
                                       p_body_runway_m=np.asarray(state.p_runway_m))
        uv, _ = r.camera.project(np.array([[30.0, 0.0, -0.02]]), R_cam_to_runway=R, p_cam_runway_m=p)
        r.set_layer_visible("distractors", False)
        hidden = r.render(state, conditions=()).image_rgb
    u, v = int(uv[0, 0]), int(uv[0, 1])
    px = img[v, u].astype(int)
    assert px[2] > px[0] + 40 and px[2] > 90                          # blue fabric, lit
    assert not np.array_equal(hidden[v, u], img[v, u])


# --- weather (truth navigation: no camera, fast) ------------------------------------------------
def test_wind_shear_changes_the_steady_wind_below_its_height(tmp_path):
    sc = load_scenario(ROOT / "scenarios" / "nominal.toml",
                       overrides=("faults.shear_below_height_m=20", "faults.shear_depth_m=5",
                                  "faults.shear_speed_mps=4", "faults.shear_from_deg=180"))
    s = run_scenario(sc, out_dir=tmp_path / "run").summary
    w = s["faults"]["weather"]
    assert w["shear_entered_height_m"] == pytest.approx(20.0, abs=0.2)
    log = pd.read_parquet(tmp_path / "run" / "steps")
    air = log[~log.weight_on_wheels]
    high, low = air[air.alt_agl_m > 21], air[air.alt_agl_m < 14]
    assert np.allclose(high.wind_x_mps, 0.0, atol=1e-6)
    assert np.allclose(low.wind_x_mps, 4.0, atol=1e-3)                 # a tailwind: from 180, runway heading 0
    assert s["outcome"] in ("landed", "go_around")


def test_flare_gust_starts_when_the_lowest_wheel_first_drops_below_its_height(tmp_path):
    sc = load_scenario(ROOT / "scenarios" / "nominal.toml",
                       overrides=("faults.flare_gust_height_m=3", "faults.flare_gust_mps=4",
                                  "faults.flare_gust_from_deg=90"))
    s = run_scenario(sc, out_dir=tmp_path / "run").summary
    w = s["faults"]["weather"]
    assert 2.8 < w["flare_gust_wheel_height_m"] < 3.0
    log = pd.read_parquet(tmp_path / "run" / "steps")
    t0 = w["flare_gust_t_s"]
    before = log[log.t_s <= t0]
    peak = log[(log.t_s > t0 + 0.6) & (log.t_s < t0 + 1.4)]
    assert np.allclose(before.wind_y_mps, 0.0, atol=1e-6)
    assert peak.wind_y_mps.min() == pytest.approx(-4.0, abs=0.05)     # from the right: air moves to -y
    assert s["outcome"] in ("landed", "go_around")


# --- the shipped fault scenarios -----------------------------------------------------------------
EVIDENCE = {   # what each fault must have done in its run (a fault that silently did nothing fails)
    "dropped_frames": lambda s, log: s["faults"]["camera"]["dropped"] > 0.2 * s["faults"]["camera"]["frames"],
    # ... and vision skipped the stale frames: the log shows detections only for the fresh ones
    "frozen_frames": lambda s, log: (s["faults"]["camera"]["stale_frames"] > 0
                                     and (log.detections >= 0).sum()
                                     == s["navigation"]["frames"] - s["faults"]["camera"]["stale_frames"]),
    "black_burst": lambda s, log: s["faults"]["camera"]["black"] == 40,
    "lens_smear": lambda s, log: s["faults"]["camera"]["smeared"] == s["faults"]["camera"]["frames"],
    "accel_bias_step": lambda s, log: s["faults"]["sensors"]["imu_samples_biased"] > 0,
    "baro_drift": lambda s, log: s["faults"]["sensors"]["baro_samples_drifted"] > 0,
    "attitude_bias_step": lambda s, log: s["faults"]["sensors"]["imu_samples_biased"] > 0,
    "gps_loss": lambda s, log: log.nav_sigma_x_m.iloc[0] > 20.0,       # started from the GPS-denied prior
    "wind_shear": lambda s, log: s["faults"]["weather"]["shear_entered_t_s"] is not None,
    # the gust fired, or the aircraft went around before any wheel came down to 3 m (its CG stayed above 3 m)
    "flare_gust": lambda s, log: (s["faults"]["weather"]["flare_gust_t_s"] is not None) != ((-log.z_m).min() > 3.0),
    # scene faults: geometry, checked above; their run checks the safety property only
    "false_objects": lambda s, log: s["scenario"]["faults"]["objects"] == ["red_car", "blue_tarpaulin", "yellow_sign"],
    "marker_missing": lambda s, log: s["scenario"]["faults"]["missing_markers"] == [0],
    "marker_moved": lambda s, log: s["scenario"]["faults"]["moved_marker"] == 1,
}


def test_envelope_allowing_a_go_around_bounds_only_the_landings():
    env = {"outcome": ["landed", "go_around"], "touchdown_x_m": [20.0, 75.0], "sink_rate_max_mps": 1.2,
           "stop_x_max_m": 200.0}
    around = {"outcome": "go_around", "touchdown": None, "stop": None}
    assert check_envelope(around, env) == []
    assert check_envelope(around, {**env, "outcome": ["landed"]}) == [
        "outcome go_around not in ['landed']", "no touchdown", "stop None beyond 200.0 m"]
    crashed = {"outcome": "crashed", "touchdown": None, "stop": None}
    assert "outcome crashed not in ['landed', 'go_around']" in check_envelope(crashed, env)
    hard = {"outcome": "landed", "touchdown": {"x_m": 40.0, "y_m": 0.0, "sink_rate_mps": 1.5}, "stop": {"x_m": 150.0}}
    assert check_envelope(hard, env) == ["sink 1.50 m/s > 1.2"]
    bounced_around = {"outcome": "go_around", "touchdown": {"x_m": 90.0, "y_m": 0.0, "sink_rate_mps": 0.5},
                      "stop": None}
    assert check_envelope(bounced_around, env)[0] == "touchdown x 90.00 m outside [20.0, 75.0]"


def test_every_fault_scenario_has_an_envelope_allowing_a_go_around():
    assert {p.stem for p in FAULT_SCENARIOS} == set(EVIDENCE)
    for p in FAULT_SCENARIOS:
        env = load_envelope(p)
        assert "crashed" not in env["outcome"] and "go_around" in env["outcome"]


@pytest.mark.parametrize("scenario", FAULT_SCENARIOS, ids=[p.stem for p in FAULT_SCENARIOS])
def test_fault_scenario_lands_in_its_envelope_or_goes_around(scenario, tmp_path):
    """At the scenario's own resolution and seed: the fault hits the vision navigation as shipped.

    This is also the regression check of the fault scenarios (envelope and exact reference, as
    ``autoland check`` does; tests/regression leaves them to this test so that each flies once)."""
    assert load_scenario(scenario).navigation.source == "vision"
    result = check_scenario(scenario, out_dir=tmp_path / "run")       # an exception out of the loop fails here
    s = result.summary
    assert result.passed, (result.failures, s["outcome"], s["touchdown"], s["phases"])
    went_around = [p for p in s["phases"] if p["to"] == "go_around"]
    assert s["outcome"] != "crashed" or went_around
    if s["outcome"] == "go_around":
        assert went_around and went_around[0]["condition"]
    log = pd.read_parquet(tmp_path / "run" / "steps")
    assert len(log) == s["log"]["rows"]
    assert EVIDENCE[scenario.stem](s, log)
