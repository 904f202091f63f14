"""Choosing the headless OpenGL platform and importing pyrender.

pyrender (through PyOpenGL) picks its OpenGL platform when it is first
imported, from the ``PYOPENGL_PLATFORM`` environment variable.  This module is
the only place that sets it: EGL if Mesa's libEGL is installed, else OSMesa,
else it raises :class:`RenderError` naming the Debian packages to install.
Nothing happens at import time; :func:`import_pyrender` does the work once per
call (Python caches the imported module).

OSMesa with the pinned pyrender 0.1.45 and the PyOpenGL 3.1.0 it requires
needs three repairs, all made here on our side (nothing in site-packages is
edited; a newer PyOpenGL would conflict with pyrender's ``PyOpenGL==3.1.0``):

* pyrender's OSMesa platform creates its context with
  ``OSMesaCreateContextAttribs`` (an OpenGL 3.3 core profile), which PyOpenGL
  binds only from 3.1.5 on.  :func:`_complete_pyopengl_osmesa` adds that one
  binding and its constants (values from Mesa's ``GL/osmesa.h``) to
  ``OpenGL.osmesa``.
* PyOpenGL keys per-context caches by the current context, and 3.1.0's
  OSMesa context handle is an unhashable ctypes pointer:
  :func:`_make_osmesa_context_hashable` hashes and compares it by address.
* pyrender assumes OSMesa has no framebuffer objects, and then renders into
  the OSMesa buffer without multisampling and reads back colour *and* depth
  every frame.  Mesa's OSMesa (gallium llvmpipe, Mesa >= 11.2, the versions
  that have ``OSMesaCreateContextAttribs``) has them, so
  :func:`make_offscreen_renderer` lets pyrender use its offscreen
  framebuffers there too: the same drawing and read-back code as on EGL, and
  (measured with Mesa 22.3.6) the same pixels.
"""
from __future__ import annotations

import ctypes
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


# From Mesa's GL/osmesa.h (Mesa >= 11.2); PyOpenGL 3.1.0 lacks them.
_OSMESA_ATTRIB_CONSTANTS = {
    "OSMESA_DEPTH_BITS": 0x30, "OSMESA_STENCIL_BITS": 0x31, "OSMESA_ACCUM_BITS": 0x32,
    "OSMESA_PROFILE": 0x33, "OSMESA_CORE_PROFILE": 0x34, "OSMESA_COMPAT_PROFILE": 0x35,
    "OSMESA_CONTEXT_MAJOR_VERSION": 0x36, "OSMESA_CONTEXT_MINOR_VERSION": 0x37,
}


def _make_osmesa_context_hashable(context_cls) -> None:
    """Let PyOpenGL 3.1.0's OSMesaContext handles be dictionary keys: hashed and compared by address.

    ``OpenGL.contextdata`` (the extension cache) and pyrender's shader cache key their entries by the current
    context; EGL's is an integer, OSMesa's a ctypes pointer, which ctypes makes unhashable.  A new pointer
    object comes back on every call, so equality must be by address too, else no cached entry is ever found.
    """
    try:
        hash(ctypes.cast(None, context_cls))
        return                       # a PyOpenGL that already made them hashable
    except TypeError:
        pass

    def address(handle) -> int | None:
        return ctypes.cast(handle, ctypes.c_void_p).value

    def __hash__(self) -> int:
        return hash((context_cls, address(self)))

    def __eq__(self, other):
        if not isinstance(other, context_cls):
            return NotImplemented
        return address(self) == address(other)

    context_cls.__hash__ = __hash__
    context_cls.__eq__ = __eq__


def _complete_pyopengl_osmesa() -> None:
    """Give PyOpenGL 3.1.0's ``OpenGL.osmesa`` the ``OSMesaCreateContextAttribs`` that pyrender 0.1.45 imports.

    Does nothing where PyOpenGL already has it (3.1.5 and later).  Needs ``PYOPENGL_PLATFORM=osmesa``.
    """
    try:
        import OpenGL.osmesa as osmesa
        from OpenGL import arrays
        from OpenGL import platform as gl_platform
        from OpenGL.constant import Constant
        from OpenGL.raw.osmesa._types import OSMesaContext
    except (ImportError, AttributeError) as exc:
        raise RenderError(f"the OSMesa OpenGL platform was chosen but libOSMesa could not be loaded "
                          f"({type(exc).__name__}: {exc}); install it: `apt-get install libosmesa6`, or use EGL: "
                          f"`apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri` and leave PYOPENGL_PLATFORM "
                          f"unset") from None
    _make_osmesa_context_hashable(OSMesaContext)
    if hasattr(osmesa, "OSMesaCreateContextAttribs"):
        return
    if not hasattr(gl_platform.PLATFORM.OSMesa, "OSMesaCreateContextAttribs"):
        raise RenderError("this libOSMesa has no OSMesaCreateContextAttribs (it is older than Mesa 11.2), which "
                          "pyrender needs for an OpenGL 3.3 core context; install a newer libosmesa6, or use EGL: "
                          "`apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri` and unset PYOPENGL_PLATFORM")

    @gl_platform.types(OSMesaContext, arrays.GLintArray, OSMesaContext)
    def OSMesaCreateContextAttribs(attribList, sharelist):  # noqa: N802 (the C name)
        pass

    osmesa.OSMesaCreateContextAttribs = gl_platform.createFunction(
        OSMesaCreateContextAttribs, gl_platform.PLATFORM.OSMesa, None, error_checker=None)
    for name, value in _OSMESA_ATTRIB_CONSTANTS.items():
        setattr(osmesa, name, Constant(name, value))


def import_pyrender():
    """Import and return the ``pyrender`` module on a headless platform."""
    platform = select_platform()
    if platform == "osmesa":
        _complete_pyopengl_osmesa()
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
        offscreen = pyrender.OffscreenRenderer(viewport_width=width_px, viewport_height=height_px)
    except Exception as exc:  # PyOpenGL raises many unrelated types here (ImportError, GLError, AttributeError)
        raise RenderError(f"could not open a {width_px}x{height_px} offscreen OpenGL context on the {platform!r} "
                          f"platform ({type(exc).__name__}: {exc}); {INSTALL_HINT}") from None
    if platform == "osmesa" and not offscreen._platform.supports_framebuffers():
        # pyrender 0.1.45 asks its platform on every render; see the module docstring.
        offscreen._platform.supports_framebuffers = lambda: True
    return offscreen
