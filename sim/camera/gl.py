"""Choosing the headless OpenGL platform and importing pyrender.

pyrender (through PyOpenGL) picks its OpenGL platform when it is first
imported, from the ``PYOPENGL_PLATFORM`` environment variable.  This module is
the only place that sets it: EGL if Mesa's libEGL is installed, else OSMesa,
else it raises :class:`RenderError` naming the Debian packages to install.
Nothing happens at import time; :func:`import_pyrender` does the work once per
call (Python caches the imported module).
"""
from __future__ import annotations

import ctypes.util
import importlib
import os

import numpy as np

INSTALL_HINT = ("install Mesa's headless OpenGL: `apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri` (EGL), "
                "or `apt-get install libosmesa6` and set PYOPENGL_PLATFORM=osmesa")


class RenderError(RuntimeError):
    """The camera view cannot be rendered; the message says what to install or change."""


def select_platform() -> str:
    """The PyOpenGL platform to use, setting ``PYOPENGL_PLATFORM`` if the user has not."""
    chosen = os.environ.get("PYOPENGL_PLATFORM")
    if chosen:
        return chosen
    if ctypes.util.find_library("EGL"):
        chosen = "egl"
    elif ctypes.util.find_library("OSMesa"):
        chosen = "osmesa"
    else:
        raise RenderError(f"no headless OpenGL library found (neither libEGL nor libOSMesa); {INSTALL_HINT}")
    os.environ["PYOPENGL_PLATFORM"] = chosen
    return chosen


def import_pyrender():
    """Import and return the ``pyrender`` module on a headless platform."""
    platform = select_platform()
    # pyrender 0.1.45 still uses ``np.infty`` (Mesh.bounds, Scene.scale), which numpy 2 removed.
    # Restore the alias (identical to np.inf) instead of editing site-packages.
    if not hasattr(np, "infty"):
        np.infty = np.inf
    try:
        return importlib.import_module("pyrender")
    except ImportError as exc:
        raise RenderError(f"pyrender could not be imported on the {platform!r} OpenGL platform ({exc}); "
                          f"{INSTALL_HINT}") from None


def make_offscreen_renderer(*, width_px: int, height_px: int):
    """A pyrender OffscreenRenderer, or a RenderError that says what to install."""
    pyrender = import_pyrender()
    platform = os.environ.get("PYOPENGL_PLATFORM", "")
    try:
        return pyrender.OffscreenRenderer(viewport_width=width_px, viewport_height=height_px)
    except Exception as exc:  # PyOpenGL raises many unrelated types here (ImportError, GLError, AttributeError)
        raise RenderError(f"could not open a {width_px}x{height_px} offscreen OpenGL context on the {platform!r} "
                          f"platform ({type(exc).__name__}: {exc}); {INSTALL_HINT}") from None
