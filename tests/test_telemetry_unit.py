"""The telemetry writer on hand-made inputs: landing targets, marker events, covariance, chunks, pacing, sinks."""
import math
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink
from pymavlink.quaternion import QuaternionBase

from aircraft.adapter import RunwayFrame
from sim.frames import R_body_to_level
from guidance.autoland import COND_NAV_UNHEALTHY, Phase, Transition
from sim.camera_params import CameraParams
from sim.messages import AircraftState, ControlCommand, MarkerDetection, NavEstimate, frozen_array
from sim.params import ParamError
from sim.telemetry import (CustomMode, GeodeticTracker, RealTimePacer, TelemetryWriter, TlogSink, UdpSink, phase_for_custom_mode,
                           read_tlog, statustext_events)
from sim.telemetry_params import TelemetryParams
from vision.camera_model import PinholeCamera

ROOT = Path(__file__).resolve().parents[1]
MARKER_DIAMETER_M = 5.0


def _frame(heading_deg=0.0):
    return RunwayFrame(lat_rad=math.radians(47.0), lon_rad=math.radians(8.0), elevation_m=400.0,
                       heading_rad=math.radians(heading_deg))


def _writer(tmp_path, *, heading_deg=0.0, params=None, control_rate_hz=60):
    path = tmp_path / "t.tlog"
    writer = TelemetryWriter(runway_frame=_frame(heading_deg), sinks=[TlogSink(path)], control_rate_hz=control_rate_hz,
                             params=params, camera=PinholeCamera.from_params(CameraParams()),
                             marker_diameter_m=MARKER_DIAMETER_M)
    return writer, path


def _state(t_s, *, p=(-100.0, 2.0, -10.0), v=(17.0, 0.0, 1.8)):
    zeros = frozen_array(np.zeros(3), (3,))
    return AircraftState(
        tick=int(round(t_s * 120)), t_s=t_s, p_runway_m=frozen_array(p, (3,)), v_runway_mps=frozen_array(v, (3,)),
        R_body_to_runway=frozen_array(np.eye(3), (3, 3)), roll_rad=0.0, pitch_rad=0.0, yaw_runway_rad=0.0,
        omega_body_radps=zeros, accel_body_mps2=zeros, airspeed_mps=17.0, alpha_rad=0.05, beta_rad=0.0,
        alt_agl_m=-p[2], wind_runway_mps=zeros, gear_names=("nose", "left", "right"),
        weight_on_wheels=(False, False, False), gear_force_body_N=(0.0, 0.0, 0.0), structure_contacts=(),
        elevator_pos_rad=0.0, aileron_pos_rad=0.0, rudder_pos_rad=0.0, flap_pos_deg=30.0, throttle_norm=0.4,
        mass_kg=11.0)


def _nav(state, *, cov_runway_m2, source="vision"):
    return NavEstimate(t_s=state.t_s, p_runway_m=state.p_runway_m, v_runway_mps=state.v_runway_mps, roll_rad=0.0,
                       pitch_rad=0.0, yaw_runway_rad=0.0, omega_body_radps=state.omega_body_radps,
                       airspeed_mps=state.airspeed_mps, alt_agl_m=state.alt_agl_m, weight_on_wheels=False,
                       cov_p_runway_m2=frozen_array(cov_runway_m2, (3, 3)), source=source)


def _cmd(t_s):
    return ControlCommand(t_s=t_s, elevator_norm=0.0, aileron_norm=0.0, rudder_norm=0.0, throttle_norm=0.4)


def _types(path, name):
    return [r for r in read_tlog(path) if r.msg.get_type() == name]


def test_every_phase_has_its_own_flight_mode_that_no_tool_mistakes_for_arduplane():
    modes = {CustomMode.for_phase(p) for p in Phase}
    assert len(modes) == len(Phase)
    assert all(phase_for_custom_mode(int(CustomMode.for_phase(p))) is p for p in Phase)
    enc = mavlink.MAVLink(None)
    for mode in modes:
        beat = enc.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC,
                                    mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, int(mode), mavlink.MAV_STATE_ACTIVE)
        assert mavutil.mode_string_v10(beat) == f"Mode({int(mode)})"


def _detection_of(camera, p_body_m, color="blue"):
    """A perfect detection of a marker whose centre is at ``p_body_m`` (body FRD, from the CG)."""
    p_cam = camera.R_cam_to_body.T @ (np.asarray(p_body_m) - np.asarray(camera.p_cam_body_m))
    u = camera.fx_px * p_cam[0] / p_cam[2] + camera.width_px / 2.0
    v = camera.fy_px * p_cam[1] / p_cam[2] + camera.height_px / 2.0
    radius_px = camera.fx_px * MARKER_DIAMETER_M / 2.0 / np.linalg.norm(p_cam)
    return MarkerDetection(color=color, u_px=u, v_px=v, radius_px=radius_px, score=0.9), p_cam


def test_landing_target_angles_distance_and_body_frame_position(tmp_path):
    writer, path = _writer(tmp_path)
    camera = writer.camera
    p_body = np.array([40.0, 3.0, 8.0])   # ahead, right and below the CG
    det, p_cam = _detection_of(camera, p_body, color="blue")
    R_body_to_runway = R_body_to_level(roll_rad=0.05, pitch_rad=-0.1, yaw_rad=math.radians(10.0))
    writer.on_detections(t_s=1.25, detections=[det], R_body_to_runway=R_body_to_runway)
    writer.close()
    (rec,) = _types(path, "LANDING_TARGET")
    m = rec.msg
    assert rec.t_s == 1.25 and m.time_usec == 1_250_000
    assert m.frame == mavlink.MAV_FRAME_BODY_FRD and m.type == mavlink.LANDING_TARGET_TYPE_VISION_OTHER
    assert m.target_num == 1 and m.position_valid == 1          # blue is colour 1 of the layout
    assert m.angle_x == pytest.approx(math.atan2(p_cam[0], p_cam[2]), abs=1e-6)
    assert m.angle_y == pytest.approx(math.atan2(p_cam[1], p_cam[2]), abs=1e-6)
    assert m.angle_y > 0.0                                       # below the optical axis: down in the image
    assert m.distance == pytest.approx(np.linalg.norm(p_cam), rel=1e-6)
    np.testing.assert_allclose([m.x, m.y, m.z], p_body, atol=1e-4)
    assert m.size_x == pytest.approx(2.0 * math.atan(det.radius_px / camera.fx_px), rel=1e-6)
    np.testing.assert_allclose(QuaternionBase(list(m.q)).dcm, R_body_to_runway.T, atol=1e-6)


def test_marker_acquisition_and_lock_lost_are_statustext_events(tmp_path):
    writer, path = _writer(tmp_path, params=TelemetryParams(marker_lock_lost_s=1.0))
    camera = writer.camera
    dets = [_detection_of(camera, (30.0, y, 7.0), color=c)[0] for y, c in ((-9.0, "yellow"), (9.0, "blue"))]
    for k in range(60):                      # 20 Hz frames: markers in view from 0.5 s to 1.45 s
        writer.on_detections(t_s=k / 20.0, detections=dets if 10 <= k < 30 else [], R_body_to_runway=np.eye(3))
    writer.close()
    events = statustext_events(read_tlog(path))
    assert [text for _t, _s, text in events] == ["MARKERS ACQUIRED: 2 in view", "MARKER LOCK LOST: none for 1.0 s"]
    assert events[0][0] == 0.5 and events[0][1] == mavlink.MAV_SEVERITY_INFO
    assert abs(events[1][0] - 2.45) <= 0.05 + 1e-9 and events[1][1] == mavlink.MAV_SEVERITY_WARNING
    assert len(_types(path, "LANDING_TARGET")) == 2 * 20


def test_long_statustext_goes_out_in_chunks(tmp_path):
    writer, path = _writer(tmp_path)
    detail = "navigation covariance 12.3 m above the 5.0 m limit at 8.2 m height"
    writer.on_transition(Transition(t_s=3.5, from_phase=Phase.APPROACH, to_phase=Phase.GO_AROUND,
                                    condition=COND_NAV_UNHEALTHY, detail=detail))
    writer.on_event(t_s=3.6, text="x" * 100, severity=mavlink.MAV_SEVERITY_INFO)
    writer.on_event(t_s=3.7, text="short", severity=mavlink.MAV_SEVERITY_INFO)
    writer.close()
    raw = _types(path, "STATUSTEXT")
    assert all(len(r.msg.text) <= 50 for r in raw)
    assert [r.msg.id for r in raw] == [1, 1, 1, 2, 2, 2, 0]
    events = statustext_events(read_tlog(path))
    assert [(sev, text) for _t, sev, text in events] == [
        (mavlink.MAV_SEVERITY_WARNING, f"GO_AROUND: {COND_NAV_UNHEALTHY}, {detail}"),
        (mavlink.MAV_SEVERITY_INFO, "x" * 100), (mavlink.MAV_SEVERITY_INFO, "short")]
    assert [t for t, _sev, _text in events] == pytest.approx([3.5, 3.6, 3.7], abs=1e-6)


def test_estimate_covariance_is_rotated_into_ned(tmp_path):
    writer, path = _writer(tmp_path, heading_deg=90.0)    # runway x points east
    state = _state(0.0)
    writer.on_control_tick(state=state, nav=_nav(state, cov_runway_m2=np.diag([4.0, 1.0, 9.0])), cmd=_cmd(0.0),
                           phase=Phase.APPROACH)
    writer.close()
    (cov,) = _types(path, "LOCAL_POSITION_NED_COV")
    m = cov.msg
    assert m.estimator_type == mavlink.MAV_ESTIMATOR_TYPE_VISION
    assert (m.x, m.y, m.z) == pytest.approx((-2.0, -100.0, -10.0), abs=1e-4)
    # upper triangle, row major: [0] xx, [1] xy, [9] yy, [17] zz of the 9x9 state covariance
    assert (m.covariance[0], m.covariance[1], m.covariance[9], m.covariance[17]) == pytest.approx((1.0, 0.0, 4.0, 9.0))
    assert all(math.isnan(c) for c in m.covariance[3:9])
    (est,) = _types(path, "ESTIMATOR_STATUS")
    assert est.msg.pos_horiz_accuracy == pytest.approx(2.0) and est.msg.pos_vert_accuracy == pytest.approx(3.0)
    (sys_status,) = _types(path, "SYS_STATUS")
    assert sys_status.msg.onboard_control_sensors_present & mavlink.MAV_SYS_STATUS_SENSOR_VISION_POSITION


def test_streams_follow_the_control_ticks_and_close_sends_a_last_heartbeat(tmp_path):
    writer, path = _writer(tmp_path, control_rate_hz=60)
    for k in range(130):                     # 0 .. 2.15 s
        t_s = k / 60.0
        state = _state(t_s)
        writer.on_control_tick(state=state, nav=_nav(state, cov_runway_m2=np.zeros((3, 3))), cmd=_cmd(t_s),
                               phase=Phase.APPROACH if k < 100 else Phase.FLARE)
    writer.close()
    writer.close()                           # idempotent
    beats = _types(path, "HEARTBEAT")
    assert [r.t_s for r in beats] == [0.0, 1.0, 2.0, pytest.approx(129 / 60.0)]
    assert [phase_for_custom_mode(r.msg.custom_mode) for r in beats] == [Phase.APPROACH] * 2 + [Phase.FLARE] * 2
    assert len(_types(path, "ATTITUDE")) == len(range(0, 130, 6))           # 10 Hz at 60 Hz ticks
    assert len(_types(path, "LOCAL_POSITION_NED_COV")) == len(range(0, 130, 30))  # 2 Hz


def test_rates_that_do_not_divide_the_control_rate_are_refused(tmp_path):
    with pytest.raises(ParamError, match=r"telemetry.attitude_rate_hz: 10 Hz does not divide sim.control_rate_hz "
                                         r"24 Hz; choose one of 1, 2, 3, 4, 6, 8, 12, 24"):
        _writer(tmp_path, control_rate_hz=24)
    proc = subprocess.run([sys.executable, "-m", "sim.cli", "run", "scenarios/nominal.toml", "--out",
                           str(tmp_path / "r"), "--set", "sim.control_rate_hz=24"], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2 and "telemetry.attitude_rate_hz" in proc.stderr and "Traceback" not in proc.stderr


def test_realtime_pacer_holds_each_tick_until_its_time():
    now = [100.0]
    slept = []

    def sleep(s):
        slept.append(s)
        now[0] += s

    pacer = RealTimePacer(monotonic_s=lambda: now[0], sleep=sleep)
    pacer.wait_until(0.0)
    now[0] += 0.004                          # the tick's work took 4 ms
    pacer.wait_until(1 / 60)
    now[0] += 0.030                          # a slow tick: 30 ms, behind schedule
    pacer.wait_until(2 / 60)
    assert slept == [pytest.approx(1 / 60 - 0.004)]


def test_udp_sink_counts_refused_sends_and_warns_once():
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    warnings = []
    sink = UdpSink(f"udpout:127.0.0.1:{port}", warn=warnings.append)
    for _ in range(20):
        sink.write(t_us=0, packet=b"\xfd" + bytes(20))
    sink.close()
    assert sink.send_errors > 0 and sink.sent + sink.send_errors == 20
    assert len(warnings) == 1 and "Connection refused" in warnings[0]


def test_geodetic_tracker_agrees_with_the_adapter():
    frame = _frame(heading_deg=70.0)
    tracker = GeodeticTracker(frame)
    rng = np.random.default_rng(3)
    path = [np.array([-600.0 + 1.7 * k, 0.3 * math.sin(k / 20.0), -60.0 + 0.1 * k]) for k in range(400)]
    jumps = [rng.uniform([-5000.0, -2000.0, -500.0], [5000.0, 2000.0, 0.0]) for _ in range(20)]
    for p in path + jumps:
        lat, lon, h = tracker(p)
        np.testing.assert_allclose(frame.runway_from_geodetic(lat_rad=lat, lon_rad=lon, h_m=h), p, atol=2e-6)
        ref = frame.geodetic_from_runway(p)
        assert abs(lat - ref[0]) < 1e-12 and abs(lon - ref[1]) < 1e-12 and h == ref[2]
