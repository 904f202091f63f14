"""The OSMesa fallback of sim/camera/gl.py: the same frame as EGL, and a one-line error when libOSMesa is broken.

Each platform gets a fresh interpreter: PyOpenGL fixes its platform at its first import.  Both
platforms are Mesa's llvmpipe, and with gl.py's repairs pyrender draws and reads back through
the same framebuffer code on both, so the frames are expected to be identical (measured: they
are, byte for byte, at 1 and at 4 samples per pixel, Mesa 22.3.6).
"""
from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import cv2
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = ROOT / "scenarios" / "nominal.toml"

needs_osmesa = pytest.mark.skipif(ctypes.util.find_library("OSMesa") is None,
                                  reason="libOSMesa is not installed (`apt-get install libosmesa6`, "
                                         "or run scripts/setup.sh as root)")


def _python(code: str, *, platform: str, env_extra: dict | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYOPENGL_PLATFORM": platform, **(env_extra or {})}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, env=env)


def _render_nominal_frame(tmp_path: Path, *, platform: str) -> np.ndarray:
    """The nominal scenario's approach frame 60 m before the threshold (what `autoland render` writes)."""
    out = tmp_path / f"{platform}.png"
    proc = _python(f"""
        from OpenGL import platform as gl_platform      # after the render: the platform PyOpenGL really used
        from sim.camera.approach import render_approach_frame
        from sim.scenario import load_scenario
        render_approach_frame(load_scenario({str(NOMINAL)!r}), distance_m=60.0, out_path={str(out)!r})
        print(type(gl_platform.PLATFORM).__name__)
    """, platform=platform)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip().splitlines()[-1] == {"egl": "EGLPlatform", "osmesa": "OSMesaPlatform"}[platform]
    image = cv2.imread(str(out), cv2.IMREAD_UNCHANGED)
    assert image is not None and image.shape == (480, 640, 3)
    return image


@needs_osmesa
def test_osmesa_renders_the_same_nominal_frame_as_egl(tmp_path):
    egl = _render_nominal_frame(tmp_path, platform="egl")
    osmesa = _render_nominal_frame(tmp_path, platform="osmesa")
    assert egl.std() > 5.0                                    # a real scene, not a cleared buffer
    diff = np.abs(egl.astype(np.int16) - osmesa.astype(np.int16))
    assert np.array_equal(egl, osmesa), (f"OSMesa and EGL frames differ: {int((diff.max(axis=2) > 0).sum())} "
                                         f"pixels, max {int(diff.max())} levels, mean {diff.mean():.3f}")


def test_broken_libosmesa_is_one_line_and_exit_2(tmp_path):
    """PYOPENGL_PLATFORM=osmesa with a libOSMesa that is not a shared library: the CLI's one-line error."""
    libdir = tmp_path / "lib"
    libdir.mkdir()
    for name in ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"):
        (libdir / name).write_bytes(b"\x7fELF truncated")
    proc = subprocess.run([sys.executable, "-m", "sim.cli", "render", str(NOMINAL), "--distance-m", "60",
                           "--out", str(tmp_path / "f.png")], cwd=ROOT, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYOPENGL_PLATFORM": "osmesa",
                               "LD_LIBRARY_PATH": f"{libdir}:{os.environ.get('LD_LIBRARY_PATH', '')}"})
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-3000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("autoland: error: "), proc.stderr[-3000:]
    assert "libOSMesa could not be loaded" in lines[0] and "apt-get install libosmesa6" in lines[0], lines[0]
    assert not (tmp_path / "f.png").exists()
