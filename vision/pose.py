"""Position fix from detected markers: planar PnP (>= 4 markers) or attitude-aided ground rays (2-3).

:func:`estimate_pose` returns a :class:`sim.messages.PoseFix` with the camera
and CG positions in the runway frame and the covariance of the CG position,
or ``None`` when the geometry does not determine the position.

* Identities: a detection can only be a layout marker of its colour.  With 6
  or 8 markers colours repeat, so every consistent assignment is solved and
  the one with the smallest weighted reprojection error wins (and, with an
  attitude, the PnP rotation must agree with it).  With 4 or more markers and
  several assignments, each is first ranked by its unrefined IPPE solutions'
  weighted reprojection cost; only the ``refined_assignments`` best are refined
  (the rest too where none of those passes the checks).  A wrong identity
  reprojects tens to hundreds of pixels off, the refinement moves a right one's
  cost by a fraction of a pixel: the same fix at a fraction of the work.
* >= 4 markers: ``cv2.solvePnPGeneric(..., SOLVEPNP_IPPE)`` (two solutions
  of the planar problem, the better reprojection kept), refined with
  ``cv2.solvePnPRefineLM`` and then on the weighted cost (below).
* 2-3 markers and a known attitude (R_body_to_runway): the camera
  orientation is known, so each marker's ray ``p_cam + lambda d_i`` must pass
  through the marker on the ground plane z = 0; linear least squares for
  ``p_cam`` then Gauss-Newton on the pixel residuals.
* Covariance: each centre's 2x2 pixel covariance is the noise floor
  s_i = max(sigma_min_px, sigma_per_radius radius_i) per coordinate plus the
  detector's hidden-part sigmas along the blob's axes
  (``MarkerDetection.shape_sigma_*``, :class:`vision.detector.CentreBiasParams`):

      C_i = s_i^2 I + R(angle_i) diag(sigma_major_i^2, sigma_minor_i^2) R(angle_i)^T

  The solution weighs each coordinate by W = diag(1 / diag(C)); with A the
  Jacobian of the projected pixels w.r.t. the unknowns (rotation perturbation
  and camera position for PnP, camera position for ground rays), its first-order
  covariance is the sandwich

      Cov = (A^T W A)^-1 A^T W C W A (A^T W A)^-1       (C = blockdiag(C_i))

  which is ``(A^T W A)^-1`` when every C_i is diagonal (no hidden part, or
  one along the image axes).  The CG covariance adds the lever arm of the
  camera mount through the rotation uncertainty.
* Ground-ray fixes hang on the attitude: the fix carries ``J_p_attitude_m_per_rad``
  = d p_body / d (roll, pitch, yaw), from the Gauss-Newton solution by the
  implicit function theorem (:func:`_ground_ray_attitude_jacobian`).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from sim.messages import MarkerDetection, PoseFix, frozen_array
from vision.camera_model import PinholeCamera
from vision.layout import MarkerLayout


@dataclass(frozen=True)
class PoseParams:
    sigma_min_px: float = 0.5        # pixel noise floor of a marker centre (per coordinate)
    sigma_per_radius: float = 0.03   # ... growing with the apparent radius (centroid bias of big blobs)
    max_condition: float = 1e12      # information matrices worse than this are under-determined
    attitude_tolerance_deg: float = 10.0  # PnP rotation must agree with a given attitude within this
    max_assignments: int = 512       # cap on identity hypotheses with repeated colours
    refined_assignments: int = 2     # PnP: hypotheses refined, the best by unrefined cost (>= 1; module docstring)

    def __post_init__(self):
        if self.refined_assignments < 1:
            raise ValueError(f"PoseParams.refined_assignments = {self.refined_assignments}: refine at least one "
                             f"identity hypothesis (default 2)")


def _weighted_cost(w: np.ndarray, res: np.ndarray) -> float:
    """sum w r^2 over the residuals ``res`` ((N, 2) pixels, flattened as the weights ``w``)."""
    return float(np.sum(w * res.ravel() ** 2))


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0.0]])


def _rotvec_to_R(w: np.ndarray) -> np.ndarray:
    R, _ = cv2.Rodrigues(np.asarray(w, dtype=np.float64).reshape(3, 1))
    return R


def _project(*, K: np.ndarray, R_cam_to_runway: np.ndarray, p_cam_runway_m: np.ndarray, P_runway_m: np.ndarray
             ) -> np.ndarray:
    """(N, 2) pixels of the runway-frame points ``P_runway_m`` seen by the camera at ``p_cam_runway_m``."""
    pc = (P_runway_m - p_cam_runway_m) @ R_cam_to_runway
    return np.column_stack([K[0, 0] * pc[:, 0] / pc[:, 2] + K[0, 2], K[1, 1] * pc[:, 1] / pc[:, 2] + K[1, 2]])


def _jacobian(*, K, R0, p0, P, with_rotation: bool) -> np.ndarray:
    """d(uv, flattened)/d(dtheta, p), analytic; R = exp(dtheta) R0 is a runway-frame perturbation.

    With v = P - p and pc = R^T v (camera frame), u = fx pc_x / pc_z + cx, v = fy pc_y / pc_z + cy:

        d(u, v)/d pc = [[fx / z, 0, -fx x / z^2], [0, fy / z, -fy y / z^2]]
        d pc / d p = -R0^T,        d pc / d dtheta = R0^T [v]x   (exp(-[dtheta]x) v = v + v x dtheta)

    Rows alternate u, v per marker, as ``_project(...).ravel()``.
    """
    V = P - p0                                   # (N, 3) camera-to-marker vectors, runway frame
    pc = V @ R0                                  # rows: R0^T v
    x, y, z = pc[:, 0], pc[:, 1], pc[:, 2]
    fx, fy = K[0, 0], K[1, 1]
    D = np.zeros((len(P), 2, 3))                 # d(u, v)/d pc per marker
    D[:, 0, 0] = fx / z
    D[:, 0, 2] = -fx * x / z ** 2
    D[:, 1, 1] = fy / z
    D[:, 1, 2] = -fy * y / z ** 2
    DRt = D @ R0.T                               # d(u, v)/d v in runway axes: D R0^T
    J_p = -DRt
    if not with_rotation:
        return J_p.reshape(2 * len(P), 3)
    # d(R0^T v')/d dtheta = R0^T [v]x, per marker
    J_theta = DRt @ np.array([_skew(v) for v in V])
    return np.concatenate([J_theta, J_p], axis=2).reshape(2 * len(P), 6)


def _pixel_covariances(dets, params: PoseParams) -> np.ndarray:
    """(N, 2, 2) covariance of each detection's centre, px^2 (module docstring, Covariance)."""
    C = np.zeros((len(dets), 2, 2))
    for i, d in enumerate(dets):
        s = max(params.sigma_min_px, params.sigma_per_radius * d.radius_px)
        C[i] = s * s * np.eye(2)
        if math.isfinite(d.shape_sigma_major_px) and math.isfinite(d.shape_sigma_minor_px):
            c, sn = math.cos(d.major_axis_angle_rad), math.sin(d.major_axis_angle_rad)
            Rm = np.array([[c, -sn], [sn, c]])
            C[i] += Rm @ np.diag([d.shape_sigma_major_px ** 2, d.shape_sigma_minor_px ** 2]) @ Rm.T
    return C


def _assignments(*, dets, layout: MarkerLayout, limit: int):
    """All injective maps detection -> layout marker index with matching colours."""
    cands = [[m.index for m in layout.markers if m.color == d.color] for d in dets]
    if any(not c for c in cands):
        return
    count = 0
    for combo in itertools.product(*cands):
        if len(set(combo)) == len(combo):
            yield combo
            count += 1
            if count >= limit:
                return


def _select(dets: list[MarkerDetection], layout: MarkerLayout) -> list[MarkerDetection]:
    """Keep at most as many detections per colour as the layout has markers of it (best scores)."""
    out = []
    for color in dict.fromkeys(layout.colors):  # ordered: set order depends on PYTHONHASHSEED
        ds = sorted((d for d in dets if d.color == color), key=lambda d: -d.score)
        out.extend(ds[:layout.colors.count(color)])
    return out


def _rot_angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return math.degrees(math.acos(float(np.clip(c, -1.0, 1.0))))


def _weighted_refine(*, K, P, uv, w, R_c2w, p_cam, iterations: int = 5):
    """Gauss-Newton on the weighted reprojection cost sum w r^2 from (R_c2w, p_cam), with the analytic Jacobian
    of :func:`_jacobian` (R = exp(dtheta) R0); a step is taken only if it lowers the cost.  OpenCV's LM
    minimises the unweighted cost: where one marker's centre is far less certain than the others' (a hidden
    part), the weighted minimum is the estimate whose covariance :func:`estimate_pose` reports."""
    res = _project(K=K, R_cam_to_runway=R_c2w, p_cam_runway_m=p_cam, P_runway_m=P) - uv
    cost = _weighted_cost(w, res)
    for _ in range(iterations):
        J = _jacobian(K=K, R0=R_c2w, p0=p_cam, P=P, with_rotation=True)
        try:
            step = np.linalg.solve(J.T @ (w[:, None] * J), -J.T @ (w * res.ravel()))
        except np.linalg.LinAlgError:
            break
        R_new, p_new = _rotvec_to_R(step[:3]) @ R_c2w, p_cam + step[3:]
        res_new = _project(K=K, R_cam_to_runway=R_new, p_cam_runway_m=p_new, P_runway_m=P) - uv
        cost_new = _weighted_cost(w, res_new)
        if not cost_new < cost:
            break
        R_c2w, p_cam, res, cost = R_new, p_new, res_new, cost_new
    return R_c2w, p_cam, res


def _ippe(*, K, P, uv) -> list[tuple[np.ndarray, np.ndarray]]:
    """The two solutions (rvec, tvec, world to camera) of the planar problem, unrefined (IPPE)."""
    obj = P.astype(np.float64).reshape(-1, 1, 3)
    img = uv.astype(np.float64).reshape(-1, 1, 2)
    try:
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, K, None, flags=cv2.SOLVEPNP_IPPE)
    except cv2.error:
        return []
    return list(zip(rvecs[:n], tvecs[:n]))


def _camera_pose(rv, tv) -> tuple[np.ndarray, np.ndarray]:
    """(R_cam_to_runway, p_cam_runway_m) from OpenCV's world-to-camera rvec, tvec."""
    R_c2w = _rotvec_to_R(rv).T
    return R_c2w, (-R_c2w @ tv).ravel()


def _solve_pnp(*, K, P, uv, w, solutions=None):
    """Each IPPE solution (``solutions``: those of :func:`_ippe`, computed here if not given) refined by LM,
    then by weighted Gauss-Newton (:func:`_weighted_refine`): [(R_cam_to_runway, p_cam_runway, residuals)]."""
    obj = P.astype(np.float64).reshape(-1, 1, 3)
    img = uv.astype(np.float64).reshape(-1, 1, 2)
    sols = []
    for rv, tv in (_ippe(K=K, P=P, uv=uv) if solutions is None else solutions):
        rv, tv = cv2.solvePnPRefineLM(obj, img, K, None, rv.copy(), tv.copy())
        R_c2w, p_cam = _camera_pose(rv, tv)
        sols.append(_weighted_refine(K=K, P=P, uv=uv, w=w, R_c2w=R_c2w, p_cam=p_cam))
    return sols


def _collinear(P: np.ndarray) -> bool:
    """Whether ground points (N, 3), z = 0, lie on one line: the smaller singular value of their centred
    horizontal positions under 1e-6 of the larger (a 4-marker rectangle's is its width)."""
    s = np.linalg.svd(P[:, :2] - P[:, :2].mean(axis=0), compute_uv=False)
    return bool(s[1] <= 1e-6 * s[0])


def _ranked_assignments(*, combos, P_all, K, uv, w, keep: int):
    """PnP identity hypotheses in the order to refine them: (combo, its IPPE solutions), the ``keep`` with the
    lowest unrefined weighted reprojection cost first, then the rest (tried only if none of the first pass).
    One hypothesis is returned as it is."""
    if len(combos) <= 1:
        return [(c, None) for c in combos], len(combos)
    scored = []
    for order, combo in enumerate(combos):
        P = P_all[list(combo)]
        solutions = _ippe(K=K, P=P, uv=uv)
        costs = [_weighted_cost(w, _project(K=K, R_cam_to_runway=R, p_cam_runway_m=p, P_runway_m=P) - uv)
                 for R, p in (_camera_pose(rv, tv) for rv, tv in solutions)]
        scored.append((min(costs, default=math.inf), order, combo, solutions))
    scored.sort(key=lambda item: item[:2])
    return [(combo, solutions) for _, _, combo, solutions in scored], keep


def _ground_rays(camera: PinholeCamera, *, R_c2w, P, uv, w):
    """Camera position with known orientation: linear LS on ray/marker collinearity, then Gauss-Newton."""
    K, Kinv = camera.K, camera.K_inv
    rows, rhs = [], []
    for Pi, (u, v) in zip(P, uv):
        d = R_c2w @ (Kinv @ np.array([u, v, 1.0]))
        d /= np.linalg.norm(d)
        S = _skew(d)
        rows.append(S)
        rhs.append(S @ Pi)
    A = np.vstack(rows)
    p, *_ = np.linalg.lstsq(A, np.concatenate(rhs), rcond=None)
    for _ in range(10):
        r = (_project(K=K, R_cam_to_runway=R_c2w, p_cam_runway_m=p, P_runway_m=P) - uv).ravel()
        J = _jacobian(K=K, R0=R_c2w, p0=p, P=P, with_rotation=False)
        step = np.linalg.solve(J.T @ (w[:, None] * J), -J.T @ (w * r))
        p = p + step
        if np.linalg.norm(step) < 1e-9 * max(1.0, np.linalg.norm(p)):
            break
    return p, _project(K=K, R_cam_to_runway=R_c2w, p_cam_runway_m=p, P_runway_m=P) - uv


def _ground_ray_attitude_jacobian(*, A_rot, A_p, info, w, R_body_to_runway, p_cam_body_m) -> np.ndarray:
    """d p_body / d (roll, pitch, yaw) of a ground-ray fix, m/rad (3x3).

    At the weighted least-squares solution p the normal equations A_p^T W r(p, a) = 0 hold for every attitude
    a near the measured one; to first order in the residual (the pixel noise),

        dp_cam / da = -(A_p^T W A_p)^-1 A_p^T W A_th E,    p_body = p_cam - R(a) l,
        dp_body / da = dp_cam / da + [R(a) l]x E

    with A_p, A_th (``A_rot``) the pixel Jacobians of :func:`_jacobian` at the solution (camera position;
    runway-frame rotation perturbation), ``info`` = A_p^T W A_p (the fix's information, already formed for
    its covariance), l the camera's lever arm in the body and E the map from (roll, pitch, yaw) increments of
    R = Rz(yaw) Ry(pitch) Rx(roll) to that perturbation: its columns are the roll axis R e_x, the pitch axis
    Rz(yaw) e_y = R Rx(roll)^T e_y and the yaw axis e_z.  One linear solve, where differencing the fix took
    three to six more fixes.
    """
    R = np.asarray(R_body_to_runway, dtype=np.float64)
    roll_rad = math.atan2(R[2, 1], R[2, 2])
    E = np.column_stack([R[:, 0], R @ np.array([0.0, math.cos(roll_rad), -math.sin(roll_rad)]),
                         np.array([0.0, 0.0, 1.0])])
    dp_cam = -np.linalg.solve(info, (w[:, None] * A_p).T @ (A_rot @ E))
    return dp_cam + _skew(R @ np.asarray(p_cam_body_m, dtype=np.float64)) @ E


def estimate_pose(detections: list[MarkerDetection], camera: PinholeCamera, layout: MarkerLayout,
                  attitude: np.ndarray | None = None, *, params: PoseParams = PoseParams()) -> PoseFix | None:
    """Position fix from one frame's detections (see the module docstring).

    ``attitude``: R_body_to_runway (3x3), needed with fewer than 4 markers.
    Returns None when fewer than 2 usable markers are detected, when fewer
    than 4 are detected and no attitude is given, or when the geometry is
    degenerate (all markers on one line through the camera, etc.).
    """
    dets = _select(list(detections), layout)
    n = len(dets)
    if n < 2 or (n < 4 and attitude is None):
        return None
    K = camera.K
    uv = np.array([[d.u_px, d.v_px] for d in dets])
    C_px = _pixel_covariances(dets, params)
    w = 1.0 / np.diagonal(C_px, axis1=1, axis2=2).ravel()      # u, v per marker, as the Jacobian's rows
    P_all = layout.positions_runway_m
    R_att = None
    if attitude is not None:
        R_att = np.asarray(attitude, dtype=np.float64) @ camera.R_cam_to_body
    best = None
    combos = list(_assignments(dets=dets, layout=layout, limit=params.max_assignments))
    # planar PnP needs markers off one line; where an assignment puts them on one (four of an 8-marker layout's
    # one side), only the ground rays with an attitude determine the position
    on_a_line, planar = [], []
    for c in combos:
        (on_a_line if n < 4 or _collinear(P_all[list(c)]) else planar).append(c)
    if n >= 4:
        ranked, first = _ranked_assignments(combos=planar, P_all=P_all, K=K, uv=uv, w=w,
                                            keep=params.refined_assignments)
        for rank, (combo, solutions) in enumerate(ranked):
            if rank == first and best is not None:
                break                    # a refined hypothesis among the best passed: the rest reproject worse
            P = P_all[list(combo)]
            for R_c2w, p_cam, res in _solve_pnp(K=K, P=P, uv=uv, w=w, solutions=solutions):
                if R_att is not None and _rot_angle_deg(R_c2w, R_att) > params.attitude_tolerance_deg:
                    continue
                if (p_cam[2] >= 0) or np.any(((P - p_cam) @ R_c2w)[:, 2] <= 0):
                    continue  # camera below the ground or markers behind it
                cost = _weighted_cost(w, res)
                if best is None or cost < best[0]:
                    best = (cost, R_c2w, p_cam, P, "pnp")
    if best is None and R_att is not None:
        for combo in on_a_line:
            P = P_all[list(combo)]
            p_cam, res = _ground_rays(camera, R_c2w=R_att, P=P, uv=uv, w=w)
            if p_cam[2] >= 0 or np.any(((P - p_cam) @ R_att)[:, 2] <= 0):
                continue
            cost = _weighted_cost(w, res)
            if best is None or cost < best[0]:
                best = (cost, R_att, p_cam, P, "ground_rays")
    if best is None:
        return None
    _, R_c2w, p_cam, P, method = best
    with_rot = method == "pnp"
    # with the rotation columns either way: PnP estimates the rotation, a ground-ray fix's lever arm on the
    # attitude needs them (below); its own unknowns are the position columns
    J_full = _jacobian(K=K, R0=R_c2w, p0=p_cam, P=P, with_rotation=True)
    J = J_full if with_rot else np.ascontiguousarray(J_full[:, 3:])
    WJ = w[:, None] * J
    info = J.T @ WJ
    if np.linalg.cond(info) > params.max_condition:
        return None
    info_inv = np.linalg.inv(info)
    meat = sum(WJ[2 * i:2 * i + 2].T @ C_px[i] @ WJ[2 * i:2 * i + 2] for i in range(n))
    cov = info_inv @ meat @ info_inv
    cov = 0.5 * (cov + cov.T)
    R_b2r = np.asarray(attitude, dtype=np.float64) if attitude is not None else R_c2w @ camera.R_cam_to_body.T
    p_body = camera.body_position_from_camera(R_body_to_runway=R_b2r, p_cam_runway_m=p_cam)
    if with_rot:
        lever = R_b2r @ np.asarray(camera.p_cam_body_m)
        G = np.hstack([_skew(lever), np.eye(3)])  # p_body = p_cam - exp(dtheta) lever
        cov_body = G @ cov @ G.T
    else:
        cov_body = cov
    J_att = np.zeros((3, 3)) if with_rot else _ground_ray_attitude_jacobian(
        A_rot=J_full[:, :3], A_p=J, info=info, w=w, R_body_to_runway=R_b2r, p_cam_body_m=camera.p_cam_body_m)
    t_vals = [d.t_s for d in dets if not math.isnan(d.t_s)]
    t_s = t_vals[0] if t_vals else float("nan")
    return PoseFix(t_s=t_s, p_body_runway_m=frozen_array(p_body, (3,)), p_cam_runway_m=frozen_array(p_cam, (3,)),
                   cov_runway_m2=frozen_array(cov_body, (3, 3)), n_markers=n, method=method,
                   J_p_attitude_m_per_rad=frozen_array(J_att, (3, 3)))
