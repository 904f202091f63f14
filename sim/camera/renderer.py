"""The onboard camera: one pyrender scene and one offscreen renderer per run.

The scene (sim/camera/scene.py) is uploaded once.  Per frame only two node
poses change: the camera, and the sky sphere, which follows the camera like a
skybox so that the horizon is the true horizon.  Rendering uses flat shading
(the diffuse sun and sky light is baked into the scene) with back-face culling
off, and reads back only the colour buffer: pyrender 0.1.45 has no
colour-only flag and always reads and linearises the depth buffer, which costs
more than the rasterisation itself on Mesa's software rasteriser, so
:func:`_install_color_only_readback` replaces that one read-back method on our
renderer instance (nothing in site-packages is edited).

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

import types

import numpy as np

from sim.camera.conditions import ImagingPipeline
from sim.camera.gl import RenderError, import_pyrender, make_offscreen_renderer
from sim.camera.scene import SceneGeometry, build_scene_geometry
from sim.camera_params import CameraParams, ImagingParams
from sim.messages import AircraftState, CameraFrame, frozen_array
from vision.camera_model import PinholeCamera, gl_pose_from_cv


def _read_color_only(self, scene, flags):
    """Replacement for pyrender.Renderer._read_main_framebuffer: resolve the multisampled colour, read it, no depth.

    With multisampling off (``_main_fb_ms`` aliased to ``_main_fb``) there is nothing to resolve.
    """
    from OpenGL.GL import (GL_COLOR_BUFFER_BIT, GL_DRAW_FRAMEBUFFER, GL_LINEAR, GL_READ_FRAMEBUFFER, GL_RGB,
                           GL_UNSIGNED_BYTE, glBindFramebuffer, glBlitFramebuffer, glReadPixels)
    width, height = self._main_fb_dims[0], self._main_fb_dims[1]
    if self._main_fb_ms != self._main_fb:
        glBindFramebuffer(GL_READ_FRAMEBUFFER, self._main_fb_ms)
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, self._main_fb)
        glBlitFramebuffer(0, 0, width, height, 0, 0, width, height, GL_COLOR_BUFFER_BIT, GL_LINEAR)
    glBindFramebuffer(GL_READ_FRAMEBUFFER, self._main_fb)
    buf = glReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE)
    color = np.frombuffer(buf, dtype=np.uint8).reshape((height, width, 3))
    return np.ascontiguousarray(color[::-1]), None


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


def _to_pyrender_mesh(pyrender, prim, textures: dict, texture_cache: dict):
    if prim.texture is not None:
        if prim.texture not in texture_cache:
            texture_cache[prim.texture] = pyrender.Texture(source=textures[prim.texture], source_channels="RGB")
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
        if camera.antialiasing_samples == 1 and self.color_only_readback:
            self._renderer.render(self._scene, flags=self._flags)   # creates the framebuffers
            _disable_multisampling(self._renderer)

    def rebind(self, rng: np.random.Generator) -> None:
        """Start a new run on this renderer: the imaging conditions draw from ``rng`` from now on."""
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
        if self._renderer is None:
            raise RenderError("this CameraRenderer has been closed; create a new one to render")
        self._scene.set_pose(self._cam_node, gl_pose_from_cv(np.asarray(R_cam_to_runway), np.asarray(p_cam_runway_m)))
        sky_pose = np.eye(4)
        sky_pose[:3, 3] = p_cam_runway_m
        self._scene.set_pose(self._sky_node, sky_pose)
        color, _depth = self._renderer.render(self._scene, flags=self._flags)
        return color

    def render(self, state: AircraftState, *, conditions: tuple[str, ...] | None = None) -> CameraFrame:
        """The camera frame seen from the aircraft's true pose, under the scheduled imaging conditions.

        ``conditions`` overrides the scenario's conditions and schedule (e.g. ``()`` for a clean render).
        """
        R_cam, p_cam = self.camera.pose_in_runway(R_body_to_runway=np.asarray(state.R_body_to_runway),
                                                  p_body_runway_m=np.asarray(state.p_runway_m))
        image = self.render_view(R_cam_to_runway=R_cam, p_cam_runway_m=p_cam)
        if conditions is None:
            conditions = self.pipeline.conditions_at(p_cam_runway_m=p_cam, t_s=state.t_s)
        image = self.pipeline.apply(image, conditions=conditions, R_cam_to_runway=R_cam, p_cam_runway_m=p_cam,
                                    state=state)
        image.flags.writeable = False
        return CameraFrame(tick=state.tick, t_s=state.t_s, image_rgb=image, p_cam_runway_m=frozen_array(p_cam, (3,)),
                           R_cam_to_runway=frozen_array(R_cam, (3, 3)))

    def close(self) -> None:
        """Free this renderer's OpenGL resources and context."""
        if self._renderer is not None:
            _delete_offscreen(self._renderer)
            self._renderer = None

    def __enter__(self) -> "CameraRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
