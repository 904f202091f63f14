"""Sweeps end to end on short approaches (250 m out, 28 m up: the same 6 degree glide path as the nominal
600 m / 60 m case, only shorter, so each run takes about a third of the time; nothing checked here
depends on the approach length)."""
import json
import os
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from sim.loop import run_scenario
from sim.scenario import load_scenario
from sim.sweep.backends import SweepError
from sim.sweep.cli import run_and_report

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = "scenarios/nominal.toml"
SHORT = ["initial.distance_m=250", "initial.altitude_m=28"]
VARY = ["initial.lateral_offset_m=uniform:-8:8", "wind.turbulence=choice:none,light"]


def _sweep(out, **kw):
    args = dict(scenario=str(ROOT / NOMINAL), runs=4, vary=VARY, overrides=SHORT, seed=11, workers=2, out=out,
                progress=False)
    args.update(kw)
    return run_and_report(**args)


def _comparable(table):
    return table.drop(columns=["wall_time_s"]).reset_index(drop=True)


def test_same_seed_same_table_and_each_row_reproduces_alone(tmp_path):
    a, summary, text = _sweep(tmp_path / "a")
    b, _, _ = _sweep(tmp_path / "b", workers=1, report=False)
    assert len(a.table) == 4 and list(a.table["run"]) == [0, 1, 2, 3]
    pd.testing.assert_frame_equal(_comparable(a.table), _comparable(b.table))
    # run 2 flown alone with the row's seed and its recorded overrides gives the row
    row = a.table.iloc[2]
    drawn = shlex.split(row["overrides"])[1::2]
    assert [d.split("=")[0] for d in drawn] == ["initial.lateral_offset_m", "wind.turbulence"]
    sc = load_scenario(ROOT / NOMINAL, overrides=(*SHORT, *drawn), seed=int(row["seed"]))
    assert sc.initial.lateral_offset_m == row["initial.lateral_offset_m"] and sc.wind.turbulence == row["wind.turbulence"]
    alone = run_scenario(sc, out_dir=tmp_path / "alone").summary
    assert alone["outcome"] == row["outcome"]
    assert alone["touchdown"]["x_m"] == row["td_x_m"] and alone["touchdown"]["sink_rate_mps"] == row["td_sink_rate_mps"]
    assert json.loads((tmp_path / "a" / "runs" / "00002" / "outcome.json").read_text())["touchdown"] == alone["touchdown"]
    # outputs: the table file, the summary and a self-contained report with every figure
    assert pd.read_parquet(tmp_path / "a" / "results.parquet").shape[0] == 4
    s = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert s["runs"] == 4 and sum(s["outcomes"].values()) == 4 and len(s["success"]["wilson_95"]) == 2
    html = (tmp_path / "a" / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 3 + len(VARY) and "src='http" not in html
    assert "Wilson" in text


def test_interrupted_sweep_resumes_without_losing_or_duplicating_a_run(tmp_path):
    out = tmp_path / "s"
    cmd = [sys.executable, "-m", "sim.cli", "sweep", NOMINAL, "--runs", "8", "--workers", "2", "--seed", "5",
           "--out", str(out), *sum((["--set", s] for s in SHORT), []), *sum((["--vary", v] for v in VARY), [])]
    # the sweep must see Ctrl-C even where the test runner was started with SIGINT ignored (a background job of a
    # non-interactive shell, nohup, some CI runners): the child would inherit the ignore and fly every run
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while len(list((out / "rows").glob("*.json"))) < 2 if (out / "rows").exists() else True:
        assert time.time() < deadline and proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "rerun the same command to resume" in err
    before = pd.read_parquet(out / "results.parquet")
    k = len(before)
    assert 2 <= k < 8 and before["run"].is_unique
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"already recorded: {k}" in again.stdout
    after = pd.read_parquet(out / "results.parquet")
    assert sorted(after["run"]) == list(range(8))
    kept = after.set_index("run").loc[before["run"]].reset_index()
    pd.testing.assert_frame_equal(kept, before)   # recorded rows are kept as they were, not flown again
    fresh, _, _ = _sweep(tmp_path / "fresh", runs=8, seed=5, report=False)
    pd.testing.assert_frame_equal(_comparable(after), _comparable(fresh.table))


def test_a_raising_run_and_a_hanging_run_become_failed_rows(tmp_path):
    res, summary, _ = _sweep(tmp_path / "f", fly="tests.sweep_faults:fly_with_faults", timeout_s=4.0,
                             kill_after_s=1.0, report=False)
    t = res.table.set_index("run_id")
    assert t.loc["00001", "failed"] and t.loc["00001", "outcome"] == "error"
    assert "RuntimeError: injected failure" in t.loc["00001", "error"]
    assert t.loc["00002", "failed"] and t.loc["00002", "outcome"] == "wall_limit"
    assert "killed" in t.loc["00002", "error"] and t.loc["00002", "wall_time_s"] > 4.0
    assert not t.loc["00000", "failed"] and not t.loc["00003", "failed"]   # the sweep went on
    assert t.loc["00003", "td_x_m"] > 0
    assert summary["failed_runs"] == 2 and summary["outcomes"]["error"] == 1


def test_a_run_past_the_wall_time_limit_is_stopped_in_the_loop(tmp_path):
    res, _, _ = _sweep(tmp_path / "w", runs=1, vary=[], backend="inline", timeout_s=0.05, report=False)
    row = res.table.iloc[0]
    assert row["failed"] and row["outcome"] == "wall_limit" and "wall-time limit of 0.05 s" in row["error"]
    s = json.loads((tmp_path / "w" / "runs" / "00000" / "outcome.json").read_text())
    assert s["outcome"] == "aborted" and s["aborted_by"] == "wall_time_limit" and s["sim_time_s"] < 20


def test_another_sweep_in_the_same_directory_is_refused_and_more_runs_extend_it(tmp_path):
    _sweep(tmp_path / "e", runs=2, vary=[], backend="inline", report=False)
    try:
        _sweep(tmp_path / "e", runs=2, vary=[], seed=12, backend="inline", report=False)
    except SweepError as exc:
        assert "seed" in str(exc) and "another --out" in str(exc)
    else:
        raise AssertionError("a sweep with another seed was accepted into the same directory")
    res, _, _ = _sweep(tmp_path / "e", runs=3, vary=[], backend="inline", report=False)
    assert res.flown == 1 and res.skipped == 2 and list(res.table["run"]) == [0, 1, 2]
