"""The vision block of the closed loop: one camera frame in, detections and a position fix out.

Per frame: predict where the markers should appear from the navigation estimate
and the measured attitude (a ``DetectionHint``, used only while the estimate is
tight enough for the prediction to mean something), detect the markers, and
compute the fix with ``estimate_pose`` using the measured attitude.  A frame
with no usable detection gives no fix: a missing update, never made-up data.
When the estimate is tight and puts every marker out of the image (on the
rollout past the last pair, say), the frame is not searched at all
(``VisionResult.searched`` False): a whole-frame search there costs 6 ms and
can find only false markers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from sim.messages import CameraFrame, MarkerDetection, NavEstimate, PoseFix, frozen_array
from vision.camera_model import PinholeCamera
from vision.detector import DetectionHint, PredictedMarker, detect_markers
from vision.layout import MarkerLayout
from vision.pose import estimate_pose


@dataclass(frozen=True)
class VisionBlockParams:
    """When the detector is given a hint, and how the attitude's uncertainty enters the fix."""

    hint_max_sigma_m: float = 3.0    # largest horizontal 1-sigma of the estimate for which markers are predicted, m
    hint_margin_px: float = 12.0     # search window margin around a predicted marker, px


@dataclass(frozen=True)
class VisionResult:
    t_s: float
    detections: tuple[MarkerDetection, ...]
    fix: PoseFix | None
    used_hint: bool        # the search was confined to the predicted windows
    searched: bool = True  # False: the estimate put every marker out of view and the frame was not searched


class VisionBlock:
    def __init__(self, *, camera: PinholeCamera, layout: MarkerLayout, attitude_noise_sigma_rad: np.ndarray,
                 params: VisionBlockParams = VisionBlockParams()):
        """``attitude_noise_sigma_rad``: 1-sigma of the white noise on the measured (roll, pitch, yaw), rad; the
        sensor's bias is the navigation filter's state, not fix noise (see :meth:`_with_attitude_uncertainty`)."""
        self.camera, self.layout, self.params = camera, layout, params
        self.attitude_var_rad2 = np.asarray(attitude_noise_sigma_rad, dtype=float) ** 2

    def _with_attitude_uncertainty(self, fix: PoseFix) -> PoseFix:
        """Ground-ray fixes hang on the attitude: the attitude's white noise enters their covariance through the
        fix's J = d p / d (roll, pitch, yaw) (``J_p_attitude_m_per_rad``, from :func:`vision.pose.estimate_pose`),
        J diag(sigma^2) J^T.

        The attitude sensor's bias moves every fix by the same J b: a 1 deg heading bias at 300 m is 5 m
        across the runway in every frame.  Added to each fix's covariance it would be averaged away over many
        fixes as if independent; with J the filter holds it as one state (guidance/estimator.py).
        """
        J = np.asarray(fix.J_p_attitude_m_per_rad)
        cov = np.asarray(fix.cov_runway_m2) + J @ np.diag(self.attitude_var_rad2) @ J.T
        return replace(fix, cov_runway_m2=frozen_array(cov, (3, 3)))

    def _hint(self, *, nav: NavEstimate, R_body_to_runway: np.ndarray) -> DetectionHint | None | bool:
        """Where the estimate puts the markers: a DetectionHint with their predicted windows; False when the
        estimate is tight and puts every marker out of the image (beyond the window margin, or behind the
        camera), so there is nothing to search for; None when the estimate is not tight enough to say."""
        sigma_h = math.sqrt(max(nav.cov_p_runway_m2[0, 0], nav.cov_p_runway_m2[1, 1]))
        if not math.isfinite(nav.t_last_fix_s) or not sigma_h <= self.params.hint_max_sigma_m:   # NaN: not tight
            return None
        R_c2r, p_cam = self.camera.pose_in_runway(R_body_to_runway=R_body_to_runway, p_body_runway_m=nav.p_runway_m)
        pts = self.layout.positions_runway_m
        uv, front = self.camera.project(pts, R_cam_to_runway=R_c2r, p_cam_runway_m=p_cam)
        depth = (pts - p_cam) @ R_c2r[:, 2]
        if not front.any():
            return False

        def margin_px(seen: np.ndarray) -> float:
            # the estimate's own position uncertainty, seen at the nearest of the markers ``seen``
            return self.params.hint_margin_px + self.camera.fx_px * 2.0 * sigma_h / float(depth[seen].min())
        diameter_m = np.array([m.diameter_m for m in self.layout.markers])
        radius_px = self.camera.fx_px * diameter_m / 2.0 / np.where(front, depth, np.inf)   # 0 behind the camera
        ok = front & self.camera.in_image(uv)
        if not ok.any():
            near = front & self.camera.in_image(uv, margin_px=-(margin_px(front) + radius_px))
            return None if near.any() else False
        margin = margin_px(ok)
        predicted = tuple(
            PredictedMarker(color=m.color, u_px=float(uv[i, 0]), v_px=float(uv[i, 1]), radius_px=float(radius_px[i]))
            for i, m in enumerate(self.layout.markers) if ok[i])
        return DetectionHint(predicted=predicted, search_margin_px=margin, camera=self.camera,
                             R_body_to_runway=R_body_to_runway)

    def process(self, frame: CameraFrame, *, R_body_to_runway: np.ndarray, nav: NavEstimate | None) -> VisionResult:
        """Detections and fix of one frame; ``R_body_to_runway`` is the measured attitude at the frame's capture
        (from the orientation sensor's roll, pitch and yaw), never the truth."""
        # Every search, windowed or not, tests each blob against the shape of a ground disc seen at its pixel
        # with the measured attitude (and, in a predicted window, against the predicted size): a fragment of a
        # marker (a washed-out or cut one) has a biased centre.
        shape_only = DetectionHint(camera=self.camera, R_body_to_runway=R_body_to_runway)
        hint = None if nav is None else self._hint(nav=nav, R_body_to_runway=R_body_to_runway)
        if hint is False:       # the tight estimate puts every marker out of view: nothing to search for
            return VisionResult(t_s=frame.t_s, detections=(), fix=None, used_hint=False, searched=False)
        detections = detect_markers(frame.image_rgb, hint=hint or shape_only, t_s=frame.t_s)
        if hint is not None and not detections:
            detections = detect_markers(frame.image_rgb, hint=shape_only, t_s=frame.t_s)  # lost the track: search
            hint = None                                                                   # the whole frame
        fix = estimate_pose(detections, self.camera, self.layout, attitude=R_body_to_runway)
        if fix is not None and fix.method == "ground_rays":
            fix = self._with_attitude_uncertainty(fix)
        return VisionResult(t_s=frame.t_s, detections=tuple(detections), fix=fix, used_hint=hint is not None)
