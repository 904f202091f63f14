"""Scoring the detector on the project's renderer: poses along the approach and flare, and ground truth.

Used by ``vision.calibrate`` (marker / background pixels of rendered frames),
``bench/bench_detector.py``, ``bench/bench_detection_range.py`` and the tests.

Ground truth comes from the shared :class:`~vision.camera_model.PinholeCamera`:
each marker's rim (a 5 m disc is drawn by the renderer as an area-matched
96-gon, so a finely sampled circle is exact to well under a pixel) is projected
with the frame's true camera pose and filled.  A marker is *scored* (required
to be found) only if its whole rim lies inside the image with
``border_margin_px`` to spare and its image is at least ``min_area_px`` large:
a marker cut by the image border has no unbiased centre, and the detector
rejects it.

Poses: :func:`glide_path_state` puts the camera on the scenario's glide path
(body pitch ``approach_pitch_deg``, the airframe's attitude on the approach);
:func:`flare_state` at a height above the runway with a nose-up pitch; both
with small jitter drawn from a passed Generator (:class:`PoseJitter`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from vision.camera_model import PinholeCamera
from vision.layout import MarkerLayout

RIM_SAMPLES = 192


@dataclass(frozen=True)
class PoseJitter:
    """1-sigma jitter of a sampled pose (normal, from the passed Generator)."""

    distance_m: float = 2.0
    lateral_m: float = 1.5
    height_m: float = 0.5
    roll_deg: float = 2.0
    pitch_deg: float = 1.0
    yaw_deg: float = 1.5


@dataclass(frozen=True)
class FlightAttitude:
    """Body attitudes used for sampling (measured by the lead in closed loop)."""

    approach_pitch_deg: float = -1.5   # body pitch on the 6 deg approach at 17 m/s
    flare_pitch_lo_deg: float = 0.0
    flare_pitch_hi_deg: float = 8.0
    flare_height_lo_m: float = 2.0
    flare_height_hi_m: float = 5.0
    touchdown_height_m: float = 0.5    # camera height at touchdown (gear on the runway)


@dataclass(frozen=True)
class RenderTruth:
    """Ground truth of one marker in one rendered frame (the fields vision.evaluate.score_image needs)."""

    color: str
    index: int
    u_px: float
    v_px: float
    bbox: tuple[int, int, int, int]             # x0, y0, x1, y1 of the full ellipse mask (exclusive end)
    mask: np.ndarray = field(repr=False)        # bool crop of the full (unoccluded) marker
    semi_major_px: float = 0.0
    semi_minor_px: float = 0.0
    visible_fraction: float = 1.0
    scored: bool = True
    in_view: bool = True                        # centre projects inside the image


@dataclass(frozen=True)
class TruthParams:
    border_margin_px: int = 2
    min_area_px: float = 4.0


def _rotation(*, roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    from sim.camera.approach import rotation_body_to_runway
    return rotation_body_to_runway(roll_rad=roll_rad, pitch_rad=pitch_rad, yaw_rad=yaw_rad)


def _state(scenario, *, p_cam_runway_m: np.ndarray, roll_deg: float, pitch_deg: float, yaw_deg: float):
    from sim.camera.approach import make_state
    roll, pitch, yaw = (math.radians(x) for x in (roll_deg, pitch_deg, yaw_deg))
    R = _rotation(roll_rad=roll, pitch_rad=pitch, yaw_rad=yaw)
    cam = PinholeCamera.from_params(scenario.camera)
    p_body = cam.body_position_from_camera(R_body_to_runway=R, p_cam_runway_m=p_cam_runway_m)
    V = scenario.guidance.approach_airspeed_mps
    gs = math.radians(scenario.guidance.glide_slope_deg)
    v = V * np.array([math.cos(gs), 0.0, math.sin(gs)])
    return make_state(p_runway_m=p_body, R_body_to_runway=R, v_runway_mps=v, roll_rad=roll, pitch_rad=pitch,
                      yaw_rad=yaw)


def glide_path_state(scenario, *, distance_m: float, rng: np.random.Generator | None = None,
                     jitter: PoseJitter = PoseJitter(), attitude: FlightAttitude = FlightAttitude()):
    """AircraftState with the camera on the glide path ``distance_m`` before the threshold (jittered if rng)."""
    j = (lambda s: float(rng.normal(0.0, s))) if rng is not None else (lambda s: 0.0)
    gs = math.radians(scenario.guidance.glide_slope_deg)
    d = distance_m + j(jitter.distance_m)
    height = max((scenario.guidance.aim_point_m + d) * math.tan(gs) + j(jitter.height_m),
                 attitude.touchdown_height_m)
    p = np.array([-d, j(jitter.lateral_m), -height])
    return _state(scenario, p_cam_runway_m=p, roll_deg=j(jitter.roll_deg),
                  pitch_deg=attitude.approach_pitch_deg + j(jitter.pitch_deg), yaw_deg=j(jitter.yaw_deg))


def flare_state(scenario, *, x_runway_m: float, height_m: float, pitch_deg: float,
                rng: np.random.Generator | None = None, jitter: PoseJitter = PoseJitter()):
    """AircraftState in the flare: camera ``height_m`` above the runway at ``x_runway_m`` beyond the threshold."""
    j = (lambda s: float(rng.normal(0.0, s))) if rng is not None else (lambda s: 0.0)
    p = np.array([x_runway_m + j(jitter.distance_m), j(jitter.lateral_m), -max(height_m, 0.3)])
    return _state(scenario, p_cam_runway_m=p, roll_deg=j(jitter.roll_deg), pitch_deg=pitch_deg + j(jitter.pitch_deg),
                  yaw_deg=j(jitter.yaw_deg))


def marker_truths(*, camera: PinholeCamera, layout: MarkerLayout, R_cam_to_runway: np.ndarray,
                  p_cam_runway_m: np.ndarray, occlusion: float = 0.0, occluded_markers: tuple[int, ...] = (),
                  params: TruthParams = TruthParams()) -> list[RenderTruth]:
    """Ground truth of every marker in front of the camera (scored or not)."""
    R = np.asarray(R_cam_to_runway, dtype=np.float64)
    p = np.asarray(p_cam_runway_m, dtype=np.float64)
    W, H = camera.width_px, camera.height_px
    a = np.linspace(0.0, 2.0 * math.pi, RIM_SAMPLES, endpoint=False)
    out = []
    for mk in layout.markers:
        c = np.asarray(mk.p_runway_m)
        r = mk.diameter_m / 2.0
        rim = np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a), np.zeros_like(a)])
        uv, front = camera.project(rim, R_cam_to_runway=R, p_cam_runway_m=p)
        if not front.all():
            continue
        cuv, _ = camera.project(c[None, :], R_cam_to_runway=R, p_cam_runway_m=p)
        lo = np.floor(uv.min(axis=0)).astype(int)
        hi = np.ceil(uv.max(axis=0)).astype(int) + 1
        x0, y0 = max(lo[0], 0), max(lo[1], 0)
        x1, y1 = min(hi[0], W), min(hi[1], H)
        if x1 <= x0 or y1 <= y0:
            continue
        mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
        pts = np.round((uv - [x0, y0]) * 16.0).astype(np.int32)
        # pixel (i, j) covers [i, i+1): shift by half a pixel so fillPoly samples pixel centres
        cv2.fillPoly(mask, [pts - 8], 1, lineType=cv2.LINE_8, shift=4)
        m = mask.astype(bool)
        area = float(m.sum())
        margin = params.border_margin_px
        inside = bool((uv[:, 0] >= margin).all() and (uv[:, 0] <= W - margin).all()
                      and (uv[:, 1] >= margin).all() and (uv[:, 1] <= H - margin).all())
        cov = np.cov(uv.T)
        ev = np.sqrt(np.maximum(np.linalg.eigvalsh(cov), 0.0)) * math.sqrt(2.0)   # rim points: var = a^2 / 2
        vis = 1.0 - occlusion if mk.index in occluded_markers else 1.0
        in_view = bool(0 <= cuv[0, 0] < W and 0 <= cuv[0, 1] < H)
        out.append(RenderTruth(color=mk.color, index=mk.index, u_px=float(cuv[0, 0]), v_px=float(cuv[0, 1]),
                               bbox=(x0, y0, x1, y1), mask=m, semi_major_px=float(ev[1]), semi_minor_px=float(ev[0]),
                               visible_fraction=vis, scored=inside and area >= params.min_area_px, in_view=in_view))
    return out


def frame_truths(scenario, frame, *, params: TruthParams = TruthParams()) -> list[RenderTruth]:
    """Ground truth for a CameraFrame rendered from ``scenario``."""
    im = scenario.imaging
    occ = im.occlusion if im.occlusion > 0.0 else 0.0
    return marker_truths(camera=PinholeCamera.from_params(scenario.camera), layout=MarkerLayout.from_runway(
        scenario.runway), R_cam_to_runway=np.asarray(frame.R_cam_to_runway), p_cam_runway_m=np.asarray(
        frame.p_cam_runway_m), occlusion=occ, occluded_markers=tuple(im.occluded_markers) if occ else (),
        params=params)


def predicted_hint(scenario, state, *, position_error_m: np.ndarray | None = None,
                   attitude_error_deg: float = 0.0, rng: np.random.Generator | None = None):
    """The DetectionHint a navigation filter would give: markers projected from a (perturbed) pose estimate.

    ``position_error_m`` is added to the true camera position; the attitude is
    rotated by ``attitude_error_deg`` about a random axis from ``rng``.
    """
    from vision.detector import DetectionHint, PredictedMarker
    cam = PinholeCamera.from_params(scenario.camera)
    layout = MarkerLayout.from_runway(scenario.runway)
    R_b = np.asarray(state.R_body_to_runway, dtype=np.float64)
    if attitude_error_deg and rng is not None:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R_b = cv2.Rodrigues(axis * math.radians(attitude_error_deg))[0] @ R_b
    R_c, p_c = cam.pose_in_runway(R_body_to_runway=R_b, p_body_runway_m=np.asarray(state.p_runway_m))
    if position_error_m is not None:
        p_c = p_c + np.asarray(position_error_m)
    preds = []
    for t in marker_truths(camera=cam, layout=layout, R_cam_to_runway=R_c, p_cam_runway_m=p_c):
        if t.in_view:
            preds.append(PredictedMarker(color=t.color, u_px=t.u_px, v_px=t.v_px, radius_px=t.semi_major_px))
    return DetectionHint(predicted=tuple(preds), camera=cam, R_body_to_runway=R_b)
