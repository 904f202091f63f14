"""The renderer and PinholeCamera.project agree: markers are drawn where vision will look for them.

Rendered at the default 640x480: the far markers at 150 m are only a few
pixels tall, so a smaller image would test the anti-aliasing, not the
geometry.  Conditions are off.
"""
from __future__ import annotations

import numpy as np
import pytest

from tests.camera_helpers import blob_centroid, polygon_centroid, rim_points_runway, scenario_with
from sim.camera.approach import approach_state
from sim.camera.renderer import CameraRenderer

POSES = [  # (distance before the threshold m, roll deg, extra pitch deg, lateral offset m)
    (20.0, 0.0, 0.0, 0.0), (40.0, 0.0, 0.0, 0.0), (80.0, 0.0, 0.0, 0.0), (150.0, 0.0, 0.0, 0.0),
    (60.0, 20.0, 0.0, 0.0), (60.0, -25.0, 4.0, 3.0), (100.0, 10.0, -5.0, -6.0), (30.0, 0.0, 6.0, 2.0),
]


@pytest.fixture(scope="module", params=[(1, 4), (4, 4), (4, 8)], ids=["1spp", "msaa4", "msaa4-8markers"])
def rig(request):
    samples, n_markers = request.param
    scenario = scenario_with(f"camera.antialiasing_samples={samples}", f"runway.markers={n_markers}")
    renderer = CameraRenderer.from_scenario(scenario, rng=np.random.default_rng(3))
    yield scenario, renderer
    renderer.close()


@pytest.mark.parametrize("distance_m,roll_deg,pitch_deg,offset_m", POSES)
def test_camera_marker_blobs_sit_on_projected_centres(rig, distance_m, roll_deg, pitch_deg, offset_m):
    """Rendered blob centroid vs (a) the exact centroid of the projected disc and (b) the projected centre.

    (a) checks the renderer's camera against PinholeCamera (intrinsics, pose, the
    one OpenGL conversion) to 0.5 px with 4x MSAA (blobs of 20 px and more), and to the issue's 1 px with one
    sample per pixel (aliasing moves a few-pixel blob's centroid by up to 0.7 px).  (b) is the detector's view: the
    projection of a circle's centre is not the centroid of the projected
    ellipse (perspective); the offset reaches about 1.0 px for the near
    markers at 20 m and is below 0.35 px from 30 m on.  Where that offset is
    under 0.5 px, centre and blob centroid must agree within 1 px.  With 8 markers (pairs out to 130 m beyond
    the threshold) every one of them, in its own colour, is held to the same.
    """
    scenario, renderer = rig
    state = approach_state(scenario, distance_m=distance_m, roll_deg=roll_deg, extra_pitch_deg=pitch_deg,
                           lateral_offset_m=offset_m)
    frame = renderer.render(state, conditions=())
    renderer.set_layer_visible("markers", False)
    background = renderer.render(state, conditions=()).image_rgb
    renderer.set_layer_visible("markers", True)
    cam = renderer.camera
    R, p = frame.R_cam_to_runway, frame.p_cam_runway_m
    checked = 0
    for marker in renderer.geometry.layout.markers:
        rim_uv, front = cam.project(rim_points_runway(marker), R_cam_to_runway=R, p_cam_runway_m=p)
        if not front.all() or not cam.in_image(rim_uv, margin_px=3.0).all():
            continue
        centre_uv = cam.project(np.array([marker.p_runway_m]), R_cam_to_runway=R, p_cam_runway_m=p)[0][0]
        exact = polygon_centroid(rim_uv)
        got, weight = blob_centroid(frame.image_rgb, background, rim_uv=rim_uv,
                                    paint_rgb=scenario.imaging.scene.marker_rgb(marker.color))
        assert weight > 5.0, f"{marker.color} marker not visible at {distance_m} m"
        # 4 samples per pixel place a blob to 0.5 px once it holds 20 px of paint; below that (a marker 130 m
        # beyond the threshold seen from 60 m out: 10 px) and at 1 sample, the 1 px
        tol_px = 0.5 if renderer.params.antialiasing_samples == 4 and weight >= 20.0 else 1.0
        assert np.linalg.norm(got - exact) < tol_px, (marker.color, got, exact, weight)
        if np.linalg.norm(exact - centre_uv) < 0.5:
            assert np.linalg.norm(got - centre_uv) < 1.0, (marker.color, got, centre_uv)
        checked += 1
    assert checked >= 2, f"fewer than two markers fully in view at {distance_m} m"
