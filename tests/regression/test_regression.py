"""Landing regression: every scenario under scenarios/ against its envelope and committed reference.

A failure here means a change made a landing leave its envelope, or changed behaviour at all (the
reference diff); accept an intended change with `autoland check --update` and commit the references.
The camera scenarios render every frame at the scenario's resolution: their checks are on the
landing, but the renderer runs because a regression in it must show up too.
"""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from sim.regression import check_envelope, diff, scenario_files

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = scenario_files(ROOT / "scenarios")
# The fault scenarios get the same check (envelope, exact reference) in tests/test_faults.py, which also
# looks into their logs for what each fault did: they fly once, there.
CHECKED_HERE = [p for p in SCENARIOS if p.parent.name != "faults"]


def test_every_scenario_has_an_envelope_and_a_reference():
    assert len(SCENARIOS) >= 19
    for p in SCENARIOS:
        assert p.with_name(p.stem + ".envelope.toml").is_file(), p
        assert p.with_name(p.stem + ".reference.json").is_file(), p


@pytest.mark.parametrize("scenario", CHECKED_HERE,
                         ids=[str(p.relative_to(ROOT / "scenarios")) for p in CHECKED_HERE])
def test_scenario_inside_envelope_and_unchanged(scenario):
    # In a subprocess: a native crash of the software OpenGL stack (seen once in CI, not reproduced) is
    # retried once instead of taking the test worker down; any other failure is the check's verdict.
    for _attempt in range(2):
        proc = subprocess.run([sys.executable, "-m", "sim.cli", "check", str(scenario)], cwd=ROOT,
                              capture_output=True, text=True, timeout=900)
        if proc.returncode >= 0:
            break
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_installed_versions_are_those_the_references_were_flown_with():
    """The references hold bit for bit only with the library versions of scripts/constraints.txt (another OpenCV or
    JSBSim release flies the vision scenarios differently): a mismatch names the package, ahead of the reference
    diffs it would cause."""
    from importlib.metadata import PackageNotFoundError, version
    pinned = {}
    for line in (ROOT / "scripts" / "constraints.txt").read_text(encoding="utf-8").splitlines():
        if line and not line.startswith("#"):
            name, _, ver = line.partition("==")
            pinned[name.strip().lower()] = ver.strip()
    assert {"numpy", "opencv-python-headless", "jsbsim", "filterpy", "scipy", "pyrender"} <= set(pinned)
    wrong = []
    for name, ver in sorted(pinned.items()):
        try:
            have = version(name)
        except PackageNotFoundError:
            have = "not installed"
        if have != ver:
            wrong.append(f"{name} {have} (constraints: {ver})")
    assert not wrong, "; ".join(wrong) + ": run scripts/setup.sh, which installs scripts/constraints.txt"


def test_envelope_catches_a_worse_landing():
    env = {"outcome": ["landed"], "touchdown_x_m": [20.0, 75.0], "touchdown_abs_y_max_m": 1.0,
           "sink_rate_max_mps": 1.2}
    good = {"outcome": "landed", "touchdown": {"x_m": 43.0, "y_m": 0.2, "sink_rate_mps": 0.9}, "stop": None}
    assert check_envelope(good, env) == []
    worse = {"outcome": "landed", "touchdown": {"x_m": 43.0, "y_m": 0.2, "sink_rate_mps": 1.3}, "stop": None}
    assert check_envelope(worse, env) == ["sink 1.30 m/s > 1.2"]
    assert diff({"a": 1.0, "b": [1, 2]}, {"a": 1.00000001, "b": [1, 3]}) == ["b[1]: 2 -> 3"]


def _fly_concurrently(scenario: str, outs: list[Path]) -> None:
    """Fly ``scenario`` once per directory, in as many processes at once, each with its own string-hash seed.

    At once and with different hash seeds on purpose: a draw order that followed the address-hashed
    iteration of pyrender's node set made camera runs differ only between processes (fixed in
    sim/camera/renderer.py); one process after the other, on a quiet machine, it often did not show."""
    procs = [subprocess.Popen([sys.executable, "-m", "sim.cli", "run", scenario, "--out", str(out)], cwd=ROOT,
                              env={**os.environ, "PYTHONHASHSEED": str(k + 1)}, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True) for k, out in enumerate(outs)]
    for proc in procs:
        _, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err


# gusty: truth navigation through turbulence; occluded_dim: the camera, the detector and the estimator,
# with occluders (the case that differed between processes), at the scenario's own resolution.
@pytest.mark.parametrize("scenario", ["scenarios/gusty.toml", "scenarios/vision/occluded_dim.toml"])
def test_byte_identical_outcome_and_step_log_across_processes(tmp_path, scenario):
    a, b = tmp_path / "a", tmp_path / "b"
    _fly_concurrently(scenario, [a, b])
    ja, jb = (json.loads((d / "outcome.json").read_text()) for d in (a, b))
    ja.pop("wall_time_s"), jb.pop("wall_time_s")
    assert ja == jb
    parts_a = sorted((a / "steps").glob("part-*.parquet"))
    parts_b = sorted((b / "steps").glob("part-*.parquet"))
    assert [p.name for p in parts_a] == [p.name for p in parts_b] and parts_a
    for pa_, pb_ in zip(parts_a, parts_b):
        assert pa_.read_bytes() == pb_.read_bytes()
    assert (a / "telemetry.tlog").read_bytes() == (b / "telemetry.tlog").read_bytes()
    assert len(pd.read_parquet(a / "steps")) == ja["log"]["rows"]


def test_check_cli_prints_a_table_and_fails_on_a_worse_envelope(tmp_path):
    scen = tmp_path / "tight.toml"
    scen.write_text((ROOT / "scenarios" / "nominal.toml").read_text())
    (tmp_path / "tight.envelope.toml").write_text("outcome = ['landed']\nsink_rate_max_mps = 0.1\n")
    proc = subprocess.run([sys.executable, "-m", "sim.cli", "check", str(scen), "--update"], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1
    assert "FAIL" in proc.stdout and "sink" in proc.stdout and "0 passed, 1 failed" in proc.stdout
    (tmp_path / "tight.envelope.toml").write_text("outcome = ['landed']\nsink_rate_max_mps = 1.2\n")
    proc = subprocess.run([sys.executable, "-m", "sim.cli", "check", str(scen)], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout
    assert "PASS" in proc.stdout and "same" in proc.stdout


def test_check_stopped_by_sigterm_exits_2_and_writes_no_reference(tmp_path):
    # A long approach (15 km out), so that the signal surely lands inside the run.
    scen = tmp_path / "long.toml"
    scen.write_text((ROOT / "scenarios" / "nominal.toml").read_text()
                    .replace("distance_m = 600.0", "distance_m = 15000.0")
                    .replace("altitude_m = 60.0", "altitude_m = 1500.0"))
    (tmp_path / "long.envelope.toml").write_text("outcome = ['landed']\n")
    ref = tmp_path / "long.reference.json"
    ref.write_text('{"outcome": "landed"}\n')
    runs = tmp_path / "tmp"
    runs.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "sim.cli", "check", str(scen), "--update"], cwd=ROOT,
                            env={**os.environ, "TMPDIR": str(runs)}, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.time() + 120
    while not list(runs.glob("*/run/steps")):   # the check's run has started (its step log exists)
        assert time.time() < deadline and proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 2
    assert stderr.count("\n") == 1 and "SIGTERM stopped the check" in stderr
    assert ref.read_text() == '{"outcome": "landed"}\n'
