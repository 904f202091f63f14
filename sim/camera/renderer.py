"""The onboard camera: one pyrender scene and one offscreen renderer per run.

The scene (sim/camera/scene.py) is uploaded once.  Per frame only two node
poses change: the camera, and the sky sphere, which follows the camera like a
skybox so that the horizon is the true horizon.  Rendering uses flat shading
(the diffuse sun and sky light is baked into the scene) with back-face culling
off, and reads back only the colour buffer: pyrender 0.1.45 has no
colour-only flag and always reads and linearises the depth buffer, which costs
more than the rasterisation itself on Mesa's software rasteriser, so
:func:`_install_color_only_readback` replaces that one read-back method on our
renderer instance (nothing in site-packages is edited).  Its per-frame draw
loop, which re-derives programs, uniform locations and GL state for every
primitive in Python, is replaced the same way by :func:`_flat_forward_pass`,
which issues the same draw with the state set once a frame; both keep the
image bit for bit pyrender's (tests/test_camera_scene.py compares them).

Anti-aliasing (``camera.antialiasing_samples`` and ``antialiasing_region``).
pyrender renders with 4x MSAA, and on Mesa's software rasteriser the 4 samples
and their resolve cost as much as the rest of the frame, while only the pixels
that an edge crosses (0.4 to 3 % of a 640x480 approach frame) come out
different from a 1-sample render.  With the region ``markers`` (the default)
the frame is drawn with 1 sample and then, inside the box around the drawn
marker discs in view (:meth:`CameraRenderer.marker_box_px`), drawn again with
4 samples under a scissor, and only that box is resolved: every pixel in the
box is exactly the full-frame 4x pixel, every other one the 1-sample pixel.
Where the box would cover more than half the frame, or a marker straddles the
camera plane, the whole frame is rendered with 4 samples.

Draw order is fixed here too.  pyrender 0.1.45 draws opaque meshes sorted by the
distance of their node's origin from the camera, and our static meshes all sit at
the origin, so the order falls back to the iteration order of the scene's Python
set of nodes: hashed by object address, it changed from process to process, and
where depths tie (the pavement, its paint and the markers are centimetres apart)
so did the image.  :func:`_install_draw_order` makes it the layer order of
``DRAW_ORDER``: upper surfaces first, so that a quantised depth tie keeps the
upper one (pyrender's depth test is GL_LESS), the sky last.
"""
from __future__ import annotations

import ctypes
import types
from typing import NamedTuple

import numpy as np

from sim.camera.conditions import FramePlan, ImagingPipeline
from sim.camera.gl import RenderError, import_pyrender, make_offscreen_renderer
from sim.camera.scene import DISC_SEGMENTS, SceneGeometry, build_scene_geometry
from sim.camera_params import CameraParams, ImagingParams
from sim.messages import AircraftState, CameraFrame, frozen_array
from vision.camera_model import PinholeCamera, gl_pose_from_cv


def _read_color_only(self, scene, flags):
    """Replacement for pyrender.Renderer._read_main_framebuffer: resolve the multisampled colour, read it, no depth.

    With multisampling off (``_main_fb_ms`` aliased to ``_main_fb``) there is nothing to resolve, with the
    marker box (``_msaa_box``, see :func:`_flat_forward_pass`) only the box, over the 1-sample frame.  The rows
    are read top row first (GL_MESA_pack_invert, where the driver has it), so the bottom-up OpenGL image
    needs no flipped copy, and as RGBA, the colour buffer's own layout, which Mesa copies as it is (its
    RGBA-to-RGB packing took twice as long as OpenCV's); the pixels are the same either way.
    """
    import cv2
    from OpenGL.GL import (GL_COLOR_BUFFER_BIT, GL_DRAW_FRAMEBUFFER, GL_LINEAR, GL_READ_FRAMEBUFFER, GL_RGBA,
                           GL_UNSIGNED_BYTE, glBindFramebuffer, glBlitFramebuffer, glReadPixels)
    width, height = self._main_fb_dims[0], self._main_fb_dims[1]
    box = getattr(self, "_msaa_box", FULL_FRAME)       # see _flat_forward_pass
    if self._main_fb_ms != self._main_fb and box is not None:
        x0, y0, x1, y1 = (0, 0, width, height) if box is FULL_FRAME else box
        glBindFramebuffer(GL_READ_FRAMEBUFFER, self._main_fb_ms)
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, self._main_fb)
        glBlitFramebuffer(x0, height - y1, x1, height - y0, x0, height - y1, x1, height - y0, GL_COLOR_BUFFER_BIT,
                          GL_LINEAR)
    glBindFramebuffer(GL_READ_FRAMEBUFFER, self._main_fb)
    rgba = np.empty((height, width, 4), dtype=np.uint8)
    inverted = _pack_invert(self, True)
    try:
        glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, rgba)
    finally:
        if inverted:
            _pack_invert(self, False)
    if not inverted:
        return np.ascontiguousarray(rgba[::-1, :, :3]), None
    return cv2.cvtColor(rgba, cv2.COLOR_RGBA2RGB), None


DEFERRED = "deferred read-back"   # _flat_forward_pass's colour when CameraRenderer.begin left the read to finish
FULL_FRAME = "full frame"    # _msaa_box: 4 samples everywhere (None: nowhere; else a pixel box x0, y0, x1, y1)
MSAA_BOX_MARGIN_PX = 2       # around the markers' projected outlines (a pixel they touch is in the box with 1 to spare)
MSAA_BOX_MAX_FRACTION = 0.5  # a larger box costs more than the whole frame at 4 samples: render that instead

GL_PACK_INVERT_MESA = 0x8758   # GL_MESA_pack_invert: glReadPixels returns the rows top to bottom


class _BegunFrame(NamedTuple):
    """A frame between :meth:`CameraRenderer.begin` and :meth:`CameraRenderer.finish`."""

    state: AircraftState
    R_cam_to_runway: np.ndarray
    p_cam_runway_m: np.ndarray
    plan: FramePlan             # its imaging conditions, prepared while the rasteriser draws
    image: object               # the (H, W, 3) uint8 image, or DEFERRED until the read-back


def _pack_invert(renderer, on: bool) -> bool:
    """Switch GL_MESA_pack_invert on or off; False (and nothing done) where the driver lacks the extension."""
    from OpenGL.GL import glPixelStorei
    supported = getattr(renderer, "_pack_invert_supported", None)
    if supported is None:
        from OpenGL.GL import GL_EXTENSIONS, GL_NUM_EXTENSIONS, glGetIntegerv, glGetStringi
        names = {glGetStringi(GL_EXTENSIONS, i) for i in range(int(glGetIntegerv(GL_NUM_EXTENSIONS)))}
        supported = renderer._pack_invert_supported = b"GL_MESA_pack_invert" in names
    if supported:
        glPixelStorei(GL_PACK_INVERT_MESA, 1 if on else 0)
    return supported


# Layers from the top down: occluders and false objects stand on the runway, markers lie on the paint, the
# paint on the pavement, the pavement on the terrain; the sky dome is drawn behind everything, last.
DRAW_ORDER = ("distractors", "occluders", "markers", "markings", "pavement", "terrain", "sky")


def _install_draw_order(offscreen, nodes_in_order: list) -> None:
    """Make this renderer draw ``nodes_in_order`` (visible or not) in that order, opaque before transparent.

    Replaces pyrender.Renderer._sorted_mesh_nodes on our instance; nodes added to the scene later and not in
    the list are drawn after them, by name, never in set order.
    """
    rank = {node: i for i, node in enumerate(nodes_in_order)}

    def _sorted_mesh_nodes(_self, scene):
        nodes = sorted(scene.mesh_nodes, key=lambda n: (rank.get(n, len(rank)), str(n.name), str(n.mesh.name)))
        return [n for n in nodes if not n.mesh.is_transparent] + [n for n in nodes if n.mesh.is_transparent]

    offscreen._renderer._sorted_mesh_nodes = types.MethodType(_sorted_mesh_nodes, offscreen._renderer)


def _install_color_only_readback(offscreen) -> bool:
    """Skip the depth read-back of this OffscreenRenderer (pyrender 0.1.45 internals); False if not possible."""
    inner = getattr(offscreen, "_renderer", None)
    if inner is None or not hasattr(inner, "_read_main_framebuffer") or not hasattr(inner, "_main_fb_ms"):
        return False
    inner._read_main_framebuffer = types.MethodType(_read_color_only, inner)
    return True


class _GlCalls:
    """The pointer-taking GL calls of :func:`_issue_draws`: glUniform*fv (a location and a float32 array) and
    glDrawElementsInstanced (from the bound element buffer).

    PyOpenGL's wrappers of pointer-taking calls convert and check every argument on every call (about 25 us
    each, 1.5 ms a frame at the 54 calls of a 640x480 frame with the marker box); here the same entry points,
    looked up once through the platform's GetProcAddress, are called through ctypes with the array's address.
    The GL calls and their values are the same; a GL error they raise is reported by :func:`_issue_draws` at
    the end of its pass.  Where the platform gives no address (None from :meth:`direct`), PyOpenGL's own
    functions make the same calls.
    """

    __slots__ = ("matrix4", "vector", "draw_elements_instanced", "direct_calls")

    def __init__(self, *, matrix4, vector: dict, draw_elements_instanced, direct_calls: bool):
        self.matrix4 = matrix4          # (location, (4, 4) float32 row-major) -> glUniformMatrix4fv, transposed
        self.vector = vector            # {n: (location, (n,) float32) -> glUniform{n}fv}
        self.draw_elements_instanced = draw_elements_instanced   # (mode, count, instances), GL_UNSIGNED_INT
        self.direct_calls = direct_calls

    @classmethod
    def pyopengl(cls) -> "_GlCalls":
        from OpenGL.GL import (GL_TRUE, GL_UNSIGNED_INT, glDrawElementsInstanced, glUniform1fv, glUniform3fv,
                               glUniform4fv, glUniformMatrix4fv)
        return cls(matrix4=lambda loc, value: glUniformMatrix4fv(loc, 1, GL_TRUE, value),
                   vector={n: (lambda f: lambda loc, value: f(loc, 1, value))(f)
                           for n, f in ((1, glUniform1fv), (3, glUniform3fv), (4, glUniform4fv))},
                   draw_elements_instanced=lambda mode, count, instances: glDrawElementsInstanced(
                       mode, count, GL_UNSIGNED_INT, None, instances),
                   direct_calls=False)

    @classmethod
    def direct(cls) -> "_GlCalls | None":
        from OpenGL import platform
        from OpenGL.GL import GL_TRUE, GL_UNSIGNED_INT
        try:
            lookup = platform.PLATFORM.getExtensionProcedure
            addresses = {name: lookup(name.encode()) for name in
                         ("glUniformMatrix4fv", "glUniform1fv", "glUniform3fv", "glUniform4fv",
                          "glDrawElementsInstanced")}
        except (AttributeError, NotImplementedError):
            return None
        if not all(addresses.values()):
            return None
        c_int, c_uint, c_ptr = ctypes.c_int, ctypes.c_uint, ctypes.c_void_p
        matrix = ctypes.CFUNCTYPE(None, c_int, c_int, ctypes.c_ubyte, c_ptr)(addresses["glUniformMatrix4fv"])
        vector_type = ctypes.CFUNCTYPE(None, c_int, c_int, c_ptr)
        vectors = {n: vector_type(addresses[f"glUniform{n}fv"]) for n in (1, 3, 4)}
        draw = ctypes.CFUNCTYPE(None, c_uint, c_int, c_uint, c_ptr, c_int)(addresses["glDrawElementsInstanced"])
        return cls(matrix4=lambda loc, value: matrix(loc, 1, GL_TRUE, value.ctypes.data),
                   vector={n: (lambda f: lambda loc, value: f(loc, 1, value.ctypes.data))(f)
                           for n, f in vectors.items()},
                   draw_elements_instanced=lambda mode, count, instances: draw(mode, count, GL_UNSIGNED_INT, None,
                                                                               instances),
                   direct_calls=True)


def _float32(array) -> np.ndarray:
    """``array`` as a C-contiguous float32 array: what PyOpenGL makes of a GLfloat argument."""
    return np.ascontiguousarray(array, dtype=np.float32)


class _Draw:
    """What drawing one primitive takes, looked up once: its program, uniform locations, material values."""

    __slots__ = ("primitive", "program", "program_id", "loc_V", "loc_P", "loc_cam_pos", "loc_M", "loc_texture",
                 "texture", "material", "material_key", "count", "instances")


def _plan_draw(renderer, primitive, flags):
    """The _Draw of ``primitive`` under ``flags``, or None where pyrender's own pass must draw it.

    Only what our scene holds is planned: opaque metallic-roughness materials, filled triangles, at most a
    base-colour texture.  pyrender compiles the program here if it has not yet (its own code).
    """
    import pyrender
    from OpenGL.GL import glGetUniformLocation
    from pyrender.constants import GLTF, ProgramFlags, TexFlags
    material = primitive.material
    if (not isinstance(material, pyrender.MetallicRoughnessMaterial) or material.alphaMode == "BLEND"
            or material.wireframe or primitive.mode == GLTF.POINTS or primitive.indices is None
            or material.tex_flags & ~TexFlags.BASE_COLOR or primitive._vaid is None):
        return None
    program = renderer._get_primitive_program(primitive, flags, ProgramFlags.USE_MATERIAL)
    pid = program._program_id
    d = _Draw()
    d.primitive, d.program, d.program_id = primitive, program, pid
    d.loc_V, d.loc_P, d.loc_cam_pos, d.loc_M = (glGetUniformLocation(pid, n) for n in ("V", "P", "cam_pos", "M"))
    d.texture = material.baseColorTexture if material.tex_flags & TexFlags.BASE_COLOR else None
    d.loc_texture = glGetUniformLocation(pid, "material.base_color_texture")
    if d.texture is not None and (d.loc_texture == -1 or d.texture._texid is None):
        return None
    # the material uniforms pyrender sets (its set_uniform skips those the compiler optimised away)
    d.material = []
    setters = renderer._gl_calls.vector
    for name, size, value in (("emissive_factor", 3, material.emissiveFactor),
                              ("base_color_factor", 4, material.baseColorFactor),
                              ("metallic_factor", 1, material.metallicFactor),
                              ("roughness_factor", 1, material.roughnessFactor)):
        loc = glGetUniformLocation(pid, "material." + name)
        if loc != -1:
            d.material.append((setters[size], loc, np.atleast_1d(np.asarray(value, dtype=np.float32)).copy()))
    d.material_key = b"".join(v.tobytes() for _, _, v in d.material)
    d.count = primitive.indices.size
    d.instances = 1 if primitive.poses is None else len(primitive.poses)
    return d


def _flat_forward_pass(self, scene, flags, seg_node_map=None):
    """Replacement for pyrender.Renderer._forward_pass on our renderer: the same GL draw, less Python.

    pyrender 0.1.45 re-derives, per primitive and frame, the shader program (a dict of defines), every
    uniform location, the material uniforms and a dozen pieces of GL state that are the same for all our
    primitives; at 6 draw calls that is about 1 ms of Python a frame, as much as the rasteriser spends on the
    sky and the markers.  Here the state is set once a frame, the program and uniform locations are looked
    up once per primitive (:func:`_plan_draw`), and each draw binds its program (when it changes), model
    matrix, vertex array and texture.  The GL state at every draw is the one pyrender's pass leaves (opaque
    blending GL_ONE/GL_ZERO, filled polygons, no face culling, multisampling on, its depth test), so the
    image is bit for bit pyrender's.  Anything else (other flags, a primitive we do not plan) goes to
    pyrender's own pass.
    """
    from OpenGL.GL import (GL_DRAW_FRAMEBUFFER, GL_SCISSOR_TEST, glBindFramebuffer, glDisable, glEnable, glFlush,
                           glScissor)
    if flags != self._flat_pass_flags or seg_node_map is not None:
        return _pyrender_full_frame_pass(self, scene, flags, seg_node_map)
    draws = []
    for node in self._sorted_mesh_nodes(scene):
        if not node.mesh.is_visible:
            continue
        pose = scene.get_pose(node)
        for primitive in node.mesh.primitives:
            d = self._flat_draws.get(primitive)
            if d is None or d.program._program_id != d.program_id:
                d = self._flat_draws[primitive] = _plan_draw(self, primitive, flags)
                if d is None:
                    del self._flat_draws[primitive]
                    return _pyrender_full_frame_pass(self, scene, flags, seg_node_map)
            draws.append((d, _float32(pose)))

    self._configure_forward_pass_viewport(flags)      # binds the multisampled framebuffer, viewport, depth test
    V, P = (_float32(m) for m in self._get_camera_matrices(scene))
    cam_pos = _float32(scene.get_pose(scene.main_camera_node)[:3, 3])
    box = getattr(self, "_msaa_box", FULL_FRAME)
    if box is FULL_FRAME or self._main_fb_ms == self._main_fb:
        _issue_draws(self, scene=scene, draws=draws, V=V, P=P, cam_pos=cam_pos)
    else:
        # The whole frame with 1 sample, then the box again with 4 (the scissor also limits the clear); the
        # read-back resolves the box over the 1-sample pixels.  Inside the box every pixel is that of a
        # full-frame 4x render: each pixel's samples see the same triangles either way.
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, self._main_fb)
        _issue_draws(self, scene=scene, draws=draws, V=V, P=P, cam_pos=cam_pos)
        if box is not None:
            x0, y0, x1, y1 = box
            glBindFramebuffer(GL_DRAW_FRAMEBUFFER, self._main_fb_ms)
            glEnable(GL_SCISSOR_TEST)
            glScissor(x0, self._main_fb_dims[1] - y1, x1 - x0, y1 - y0)
            try:
                _issue_draws(self, scene=scene, draws=draws, V=V, P=P, cam_pos=cam_pos)
            finally:
                glDisable(GL_SCISSOR_TEST)
    glFlush()
    if getattr(self, "_defer_read", False):
        return DEFERRED, None        # CameraRenderer.finish reads it back, once the caller has done other work
    return self._read_main_framebuffer(scene, flags)


def _pyrender_full_frame_pass(self, scene, flags, seg_node_map):
    """pyrender's own forward pass (4 samples over the whole frame, as it knows no marker box)."""
    box, self._msaa_box = getattr(self, "_msaa_box", FULL_FRAME), FULL_FRAME
    try:
        return self._pyrender_forward_pass(scene, flags, seg_node_map)
    finally:
        self._msaa_box = box


def _issue_draws(renderer, *, scene, draws, V, P, cam_pos) -> None:
    """Clear the bound framebuffer and issue ``draws`` (from :func:`_flat_forward_pass`) with pyrender's GL state.

    ``V``, ``P``, ``cam_pos`` and the draws' poses are float32 arrays, set through ``renderer._gl_calls``.
    """
    from OpenGL.GL import (GL_BLEND, GL_COLOR_BUFFER_BIT, GL_CULL_FACE, GL_DEPTH_BUFFER_BIT, GL_FILL,
                           GL_FRONT_AND_BACK, GL_MULTISAMPLE, GL_NO_ERROR, GL_ONE, GL_PROGRAM_POINT_SIZE,
                           GL_TEXTURE0, GL_ZERO, glActiveTexture, glBindTexture, glBindVertexArray, glBlendFunc,
                           glClear, glClearColor, glDisable, glEnable, glGetError, glPolygonMode, glUniform1i,
                           glUseProgram)
    gl = renderer._gl_calls
    set_matrix4, set_vector3 = gl.matrix4, gl.vector[3]
    glClearColor(*scene.bg_color)
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT)
    glEnable(GL_MULTISAMPLE)
    glEnable(GL_BLEND)
    glBlendFunc(GL_ONE, GL_ZERO)
    glPolygonMode(GL_FRONT_AND_BACK, GL_FILL)
    glDisable(GL_CULL_FACE)
    glDisable(GL_PROGRAM_POINT_SIZE)
    current = None
    material_set = {}     # program -> the material values its uniforms hold in this pass
    for d, pose in draws:
        if d.program_id != current:
            current = d.program_id
            glUseProgram(current)
            if current not in material_set:
                set_matrix4(d.loc_V, V)
                set_matrix4(d.loc_P, P)
                if d.loc_cam_pos != -1:
                    set_vector3(d.loc_cam_pos, cam_pos)
        set_matrix4(d.loc_M, pose)
        if material_set.get(current) != d.material_key:
            for setter, loc, value in d.material:
                setter(loc, value)
            material_set[current] = d.material_key
        glBindVertexArray(d.primitive._vaid)
        if d.texture is not None:
            glActiveTexture(GL_TEXTURE0)
            glBindTexture(d.texture.tex_type, d.texture._texid)
            glUniform1i(d.loc_texture, 0)
        gl.draw_elements_instanced(d.primitive.mode, d.count, d.instances)
    glBindVertexArray(0)
    if current is not None:
        glUseProgram(0)
    if gl.direct_calls:
        error = glGetError()
        if error != GL_NO_ERROR:
            raise RenderError(f"OpenGL error 0x{int(error):x} in the camera's draw pass (sim/camera/renderer.py)")


def _install_flat_forward_pass(offscreen, flags) -> bool:
    """Draw ``flags`` renders of this OffscreenRenderer with :func:`_flat_forward_pass`; False if not possible."""
    import pyrender
    inner = getattr(offscreen, "_renderer", None)
    needed = ("_forward_pass", "_configure_forward_pass_viewport", "_get_camera_matrices", "_get_primitive_program",
              "_sorted_mesh_nodes", "_read_main_framebuffer")
    if inner is None or not all(hasattr(inner, n) for n in needed):
        return False
    inner._pyrender_forward_pass = inner._forward_pass
    inner._flat_pass_flags = flags | pyrender.RenderFlags.OFFSCREEN   # OffscreenRenderer.render adds OFFSCREEN
    inner._flat_draws = {}
    inner._gl_calls = _GlCalls.direct() or _GlCalls.pyopengl()
    inner._msaa_box = FULL_FRAME
    inner._forward_pass = types.MethodType(_flat_forward_pass, inner)
    return True


def _disable_multisampling(offscreen) -> None:
    """Draw straight into pyrender's single-sample framebuffer (pyrender 0.1.45 hard-codes 4x MSAA).

    On Mesa's software rasteriser 4x MSAA roughly doubles the cost of a frame.  The framebuffers exist
    only after a first render, so the caller renders once before calling this; pyrender's own delete()
    frees both names, which are then the same one (deleting a name twice is harmless in OpenGL).
    """
    inner = offscreen._renderer
    inner._main_fb_ms = inner._main_fb


def _delete_offscreen(offscreen) -> None:
    """Delete an OffscreenRenderer without terminating the process-wide EGL display.

    pyrender's own delete() calls eglTerminate, which destroys every other live
    context on the same display (a second CameraRenderer in the process would
    then fail).  Destroy only this context; the display stays initialised until
    the process exits.
    """
    platform = getattr(offscreen, "_platform", None)
    if platform is None or not hasattr(platform, "_egl_context"):
        offscreen.delete()
        return
    from OpenGL.EGL import eglDestroyContext
    platform.make_current()
    offscreen._renderer.delete()
    if platform._egl_context is not None:
        eglDestroyContext(platform._egl_display, platform._egl_context)
        platform._egl_context = None
    # OffscreenRenderer.__del__ calls delete() again, which would terminate the display: leave it nothing to do.
    platform._egl_display = None
    offscreen._renderer = None
    offscreen._platform = None


def _marker_outlines(geometry: SceneGeometry):
    """(markers, points, 3) runway-frame vertices of each drawn marker disc, or None when no marker is drawn.

    The markers primitive (sim/camera/scene.py) merges the discs, DISC_SEGMENTS + 1 vertices each; a disc's
    image lies inside the hull of its vertices' images when they are all in front of the camera.
    """
    prims = [p for p in geometry.static if p.name == "markers"]
    if not prims:
        return None
    pos = np.asarray(prims[0].positions_runway_m, dtype=np.float64)
    per = DISC_SEGMENTS + 1
    return pos.reshape(-1, per, 3) if len(pos) % per == 0 else pos[None]


def _ground_sampler(pyrender):
    """The ground textures' sampler: minified bilinearly within the nearest mip level (LINEAR_MIPMAP_NEAREST)
    rather than pyrender's trilinear default (two levels blended).  The ground covers half the frame, and on
    the software rasteriser the second level's fetches cost 0.37 ms of a 4.2 ms 640x480 frame (paired, same
    frames); the pixels move by 0.14 levels of 255 on average (at most 8, at the seams between mip levels)."""
    from pyrender.constants import GLTF
    return pyrender.Sampler(magFilter=GLTF.LINEAR, minFilter=GLTF.LINEAR_MIPMAP_NEAREST)


def _to_pyrender_mesh(pyrender, prim, textures: dict, texture_cache: dict):
    if prim.texture is not None:
        if prim.texture not in texture_cache:
            texture_cache[prim.texture] = pyrender.Texture(source=textures[prim.texture], source_channels="RGB",
                                                           sampler=_ground_sampler(pyrender))
        material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[1.0, 1.0, 1.0, 1.0],
                                                      baseColorTexture=texture_cache[prim.texture],
                                                      metallicFactor=0.0, roughnessFactor=1.0)
        p = pyrender.Primitive(positions=prim.positions_runway_m.astype(np.float32), indices=prim.indices,
                               texcoord_0=prim.uv.astype(np.float32), material=material)
    else:
        material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[1.0, 1.0, 1.0, 1.0], metallicFactor=0.0,
                                                      roughnessFactor=1.0)
        colors = np.column_stack([prim.colors_srgb, np.ones(len(prim.colors_srgb))]).astype(np.float32)
        p = pyrender.Primitive(positions=prim.positions_runway_m.astype(np.float32), indices=prim.indices,
                               color_0=colors, material=material)
    return pyrender.Mesh(primitives=[p], name=prim.name)


class CameraRenderer:
    """Renders the onboard camera's view of the runway and applies the imaging conditions.

    Takes the scenario's camera, imaging and runway parameters and the run's
    Generator (used for the procedural textures, the lens ghosts and the
    noise).  ``render(state)`` returns a :class:`CameraFrame`;
    ``render_view(...)`` the plain rendered image of a camera pose.
    Close it (or use it as a context manager) to free the OpenGL context.
    """

    def __init__(self, *, camera: CameraParams, imaging: ImagingParams, runway, rng: np.random.Generator,
                 faults=None):
        self.params = camera
        self.imaging = imaging
        self.camera = PinholeCamera.from_params(camera)
        self.runway = runway
        self.faults = faults
        # The scene's textures are the world's, seeded by imaging.scene.texture_seed; the run's generator
        # only drives what changes from run to run (lens ghosts, sensor noise).
        self.geometry: SceneGeometry = build_scene_geometry(
            runway=runway, imaging=imaging, camera=camera, rng=np.random.default_rng(imaging.scene.texture_seed),
            faults=faults)
        self.rebind(rng)
        pyrender = import_pyrender()
        self._flags = pyrender.RenderFlags.FLAT | pyrender.RenderFlags.SKIP_CULL_FACES
        self._scene = pyrender.Scene(bg_color=[*imaging.scene.haze_rgb, 1.0], ambient_light=[0.0, 0.0, 0.0])
        cache: dict = {}
        self._meshes: dict[str, list] = {}
        nodes: dict[str, list] = {}
        for prim in self.geometry.static:
            mesh = _to_pyrender_mesh(pyrender, prim, self.geometry.textures, cache)
            layer = ("occluders" if prim.name.startswith("occluder_")
                     else "distractors" if prim.name.startswith("distractor_") else prim.name)
            self._meshes.setdefault(layer, []).append(mesh)
            nodes.setdefault(layer, []).append(self._scene.add(mesh))
        sky = pyrender.Mesh(primitives=[_to_pyrender_mesh(pyrender, p, {}, cache).primitives[0]
                                        for p in self.geometry.sky], name="sky")
        self._sky_node = self._scene.add(sky, pose=np.eye(4))
        self._meshes["sky"] = [sky]
        nodes["sky"] = [self._sky_node]
        unranked = [layer for layer in nodes if layer not in DRAW_ORDER]
        if unranked:
            raise RenderError(f"scene layers {unranked} have no place in DRAW_ORDER (sim/camera/renderer.py); "
                              f"add them there")
        draw_order = [n for layer in DRAW_ORDER for n in nodes.get(layer, [])]
        K = self.camera.K
        cam = pyrender.IntrinsicsCamera(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2], znear=camera.near_m,
                                        zfar=camera.far_m)
        self._cam_node = self._scene.add(cam, pose=np.eye(4))
        self._renderer = make_offscreen_renderer(width_px=camera.width, height_px=camera.height)
        self.color_only_readback = _install_color_only_readback(self._renderer)
        _install_draw_order(self._renderer, draw_order)
        self.flat_forward_pass = _install_flat_forward_pass(self._renderer, self._flags)
        if camera.antialiasing_samples == 1 and self.color_only_readback:
            self._renderer.render(self._scene, flags=self._flags)   # creates the framebuffers
            _disable_multisampling(self._renderer)
        # Where the 4 samples apply: "none", "full" or "markers" (camera.antialiasing_region; the marker box
        # needs our own pass and read-back, without them pyrender renders the whole frame with 4).
        self.msaa_region = "full"
        self._marker_outlines = None
        if camera.antialiasing_samples == 1 and self.color_only_readback:
            self.msaa_region = "none"
        elif camera.antialiasing_region == "markers" and self.flat_forward_pass and self.color_only_readback:
            self.msaa_region = "markers"
            self._marker_outlines = _marker_outlines(self.geometry)

    def rebind(self, rng: np.random.Generator) -> None:
        """Start a new run on this renderer: the imaging conditions draw from ``rng`` from now on (a frame begun
        and never finished by the last run is dropped)."""
        self._pending = None
        self.pipeline = ImagingPipeline(imaging=self.imaging, camera=self.camera,
                                        sun_dir_runway=self.geometry.sun_dir_runway, rng=rng)

    def serves(self, scenario) -> bool:
        """True when this renderer draws exactly ``scenario``'s camera, imaging, runway and scene faults."""
        return ((scenario.camera, scenario.imaging, scenario.runway, scenario.faults)
                == (self.params, self.imaging, self.runway, self.faults))

    @classmethod
    def from_scenario(cls, scenario, *, rng: np.random.Generator) -> "CameraRenderer":
        return cls(camera=scenario.camera, imaging=scenario.imaging, runway=scenario.runway, rng=rng,
                   faults=scenario.faults)

    @property
    def layers(self) -> tuple[str, ...]:
        """Names of the scene's layers: terrain, pavement, markings, markers, occluders and distractors (the
        false objects of sim/camera/fault_objects.py; each if any), sky."""
        return tuple(self._meshes)

    def set_layer_visible(self, layer: str, visible: bool) -> None:
        """Show or hide one layer (e.g. render without the markers to get the background for ground truth)."""
        if layer not in self._meshes:
            raise KeyError(f"no scene layer {layer!r}; layers are {', '.join(self._meshes)}")
        for mesh in self._meshes[layer]:
            mesh.is_visible = visible

    def render_view(self, *, R_cam_to_runway: np.ndarray, p_cam_runway_m: np.ndarray) -> np.ndarray:
        """The rendered (H, W, 3) uint8 RGB image of a camera pose, without imaging conditions."""
        return self._draw(R_cam_to_runway=R_cam_to_runway, p_cam_runway_m=p_cam_runway_m, defer=False)

    def _draw(self, *, R_cam_to_runway: np.ndarray, p_cam_runway_m: np.ndarray, defer: bool):
        """Draw a camera pose: the image, or DEFERRED when ``defer`` and our own pass drew it (the read-back
        then waits for :meth:`_read_back`)."""
        if self._renderer is None:
            raise RenderError("this CameraRenderer has been closed; create a new one to render")
        self._scene.set_pose(self._cam_node, gl_pose_from_cv(np.asarray(R_cam_to_runway), np.asarray(p_cam_runway_m)))
        sky_pose = np.eye(4)
        sky_pose[:3, 3] = p_cam_runway_m
        self._scene.set_pose(self._sky_node, sky_pose)
        inner = self._renderer._renderer
        if self.msaa_region == "markers":
            inner._msaa_box = self.marker_box_px(R_cam_to_runway=R_cam_to_runway, p_cam_runway_m=p_cam_runway_m)
        inner._defer_read = defer and self.flat_forward_pass and self.color_only_readback
        try:
            color, _depth = self._renderer.render(self._scene, flags=self._flags)
        finally:
            inner._defer_read = False
        return color

    def _read_back(self) -> np.ndarray:
        """The image of the last deferred draw (waits for the rasteriser to finish it)."""
        platform = self._renderer._platform
        platform.make_current()
        try:
            color, _depth = self._renderer._renderer._read_main_framebuffer(self._scene, self._flags)
        finally:
            platform.make_uncurrent()
        return color

    def marker_box_px(self, *, R_cam_to_runway: np.ndarray, p_cam_runway_m: np.ndarray):
        """The pixels rendered with 4 samples under ``camera.antialiasing_region = "markers"`` for this pose.

        The box ``(x0, y0, x1, y1)`` (pixel columns x0..x1-1, rows y0..y1-1 from the top left) around the
        drawn marker discs in view, visible or hidden, with MSAA_BOX_MARGIN_PX to spare; None when no marker is
        in view (1 sample everywhere); FULL_FRAME when a marker straddles the camera plane (its outline does not
        bound its image) or the box would exceed MSAA_BOX_MAX_FRACTION of the frame (4 samples everywhere).
        """
        pts = self._marker_outlines
        if pts is None:
            return None
        pc = (pts - np.asarray(p_cam_runway_m)) @ np.asarray(R_cam_to_runway)     # camera axes, z forward
        front = pc[..., 2] > 1e-3
        if (front.any(axis=1) & ~front.all(axis=1)).any():
            return FULL_FRAME
        pc = pc[front.all(axis=1)]
        if not len(pc):
            return None
        K = self.camera.K
        u = K[0, 0] * pc[..., 0] / pc[..., 2] + K[0, 2]
        v = K[1, 1] * pc[..., 1] / pc[..., 2] + K[1, 2]
        w, h = self.params.width, self.params.height
        x0 = int(np.clip(np.floor(u.min()) - MSAA_BOX_MARGIN_PX, 0, w))
        x1 = int(np.clip(np.ceil(u.max()) + MSAA_BOX_MARGIN_PX, 0, w))
        y0 = int(np.clip(np.floor(v.min()) - MSAA_BOX_MARGIN_PX, 0, h))
        y1 = int(np.clip(np.ceil(v.max()) + MSAA_BOX_MARGIN_PX, 0, h))
        if x1 <= x0 or y1 <= y0:
            return None
        if (x1 - x0) * (y1 - y0) > MSAA_BOX_MAX_FRACTION * w * h:
            return FULL_FRAME
        return x0, y0, x1, y1

    def render(self, state: AircraftState, *, conditions: tuple[str, ...] | None = None) -> CameraFrame:
        """The camera frame seen from the aircraft's true pose, under the scheduled imaging conditions.

        ``conditions`` overrides the scenario's conditions and schedule (e.g. ``()`` for a clean render).
        """
        self.begin(state, conditions=conditions)
        return self.finish()

    def begin(self, state: AircraftState, *, conditions: tuple[str, ...] | None = None) -> None:
        """Start the frame of ``state``: submit its draws and return; :meth:`finish` completes it.

        Mesa's software rasteriser works on its own threads once the draws are flushed, so the caller's work
        between the two (vision on the previous frame, in the loop) overlaps the rasterisation: on 2 cores
        about 4 ms of a 640x480 frame.  The frame is the same as :meth:`render`'s.
        """
        if self._pending is not None:
            raise RenderError("CameraRenderer.begin: the previous frame was not finished; call finish() first")
        R_cam, p_cam = self.camera.pose_in_runway(R_body_to_runway=np.asarray(state.R_body_to_runway),
                                                  p_body_runway_m=np.asarray(state.p_runway_m))
        if conditions is None:
            conditions = self.pipeline.conditions_at(p_cam_runway_m=p_cam, t_s=state.t_s)
        image = self._draw(R_cam_to_runway=R_cam, p_cam_runway_m=p_cam, defer=True)
        # the conditions' pose-dependent work (overlays, blur fields, noise words) while Mesa's threads draw
        plan = self.pipeline.prepare(conditions=conditions, R_cam_to_runway=R_cam, p_cam_runway_m=p_cam, state=state)
        self._pending = _BegunFrame(state=state, R_cam_to_runway=R_cam, p_cam_runway_m=p_cam, plan=plan, image=image)

    def finish(self) -> CameraFrame:
        """The frame started by :meth:`begin`: read back, under its imaging conditions."""
        if self._pending is None:
            raise RenderError("CameraRenderer.finish: no frame was begun; call begin(state) first")
        begun, self._pending = self._pending, None
        state, R_cam, p_cam = begun.state, begun.R_cam_to_runway, begun.p_cam_runway_m
        image = self._read_back() if begun.image is DEFERRED else begun.image
        image = self.pipeline.execute(image, begun.plan)
        image.flags.writeable = False
        return CameraFrame(tick=state.tick, t_s=state.t_s, image_rgb=image, p_cam_runway_m=frozen_array(p_cam, (3,)),
                           R_cam_to_runway=frozen_array(R_cam, (3, 3)))

    def close(self) -> None:
        """Free this renderer's OpenGL resources and context."""
        self._pending = None
        if self._renderer is not None:
            _delete_offscreen(self._renderer)
            self._renderer = None

    def __enter__(self) -> "CameraRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
