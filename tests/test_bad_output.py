"""Bad output and lost data: unwritable output directories, a full disk, a missing or broken EGL, killed runs.

Every user-fixable failure is one line on stderr with exit status 2 (never a traceback); a
failed write leaves no half-written outcome.json and no temporary files, and the step-log parts
already written stay readable.  The runs here are truth-navigation runs (no camera) unless the
test is about the camera, so they are fast.
"""
from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pandas as pd
import pytest

from sim.loop import Simulation, StopFlag, prepare_out_dir
from sim.scenario import load_scenario
from sim.telemetry import read_tlog
from tests.gl_helpers import broken_library_path

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = ROOT / "scenarios" / "nominal.toml"
LONG = ("--set", "initial.distance_m=15000", "--set", "initial.altitude_m=1500", "--set", "sim.max_time_s=3600")


def _autoland(*args, env=None):
    return subprocess.run([sys.executable, "-m", "sim.cli", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, env=env)


def _python(code: str, *, env=None):
    """Run ``code`` in a fresh interpreter in the repository (for a failure injected before the CLI runs)."""
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, env=env)


def _one_line_error(proc, *needles):
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("autoland: error: "), proc.stderr[-2000:]
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


# --- unwritable output directories --------------------------------------------------------------
@pytest.mark.parametrize("where", ["under_a_file", "proc"])
def test_unwritable_output_directory_is_one_line_and_exit_2(tmp_path, where):
    # CI runs as root, where chmod does not stop writes: a path under a regular file, or in /proc, cannot be made
    if where == "under_a_file":
        (tmp_path / "file").write_text("x")
        out = tmp_path / "file" / "run"
    else:
        out = Path("/proc") / f"autoland-test-{os.getpid()}"
    proc = _autoland("run", str(NOMINAL), "--out", str(out))
    _one_line_error(proc, "cannot write to output directory", "pass a writable --out")
    assert not out.exists()


# --- a full disk -----------------------------------------------------------------------------------
def _fail_parquet_after(monkeypatch, parts: int) -> list:
    import sim.steplog

    calls = []
    real = sim.steplog.pq.write_table

    def write_table(table, where, *a, **kw):
        calls.append(where)
        if len(calls) > parts:
            Path(where).write_bytes(b"PAR1 half a part")          # the disk filled up half-way through
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(where))
        return real(table, where, *a, **kw)

    monkeypatch.setattr(sim.steplog.pq, "write_table", write_table)
    return calls


def test_disk_full_mid_run_raises_closes_everything_and_keeps_the_written_parts(tmp_path, monkeypatch):
    calls = _fail_parquet_after(monkeypatch, parts=2)
    out = prepare_out_dir(tmp_path / "run")
    sim = Simulation(load_scenario(NOMINAL), out_dir=out)
    with pytest.raises(OSError) as info:
        sim.run(stop=StopFlag())
    assert info.value.errno == errno.ENOSPC and len(calls) == 3
    assert sorted(p.name for p in out.iterdir()) == ["steps", "telemetry.tlog"]      # no outcome.json at all
    assert sorted(p.name for p in (out / "steps").iterdir()) == ["part-00000.parquet", "part-00001.parquet"]
    assert len(pd.read_parquet(out / "steps")) == 2 * sim.log.part_rows
    assert sim.telemetry._closed and read_tlog(out / "telemetry.tlog")             # closed, and readable


def test_disk_full_writing_outcome_json_leaves_no_half_file(tmp_path, monkeypatch):
    import sim.loop

    real = os.replace

    def replace(src, dst):
        if Path(dst).name == "outcome.json":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(dst))
        return real(src, dst)

    monkeypatch.setattr(sim.loop.os, "replace", replace)
    out = prepare_out_dir(tmp_path / "run")
    with pytest.raises(OSError):
        Simulation(load_scenario(NOMINAL), out_dir=out).run(stop=StopFlag())
    assert not (out / "outcome.json").exists() and not (out / ".outcome.json.tmp").exists()
    assert len(pd.read_parquet(out / "steps")) > 0


def test_disk_full_through_the_cli_is_one_line_and_exit_2(tmp_path):
    out = tmp_path / "run"
    proc = _python(f"""
        import errno, os, sys
        import pyarrow.parquet as pq
        real, calls = pq.write_table, []
        def write_table(table, where, *a, **kw):   # the disk is full from the second part on
            calls.append(where)
            if len(calls) > 1:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(where))
            return real(table, where, *a, **kw)
        pq.write_table = write_table
        from sim.cli import main
        sys.exit(main(["run", {str(NOMINAL)!r}, "--out", {str(out)!r}]))
    """)
    _one_line_error(proc, "No space left on device", "free disk space or pass another --out")
    assert not (out / "outcome.json").exists()
    assert len(pd.read_parquet(out / "steps")) == 600


# --- missing or broken EGL -------------------------------------------------------------------------
CAMERA_RUN = ("run", str(ROOT / "scenarios" / "vision" / "nominal.toml"), "--set", "sim.max_time_s=1")


def test_unknown_opengl_platform_is_one_line_and_exit_2(tmp_path):
    env = {**os.environ, "PYOPENGL_PLATFORM": "no-such-platform"}
    proc = _autoland(*CAMERA_RUN, "--out", str(tmp_path / "run"), env=env)
    _one_line_error(proc, "OpenGL", "apt-get install libegl1")


def test_no_opengl_library_found_is_one_line_and_exit_2(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    proc = _python(f"""
        import ctypes.util, sys
        ctypes.util.find_library = lambda name: None      # neither libEGL nor libOSMesa is installed
        from sim.cli import main
        sys.exit(main({list(CAMERA_RUN) + ["--out", str(tmp_path / "run")]!r}))
    """, env=env)
    _one_line_error(proc, "no headless OpenGL library found", "apt-get install libegl1")


def test_broken_libegl_is_one_line_and_exit_2(tmp_path):
    """A libEGL.so.1 that is not a shared library (a truncated install) found first on the library path."""
    env = {**os.environ, "PYOPENGL_PLATFORM": "egl", **broken_library_path(tmp_path, "libEGL.so.1", "libEGL.so")}
    proc = _autoland(*CAMERA_RUN, "--out", str(tmp_path / "run"), env=env)
    _one_line_error(proc, "OpenGL")


# --- killed runs ---------------------------------------------------------------------------------
def _start_long_run(out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "sim.cli", "run", str(NOMINAL), "--out", str(out), *LONG], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_parts(proc, out: Path, n: int) -> None:
    deadline = time.time() + 120
    while len(list((out / "steps").glob("part-*.parquet")) if (out / "steps").exists() else []) < n:
        assert time.time() < deadline and proc.poll() is None, proc.stderr.read() if proc.poll() is not None else ""
        time.sleep(0.05)


def test_sigkill_leaves_a_readable_partial_log(tmp_path):
    out = tmp_path / "killed"
    proc = _start_long_run(out)
    try:
        _wait_for_parts(proc, out, 3)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (out / "outcome.json").exists()
    log = pd.read_parquet(out / "steps")           # only complete parts: the one in progress is a dot-file
    parts = sorted((out / "steps").glob("part-*.parquet"))
    assert len(log) == 600 * len(parts) and len(parts) >= 3
    assert log.tick.is_monotonic_increasing and log.t_s.iloc[0] == 0.0


def test_sigint_ends_the_run_as_aborted_with_a_readable_log(tmp_path):
    out = tmp_path / "interrupted"
    proc = _start_long_run(out)
    _wait_for_parts(proc, out, 1)
    os.kill(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 0, stderr
    assert stdout.startswith("outcome: aborted")
    s = json.loads((out / "outcome.json").read_text())
    assert s["outcome"] == "aborted" and s["aborted_by"] == "SIGINT"
    assert len(pd.read_parquet(out / "steps")) == s["log"]["rows"] > 0
    assert read_tlog(out / "telemetry.tlog")
