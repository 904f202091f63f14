"""Vision navigation pieces of the loop: the GPS policy, the go-around on a bad estimate, the fix's attitude term."""
import math

import numpy as np
import pytest

from guidance.autoland import COND_NAV_UNHEALTHY, AutolandGuidance, Phase
from guidance.params import GuidanceParams
from sim.camera.approach import approach_state
from sim.frames import R_body_to_level
from sim.messages import NavEstimate, frozen_array
from sim.scenario import load_scenario
from vision.block import VisionBlock
from vision.camera_model import PinholeCamera
from vision.layout import MarkerLayout

MAINS = np.array([[0.15, -0.35, 0.40], [0.15, 0.35, 0.40]])


def _nav(*, t_s, x_m, h_m, t_last_fix_s, sigma_m=0.3):
    gamma = math.radians(6.0)
    return NavEstimate(t_s=t_s, p_runway_m=frozen_array([x_m, 0.0, -h_m], (3,)),
                       v_runway_mps=frozen_array([17.0, 0.0, 17.0 * math.tan(gamma)], (3,)), roll_rad=0.0,
                       pitch_rad=-0.02, yaw_runway_rad=0.0, omega_body_radps=frozen_array([0, 0, 0], (3,)),
                       airspeed_mps=17.0, alt_agl_m=h_m, weight_on_wheels=False,
                       cov_p_runway_m2=frozen_array(np.eye(3) * sigma_m ** 2, (3, 3)), source="vision",
                       t_last_fix_s=t_last_fix_s)


def _fly(navs):
    g = AutolandGuidance(params=GuidanceParams(), dt_s=1 / 60, main_gear_body_m=MAINS)
    for n in navs:
        g.update(n)
    return g


def _on_path(x_m):
    return (30.0 - x_m) * math.tan(math.radians(6.0)) + 0.4


@pytest.mark.parametrize("case, t_last_fix, sigma, expect_go_around", [
    ("fresh fixes", lambda t: t - 0.05, 0.3, False),
    ("markers lost 1.5 s", lambda t: t - 1.5, 0.3, True),
    ("never acquired", lambda t: math.nan, 0.3, True),
    ("estimate too loose", lambda t: t - 0.05, 3.0, True),
])
def test_go_around_below_decision_height_on_a_bad_vision_estimate(case, t_last_fix, sigma, expect_go_around):
    navs = []
    for k in range(120):
        t = 20.0 + k / 60.0
        x = -120.0 + 17.0 * (k / 60.0)   # 16.2 m down to 12.6 m on the glide path: crosses the 15 m decision height
        navs.append(_nav(t_s=t, x_m=x, h_m=_on_path(x), t_last_fix_s=t_last_fix(t), sigma_m=sigma))
    g = _fly(navs)
    if expect_go_around:
        assert g.phase is Phase.GO_AROUND, case
        tr = g.transitions[-1]
        assert tr.condition == COND_NAV_UNHEALTHY and tr.detail
        assert navs[0].alt_agl_m > 15.0 and tr.t_s > navs[0].t_s   # only below the decision height
    else:
        assert g.phase is Phase.APPROACH, [t.detail for t in g.transitions]


def test_ground_ray_fix_covariance_carries_the_heading_uncertainty():
    """1 deg of heading noise at 200 m must show up as metres across the runway, not 0.2 m, and the fix must carry
    its lever arm on the attitude (for the filter's attitude-bias state)."""
    sc = load_scenario(None, overrides=("runway.markers=4",))
    cam, layout = PinholeCamera.from_params(sc.camera), MarkerLayout.from_runway(sc.runway)
    state = approach_state(sc, distance_m=200.0)
    R_c2r, p_cam = cam.pose_in_runway(R_body_to_runway=state.R_body_to_runway, p_body_runway_m=state.p_runway_m)
    uv, _ = cam.project(layout.positions_runway_m, R_cam_to_runway=R_c2r, p_cam_runway_m=p_cam)
    from sim.messages import MarkerDetection
    dets = [MarkerDetection(color=m.color, u_px=float(uv[i, 0]), v_px=float(uv[i, 1]), radius_px=3.0, score=1.0,
                            t_s=1.0) for i, m in enumerate(layout.markers[:2])]   # two markers: ground rays
    euler = np.array([state.roll_rad, state.pitch_rad, state.yaw_runway_rad])

    class _Frame:
        t_s = 1.0
        image_rgb = None

    def fix_with(sigma_yaw):
        block = VisionBlock(camera=cam, layout=layout, attitude_noise_sigma_rad=np.array([0.0, 0.0, sigma_yaw]))
        from vision.pose import estimate_pose
        from sim.frames import R_body_to_level
        f = estimate_pose(dets, cam, layout, attitude=R_body_to_level(roll_rad=euler[0], pitch_rad=euler[1],
                                                                         yaw_rad=euler[2]))
        return block._with_attitude_uncertainty(f)

    plain, with_yaw = fix_with(0.0), fix_with(math.radians(1.0))
    assert plain.method == "ground_rays"
    assert np.allclose(plain.p_body_runway_m, state.p_runway_m, atol=0.05)
    sigma_y_plain = math.sqrt(plain.cov_runway_m2[1, 1])
    sigma_y = math.sqrt(with_yaw.cov_runway_m2[1, 1])
    # range ~ 240 m to the markers: 1 deg of heading moves the fix ~ 240 * 0.0175 = 4 m across.
    assert sigma_y_plain < 1.0 and 2.5 < sigma_y < 6.0
    # The same lever arm goes with the fix for the filter's attitude-bias state: d y / d yaw ~ 240 m/rad.
    J = np.asarray(plain.J_p_attitude_m_per_rad)
    assert 200.0 < abs(J[1, 2]) < 280.0 and np.array_equal(J, np.asarray(with_yaw.J_p_attitude_m_per_rad))


def test_gps_is_used_until_the_markers_are_acquired_and_not_after():
    from types import SimpleNamespace

    from guidance.vision_navigation import VisionNavigation
    from sim.sensor_params import SensorParams

    nav = VisionNavigation(sensors=SensorParams())
    seen = []

    def fake_update(**kw):
        seen.append(kw["gps"])
        accepted = bool(kw["fixes"])
        nav.estimator.last_innovations = [SimpleNamespace(sensor="vision", accepted=True, t_s=kw["fixes"][0].t_s)] \
            if accepted else []
        return _nav(t_s=kw["t_s"], x_m=-100.0, h_m=10.0, t_last_fix_s=math.nan)

    nav.estimator.update = fake_update
    gps = object()
    fix = SimpleNamespace(t_s=1.0)
    readings = lambda t: SimpleNamespace(t_s=t, imu=None, gps=gps, baro=None, airspeed=None, weight_on_wheels=False)
    nav.update(readings=readings(0.9), fix=None)
    nav.update(readings=readings(1.0), fix=fix)            # the fix waits out its latency...
    assert not nav.acquired and seen == [gps, gps]
    nav.update(readings=readings(1.0 + SensorParams().vision.latency_s), fix=None)   # ...and is accepted here
    assert nav.acquired and nav.t_acquired_s == 1.0
    nav.update(readings=readings(1.5), fix=None)
    assert seen[-1] is None                                 # no GPS below the acquisition point


class _BlackFrame:
    """A frame whose search would find nothing: counts how often the detector is asked to look at it."""

    def __init__(self, cam):
        self.t_s = 40.0
        self.image_rgb = np.zeros((cam.height_px, cam.width_px, 3), np.uint8)


@pytest.mark.parametrize("x_m, h_m, sigma_m, t_last_fix_s, searched", [
    (120.0, 0.0, 0.5, 39.0, False),    # rollout past the last marker, tight estimate: nothing can be in view
    (120.0, 0.0, 5.0, 39.0, True),     # the same, estimate too loose to say: search the whole frame
    (120.0, 0.0, 0.5, math.nan, True),  # never had a fix: the estimate says nothing of the markers
    (-200.0, 21.4, 0.5, 39.0, True),   # on the glide path: the markers are ahead, in view
])
def test_a_frame_is_not_searched_only_when_a_tight_estimate_puts_every_marker_out_of_view(
        monkeypatch, x_m, h_m, sigma_m, t_last_fix_s, searched):
    import vision.block as block_module
    sc = load_scenario(None)
    cam, layout = PinholeCamera.from_params(sc.camera), MarkerLayout.from_runway(sc.runway)
    calls = []
    monkeypatch.setattr(block_module, "detect_markers", lambda image, *, hint, t_s: calls.append(hint) or [])
    block = VisionBlock(camera=cam, layout=layout, attitude_noise_sigma_rad=np.array([0.002, 0.002, 0.005]))
    nav = _nav(t_s=40.0, x_m=x_m, h_m=h_m, t_last_fix_s=t_last_fix_s, sigma_m=sigma_m)
    attitude = R_body_to_level(roll_rad=0.0, pitch_rad=-0.02, yaw_rad=0.0)
    result = block.process(_BlackFrame(cam), R_body_to_runway=attitude, nav=nav)
    assert result.searched is searched and result.detections == () and result.fix is None
    assert (len(calls) > 0) is searched


def test_window_margin_is_set_by_the_nearest_marker_in_view_not_one_below_the_image():
    """In the flare the near pair is in front of the camera but already below the image: the windows around
    the far pair must not be widened by the near pair's short range (68.6 px instead of 23.3 px here)."""
    sc = load_scenario(None)
    cam, layout = PinholeCamera.from_params(sc.camera), MarkerLayout.from_runway(sc.runway)
    block = VisionBlock(camera=cam, layout=layout, attitude_noise_sigma_rad=np.array([0.002, 0.002, 0.005]))
    nav = _nav(t_s=40.0, x_m=0.0, h_m=1.5, t_last_fix_s=39.9, sigma_m=0.5)
    R_b2r = np.eye(3)
    hint = block._hint(nav=nav, R_body_to_runway=R_b2r)
    R_c2r, p_cam = cam.pose_in_runway(R_body_to_runway=R_b2r, p_body_runway_m=nav.p_runway_m)
    uv, front = cam.project(layout.positions_runway_m, R_cam_to_runway=R_c2r, p_cam_runway_m=p_cam)
    assert front.all() and not cam.in_image(uv).all()                 # a marker ahead but out of the frame
    depth_in_view = ((layout.positions_runway_m - p_cam) @ R_c2r[:, 2])[cam.in_image(uv)]
    assert hint and len(hint.predicted) == int(cam.in_image(uv).sum())
    assert hint.search_margin_px == pytest.approx(12.0 + cam.fx_px * 2.0 * 0.5 / depth_in_view.min())
    assert hint.search_margin_px < 30.0


def test_a_nan_covariance_is_not_a_tight_estimate():
    sc = load_scenario(None)
    cam, layout = PinholeCamera.from_params(sc.camera), MarkerLayout.from_runway(sc.runway)
    block = VisionBlock(camera=cam, layout=layout, attitude_noise_sigma_rad=np.array([0.002, 0.002, 0.005]))
    nav = _nav(t_s=40.0, x_m=120.0, h_m=0.0, t_last_fix_s=39.0, sigma_m=math.nan)
    assert block._hint(nav=nav, R_body_to_runway=np.eye(3)) is None   # searched as a whole, never skipped
