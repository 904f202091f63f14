"""MP4 video of the camera view, with an optional overlay drawn on each frame.

opencv-python-headless here writes MP4 with the 'mp4v' (MPEG-4 part 2)
codec; 'avc1' (H.264) is not available in that build, so it is not tried.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from sim.frames import R_body_to_level
from sim.messages import RESCUE_SOURCES, CameraFrame, NavEstimate

# overlay(image_bgr, frame) draws in place on a writable BGR copy of the frame (cv2 drawing functions)
Overlay = Callable[[np.ndarray, CameraFrame], None]


class VideoWriter:
    """Writes CameraFrames to an MP4 file; use as a context manager or call close()."""

    def __init__(self, path: str | Path, *, fps: float, width_px: int, height_px: int,
                 overlay: Overlay | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.size = (int(width_px), int(height_px))
        self.overlay = overlay
        self.frames_written = 0
        self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), self.size)
        if not self._writer.isOpened():
            raise OSError(f"could not open {self.path} for MP4 writing with the mp4v codec; check the folder is "
                          f"writable and that opencv-python-headless was built with FFMPEG (cv2.getBuildInformation())")

    def write(self, frame: CameraFrame) -> None:
        image = frame.image_rgb
        if (image.shape[1], image.shape[0]) != self.size:
            raise ValueError(f"frame is {image.shape[1]}x{image.shape[0]}, the video {self.size[0]}x{self.size[1]}; "
                             f"write frames of the camera's resolution")
        bgr = cv2.cvtColor(image, cv2.COLOR_RGB2BGR)
        if self.overlay is not None:
            self.overlay(bgr, frame)
        self._writer.write(bgr)
        self.frames_written += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None

    def __enter__(self) -> "VideoWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def draw_time(image_bgr: np.ndarray, frame: CameraFrame) -> None:
    """A simple overlay: the frame time in the top-left corner."""
    cv2.putText(image_bgr, f"t = {frame.t_s:6.2f} s", (8, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1,
                cv2.LINE_AA)


DASH_DEG = 30       # circles of the rescue searches' detections (RESCUE_SOURCES): dashes and gaps, degrees

# BGR drawing colours of the marker paints.
DRAW_COLORS_BGR = {"yellow": (0, 220, 255), "blue": (255, 80, 0), "green": (0, 200, 0), "red": (0, 0, 255)}


def draw_navigation_overlay(image_bgr: np.ndarray, frame: CameraFrame, *, vision_result, nav: NavEstimate | None,
                            camera, phase: str) -> None:
    """The closed loop's overlay: the frame's detections (circles in their colour, dashed for those found relative
    to the surround, RESCUE_SOURCES; only if ``vision_result`` is of this frame), the estimate's threshold
    position projected with the estimated pose (a white cross; ``camera`` a vision PinholeCamera, None for none)
    and a line of time, phase and navigation source."""
    r = vision_result
    if r is not None and r.t_s == frame.t_s:
        for d in r.detections:
            centre, radius = (int(round(d.u_px)), int(round(d.v_px))), max(3, int(round(d.radius_px * 1.5)))
            colour = DRAW_COLORS_BGR.get(d.color, (255, 255, 255))
            if d.source in RESCUE_SOURCES:       # found relative to the surround: a dashed circle
                for start_deg in range(0, 360, 2 * DASH_DEG):
                    cv2.ellipse(image_bgr, centre, (radius, radius), 0.0, start_deg, start_deg + DASH_DEG, colour, 1)
            else:
                cv2.circle(image_bgr, centre, radius, colour, 1)
    if nav is not None and camera is not None:
        R_c2r, p_cam = camera.pose_in_runway(
            R_body_to_runway=R_body_to_level(roll_rad=nav.roll_rad, pitch_rad=nav.pitch_rad, yaw_rad=nav.yaw_runway_rad),
            p_body_runway_m=nav.p_runway_m)
        uv, front = camera.project(np.zeros((1, 3)), R_cam_to_runway=R_c2r, p_cam_runway_m=p_cam)
        if front[0] and np.all(np.isfinite(uv)):
            cv2.drawMarker(image_bgr, (int(uv[0, 0]), int(uv[0, 1])), (255, 255, 255), cv2.MARKER_CROSS, 14, 1)
    cv2.putText(image_bgr, f"t {frame.t_s:6.2f} s  {phase}  nav {nav.source if nav else '-'}",
                (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
