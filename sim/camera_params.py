"""Camera and imaging-condition parameters: the `[camera]` and `[imaging]` tables of a scenario."""
from __future__ import annotations

from dataclasses import dataclass

from sim.params import param

CONDITION_CHOICES = (
    "normal", "dim", "glare", "high_exposure", "low_exposure", "dark_gradient", "light_gradient",
    "lens_flare", "motion_blur", "noise",
)


@dataclass(frozen=True)
class CameraParams:
    """The onboard camera (rendering and vision come with the camera and vision issues)."""

    width: int = param(640, unit="px", lo=64, hi=4096, doc="image width")
    height: int = param(480, unit="px", lo=48, hi=4096, doc="image height")
    fov_deg: float = param(60.0, unit="deg", lo=10.0, hi=150.0, doc="horizontal field of view")
    pitch_deg: float = param(-10.0, unit="deg", lo=-90.0, hi=30.0,
                             doc="camera pitch relative to the body x axis, + = up")
    mount_x_m: float = param(0.3, unit="m", lo=-5.0, hi=5.0, doc="camera position ahead of the CG, body x")
    mount_y_m: float = param(0.0, unit="m", lo=-5.0, hi=5.0, doc="camera position right of the CG, body y")
    mount_z_m: float = param(0.05, unit="m", lo=-5.0, hi=5.0, doc="camera position below the CG, body z")
    rate_hz: int = param(20, unit="Hz", lo=1, hi=120, doc="frame rate; must divide the simulation base rate")
    enabled: bool = param(False, unit="", doc="render camera frames in the loop")


@dataclass(frozen=True)
class ImagingParams:
    """Imaging conditions of the seed paper, applied to the rendered frames."""

    conditions: tuple[str, ...] = param(("normal",), unit="", choices=CONDITION_CHOICES,
                                        doc="imaging conditions, combined in order")
    occlusion: float = param(0.0, unit="fraction", lo=0.0, hi=0.9,
                             doc="fraction of each occluded marker's area hidden by an object")
