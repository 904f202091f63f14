"""Choosing the headless OpenGL platform and importing pyrender.

pyrender (through PyOpenGL) picks its OpenGL platform when it is first
imported, from the ``PYOPENGL_PLATFORM`` environment variable.  This module is
the only place that sets it: EGL if libEGL is installed and opens pyrender's
context (probed first, :func:`egl_failure`), else OSMesa, else it raises
:class:`RenderError` naming the Debian packages to install.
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
    """The PyOpenGL platform to use, setting ``PYOPENGL_PLATFORM`` if the user has not.

    EGL where libEGL is installed and opens the context pyrender asks for (:func:`egl_failure`), else OSMesa
    where libOSMesa is installed, else a :class:`RenderError` saying why EGL failed and what to install.  A
    platform the user set is taken as it is (its failures are reported when the context is made).  The choice
    is written to the environment, so child processes (sweep workers) inherit it without probing again.
    """
    chosen = os.environ.get("PYOPENGL_PLATFORM")
    if chosen:
        return chosen
    libegl = ctypes.util.find_library("EGL")
    egl_problem = egl_failure(libegl) if libegl else None
    if libegl and egl_problem is None:
        chosen = "egl"
    elif ctypes.util.find_library("OSMesa"):
        chosen = "osmesa"
    elif not libegl:
        raise RenderError(f"no headless OpenGL library found (neither libEGL nor libOSMesa); {INSTALL_HINT}")
    else:
        raise RenderError(f"EGL cannot open an OpenGL context ({egl_problem}) and libOSMesa, the fallback, is not "
                          f"installed; {INSTALL_HINT}")
    os.environ["PYOPENGL_PLATFORM"] = chosen
    return chosen


# EGL 1.5 and EGL_EXT_platform_device values (Khronos eglext.h; the same as PyOpenGL's OpenGL.raw.EGL).
_EGL = {"NONE": 0x3038, "SURFACE_TYPE": 0x3033, "PBUFFER_BIT": 0x0001, "BLUE_SIZE": 0x3022, "GREEN_SIZE": 0x3023,
        "RED_SIZE": 0x3024, "DEPTH_SIZE": 0x3025, "COLOR_BUFFER_TYPE": 0x303F, "RGB_BUFFER": 0x308E,
        "RENDERABLE_TYPE": 0x3040, "OPENGL_BIT": 0x0008, "CONFORMANT": 0x3042, "OPENGL_API": 0x30A2,
        "CONTEXT_MAJOR_VERSION": 0x3098, "CONTEXT_MINOR_VERSION": 0x30FB, "CONTEXT_OPENGL_PROFILE_MASK": 0x30FD,
        "CONTEXT_OPENGL_CORE_PROFILE_BIT": 0x0001, "PLATFORM_DEVICE_EXT": 0x313F}


def egl_failure(library: str = "libEGL.so.1") -> str | None:
    """Why EGL (``library``, a name ctypes loads) cannot give pyrender its context, or None where it can.

    Makes, with ctypes and before PyOpenGL is imported (PyOpenGL fixes its platform at its first import), what
    pyrender 0.1.45's ``EGLPlatform.init_context`` makes: the first device's display (``eglQueryDevicesEXT``,
    ``eglGetPlatformDisplayEXT``; the default display without the extension), ``eglInitialize``, a pbuffer
    configuration with 8-bit colour and a 24-bit depth buffer, the OpenGL API and a 4.1 core context, which it
    then destroys.  A libEGL that loads but has no working driver (no Mesa EGL vendor, a broken DRI install)
    fails here instead of inside pyrender, so that OSMesa can be used instead.
    """
    try:
        lib = ctypes.CDLL(library)
    except OSError as exc:
        return f"libEGL could not be loaded: {exc}"
    vp, i32 = ctypes.c_void_p, ctypes.c_int32
    proc = lib.eglGetProcAddress
    proc.restype, proc.argtypes = vp, [ctypes.c_char_p]
    lib.eglGetDisplay.restype, lib.eglGetDisplay.argtypes = vp, [vp]
    lib.eglInitialize.restype, lib.eglInitialize.argtypes = ctypes.c_uint, [vp, ctypes.POINTER(i32),
                                                                            ctypes.POINTER(i32)]
    lib.eglChooseConfig.restype = ctypes.c_uint
    lib.eglChooseConfig.argtypes = [vp, ctypes.POINTER(i32), ctypes.POINTER(vp), i32, ctypes.POINTER(i32)]
    lib.eglBindAPI.restype, lib.eglBindAPI.argtypes = ctypes.c_uint, [ctypes.c_uint]
    lib.eglCreateContext.restype, lib.eglCreateContext.argtypes = vp, [vp, vp, vp, ctypes.POINTER(i32)]
    lib.eglDestroyContext.restype, lib.eglDestroyContext.argtypes = ctypes.c_uint, [vp, vp]
    query = proc(b"eglQueryDevicesEXT")
    platform_display = proc(b"eglGetPlatformDisplayEXT")
    if query and platform_display:
        query_devices = ctypes.CFUNCTYPE(ctypes.c_uint, i32, ctypes.POINTER(vp), ctypes.POINTER(i32))(query)
        n = i32(0)
        if not query_devices(0, None, ctypes.byref(n)) or n.value < 1:
            return "eglQueryDevicesEXT found no EGL device"
        devices = (vp * n.value)()
        if not query_devices(n.value, devices, ctypes.byref(n)) or n.value < 1:
            return "eglQueryDevicesEXT found no EGL device"
        display = ctypes.CFUNCTYPE(vp, ctypes.c_uint, vp, ctypes.POINTER(i32))(platform_display)(
            _EGL["PLATFORM_DEVICE_EXT"], devices[0], None)
    else:
        display = lib.eglGetDisplay(None)
    if not display:
        return "no EGL display"
    major, minor = i32(0), i32(0)
    if not lib.eglInitialize(display, ctypes.byref(major), ctypes.byref(minor)):
        return "eglInitialize failed"
    e = _EGL
    config_attributes = (i32 * 17)(e["SURFACE_TYPE"], e["PBUFFER_BIT"], e["BLUE_SIZE"], 8, e["RED_SIZE"], 8,
                                   e["GREEN_SIZE"], 8, e["DEPTH_SIZE"], 24, e["COLOR_BUFFER_TYPE"], e["RGB_BUFFER"],
                                   e["RENDERABLE_TYPE"], e["OPENGL_BIT"], e["CONFORMANT"], e["OPENGL_BIT"], e["NONE"])
    config, n_configs = vp(), i32(0)
    if not lib.eglChooseConfig(display, config_attributes, ctypes.byref(config), 1, ctypes.byref(n_configs)) \
            or n_configs.value < 1:
        return "no EGL configuration with a pbuffer, 8-bit RGB and a 24-bit depth buffer for OpenGL"
    if not lib.eglBindAPI(e["OPENGL_API"]):
        return "eglBindAPI(EGL_OPENGL_API) failed"
    context_attributes = (i32 * 7)(e["CONTEXT_MAJOR_VERSION"], 4, e["CONTEXT_MINOR_VERSION"], 1,
                                   e["CONTEXT_OPENGL_PROFILE_MASK"], e["CONTEXT_OPENGL_CORE_PROFILE_BIT"], e["NONE"])
    context = lib.eglCreateContext(display, config, None, context_attributes)
    if not context:
        return "eglCreateContext could not make an OpenGL 4.1 core context"
    lib.eglDestroyContext(display, context)
    return None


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
