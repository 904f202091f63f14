"""CLI smoke tests: the main job, signals, and unusable output directories."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


def _autoland(*args, **kw):
    return subprocess.run([sys.executable, "-m", "sim.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, **kw)


def test_run_prints_outcome_and_writes_logs(tmp_path):
    out = tmp_path / "nominal"
    proc = _autoland("run", "scenarios/nominal.toml", "--out", str(out), "--set", "wind.speed_mps=2")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("outcome: landed")
    s = json.loads((out / "outcome.json").read_text())
    assert s["scenario"]["wind"]["speed_mps"] == 2.0
    assert {"x_m", "y_m", "sink_rate_mps", "airspeed_mps", "pitch_deg", "roll_deg", "time_s"} <= set(s["touchdown"])
    assert pd.read_parquet(out / "steps").shape[0] == s["log"]["rows"]


def test_existing_output_directory_is_refused(tmp_path):
    out = tmp_path / "used"
    out.mkdir()
    (out / "outcome.json").write_text("{}")
    proc = _autoland("run", "scenarios/nominal.toml", "--out", str(out))
    assert proc.returncode == 2 and "already exists" in proc.stderr and "Traceback" not in proc.stderr


def test_sigterm_ends_the_run_as_aborted_with_a_readable_log(tmp_path):
    out = tmp_path / "long"
    proc = subprocess.Popen([sys.executable, "-m", "sim.cli", "run", "scenarios/nominal.toml", "--out", str(out),
                             "--set", "initial.distance_m=15000", "--set", "initial.altitude_m=1500",
                             "--set", "sim.max_time_s=3600"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not (out / "steps").exists() or not any((out / "steps").glob("part-*.parquet")):
        assert time.time() < deadline and proc.poll() is None
        time.sleep(0.1)
    os.kill(proc.pid, signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    s = json.loads((out / "outcome.json").read_text())
    assert s["outcome"] == "aborted" and s["aborted_by"] == "SIGTERM"
    log = pd.read_parquet(out / "steps")
    assert len(log) == s["log"]["rows"] > 0


def test_render_writes_one_approach_frame(tmp_path):
    import cv2

    out = tmp_path / "f.png"
    proc = _autoland("render", "scenarios/nominal.toml", "--distance-m", "120", "--out", str(out),
                     "--set", "camera.width=320", "--set", "camera.height=240")  # small: the test checks the file
    assert proc.returncode == 0, proc.stderr
    img = cv2.imread(str(out))
    assert img.shape == (240, 320, 3) and img.std() > 5.0


def test_video_has_one_frame_per_camera_period(tmp_path):
    import cv2

    out = tmp_path / "v"
    proc = _autoland("run", "scenarios/nominal.toml", "--out", str(out), "--video", "--set", "camera.width=160",
                     "--set", "camera.height=120", "--set", "camera.rate_hz=10")  # small and slow: counts frames
    assert proc.returncode == 0, proc.stderr
    s = json.loads((out / "outcome.json").read_text())
    cap = cv2.VideoCapture(str(out / "camera.mp4"))
    n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    assert n == s["camera"]["frames"] == int(s["sim_time_s"] * 10) + 1


def test_camera_rate_must_be_a_multiple_of_the_control_period(tmp_path):
    proc = _autoland("run", "scenarios/nominal.toml", "--out", str(tmp_path / "x"), "--video",
                     "--set", "camera.rate_hz=40", "--set", "sim.control_rate_hz=30")
    assert proc.returncode == 2 and "camera.rate_hz" in proc.stderr
