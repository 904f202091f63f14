"""The one pinhole camera model shared by the renderer and by vision.

Frames: ``body`` is FRD (x nose, y right wing, z down); ``cam`` is the OpenCV
camera frame (x right in the image, y down in the image, z along the optical
axis); ``runway`` is x along the runway, y right, z down (see sim.messages).

The OpenGL camera convention (x right, y up, looking along -z) appears in
exactly one function, :func:`gl_pose_from_cv`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from sim.camera_params import CameraParams


def srgb_decode_lut() -> np.ndarray:
    """(256,) float32 linear radiance (of white: 1) of each 8-bit sRGB code, the exact curve (IEC 61966-2-1:
    c / 12.92 up to 0.04045, ((c + 0.055) / 1.055)**2.4 above): the sensor's transfer curve, which the renderer
    encodes and vision decodes."""
    c = np.arange(256, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


def gl_pose_from_cv(R_cam_to_world: np.ndarray, p_cam_world_m: np.ndarray) -> np.ndarray:
    """4x4 OpenGL camera pose (camera-to-world) from an OpenCV camera pose.

    OpenGL's camera looks along its -z with y up; OpenCV's along +z with y
    down.  The two differ by a rotation of pi about the camera x axis:
    ``R_gl = R_cv @ diag(1, -1, -1)``.  This is the only place in the project
    where that conversion is made.
    """
    pose = np.eye(4)
    pose[:3, :3] = R_cam_to_world @ np.diag([1.0, -1.0, -1.0])
    pose[:3, 3] = p_cam_world_m
    return pose


def _read_only(array: np.ndarray) -> np.ndarray:
    array.flags.writeable = False
    return array


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics and airframe mount of the onboard camera.

    Pixel coordinates: u to the right, v down, (0, 0) the top-left corner of the
    top-left pixel, so the centre of pixel (i, j) is (i + 0.5, j + 0.5) and the
    principal point of a centred camera is (width / 2, height / 2).
    """

    width_px: int
    height_px: int
    fov_h_deg: float                # horizontal field of view
    p_cam_body_m: tuple[float, float, float]  # mount position relative to the CG, body axes
    pitch_deg: float                # optical axis elevation above the body x axis

    @classmethod
    def from_params(cls, params: CameraParams) -> "PinholeCamera":
        return cls(width_px=params.width, height_px=params.height, fov_h_deg=params.fov_deg,
                   p_cam_body_m=(params.mount_x_m, params.mount_y_m, params.mount_z_m), pitch_deg=params.pitch_deg)

    # Derived quantities are computed once per camera (the pose code asks for them thousands of times per
    # run); cached arrays are read-only, as the camera itself is immutable.
    @cached_property
    def fx_px(self) -> float:
        return 0.5 * self.width_px / math.tan(math.radians(self.fov_h_deg) / 2.0)

    @property
    def fy_px(self) -> float:
        return self.fx_px  # square pixels

    @property
    def fov_v_deg(self) -> float:
        return math.degrees(2.0 * math.atan(0.5 * self.height_px / self.fy_px))

    @cached_property
    def K(self) -> np.ndarray:
        return _read_only(np.array([[self.fx_px, 0.0, self.width_px / 2.0],
                                    [0.0, self.fy_px, self.height_px / 2.0],
                                    [0.0, 0.0, 1.0]]))

    @cached_property
    def K_inv(self) -> np.ndarray:
        """K^-1: pixel (u, v, 1) -> ray direction in camera axes (z = 1)."""
        return _read_only(np.linalg.inv(self.K))

    @cached_property
    def R_cam_to_body(self) -> np.ndarray:
        """Columns: the camera's x, y, z axes in body axes.

        With zero pitch the optical axis is the body x axis, image right is body
        y and image down is body z.  A positive pitch raises the optical axis
        (towards body -z).
        """
        th = math.radians(self.pitch_deg)
        z_cam = np.array([math.cos(th), 0.0, -math.sin(th)])
        x_cam = np.array([0.0, 1.0, 0.0])
        y_cam = np.cross(z_cam, x_cam)
        return _read_only(np.column_stack([x_cam, y_cam, z_cam]))

    def pose_in_runway(self, *, R_body_to_runway: np.ndarray, p_body_runway_m: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Camera orientation (cam -> runway) and position in the runway frame."""
        R_cam_to_runway = R_body_to_runway @ self.R_cam_to_body
        p_cam_runway_m = p_body_runway_m + R_body_to_runway @ np.asarray(self.p_cam_body_m)
        return R_cam_to_runway, p_cam_runway_m

    def body_position_from_camera(self, *, R_body_to_runway: np.ndarray, p_cam_runway_m: np.ndarray) -> np.ndarray:
        """CG position in the runway frame given the camera position and the attitude."""
        return p_cam_runway_m - R_body_to_runway @ np.asarray(self.p_cam_body_m)

    def project(self, points_runway_m: np.ndarray, *, R_cam_to_runway: np.ndarray, p_cam_runway_m: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (N, 2) of runway-frame points (N, 3), and a mask of those in front of the camera."""
        pts = np.atleast_2d(points_runway_m)
        p_cam = (pts - p_cam_runway_m) @ R_cam_to_runway  # rows: R^T (p - c)
        z = p_cam[:, 2]
        in_front = z > 1e-6
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.fx_px * p_cam[:, 0] / z + self.width_px / 2.0
            v = self.fy_px * p_cam[:, 1] / z + self.height_px / 2.0
        return np.column_stack([u, v]), in_front

    def in_image(self, uv: np.ndarray, *, margin_px: float = 0.0) -> np.ndarray:
        return ((uv[:, 0] >= margin_px) & (uv[:, 0] < self.width_px - margin_px)
                & (uv[:, 1] >= margin_px) & (uv[:, 1] < self.height_px - margin_px))
