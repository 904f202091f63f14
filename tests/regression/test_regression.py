"""Landing regression: every scenario under scenarios/ against its envelope and committed reference.

A failure here means a change made a landing leave its envelope, or changed behaviour at all (the
reference diff); accept an intended change with `autoland check --update` and commit the references.
The camera scenarios render every frame at the scenario's resolution: their checks are on the
landing, but the renderer runs because a regression in it must show up too.
"""
import json
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from sim.regression import check_envelope, diff, scenario_files

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = scenario_files(ROOT / "scenarios")


def test_every_scenario_has_an_envelope_and_a_reference():
    assert len(SCENARIOS) >= 19
    for p in SCENARIOS:
        assert p.with_name(p.stem + ".envelope.toml").is_file(), p
        assert p.with_name(p.stem + ".reference.json").is_file(), p


@pytest.mark.parametrize("scenario", SCENARIOS, ids=[str(p.relative_to(ROOT / "scenarios")) for p in SCENARIOS])
def test_scenario_inside_envelope_and_unchanged(scenario):
    # In a subprocess: a native crash of the software OpenGL stack (seen once in CI, not reproduced) is
    # retried once instead of taking the test worker down; any other failure is the check's verdict.
    for _attempt in range(2):
        proc = subprocess.run([sys.executable, "-m", "sim.cli", "check", str(scenario)], cwd=ROOT,
                              capture_output=True, text=True, timeout=900)
        if proc.returncode >= 0:
            break
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_envelope_catches_a_worse_landing():
    env = {"outcome": ["landed"], "touchdown_x_m": [20.0, 75.0], "touchdown_abs_y_max_m": 1.0,
           "sink_rate_max_mps": 1.2}
    good = {"outcome": "landed", "touchdown": {"x_m": 43.0, "y_m": 0.2, "sink_rate_mps": 0.9}, "stop": None}
    assert check_envelope(good, env) == []
    worse = {"outcome": "landed", "touchdown": {"x_m": 43.0, "y_m": 0.2, "sink_rate_mps": 1.3}, "stop": None}
    assert check_envelope(worse, env) == ["sink 1.30 m/s > 1.2"]
    assert diff({"a": 1.0, "b": [1, 2]}, {"a": 1.00000001, "b": [1, 3]}) == ["b[1]: 2 -> 3"]


def _run_in_subprocess(out: Path) -> None:
    subprocess.run([sys.executable, "-m", "sim.cli", "run", "scenarios/gusty.toml", "--out", str(out)], cwd=ROOT,
                   check=True, capture_output=True, timeout=300)


def test_byte_identical_outcome_and_step_log_across_processes(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    _run_in_subprocess(a)
    _run_in_subprocess(b)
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
