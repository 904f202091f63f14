"""The OSMesa fallback of sim/camera/gl.py: the same frame as EGL, chosen by itself where EGL cannot open a
context, and a one-line error when libOSMesa is broken or EGL fails with no OSMesa to fall back on.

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

from tests.gl_helpers import broken_library_path

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = ROOT / "scenarios" / "nominal.toml"

needs_osmesa = pytest.mark.skipif(ctypes.util.find_library("OSMesa") is None,
                                  reason="libOSMesa is not installed (`apt-get install libosmesa6`, "
                                         "or run scripts/setup.sh as root)")


# glvnd's libEGL (Debian's libegl1) with no vendor library to dispatch to: it loads, but has no device.
NO_EGL_VENDOR = {"__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent/no_vendor.json"}


def _python(code: str, *, platform: str | None, env_extra: dict | None = None) -> subprocess.CompletedProcess:
    """A fresh interpreter; ``platform=None`` leaves PYOPENGL_PLATFORM unset, for gl.py to choose."""
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    env.update({"PYOPENGL_PLATFORM": platform} if platform else {})
    env.update(env_extra or {})
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT, capture_output=True, text=True,
                          timeout=120, env=env)


def _render_nominal_frame(tmp_path: Path, *, platform: str | None, expect: str | None = None,
                          env_extra: dict | None = None) -> np.ndarray:
    """The nominal scenario's approach frame 60 m before the threshold (what `autoland render` writes), drawn on
    ``platform`` (None: the one gl.py chooses) by the platform ``expect`` (default: ``platform``)."""
    expect = expect or platform
    out = tmp_path / f"{platform}-{expect}.png"
    proc = _python(f"""
        from sim.camera.approach import render_approach_frame
        from sim.scenario import load_scenario
        render_approach_frame(load_scenario({str(NOMINAL)!r}), distance_m=60.0, out_path={str(out)!r})
        from OpenGL import platform as gl_platform      # after the render: the platform PyOpenGL really used
        print(type(gl_platform.PLATFORM).__name__)
    """, platform=platform, env_extra=env_extra)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert proc.stdout.strip().splitlines()[-1] == {"egl": "EGLPlatform", "osmesa": "OSMesaPlatform"}[expect]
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
    proc = subprocess.run([sys.executable, "-m", "sim.cli", "render", str(NOMINAL), "--distance-m", "60",
                           "--out", str(tmp_path / "f.png")], cwd=ROOT, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYOPENGL_PLATFORM": "osmesa",
                               **broken_library_path(tmp_path, "libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")})
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-3000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("autoland: error: "), proc.stderr[-3000:]
    assert "libOSMesa could not be loaded" in lines[0] and "apt-get install libosmesa6" in lines[0], lines[0]
    assert not (tmp_path / "f.png").exists()


@needs_osmesa
def test_egl_without_a_driver_falls_back_to_osmesa_by_itself(tmp_path):
    """PYOPENGL_PLATFORM unset and a libEGL that loads but has no device: gl.py's probe sees it and OSMesa draws
    the same frame that EGL draws where it works."""
    egl = _render_nominal_frame(tmp_path, platform=None, expect="egl")
    fallback = _render_nominal_frame(tmp_path, platform=None, expect="osmesa", env_extra=NO_EGL_VENDOR)
    assert egl.std() > 5.0
    assert np.array_equal(egl, fallback)


@needs_osmesa
def test_unloadable_libegl_falls_back_to_osmesa_by_itself(tmp_path):
    """A truncated libEGL.so.1 first on the library path (a broken install), PYOPENGL_PLATFORM unset."""
    frame = _render_nominal_frame(tmp_path, platform=None, expect="osmesa",
                                  env_extra=broken_library_path(tmp_path, "libEGL.so.1", "libEGL.so"))
    assert frame.std() > 5.0


def test_failing_egl_without_osmesa_is_one_line_and_exit_2(tmp_path):
    """EGL loads but opens no context, and no libOSMesa is installed: one line that says why and what to install."""
    proc = _python(f"""
        import ctypes.util, sys
        find = ctypes.util.find_library
        ctypes.util.find_library = lambda name: None if name == "OSMesa" else find(name)   # no libOSMesa
        from sim.cli import main
        sys.exit(main(["render", {str(NOMINAL)!r}, "--distance-m", "60", "--out", {str(tmp_path / "f.png")!r}]))
    """, platform=None, env_extra=NO_EGL_VENDOR)
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-3000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("autoland: error: "), proc.stderr[-3000:]
    assert "EGL cannot open an OpenGL context (eglQueryDevicesEXT found no EGL device)" in lines[0], lines[0]
    assert "apt-get install libegl1" in lines[0] and "libosmesa6" in lines[0], lines[0]
    assert not (tmp_path / "f.png").exists()
