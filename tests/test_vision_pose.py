"""estimate_pose: exact projections, covariance consistency (NEES), under-determined cases."""
import dataclasses
import math

import numpy as np
import pytest
from scipy import stats

from sim.messages import MarkerDetection
from sim.scenario import load_scenario
from vision import PoseParams, estimate_pose
from vision.camera_model import PinholeCamera
from vision.layout import MarkerLayout


def euler_R(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return Rz @ Ry @ Rx


def setup(markers=4, range_m=120.0, glide_deg=5.0):
    sc = load_scenario(None, overrides=(f"runway.markers={markers}",))
    cam = PinholeCamera.from_params(sc.camera)
    layout = MarkerLayout.from_runway(sc.runway)
    mid_x = layout.positions_runway_m[:, 0].mean()
    g = math.radians(glide_deg)
    p_body = np.array([mid_x - range_m * math.cos(g), 1.5, -range_m * math.sin(g)])
    # nose pointed at the markers: pitch down by the glide angle minus the camera's -10 deg mount
    R_b2r = euler_R(math.radians(2.0), -g + math.radians(10.0) - math.atan2(-p_body[2], mid_x - p_body[0]) + g, 0.01)
    return cam, layout, p_body, R_b2r


def detections(cam, layout, p_body, R_b2r, *, idx=None, rng=None, params=PoseParams(), t_s=1.25):
    R_c2r, p_cam = cam.pose_in_runway(R_body_to_runway=R_b2r, p_body_runway_m=p_body)
    uv, front = cam.project(layout.positions_runway_m, R_cam_to_runway=R_c2r, p_cam_runway_m=p_cam)
    assert front.all() and cam.in_image(uv).all()
    out = []
    for k in (range(len(layout.markers)) if idx is None else idx):
        m = layout.markers[k]
        radius = m.diameter_m / 2 * cam.fx_px / np.linalg.norm(np.array(m.p_runway_m) - p_cam)
        u, v = uv[k]
        if rng is not None:
            s = max(params.sigma_min_px, params.sigma_per_radius * radius)
            u, v = u + rng.normal(0, s), v + rng.normal(0, s)
        out.append(MarkerDetection(color=m.color, u_px=u, v_px=v, radius_px=radius, score=1.0, t_s=t_s))
    return out


@pytest.mark.parametrize("markers", [4, 6, 8])
def test_pnp_exact_projections_recover_position(markers):
    cam, layout, p_body, R = setup(markers=markers)
    fix = estimate_pose(detections(cam, layout, p_body, R), cam, layout)
    assert fix is not None and fix.method == "pnp" and fix.n_markers == markers
    assert np.allclose(fix.p_body_runway_m, p_body, atol=1e-3)
    assert fix.t_s == 1.25
    R_c2r, p_cam = cam.pose_in_runway(R_body_to_runway=R, p_body_runway_m=p_body)
    assert np.allclose(fix.p_cam_runway_m, p_cam, atol=1e-3)


def test_ground_rays_exact_with_attitude():
    cam, layout, p_body, R = setup()
    for idx in ([0, 1], [1, 2, 3]):
        fix = estimate_pose(detections(cam, layout, p_body, R, idx=idx), cam, layout, attitude=R)
        assert fix is not None and fix.method == "ground_rays" and fix.n_markers == len(idx)
        assert np.allclose(fix.p_body_runway_m, p_body, atol=1e-4)


def test_under_determined_returns_none():
    cam, layout, p_body, R = setup()
    dets = detections(cam, layout, p_body, R)
    assert estimate_pose(dets[:3], cam, layout) is None          # < 4 markers and no attitude
    assert estimate_pose(dets[:1], cam, layout, attitude=R) is None  # one marker: 2 equations, 3 unknowns
    assert estimate_pose([], cam, layout, attitude=R) is None


@pytest.mark.parametrize("method_idx", [None, [0, 1, 3]])
def test_nees_is_chi2_3(method_idx):
    """Normalised estimation error squared over N noisy trials: mean within the chi2(3N)/N 95 % bounds."""
    cam, layout, p_body, R = setup(range_m=150.0)
    rng = np.random.default_rng(11)
    N = 300
    nees = []
    for _ in range(N):
        dets = detections(cam, layout, p_body, R, idx=method_idx, rng=rng)
        fix = estimate_pose(dets, cam, layout, attitude=R if method_idx else None)
        e = fix.p_body_runway_m - p_body
        nees.append(float(e @ np.linalg.solve(fix.cov_runway_m2, e)))
    nees = np.array(nees)
    lo, hi = stats.chi2.ppf([0.025, 0.975], 3 * N) / N
    assert lo <= nees.mean() <= hi, (nees.mean(), lo, hi)
    # the distribution too: the fraction inside the chi2(3) 95 % interval is about 95 %
    a, b = stats.chi2.ppf([0.025, 0.975], 3)
    inside = np.mean((nees >= a) & (nees <= b))
    assert 0.91 <= inside <= 0.99, inside


def test_analytic_pose_jacobian_matches_central_differences():
    """The fix's covariance and the ground-ray Gauss-Newton use the analytic projection Jacobian; it must equal
    the finite-difference derivative of the projection itself, for position and for the rotation perturbation."""
    from vision.pose import _jacobian, _rotvec_to_R

    rng = np.random.default_rng(7)
    K = np.array([[554.3, 0.0, 320.0], [0.0, 554.3, 240.0], [0.0, 0.0, 1.0]])
    R_look_along_x = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # cam z along runway x
    for _ in range(10):
        R0 = _rotvec_to_R(rng.normal(size=3) * 0.2) @ R_look_along_x
        p0 = np.array([-rng.uniform(20.0, 400.0), rng.uniform(-30.0, 30.0), -rng.uniform(2.0, 40.0)])
        P = np.array([p0 + R0 @ np.array([rng.uniform(-20, 20), rng.uniform(-10, 10), rng.uniform(20, 300)])
                      for _ in range(int(rng.integers(2, 9)))])
        for with_rotation in (False, True):
            analytic = _jacobian(K=K, R0=R0, p0=p0, P=P, with_rotation=with_rotation)
            numeric = _jacobian_numeric(K, R0, p0, P, with_rotation=with_rotation)
            assert analytic.shape == numeric.shape
            np.testing.assert_allclose(analytic, numeric, rtol=0, atol=1e-6 * np.abs(numeric).max())


def _jacobian_numeric(K, R0, p0, P, *, with_rotation: bool) -> np.ndarray:
    """Central differences of vision.pose._project: the reference the analytic _jacobian is held to."""
    from vision.pose import _project, _rotvec_to_R

    n_par = 6 if with_rotation else 3
    J = np.zeros((2 * len(P), n_par))
    h = 1e-6
    for k in range(n_par):
        dp = np.zeros(n_par)
        dp[k] = h * (1.0 if (with_rotation and k < 3) else max(1.0, float(np.linalg.norm(p0)) * 1e-3))

        def f(x):
            if with_rotation:
                return _project(K=K, R_cam_to_runway=_rotvec_to_R(x[:3]) @ R0, p_cam_runway_m=p0 + x[3:],
                                P_runway_m=P).ravel()
            return _project(K=K, R_cam_to_runway=R0, p_cam_runway_m=p0 + x, P_runway_m=P).ravel()
        J[:, k] = (f(dp) - f(-dp)) / (2 * dp[k])
    return J


@pytest.mark.parametrize("range_m", [60.0, 200.0])
@pytest.mark.parametrize("idx", [[0, 1], [1, 2, 3]])
@pytest.mark.parametrize("noisy", [False, True])
def test_ground_ray_attitude_jacobian_matches_differencing_the_fix(range_m, idx, noisy):
    """The fix's d p_body / d (roll, pitch, yaw) from the implicit function theorem against central differences of
    whole fixes recomputed at perturbed attitudes: to 1e-4 with exact pixels, to 5 % of the largest entry with the
    pixel noise (the first-order formula drops the residual's curvature: 3 % at 200 m with 3 markers, 0.2 m of
    fix for a 1 deg bias, against metres of along-track noise there), and large where it must be."""
    cam, layout, p_body, R = setup(range_m=range_m)
    rng = np.random.default_rng(7) if noisy else None
    dets = detections(cam, layout, p_body, R, idx=idx, rng=rng)
    euler = np.array([math.atan2(R[2, 1], R[2, 2]), -math.asin(R[2, 0]), math.atan2(R[1, 0], R[0, 0])])
    assert np.allclose(euler_R(*euler), R, atol=1e-12)
    fix = estimate_pose(dets, cam, layout, attitude=R)
    assert fix.method == "ground_rays"
    J = np.asarray(fix.J_p_attitude_m_per_rad)
    h = 1e-5
    J_fd = np.empty((3, 3))
    for k in range(3):
        up, dn = euler.copy(), euler.copy()
        up[k] += h
        dn[k] -= h
        f_up = estimate_pose(dets, cam, layout, attitude=euler_R(*up))
        f_dn = estimate_pose(dets, cam, layout, attitude=euler_R(*dn))
        J_fd[:, k] = (np.asarray(f_up.p_body_runway_m) - np.asarray(f_dn.p_body_runway_m)) / (2 * h)
    scale = np.abs(J_fd).max()
    assert scale > 0.5 * range_m                       # a radian of attitude moves the fix by about the range
    assert np.abs(J - J_fd).max() <= (5e-2 if noisy else 1e-4) * scale, (J, J_fd)


@pytest.mark.parametrize("method_idx", [None, [0, 1, 3]])
def test_nees_is_chi2_3_with_hidden_part_sigmas_along_tilted_axes(method_idx):
    """Centres displaced along tilted blob axes by the detector's hidden-part sigmas (one marker 3 px along a
    major axis at 20 deg, one 1 px across it): the fix's sandwich covariance still gives chi2(3) NEES, and it
    is larger than the covariance the noise floor alone would give."""
    cam, layout, p_body, R = setup(range_m=150.0)
    rng = np.random.default_rng(12)
    shape = {0: (3.0, 0.2, math.radians(20.0)), 1: (0.4, 1.0, math.radians(-35.0))}
    N = 300
    nees, widened = [], []
    for _ in range(N):
        dets = []
        for k, d in enumerate(detections(cam, layout, p_body, R, idx=method_idx, rng=rng)):
            if k in shape:
                sa, sb, ang = shape[k]
                c, s = math.cos(ang), math.sin(ang)
                ea, eb = rng.normal(0, sa), rng.normal(0, sb)
                d = dataclasses.replace(d, u_px=d.u_px + c * ea - s * eb, v_px=d.v_px + s * ea + c * eb,
                                        shape_sigma_major_px=sa, shape_sigma_minor_px=sb, major_axis_angle_rad=ang)
            dets.append(d)
        fix = estimate_pose(dets, cam, layout, attitude=R if method_idx else None)
        plain = estimate_pose([dataclasses.replace(d, shape_sigma_major_px=math.nan) for d in dets], cam, layout,
                              attitude=R if method_idx else None)
        e = fix.p_body_runway_m - p_body
        nees.append(float(e @ np.linalg.solve(fix.cov_runway_m2, e)))
        widened.append(np.trace(fix.cov_runway_m2) / np.trace(plain.cov_runway_m2))
    nees = np.array(nees)
    lo, hi = stats.chi2.ppf([0.025, 0.975], 3 * N) / N
    assert lo <= nees.mean() <= hi, (nees.mean(), lo, hi)
    a, b = stats.chi2.ppf([0.025, 0.975], 3)
    assert 0.91 <= np.mean((nees >= a) & (nees <= b)) <= 0.99
    assert np.median(widened) > 1.5, np.median(widened)


def test_repeated_colours_four_markers_on_one_line_need_the_attitude():
    """Four of an 8-marker layout's right-hand markers (blue, red, blue, red in a line): planar PnP is undetermined
    (None without an attitude, where the solver used to fail inside SVD); with the attitude the ground rays fix
    the position."""
    cam, layout, p_body, R = setup(markers=8, range_m=100.0)
    dets = detections(cam, layout, p_body, R, idx=[1, 3, 5, 7])
    assert estimate_pose(dets, cam, layout) is None
    fix = estimate_pose(dets, cam, layout, R)
    assert fix is not None and fix.method == "ground_rays" and fix.n_markers == 4
    assert np.allclose(fix.p_body_runway_m, p_body, atol=1e-6)


@pytest.mark.parametrize("markers", [6, 8])
def test_refining_the_two_best_identity_hypotheses_gives_the_exhaustive_fix(markers):
    """With repeated colours the hypotheses are ranked by their unrefined IPPE cost and the best two refined: on
    random subsets of 4 or more noisy markers from 100 to 400 m, with and without the attitude, the very fix
    (position and covariance, bit for bit) of refining every hypothesis."""
    rng = np.random.default_rng(7)
    checked, errors = 0, []
    for range_m in (100.0, 200.0, 400.0):
        cam, layout, p_body, R = setup(markers=markers, range_m=range_m)
        for trial in range(12):
            idx = sorted(rng.choice(markers, size=int(rng.integers(4, markers + 1)), replace=False))
            dets = detections(cam, layout, p_body, R, idx=idx, rng=rng)
            att = R if trial % 2 else None
            pruned = estimate_pose(dets, cam, layout, att)
            every = estimate_pose(dets, cam, layout, att, params=PoseParams(refined_assignments=512))
            assert (pruned is None) == (every is None), (range_m, idx)
            if pruned is not None:
                assert np.array_equal(pruned.p_body_runway_m, every.p_body_runway_m), (range_m, idx)
                assert np.array_equal(pruned.cov_runway_m2, every.cov_runway_m2)
                errors.append(float(np.linalg.norm(np.asarray(pruned.p_body_runway_m) - p_body)) / range_m)
                checked += 1
    assert checked >= 24
    assert np.median(errors) < 0.015           # of the range (measured 0.008-0.009; a far wrong identity: 0.22)
