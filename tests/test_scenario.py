"""Scenario validation: every bad input is one clear message naming the key."""
import math
import subprocess
import sys
from pathlib import Path

import pytest

from sim.params import ParamError, check_defaults, describe
from sim.regression import scenario_files
from sim.scenario import Scenario, load_scenario

ROOT = Path(__file__).resolve().parents[1]


def test_defaults_respect_their_own_ranges_and_every_key_is_documented():
    check_defaults(Scenario)
    rows = describe(Scenario)
    assert len(rows) > 60
    for key, _tp, unit, allowed, default, doc in rows:
        assert doc, key
        assert allowed, key


@pytest.mark.parametrize("text, key, words", [
    ("[wind]\nspeedd_mps = 3\n", "wind.speedd_mps", "unknown key"),
    ("[wind]\nspeed_mps = 'fast'\n", "wind.speed_mps", "expected a number"),
    ("[wind]\nspeed_mps = nan\n", "wind.speed_mps", "finite"),
    ("[wind]\nspeed_mps = 99\n", "wind.speed_mps", "out of range"),
    ("[wind]\nturbulence = 'extreme'\n", "wind.turbulence", "choose one of"),
    ("seed = 1.5\n", "seed", "integer"),
    ("[runway]\nmarkers = 5\n", "runway.markers", "choose one of"),
    ("[camera]\nrate_hz = 7\n", "camera.rate_hz", "does not divide"),
    ("wind = 3\n", "wind", "expected a table"),
    ("[initial\n", "", "not valid TOML"),
])
def test_bad_files_name_the_key(tmp_path, text, key, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParamError) as exc:
        load_scenario(path)
    assert key in str(exc.value) and words in str(exc.value)


def test_missing_file():
    with pytest.raises(ParamError, match="not found"):
        load_scenario("/nonexistent/scenario.toml")


def test_overrides_use_the_same_validation():
    sc = load_scenario(ROOT / "scenarios" / "nominal.toml", overrides=("wind.speed_mps=6", "aircraft=c172p"))
    assert sc.wind.speed_mps == 6.0 and sc.aircraft == "c172p"
    with pytest.raises(ParamError, match="wind.speed_mps"):
        load_scenario(None, overrides=("wind.speed_mps=-1",))
    with pytest.raises(ParamError, match="KEY=VALUE"):
        load_scenario(None, overrides=("wind.speed_mps",))


@pytest.mark.parametrize("path", scenario_files(ROOT / "scenarios"), ids=lambda p: p.name)
def test_shipped_scenarios_load(path):
    sc = load_scenario(path)
    assert math.isfinite(sc.initial.distance_m)


def test_cli_bad_scenario_is_one_line_exit_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[initial]\naltitude_m = -5\n")
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "sim.cli", "run", str(bad), "--out", str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "initial.altitude_m" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_base_file_is_amended_and_loops_are_refused(tmp_path):
    (tmp_path / "a.toml").write_text("seed = 5\n[wind]\nspeed_mps = 3.0\nfrom_deg = 90.0\n")
    (tmp_path / "b.toml").write_text('base = "a.toml"\n[wind]\nspeed_mps = 6.0\n')
    sc = load_scenario(tmp_path / "b.toml")
    assert (sc.seed, sc.wind.speed_mps, sc.wind.from_deg) == (5, 6.0, 90.0)
    (tmp_path / "c.toml").write_text('base = "d.toml"\n')
    (tmp_path / "d.toml").write_text('base = "c.toml"\n')
    with pytest.raises(ParamError, match="loop"):
        load_scenario(tmp_path / "c.toml")
    (tmp_path / "e.toml").write_text('base = "missing.toml"\n')
    with pytest.raises(ParamError, match="named as base"):
        load_scenario(tmp_path / "e.toml")
