"""MAVLink telemetry of a whole run, read back with pymavlink: streams, rates, clock, positions, events.

The run lands on a runway heading 070 so that NED and runway axes differ.
"""
import json
import math
import shutil
import socket
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from pymavlink.dialects.v20 import common as mavlink

from aircraft.adapter import RunwayFrame
from sim.loop import run_scenario
from sim.scenario import load_scenario
from sim.telemetry import TLOG_NAME, phase_for_custom_mode, read_tlog, statustext_events

ROOT = Path(__file__).resolve().parents[1]
HEADING_DEG = 70.0
# Which messages each rate parameter drives.
STREAMS = {
    "heartbeat_rate_hz": ("HEARTBEAT",),
    "sys_status_rate_hz": ("SYS_STATUS",),
    "attitude_rate_hz": ("ATTITUDE",),
    "global_position_rate_hz": ("GLOBAL_POSITION_INT",),
    "local_position_rate_hz": ("LOCAL_POSITION_NED",),
    "vfr_hud_rate_hz": ("VFR_HUD",),
    "nav_cov_rate_hz": ("LOCAL_POSITION_NED_COV",),
    "estimator_status_rate_hz": ("ESTIMATOR_STATUS",),
}


def _autoland(*args, **kw):
    return subprocess.run([sys.executable, "-m", "sim.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, **kw)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    sc = load_scenario(ROOT / "scenarios" / "nominal.toml", overrides=(f"runway.heading_deg={HEADING_DEG}",))
    out = tmp_path_factory.mktemp("telemetry") / "run"
    result = run_scenario(sc, out_dir=out)
    steps = pd.read_parquet(out / "steps").set_index("tick")
    steps["k"] = np.rint(steps["t_s"] * sc.sim.control_rate_hz).astype(int)
    records = read_tlog(out / TLOG_NAME)
    return {"scenario": sc, "summary": result.summary, "out": out, "steps": steps.set_index("k"),
            "records": records}


def _of_type(records, name):
    return [r for r in records if r.msg.get_type() == name]


def _step(run, t_s):
    return run["steps"].loc[int(round(t_s * run["scenario"].sim.control_rate_hz))]


def test_the_run_lands_and_reports_its_telemetry(run):
    s = run["summary"]
    assert s["outcome"] == "landed"
    counts = Counter(r.msg.get_type() for r in run["records"])
    assert s["telemetry"]["messages"] == dict(sorted(counts.items()))
    assert s["telemetry"]["tlog"]["packets"] == len(run["records"])
    assert s["telemetry"]["live"] is None
    assert set(counts) == {n for names in STREAMS.values() for n in names} | {"STATUSTEXT"}


@pytest.mark.parametrize("rate_name", sorted(STREAMS))
def test_each_stream_runs_at_its_configured_rate_of_simulated_time(run, rate_name):
    rate_hz = getattr(run["scenario"].telemetry, rate_name)
    end_s = run["summary"]["sim_time_s"]
    for name in STREAMS[rate_name]:
        times = np.array([r.t_s for r in _of_type(run["records"], name)])
        assert times[0] == 0.0
        per_second = np.histogram(times, bins=np.arange(0.0, math.floor(end_s) + 1.0))[0]
        assert len(per_second) >= 40
        assert np.all(np.abs(per_second - rate_hz) <= 1), (name, per_second)
        assert abs(np.mean(per_second) - rate_hz) < 0.05 * rate_hz


def test_timestamps_are_the_simulation_clock(run):
    records = run["records"]
    t = np.array([r.t_s for r in records])
    assert np.all(np.diff(t) >= 0.0)
    assert t[-1] == pytest.approx(run["summary"]["sim_time_s"], abs=1e-4)  # outcome.json rounds to 0.1 ms
    # The run takes about a second of wall time; the log spans the simulated 47 s.
    assert run["summary"]["wall_time_s"] < 0.5 * t[-1]
    for r in records:
        m = r.msg
        if hasattr(m, "time_boot_ms"):
            assert m.time_boot_ms == round(r.t_s * 1000), m
        elif hasattr(m, "time_usec"):
            assert m.time_usec == pytest.approx(r.t_s * 1e6, abs=1.0), m


def test_global_positions_match_the_step_log_and_the_touchdown(run):
    frame = RunwayFrame.from_params(run["scenario"].runway)
    msgs = _of_type(run["records"], "GLOBAL_POSITION_INT")
    errors, fixes = [], []
    for r in msgs:
        m = r.msg
        p = frame.runway_from_geodetic(lat_rad=math.radians(m.lat * 1e-7), lon_rad=math.radians(m.lon * 1e-7),
                                       h_m=m.alt * 1e-3)
        row = _step(run, r.t_s)
        errors.append(p - row[["x_m", "y_m", "z_m"]].to_numpy(dtype=float))
        assert m.relative_alt == pytest.approx(-row["z_m"] * 1000.0, abs=1.0)
        fixes.append((r.t_s, p))
    errors = np.array(errors)
    assert np.abs(errors[:, :2]).max() < 0.015   # 1e-7 deg is 1.1 cm of latitude
    assert np.abs(errors[:, 2]).max() < 0.001
    td = run["summary"]["touchdown"]
    t_fix, p_fix = min(fixes, key=lambda f: abs(f[0] - td["time_s"]))
    assert abs(t_fix - td["time_s"]) <= 0.05
    moved_m = 20.0 * abs(t_fix - td["time_s"])
    assert abs(p_fix[0] - td["x_m"]) <= moved_m + 0.02 and abs(p_fix[1] - td["y_m"]) <= moved_m + 0.02


def test_local_positions_are_ned_at_the_threshold(run):
    R_ned_to_runway = RunwayFrame.from_params(run["scenario"].runway).R_ned_to_runway
    msgs = _of_type(run["records"], "LOCAL_POSITION_NED")
    for r in msgs:
        m = r.msg
        row = _step(run, r.t_s)
        p_runway = R_ned_to_runway @ np.array([m.x, m.y, m.z])
        v_runway = R_ned_to_runway @ np.array([m.vx, m.vy, m.vz])
        np.testing.assert_allclose(p_runway, row[["x_m", "y_m", "z_m"]].to_numpy(dtype=float), atol=2e-3)
        np.testing.assert_allclose(v_runway, row[["vx_mps", "vy_mps", "vz_mps"]].to_numpy(dtype=float), atol=1e-4)
    # On the approach the aircraft flies the runway heading: north and east both grow.
    first, last = msgs[0].msg, msgs[-1].msg
    assert last.x - first.x == pytest.approx(math.cos(math.radians(HEADING_DEG)) * 715.0, rel=0.05)
    assert last.y - first.y == pytest.approx(math.sin(math.radians(HEADING_DEG)) * 715.0, rel=0.05)


def test_attitude_and_hud_match_the_step_log(run):
    for r in _of_type(run["records"], "ATTITUDE"):
        m, row = r.msg, _step(run, r.t_s)
        assert math.degrees(m.roll) == pytest.approx(row["roll_deg"], abs=1e-4)
        assert math.degrees(m.pitch) == pytest.approx(row["pitch_deg"], abs=1e-4)
        yaw_err = (math.degrees(m.yaw) - row["yaw_runway_deg"] - HEADING_DEG + 180.0) % 360.0 - 180.0
        assert abs(yaw_err) < 1e-4
        assert m.rollspeed == pytest.approx(row["p_radps"], abs=1e-5)
    for r in _of_type(run["records"], "VFR_HUD"):
        m, row = r.msg, _step(run, r.t_s)
        assert m.airspeed == pytest.approx(row["airspeed_mps"], abs=1e-4)
        assert m.climb == pytest.approx(-row["vz_mps"], abs=1e-4)
        assert m.throttle == round(100.0 * row["cmd_throttle_norm"])
        assert abs((m.heading - row["yaw_runway_deg"] - HEADING_DEG + 180.0) % 360.0 - 180.0) <= 0.5


def test_navigation_estimate_and_its_uncertainty(run):
    R_ned_to_runway = RunwayFrame.from_params(run["scenario"].runway).R_ned_to_runway
    cov_msgs = _of_type(run["records"], "LOCAL_POSITION_NED_COV")
    for r in cov_msgs:
        m, row = r.msg, _step(run, r.t_s)
        assert m.estimator_type == mavlink.MAV_ESTIMATOR_TYPE_MOCAP   # truth navigation
        p_runway = R_ned_to_runway @ np.array([m.x, m.y, m.z])
        np.testing.assert_allclose(p_runway, row[["nav_x_m", "nav_y_m", "nav_z_m"]].to_numpy(dtype=float), atol=2e-3)
        assert m.covariance[0] == 0.0 and math.isnan(m.covariance[3])   # position exact, velocity not estimated
    for r in _of_type(run["records"], "ESTIMATOR_STATUS"):
        row = _step(run, r.t_s)
        assert r.msg.pos_horiz_accuracy == pytest.approx(max(row["nav_sigma_x_m"], row["nav_sigma_y_m"]), abs=1e-6)
        assert r.msg.pos_vert_accuracy == pytest.approx(row["nav_sigma_z_m"], abs=1e-6)


def test_statustext_reports_every_phase_transition_at_its_time(run):
    events = statustext_events(run["records"])
    phases = run["summary"]["phases"]
    assert len(events) == len(phases) == 4
    for (t_s, severity, text), tr in zip(events, phases):
        assert t_s == pytest.approx(tr["t_s"], abs=1e-4)
        assert text.startswith(f"{tr['to'].upper()}: {tr['condition']}")
        assert tr["detail"] in text
        assert severity == mavlink.MAV_SEVERITY_NOTICE


def test_heartbeat_mode_follows_the_guidance_phase(run):
    beats = _of_type(run["records"], "HEARTBEAT")
    for r in beats:
        m = r.msg
        assert (m.type, m.autopilot) == (mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC)
        assert m.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        phase = phase_for_custom_mode(m.custom_mode)
        assert phase.value == _step(run, r.t_s)["phase"], r.t_s
        assert bool(m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED) == (phase.value != "stopped")
    modes = [phase_for_custom_mode(r.msg.custom_mode).value for r in beats]
    assert modes[0] == "approach" and modes[-1] == "stopped"
    assert [p for i, p in enumerate(modes) if i == 0 or p != modes[i - 1]] == \
        ["approach", "flare", "touchdown", "rollout", "stopped"]


def _mavlogdump_command():
    """pymavlink's mavlogdump.py from the running interpreter's environment."""
    script = shutil.which("mavlogdump.py", path=str(Path(sys.executable).parent))
    return [sys.executable, script] if script else [sys.executable, "-m", "pymavlink.tools.mavlogdump"]


def test_mavlogdump_parses_the_tlog(run):
    proc = subprocess.run([*_mavlogdump_command(), str(run["out"] / TLOG_NAME)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    counts = Counter(line.split()[2] for line in proc.stdout.splitlines() if len(line.split()) > 2)
    assert dict(counts) == run["summary"]["telemetry"]["messages"]
    assert "BAD_DATA" not in proc.stdout


# ------------------------------------------------------------------------------------------------------
# Live stream
# ------------------------------------------------------------------------------------------------------
def test_live_udp_stream_carries_the_tlog_packets_in_real_time(tmp_path):
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.2)
    port = rx.getsockname()[1]
    out = tmp_path / "live"
    sim_s = 2.0
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "sim.cli", "run", "scenarios/nominal.toml", "--out", str(out),
                             "--set", f"sim.max_time_s={sim_s}", "--mavlink", f"udpout:127.0.0.1:{port}",
                             "--realtime"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    datagrams, first_rx = [], None
    try:
        while True:
            try:
                datagrams.append(rx.recv(65535))
                first_rx = first_rx if first_rx is not None else time.monotonic()
            except socket.timeout:
                if proc.poll() is not None:
                    break
    finally:
        rx.close()
        stdout, stderr = proc.communicate(timeout=60)
    wall_s = time.monotonic() - first_rx
    assert proc.returncode == 0, stderr
    parser = mavlink.MAVLink(None)
    live = [m for d in datagrams for m in (parser.parse_buffer(d) or [])]
    assert len(live) == len(datagrams) > 0 and all(m.get_type() != "BAD_DATA" for m in live)
    logged = [r.msg for r in read_tlog(out / TLOG_NAME)]
    assert [m.get_msgbuf() for m in live] == [m.get_msgbuf() for m in logged]
    assert {"HEARTBEAT", "ATTITUDE", "GLOBAL_POSITION_INT"} <= {m.get_type() for m in live}
    s = json.loads((out / "outcome.json").read_text())
    assert s["telemetry"]["live"]["sent"] == len(live) and s["telemetry"]["live"]["send_errors"] == 0
    assert wall_s >= 0.9 * sim_s   # paced: 2 s of simulated time took 2 s on the wall clock
    assert time.monotonic() - t0 < 30


def test_a_refused_live_stream_does_not_break_the_run(tmp_path):
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()   # nobody listens there now
    out = tmp_path / "refused"
    proc = _autoland("run", "scenarios/nominal.toml", "--out", str(out), "--mavlink", f"udpout:127.0.0.1:{port}")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("outcome: landed")
    s = json.loads((out / "outcome.json").read_text())
    live = s["telemetry"]["live"]
    assert live["send_errors"] > 0 and "ConnectionRefusedError" in live["first_error"]
    assert live["sent"] + live["send_errors"] == s["telemetry"]["tlog"]["packets"]
    assert proc.stderr.count("warning") == 1 and "send_errors" in proc.stderr


@pytest.mark.parametrize("url, words", [
    ("udpout:8.8.8.8:14550", "--mavlink-remote"),
    ("tcp:127.0.0.1:5760", "expected udpout:HOST:PORT"),
    ("udpout:127.0.0.1:0", "port must be"),
])
def test_unusable_live_targets_are_one_line_errors(tmp_path, url, words):
    out = tmp_path / "never"
    proc = _autoland("run", "scenarios/nominal.toml", "--out", str(out), "--mavlink", url)
    assert proc.returncode == 2 and words in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_the_tlog_depends_only_on_the_simulation(tmp_path):
    sc = load_scenario(ROOT / "scenarios" / "nominal.toml", overrides=("sim.max_time_s=4",))
    logs = [(run_scenario(sc, out_dir=tmp_path / f"r{i}").out_dir / TLOG_NAME).read_bytes() for i in range(2)]
    assert len(logs[0]) > 0 and logs[0] == logs[1]


def test_vision_run_sends_landing_target_for_every_frame_with_markers(tmp_path):
    """LANDING_TARGET comes from the loop's own detections: one per detected marker per processed frame."""
    import pandas as pd
    from sim.loop import run_scenario
    from sim.scenario import load_scenario
    from sim.telemetry import read_tlog

    # 20 s of the vision approach at 320x240: enough frames with markers; the check is on counts and times.
    sc = load_scenario(ROOT / "scenarios" / "vision" / "nominal.toml",
                       overrides=("sim.max_time_s=20", "initial.distance_m=350", "initial.altitude_m=37"))
    summary = run_scenario(sc, out_dir=tmp_path / "v").summary
    steps = pd.read_parquet(tmp_path / "v" / "steps")
    targets = [r for r in read_tlog(tmp_path / "v" / "telemetry.tlog") if r.msg.get_type() == "LANDING_TARGET"]
    framed = steps[steps["detections"] > 0]
    assert len(framed) > 50
    assert len(targets) == int(framed["detections"].sum())
    # time_usec is the frame's capture time; the record's own time is when vision had processed it (a camera
    # period later where the loop runs vision one frame behind: sim/loop.py)
    assert {round(r.msg.time_usec * 1e-6, 3) for r in targets} == {round(t, 3) for t in framed["t_s"]}
    assert all(0.0 <= r.t_s - r.msg.time_usec * 1e-6 <= 0.05 + 1e-6 for r in targets)
    assert all(r.msg.frame == 12 for r in targets)          # MAV_FRAME_BODY_FRD
    assert all(r.msg.distance > 0.0 for r in targets), sorted(r.msg.distance for r in targets)[:3]
    assert summary["navigation"]["frames_with_detections"] == len(framed)
