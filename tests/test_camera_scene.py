"""Occluders, determinism, the approach-frame function, video, parameters and scenario files."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.camera_helpers import paint_share, scenario_with
from sim.regression import scenario_files
from sim.camera.approach import approach_state, make_state, render_approach_frame, rotation_body_to_runway
from sim.camera.renderer import CameraRenderer
from sim.camera.gl import RenderError
from sim.camera.scene import chord_offset_for_fraction, make_occluder, segment_fraction
from sim.camera.video import VideoWriter, draw_time
from sim.camera_params import CONDITION_CHOICES, CameraParams, ImagingParams
from sim.params import ParamError, check_defaults, describe
from sim.scenario import load_scenario
from vision.layout import MarkerLayout

REPO = Path(__file__).resolve().parents[1]
BLACK_BOX = "imaging.occluder_rgb=[0.05, 0.05, 0.05]"   # far from every paint colour, so it never counts as paint


@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.3, 0.5, 0.6, 0.9])
def test_camera_occluder_footprint_covers_the_stated_fraction(fraction):
    marker = MarkerLayout.from_runway(load_scenario(None).runway).markers[1]
    occ = make_occluder(marker=marker, fraction=fraction, side="far", height_m=0.5)
    assert occ.hidden_fraction_from_above == pytest.approx(fraction, abs=1e-9)
    # Monte Carlo over the disc: share of points inside the box footprint
    rng = np.random.default_rng(0)
    r = marker.diameter_m / 2.0
    pts = rng.uniform(-r, r, (200_000, 2))
    pts = pts[(pts ** 2).sum(axis=1) <= r * r] + np.asarray(marker.p_runway_m[:2])
    foot = occ.corners_runway_m[:4, :2].astype(np.float32)
    inside = np.array([cv2.pointPolygonTest(foot, (float(x), float(y)), False) >= 0 for x, y in pts[:20_000]])
    assert inside.mean() == pytest.approx(fraction, abs=0.01)
    assert chord_offset_for_fraction(segment_fraction(0.3)) == pytest.approx(0.3, abs=1e-9)


def _visible_paint(renderer, state, *, paint_rgb) -> tuple[float, float]:
    """Marker paint (in pixels) visible with and without the occluders.

    Four renders (markers and boxes on/off) give the background of each pixel
    and which pixels show a box; box pixels count as no paint.
    """
    def shot(markers: bool, boxes: bool) -> np.ndarray:
        renderer.set_layer_visible("markers", markers)
        renderer.set_layer_visible("occluders", boxes)
        return renderer.render(state, conditions=()).image_rgb.astype(np.int16)

    with_box, without_box, box_only, background = shot(True, True), shot(True, False), shot(False, True), shot(False, False)
    renderer.set_layer_visible("markers", True)
    renderer.set_layer_visible("occluders", True)
    box = np.abs(box_only - background).sum(axis=2) > 0
    seen_with = paint_share(with_box, background, paint_rgb=paint_rgb)
    seen_with[box] = 0.0
    return float(seen_with.sum()), float(paint_share(without_box, background, paint_rgb=paint_rgb).sum())


def _nadir_state(marker, *, height_m: float):
    # body pitched 90 deg nose down; the test's camera has pitch 0, so it looks straight down
    R = rotation_body_to_runway(roll_rad=0.0, pitch_rad=-math.pi / 2, yaw_rad=0.0)
    x, y, _ = marker.p_runway_m
    return make_state(p_runway_m=[x, y, -height_m], R_body_to_runway=R)


def test_camera_occluder_hides_the_stated_area_seen_from_above():
    """Marker pixels counted from straight above, with and without the box.

    Narrow 10 deg view from 40 m so that the box's 0.2 m height adds under
    0.3 percent of perspective (its top face is nearer the camera); 320x240
    puts the 5 m marker about 230 px across.
    """
    fraction = 0.4
    base = scenario_with(f"imaging.occlusion={fraction}", "imaging.occluded_markers=[1]",
                         "imaging.occluder_height_m=0.2", "camera.fov_deg=10", "camera.pitch_deg=0",
                         "camera.mount_x_m=0", "camera.mount_z_m=0", BLACK_BOX, width=320, height=240)
    with CameraRenderer.from_scenario(base, rng=np.random.default_rng(4)) as renderer:
        marker = renderer.geometry.layout.markers[1]
        state = _nadir_state(marker, height_m=40.0)
        seen_with, seen_without = _visible_paint(renderer, state, paint_rgb=base.imaging.scene.marker_rgb(marker.color))
    assert seen_without > 30_000
    assert 1.0 - seen_with / seen_without == pytest.approx(fraction, abs=0.01)


def test_camera_occluder_on_the_far_side_hides_the_stated_area_from_the_approach():
    """From the approach, a box beyond the marker hides the same share of its ground area (see make_occluder).

    The share of image area differs only by the foreshortening across the disc: a few percent at 40 m.
    """
    fraction = 0.5
    sc = scenario_with(f"imaging.occlusion={fraction}", "imaging.occluded_markers=[0]", BLACK_BOX, width=640,
                       height=480)
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(4)) as renderer:
        state = approach_state(sc, distance_m=40.0)
        seen_with, seen_without = _visible_paint(renderer, state, paint_rgb=sc.imaging.scene.marker_rgb("yellow"))
    hidden = 1.0 - seen_with / seen_without
    assert hidden == pytest.approx(fraction, abs=0.05)


def test_camera_same_seed_same_frames_other_seed_differs():
    sc = scenario_with('imaging.conditions=["lens_flare", "noise"]', *("imaging.sun_azimuth_deg=10",
                       "imaging.sun_elevation_deg=5"), width=160, height=120)
    state = approach_state(sc, distance_m=50.0)

    def frames(seed):
        with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(seed)) as r:
            return [r.render(state).image_rgb for _ in range(2)], r.pipeline.ghosts

    (a1, a2), ghosts_a = frames(5)
    (b1, b2), ghosts_b = frames(5)
    (c1, _), ghosts_c = frames(6)
    assert np.array_equal(a1, b1) and np.array_equal(a2, b2)
    assert not np.array_equal(a1, a2)            # the noise is fresh each frame
    assert not np.array_equal(a1, c1)
    assert ghosts_a == ghosts_b and ghosts_a != ghosts_c


def test_camera_begun_frame_finished_after_other_work_is_the_synchronous_frame():
    """begin() submits and returns, finish() reads back: with other GL-free work between them (the loop's
    vision) the frame is the one render_view draws in one go, and begin/finish out of turn are clear errors."""
    sc = scenario_with(width=320, height=240)
    states = [approach_state(sc, distance_m=d) for d in (200.0, 60.0)]
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(0)) as r:
        for st in states:
            R, p = r.camera.pose_in_runway(R_body_to_runway=st.R_body_to_runway, p_body_runway_m=st.p_runway_m)
            plain = r.render_view(R_cam_to_runway=R, p_cam_runway_m=p).copy()
            r.begin(st, conditions=())
            busy = np.linalg.norm(np.random.default_rng(1).random((300, 300)) @ np.ones(300))   # not GL
            frame = r.finish()
            assert busy > 0 and np.array_equal(frame.image_rgb, plain)
            assert frame.t_s == st.t_s and np.allclose(frame.p_cam_runway_m, p)
        r.begin(states[0])
        with pytest.raises(RenderError, match="finish"):
            r.begin(states[1])
        r.finish()
        with pytest.raises(RenderError, match="begin"):
            r.finish()


STACK_TWICE_BLURRED = ("dim", "glare", "motion_blur", "lens_flare", "dark_gradient", "motion_blur", "noise")


def test_camera_conditions_prepared_during_the_raster_give_the_frame_of_apply():
    """begin() prepares the conditions' pose work (overlays, blur maps, noise words) while Mesa draws; finish()
    runs the pixel passes: the frame is that of render_view + pipeline.apply on a pipeline seeded alike, with
    two affine runs and two motion blurs in one plan."""
    sc = scenario_with("imaging.sun_azimuth_deg=10", "imaging.sun_elevation_deg=12", width=320, height=240)
    states = [approach_state(sc, distance_m=d) for d in (150.0, 40.0)]
    moving = [dataclasses.replace(st, omega_body_radps=np.array([0.05, 0.4, 0.02])) for st in states]
    with (CameraRenderer.from_scenario(sc, rng=np.random.default_rng(3)) as a,
          CameraRenderer.from_scenario(sc, rng=np.random.default_rng(3)) as b):
        for st in moving:
            frame = a.render(st, conditions=STACK_TWICE_BLURRED)
            R, p = b.camera.pose_in_runway(R_body_to_runway=st.R_body_to_runway, p_body_runway_m=st.p_runway_m)
            plain = b.render_view(R_cam_to_runway=R, p_cam_runway_m=p)
            ref = b.pipeline.apply(plain, conditions=STACK_TWICE_BLURRED, R_cam_to_runway=R, p_cam_runway_m=p,
                                   state=st)
            assert np.array_equal(frame.image_rgb, ref)
            assert np.abs(ref.astype(int) - plain).mean() > 5.0        # the conditions did change the frame


def test_camera_plan_steps_keep_their_maps_and_overlays_apart():
    """A plan holds every run's overlay and every blur's homographies and sky mask at once: no two of them share
    memory, or the second would overwrite the first before the pixels are done."""
    sc = scenario_with("imaging.sun_azimuth_deg=10", "imaging.sun_elevation_deg=12", width=320, height=240)
    st = dataclasses.replace(approach_state(sc, distance_m=60.0), omega_body_radps=np.array([0.05, 0.4, 0.02]))
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(3)) as r:
        R, p = r.camera.pose_in_runway(R_body_to_runway=st.R_body_to_runway, p_body_runway_m=st.p_runway_m)
        plan = r.pipeline.prepare(conditions=STACK_TWICE_BLURRED, R_cam_to_runway=R, p_cam_runway_m=p, state=st)
    kinds = [kind for kind, *_ in plan.steps]
    assert kinds.count("blur_linear") == 2 and kinds.count("concrete") == 2 and kinds.count("encode") == 1
    arrays = []
    for kind, *args in plan.steps:
        if kind in ("concrete", "encode") and args[0].overlay is not None:
            arrays.append(args[0].overlay)
        elif kind == "blur_linear":
            blur = args[0]
            arrays += [H for _, _, *pairs in blur.first for pair in pairs for H in pair]
            arrays += [H for _, _, pair in blur.finer for H in pair]
            arrays += [] if blur.sky_mask is None else [blur.sky_mask]
    assert len(arrays) >= 6
    assert not any(np.shares_memory(x, y) for i, x in enumerate(arrays) for y in arrays[i + 1:])


def test_camera_render_approach_frame_writes_a_png(tmp_path):
    sc = scenario_with(width=160, height=120)
    out = tmp_path / "approach.png"
    frame = render_approach_frame(sc, distance_m=100.0, out_path=out)
    img = cv2.imread(str(out))
    assert img.shape == (120, 160, 3)
    assert np.array_equal(img[:, :, ::-1], frame.image_rgb)
    gs = math.radians(sc.guidance.glide_slope_deg)
    assert frame.p_cam_runway_m[0] == pytest.approx(-100.0)
    assert -frame.p_cam_runway_m[2] == pytest.approx((sc.guidance.aim_point_m + 100.0) * math.tan(gs))
    with pytest.raises(ParamError, match="distance_m"):
        approach_state(sc, distance_m=-sc.guidance.aim_point_m - 5.0)


def test_camera_video_writer_round_trip(tmp_path):
    sc = scenario_with(width=160, height=120)
    path = tmp_path / "cam.mp4"
    drawn = []
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(1)) as r, \
            VideoWriter(path, fps=20, width_px=160, height_px=120,
                        overlay=lambda img, f: (drawn.append(f.t_s), draw_time(img, f))) as video:
        for k in range(6):
            video.write(r.render(approach_state(sc, distance_m=100.0 - k)))
    assert drawn == [0.0] * 6 and video.frames_written == 6
    cap = cv2.VideoCapture(str(path))
    n = 0
    while True:
        ok, img = cap.read()
        if not ok:
            break
        assert img.shape == (120, 160, 3)
        n += 1
    assert n == 6


def test_camera_params_are_documented_and_valid():
    check_defaults(ImagingParams)
    check_defaults(CameraParams)
    for key, _type, unit, allowed, default, doc in describe(ImagingParams) + describe(CameraParams):
        assert doc, f"{key} has no doc"
    with pytest.raises(ParamError, match="occluded_markers"):
        load_scenario(None, overrides=("imaging.occluded_markers=[1, 1]",))
    with pytest.raises(ParamError, match="asphalt_rgb"):
        load_scenario(None, overrides=("imaging.scene.asphalt_rgb=[0.3, 0.3]",))
    with pytest.raises(ParamError, match="occlusion"):
        load_scenario(None, overrides=("imaging.occlusion=0.95",))


def test_camera_condition_scenarios_load_and_cover_every_condition():
    files = scenario_files(REPO / "scenarios" / "conditions")  # envelopes and references are not scenarios
    seen = set()
    for f in files:
        sc = load_scenario(f)
        assert sc.camera.enabled
        seen.update(sc.imaging.conditions)
        if sc.imaging.occlusion > 0:
            seen.add("occlusion")
    assert seen >= set(CONDITION_CHOICES) | {"occlusion"}


def test_camera_missing_marker_index_is_a_clear_error():
    sc = load_scenario(None, overrides=("imaging.occlusion=0.3", "imaging.occluded_markers=[6]"))
    with pytest.raises(ParamError, match="marker 6 does not exist"):
        CameraRenderer.from_scenario(dataclasses.replace(sc), rng=np.random.default_rng(0))


def test_camera_missing_opengl_names_the_packages(monkeypatch):
    import ctypes.util

    from sim.camera import gl
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    with pytest.raises(gl.RenderError, match="libegl1 libegl-mesa0 libgl1-mesa-dri.*libosmesa6"):
        gl.select_platform()


def test_camera_draw_order_is_the_layer_order_not_the_set_order():
    # pyrender sorts opaque meshes by their node's distance, which ties for our static meshes; the order
    # then came from a set of nodes hashed by address and changed between processes (and images with it).
    from sim.camera.renderer import DRAW_ORDER

    sc = scenario_with("imaging.occlusion=0.4", "faults.objects=['red_car', 'blue_tarpaulin']", width=64, height=48)
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(1)) as r:
        inner = r._renderer._renderer
        for _ in range(3):   # rebuild the set: a different iteration order, the same draw order
            r._scene._mesh_nodes = set(reversed(list(r._scene._mesh_nodes)))
            names = [n.mesh.name for n in inner._sorted_mesh_nodes(r._scene)]
            assert names[-1] == "sky"
            layers = ["occluders" if n.startswith("occluder_") else "distractors" if n.startswith("distractor_")
                      else n for n in names]
            ranks = [DRAW_ORDER.index(layer) for layer in layers]
            assert ranks == sorted(ranks) and {"occluders", "distractors", "markers", "pavement"} <= set(layers)
            assert [n for n in names if n.startswith("occluder_")] == [f"occluder_{i}" for i in range(4)]


def test_navigation_overlay_draws_this_frames_detections_the_estimate_and_the_phase():
    from types import SimpleNamespace

    from sim.camera.video import DRAW_COLORS_BGR, draw_navigation_overlay
    from sim.messages import CameraFrame, MarkerDetection, NavEstimate, frozen_array
    from vision.camera_model import PinholeCamera

    sc = scenario_with(width=160, height=120)
    frame = CameraFrame(tick=2, t_s=1.0, image_rgb=np.zeros((120, 160, 3), np.uint8),
                        p_cam_runway_m=frozen_array(np.zeros(3), (3,)), R_cam_to_runway=frozen_array(np.eye(3), (3, 3)))
    det = MarkerDetection(color="red", u_px=50.0, v_px=80.0, radius_px=4.0, score=1.0, t_s=1.0)
    # level, on the centreline 100 m out and 10 m up: the threshold centre is ahead, below the horizon
    nav = NavEstimate(t_s=1.0, p_runway_m=frozen_array([-100.0, 0.0, -10.0], (3,)),
                      v_runway_mps=frozen_array([15.0, 0.0, 0.0], (3,)),
                      cov_p_runway_m2=frozen_array(np.eye(3), (3, 3)), roll_rad=0.0, pitch_rad=0.0,
                      yaw_runway_rad=0.0, omega_body_radps=frozen_array(np.zeros(3), (3,)), airspeed_mps=15.0,
                      alt_agl_m=10.0, weight_on_wheels=False, source="vision", t_last_fix_s=0.9)
    cam = PinholeCamera.from_params(sc.camera)
    img = np.zeros((120, 160, 3), np.uint8)
    draw_navigation_overlay(img, frame, vision_result=SimpleNamespace(t_s=1.0, detections=(det,)), nav=nav,
                            camera=cam, phase="approach")
    ring = img[80 - 7:80 + 8, 50 - 7:50 + 8]
    assert (ring == DRAW_COLORS_BGR["red"]).all(axis=2).sum() > 10         # the circle, in the marker's colour
    assert img[:24].max() == 255                                            # the text line
    R_c2r, p_cam = cam.pose_in_runway(R_body_to_runway=np.eye(3), p_body_runway_m=np.asarray(nav.p_runway_m))
    uv, front = cam.project(np.zeros((1, 3)), R_cam_to_runway=R_c2r, p_cam_runway_m=p_cam)
    u, v = int(uv[0, 0]), int(uv[0, 1])
    assert front[0] and (img[v - 3:v + 4, u] == 255).all()                 # the cross at the estimate's threshold
    stale = np.zeros_like(img)
    draw_navigation_overlay(stale, frame, vision_result=SimpleNamespace(t_s=0.95, detections=(det,)), nav=None,
                            camera=None, phase="approach")
    assert not (stale == DRAW_COLORS_BGR["red"]).all(axis=2).any()          # an older frame's detections: not drawn
    # a detection found relative to the surround is drawn dashed: the same circle with gaps
    solid, dashed = np.zeros_like(img), np.zeros_like(img)
    for canvas, source in ((solid, "blob"), (dashed, "frame_surround")):
        d = MarkerDetection(color="red", u_px=50.0, v_px=80.0, radius_px=8.0, score=0.3, t_s=1.0, source=source)
        draw_navigation_overlay(canvas, frame, vision_result=SimpleNamespace(t_s=1.0, detections=(d,)), nav=None,
                                camera=None, phase="approach")
    n_solid, n_dashed = ((c == DRAW_COLORS_BGR["red"]).all(axis=2).sum() for c in (solid, dashed))
    # measured: 64 and 40 pixels (a 12 px circle; six 30 degree dashes, their ends overlapping a pixel each)
    assert 0.4 * n_solid < n_dashed < 0.7 * n_solid, (n_solid, n_dashed)


def test_camera_lean_pass_and_readback_draw_pyrenders_own_image():
    # sim/camera/renderer.py replaces pyrender's per-frame draw loop (_flat_forward_pass) and its read-back
    # (_read_color_only, rows read top first); the pixels must stay exactly those of pyrender's own code.
    import pyrender

    sc = scenario_with("imaging.occlusion=0.4", "faults.objects=['red_car', 'blue_tarpaulin']",
                       "camera.antialiasing_region=full", width=160, height=120)
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(1)) as r:
        inner = r._renderer._renderer
        assert r.flat_forward_pass and r.color_only_readback and r.msaa_region == "full"
        states = [approach_state(sc, distance_m=d, roll_deg=4.0) for d in (400.0, 90.0, 25.0)]
        ours = [r.render(st, conditions=()).image_rgb.copy() for st in states]
        r.set_layer_visible("markers", False)
        ours_hidden = r.render(states[1], conditions=()).image_rgb.copy()
        r.set_layer_visible("markers", True)
        inner._pack_invert_supported = False            # the read-back without GL_MESA_pack_invert
        assert all(np.array_equal(r.render(st, conditions=()).image_rgb, o) for st, o in zip(states, ours))
        lean_pass, lean_read = inner._forward_pass, inner._read_main_framebuffer
        inner._forward_pass = inner._pyrender_forward_pass
        inner._read_main_framebuffer = pyrender.Renderer._read_main_framebuffer.__get__(inner)
        try:
            theirs = [r.render(st, conditions=()).image_rgb for st in states]
            r.set_layer_visible("markers", False)
            theirs_hidden = r.render(states[1], conditions=()).image_rgb
        finally:
            inner._forward_pass, inner._read_main_framebuffer = lean_pass, lean_read
    for o, t in zip(ours + [ours_hidden], theirs + [theirs_hidden]):
        assert np.array_equal(o, t)
    assert not np.array_equal(ours[1], ours_hidden)


def test_camera_direct_gl_calls_draw_what_pyopengls_wrappers_draw():
    # the lean pass calls glUniform*fv / glDrawElementsInstanced through ctypes where the platform gives
    # their addresses (EGL does); PyOpenGL's own wrappers are the fallback and must give the same bytes
    from sim.camera.renderer import _GlCalls

    sc = scenario_with("imaging.occlusion=0.4", width=160, height=120)
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(1)) as r:
        inner = r._renderer._renderer
        assert inner._gl_calls.direct_calls
        states = [approach_state(sc, distance_m=d, roll_deg=4.0) for d in (400.0, 90.0, 25.0)]
        direct = [r.render(st, conditions=()).image_rgb.copy() for st in states]
        inner._gl_calls = _GlCalls.pyopengl()
        inner._flat_draws.clear()                     # the draw plans hold the setters: plan them again
        wrapped = [r.render(st, conditions=()).image_rgb for st in states]
    assert all(np.array_equal(a, b) for a, b in zip(direct, wrapped))
    assert not np.array_equal(direct[0], direct[1])


def test_camera_marker_box_is_the_full_frame_msaa_render_and_one_sample_outside():
    from sim.camera.renderer import FULL_FRAME

    common = ("imaging.occlusion=0.4", "faults.objects=['red_car', 'blue_tarpaulin']")
    sc = {region: scenario_with(*common, f"camera.antialiasing_region={region}", width=320, height=240)
          for region in ("markers", "full")}
    sc1 = scenario_with(*common, "camera.antialiasing_samples=1", width=320, height=240)
    poses = {"far": approach_state(sc1, distance_m=300.0), "mid": approach_state(sc1, distance_m=60.0, roll_deg=5.0),
             "over the markers": approach_state(sc1, distance_m=-5.0),
             "away": approach_state(sc1, distance_m=100.0, extra_pitch_deg=40.0)}
    images = {}
    for name, s in (("markers", sc["markers"]), ("full", sc["full"]), ("one", sc1)):
        with CameraRenderer.from_scenario(s, rng=np.random.default_rng(1)) as r:
            images[name] = {k: r.render(st, conditions=()).image_rgb for k, st in poses.items()}
            if name == "markers":
                assert r.msaa_region == "markers"
                boxes = {k: r.marker_box_px(R_cam_to_runway=f.R_cam_to_runway, p_cam_runway_m=f.p_cam_runway_m)
                         for k, f in ((k, r.render(st, conditions=())) for k, st in poses.items())}
    assert boxes["over the markers"] is FULL_FRAME and boxes["away"] is None
    for k, box in boxes.items():
        got, full, one = images["markers"][k], images["full"][k], images["one"][k]
        inside = np.zeros(got.shape[:2], bool)
        if box is FULL_FRAME:
            inside[:] = True
        elif box is not None:
            x0, y0, x1, y1 = box
            assert 0 < (x1 - x0) * (y1 - y0) < 0.1 * inside.size, (k, box)
            inside[y0:y1, x0:x1] = True
        assert np.array_equal(got[inside], full[inside]), k
        assert np.array_equal(got[~inside], one[~inside]), k
        # the markers' own pixels (where the 1-sample and the 4-sample renders differ because of them) are inside
    for k in ("far", "mid"):
        differs = (images["full"][k] != images["one"][k]).any(axis=-1)
        assert differs.any() and not np.array_equal(images["markers"][k], images["one"][k])


@pytest.mark.parametrize("n_markers", [4, 6, 8])
def test_camera_marker_layout_is_pairs_at_the_edges_in_the_papers_colour_order(n_markers):
    """runway.markers = 4, 6 or 8: pairs marker_spacing_m apart from marker_first_x_m, left (-y) first, each rim
    marker_edge_inset_m inside the paved edge, colours yellow, blue, green, red repeating."""
    runway = scenario_with(f"runway.markers={n_markers}").runway
    layout = MarkerLayout.from_runway(runway)
    order = ("yellow", "blue", "green", "red")
    assert layout.colors == tuple(order[i % 4] for i in range(n_markers))
    p = layout.positions_runway_m
    y_edge = runway.width_m / 2 - runway.marker_edge_inset_m - runway.marker_diameter_m / 2
    for k in range(n_markers // 2):
        left, right = p[2 * k], p[2 * k + 1]
        assert left[0] == right[0] == pytest.approx(runway.marker_first_x_m + k * runway.marker_spacing_m)
        assert (left[1], right[1]) == (pytest.approx(-y_edge), pytest.approx(y_edge))
    assert np.all(p[:, 2] == 0.0)
    assert all(m.diameter_m == runway.marker_diameter_m for m in layout.markers)


def _ground_rect(x0_m: float, x1_m: float, y0_m: float, y1_m: float) -> list[tuple[float, float, float]]:
    """The corners of a runway-frame rectangle on the ground (z = 0), in order around it."""
    return [(x0_m, y0_m, 0.0), (x1_m, y0_m, 0.0), (x1_m, y1_m, 0.0), (x0_m, y1_m, 0.0)]


def _projected_mask(cam, frame, quads_runway_m, *, shape) -> np.ndarray:
    """Pixels inside the projections of flat runway-frame quads (4 x 3 corners each) wholly in front."""
    mask = np.zeros(shape, np.uint8)
    for quad in quads_runway_m:
        uv, front = cam.project(np.asarray(quad, float), R_cam_to_runway=frame.R_cam_to_runway,
                                p_cam_runway_m=frame.p_cam_runway_m)
        if front.all():
            cv2.fillConvexPoly(mask, np.round(uv * 16).astype(np.int32), 1, lineType=cv2.LINE_8, shift=4)
    return mask.astype(bool)


def test_camera_scene_has_textured_asphalt_white_markings_grass_and_sky():
    """Seen from the glide path 5 m before the threshold: the white markings are drawn where runway_markings puts them (hiding the
    layer takes 45+ levels off their pixels and nothing elsewhere), the pavement is gray asphalt with texture
    (asphalt_grain = 0 takes most of it away), the ground beside it grass-green, and the sky above the horizon blue."""
    from sim.camera.scene import runway_markings
    sc = scenario_with()
    renderer = CameraRenderer.from_scenario(sc, rng=np.random.default_rng(5))
    flat = CameraRenderer.from_scenario(scenario_with("imaging.scene.asphalt_grain=0"), rng=np.random.default_rng(5))
    try:
        state = approach_state(sc, distance_m=5.0)
        renderer.set_layer_visible("markers", False)
        frame = renderer.render(state, conditions=())
        renderer.set_layer_visible("markings", False)
        bare = renderer.render(state, conditions=()).image_rgb.astype(np.int16)
        flat.set_layer_visible("markings", False)
        flat.set_layer_visible("markers", False)
        flat_bare = flat.render(state, conditions=()).image_rgb.astype(np.int16)
        cam, shape = renderer.camera, frame.image_rgb.shape[:2]
        drop = (frame.image_rgb.astype(np.int16) - bare).min(axis=2)
        prims = runway_markings(runway=sc.runway, scene=sc.imaging.scene)
        kinds = {p.name.rstrip("_0123456789") for p in prims}
        assert {"threshold_line", "threshold_bar", "centreline", "edge_line"} <= kinds
        painted = _projected_mask(cam, frame, [p.positions_runway_m for p in prims], shape=shape)
        layout = renderer.geometry.layout
        assert painted.sum() > 2000
        inner = cv2.erode(painted.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
        outside = ~cv2.dilate(painted.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
        assert np.median(drop[inner]) >= 45 and np.percentile(drop[inner], 10) >= 20
        assert np.abs(drop[outside]).max() <= 2           # the markings' layer changes nothing else
        for kind in ("threshold_bar", "centreline", "edge_line"):   # each kind drawn, not only the sum of them
            m = _projected_mask(cam, frame, [p.positions_runway_m for p in prims if p.name.startswith(kind)],
                                shape=shape)
            m = cv2.erode(m.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
            assert m.sum() > 30 and np.median(drop[m]) >= 45, kind
        half_w, length = sc.runway.width_m / 2, sc.runway.length_m
        pavement = _projected_mask(cam, frame, [_ground_rect(0, length, -half_w, half_w)], shape=shape)
        marker_zone = _projected_mask(cam, frame, [_ground_rect(m.p_runway_m[0] - 4, m.p_runway_m[0] + 4,
                                                                m.p_runway_m[1] - 4, m.p_runway_m[1] + 4)
                                                   for m in layout.markers], shape=shape)
        asphalt = cv2.erode((pavement & ~painted & ~marker_zone).astype(np.uint8),
                            np.ones((9, 9), np.uint8)).astype(bool)
        assert asphalt.sum() > 5000
        px = bare[asphalt]
        assert np.abs(px.mean(axis=0) - px.mean()).max() < 6          # gray
        assert px.std(axis=0).min() > 6.0                             # textured (measured 8.9-9.0 levels)
        # asphalt_grain = 0 leaves only the faint large-scale tint (measured 2.9-4.8): the grain is the rest
        assert np.all(px.std(axis=0) > 1.5 * flat_bare[asphalt].std(axis=0))
        grass = _projected_mask(cam, frame, [_ground_rect(0, 60, half_w + 8, half_w + 40)], shape=shape)
        g = bare[grass].mean(axis=0)
        assert grass.sum() > 1000 and g[1] > g[0] + 10 and g[1] > g[2] + 20
        horizon_v = cam.project(np.array([[20000.0, 0.0, 0.0]]), R_cam_to_runway=frame.R_cam_to_runway,
                                p_cam_runway_m=frame.p_cam_runway_m)[0][0][1]
        assert 10 < horizon_v < shape[0] - 10
        sky = bare[: int(horizon_v) - 10].reshape(-1, 3).mean(axis=0)
        assert sky[2] > sky[0] + 20
    finally:
        renderer.close()
        flat.close()


def test_camera_sun_direction_is_relative_to_the_runway_heading():
    """Runway frame x along the runway, y to its right, z down: a sun at the runway's heading stands ahead, 90 deg
    clockwise of it to the right, and its elevation lifts it (z < 0)."""
    from sim.camera.scene import sun_direction_runway
    ahead = sun_direction_runway(elevation_deg=0.0, azimuth_deg=250.0, runway_heading_deg=250.0)
    right = sun_direction_runway(elevation_deg=30.0, azimuth_deg=340.0, runway_heading_deg=250.0)
    behind_right = sun_direction_runway(elevation_deg=60.0, azimuth_deg=25.0, runway_heading_deg=250.0)  # 135 deg cw
    np.testing.assert_allclose(ahead, [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(right, [0.0, math.cos(math.radians(30)), -0.5], atol=1e-12)
    c = math.cos(math.radians(60))
    np.testing.assert_allclose(behind_right, [-c * math.sqrt(0.5), c * math.sqrt(0.5), -math.sin(math.radians(60))],
                               atol=1e-12)
    assert np.linalg.norm(behind_right) == pytest.approx(1.0)
