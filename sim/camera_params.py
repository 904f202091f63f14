"""Camera and imaging-condition parameters: the `[camera]` and `[imaging]` tables of a scenario.

``[imaging]`` holds the imaging conditions of the seed paper (normal, dim light,
glare, high/low exposure, dark/light gradient, lens flare, motion blur, uniform
noise, object occlusion), one strength parameter per condition, the sun, the
occluding objects, an optional schedule that switches conditions during a run
(``[imaging.schedule]``) and the appearance of the rendered scene
(``[imaging.scene]``).  How each condition is computed is documented in
``sim/camera/conditions.py``.
"""
from __future__ import annotations

from dataclasses import dataclass

from sim.params import ParamError, group, param

CONDITION_CHOICES = (
    "normal", "dim", "glare", "high_exposure", "low_exposure", "dark_gradient", "light_gradient",
    "lens_flare", "motion_blur", "noise",
)
OCCLUDER_SIDES = ("far", "near", "outer", "inner")
FLARE_PALETTES = ("red", "white", "red_blue", "rainbow")
MAX_MARKERS = 8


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
    antialiasing_samples: int = param(4, unit="", choices=(1, 4),
                                      doc="samples per pixel: 1 (fast on the software rasteriser) or 4 (pyrender's MSAA)")
    antialiasing_region: str = param("markers", unit="", choices=("markers", "full"),
                                     doc="where the 4 samples apply: markers = the box around the markers in view "
                                         "(exactly the full-frame pixels there, 1 sample elsewhere: about half the "
                                         "cost on the software rasteriser), full = the whole frame")
    rate_hz: int = param(20, unit="Hz", lo=1, hi=120, doc="frame rate; must divide the simulation base rate")
    enabled: bool = param(False, unit="", doc="render camera frames in the loop")
    near_m: float = param(0.5, unit="m", lo=0.05, hi=10.0, doc="near clipping plane of the renderer")
    far_m: float = param(3000.0, unit="m", lo=100.0, hi=20000.0,
                         doc="far clipping plane; the sky sphere and the visible terrain lie inside it")


def _check_rgb(value: tuple[float, ...], key: str) -> None:
    if len(value) != 3:
        raise ParamError(f"{key}: expected three numbers (red, green, blue, sRGB 0..1), found {len(value)}")


@dataclass(frozen=True)
class SceneParams:
    """Appearance of the rendered runway scene (paint, pavement, terrain, sky, markings)."""

    texture_seed: int = param(0, unit="", lo=0, hi=2**31 - 1,
                              doc="seed of the procedural asphalt and grass textures: the runway's look, the same "
                                  "in every run (so one renderer can serve many runs)")
    asphalt_rgb: tuple[float, ...] = param((0.36, 0.36, 0.37), unit="sRGB 0..1", lo=0.0, hi=1.0,
                                           doc="mean colour of the asphalt")
    asphalt_grain: float = param(0.12, unit="fraction", lo=0.0, hi=0.5,
                                 doc="standard deviation of the asphalt texture, relative to its mean")
    grass_rgb: tuple[float, ...] = param((0.36, 0.44, 0.25), unit="sRGB 0..1", lo=0.0, hi=1.0,
                                         doc="mean colour of the grass around the runway")
    grass_patchiness: float = param(0.08, unit="fraction", lo=0.0, hi=0.5,
                                    doc="standard deviation of the large grass patches, relative to the mean")
    paint_white_rgb: tuple[float, ...] = param((0.88, 0.88, 0.86), unit="sRGB 0..1", lo=0.0, hi=1.0,
                                               doc="white runway paint (centreline, threshold, edges)")
    marker_yellow_rgb: tuple[float, ...] = param((0.93, 0.74, 0.10), unit="sRGB 0..1", lo=0.0, hi=1.0,
                                                 doc="yellow marker paint (close to RAL 1023 traffic yellow)")
    marker_blue_rgb: tuple[float, ...] = param((0.10, 0.36, 0.68), unit="sRGB 0..1", lo=0.0, hi=1.0,
                                               doc="blue marker paint (close to RAL 5015 sky blue)")
    marker_green_rgb: tuple[float, ...] = param((0.15, 0.56, 0.27), unit="sRGB 0..1", lo=0.0, hi=1.0,
                                                doc="green marker paint (close to RAL 6024 traffic green)")
    marker_red_rgb: tuple[float, ...] = param((0.78, 0.12, 0.10), unit="sRGB 0..1", lo=0.0, hi=1.0,
                                              doc="red marker paint (close to RAL 3020 traffic red)")
    sky_zenith_rgb: tuple[float, ...] = param((0.30, 0.50, 0.82), unit="sRGB 0..1", lo=0.0, hi=1.0,
                                              doc="sky colour straight up")
    sky_horizon_rgb: tuple[float, ...] = param((0.74, 0.81, 0.90), unit="sRGB 0..1", lo=0.0, hi=1.0,
                                               doc="sky colour at the horizon")
    haze_rgb: tuple[float, ...] = param((0.52, 0.59, 0.53), unit="sRGB 0..1", lo=0.0, hi=1.0,
                                        doc="colour of the hazy terrain below the horizon beyond the modelled ground")
    ambient_fraction: float = param(0.35, unit="fraction", lo=0.0, hi=1.0,
                                    doc="share of sky (ambient) light in the illumination of a horizontal surface")
    texture_m_per_px: float = param(0.04, unit="m/px", lo=0.005, hi=0.5,
                                    doc="asphalt texture resolution on the ground")
    terrain_half_size_m: float = param(4000.0, unit="m", lo=200.0, hi=20000.0,
                                       doc="half side of the square of modelled grass around the runway")
    edge_line_width_m: float = param(0.3, unit="m", lo=0.0, hi=2.0, doc="white edge line width (0 = none)")
    centreline_width_m: float = param(0.45, unit="m", lo=0.0, hi=2.0, doc="centreline dash width (0 = none)")
    centreline_dash_m: float = param(8.0, unit="m", lo=0.5, hi=100.0, doc="centreline dash length")
    centreline_gap_m: float = param(6.0, unit="m", lo=0.5, hi=100.0, doc="gap between centreline dashes")
    threshold_bars: int = param(8, unit="", lo=0, hi=32, doc="number of threshold bars (split evenly across the centreline)")
    threshold_bar_length_m: float = param(4.0, unit="m", lo=0.5, hi=60.0, doc="threshold bar length along the runway")
    threshold_bar_width_m: float = param(0.9, unit="m", lo=0.1, hi=5.0, doc="threshold bar width")
    threshold_offset_m: float = param(1.0, unit="m", lo=0.0, hi=50.0,
                                      doc="distance of the threshold bars beyond the threshold line")
    sun_disc_radius_deg: float = param(0.8, unit="deg", lo=0.1, hi=5.0,
                                       doc="apparent radius of the drawn sun (larger than the true 0.27 deg so it spans pixels)")

    def validate(self) -> None:
        for name in ("asphalt_rgb", "grass_rgb", "paint_white_rgb", "marker_yellow_rgb", "marker_blue_rgb",
                     "marker_green_rgb", "marker_red_rgb", "sky_zenith_rgb", "sky_horizon_rgb", "haze_rgb"):
            _check_rgb(getattr(self, name), f"imaging.scene.{name}")

    def marker_rgb(self, color: str) -> tuple[float, float, float]:
        """The paint colour (sRGB 0..1) of a marker of the given colour name."""
        try:
            return tuple(getattr(self, f"marker_{color}_rgb"))
        except AttributeError:
            raise ParamError(f"marker colour {color!r} has no paint in imaging.scene; use yellow, blue, green "
                             f"or red") from None


@dataclass(frozen=True)
class ScheduleParams:
    """Conditions that take over during a run once the camera is low or close enough (or late enough)."""

    enabled: bool = param(False, unit="", doc="switch conditions during the run")
    conditions: tuple[str, ...] = param(("glare",), unit="", choices=CONDITION_CHOICES,
                                        doc="conditions in force while the trigger holds")
    mode: str = param("add", unit="", choices=("add", "replace"),
                      doc="add: applied after imaging.conditions; replace: used instead of them")
    below_height_m: float = param(10000.0, unit="m", lo=0.0, hi=10000.0,
                                  doc="trigger only while the camera is lower than this above the runway")
    within_distance_m: float = param(100000.0, unit="m", lo=0.0, hi=100000.0,
                                     doc="trigger only while the camera is closer than this to the threshold centre")
    after_time_s: float = param(0.0, unit="s", lo=0.0, hi=3600.0, doc="trigger only from this simulation time on")


@dataclass(frozen=True)
class ImagingParams:
    """Imaging conditions of the seed paper, applied to the rendered frames."""

    conditions: tuple[str, ...] = param(("normal",), unit="", choices=CONDITION_CHOICES,
                                        doc="imaging conditions, combined in the order listed")
    occlusion: float = param(0.0, unit="fraction", lo=0.0, hi=0.9,
                             doc="fraction of each occluded marker's area hidden by an object, as seen from above")
    occluded_markers: tuple[int, ...] = param((0, 1, 2, 3), unit="", lo=0, hi=MAX_MARKERS - 1,
                                              doc="indices of the markers (MarkerLayout order) that get an occluder "
                                                  "when occlusion > 0")
    occluder_side: str = param("far", unit="", choices=OCCLUDER_SIDES,
                               doc="side of the marker the box stands on: far (beyond it, seen from the approach), "
                                   "near, outer (towards the runway edge) or inner")
    occluder_height_m: float = param(0.5, unit="m", lo=0.05, hi=5.0, doc="height of each occluding box")
    occluder_rgb: tuple[float, ...] = param((0.47, 0.36, 0.24), unit="sRGB 0..1", lo=0.0, hi=1.0,
                                            doc="colour of the occluding boxes (cardboard)")
    sun_elevation_deg: float = param(40.0, unit="deg", lo=0.0, hi=90.0, doc="sun elevation above the horizon")
    sun_azimuth_deg: float = param(200.0, unit="deg", lo=0.0, hi=360.0,
                                   doc="sun azimuth, degrees true (clockwise from north); with runway.heading_deg "
                                       "it fixes where the sun stands relative to the runway")
    high_exposure_ev: float = param(2.0, unit="EV", lo=0.0, hi=8.0,
                                    doc="high_exposure: linear radiance multiplied by 2**EV before the sensor clips")
    low_exposure_ev: float = param(-2.0, unit="EV", lo=-8.0, hi=0.0,
                                   doc="low_exposure: linear radiance multiplied by 2**EV")
    dim_light_fraction: float = param(0.3, unit="fraction", lo=0.01, hi=1.0,
                                      doc="dim: scene illuminance as a fraction of the nominal")
    dim_desaturation: float = param(0.35, unit="fraction", lo=0.0, hi=1.0,
                                    doc="dim: loss of colour saturation (0 = none, 1 = grey)")
    glare_strength: float = param(1.5, unit="x white", lo=0.0, hi=20.0,
                                  doc="glare: peak linear radiance of the sun's reflection, relative to white")
    glare_lobe_deg: float = param(9.0, unit="deg", lo=0.5, hi=60.0,
                                  doc="glare: angular 1/e radius of the reflection lobe (surface roughness)")
    glare_veil: float = param(0.06, unit="x white", lo=0.0, hi=1.0,
                              doc="glare: veiling light added everywhere (scatter in the lens), linear")
    dark_gradient_ev: float = param(-2.5, unit="EV", lo=-8.0, hi=0.0,
                                    doc="dark_gradient: exposure change from one image edge to the other")
    light_gradient_ev: float = param(1.5, unit="EV", lo=0.0, hi=8.0,
                                     doc="light_gradient: exposure change from one image edge to the other")
    gradient_direction_deg: float = param(90.0, unit="deg", lo=0.0, hi=360.0,
                                          doc="image direction in which the gradient grows: 0 = to the right, "
                                              "90 = downwards")
    flare_strength: float = param(0.5, unit="x white", lo=0.0, hi=10.0,
                                  doc="lens_flare: peak linear radiance of the ghosts, relative to white")
    flare_palette: str = param("red", unit="", choices=FLARE_PALETTES, doc="lens_flare: colours of the ghosts")
    flare_ghosts: int = param(7, unit="", lo=1, hi=16, doc="lens_flare: number of ghosts")
    flare_falloff_deg: float = param(15.0, unit="deg", lo=1.0, hi=90.0,
                                     doc="lens_flare: fades to nothing when the sun is this far outside the view")
    motion_blur_exposure_s: float = param(0.02, unit="s", lo=0.0, hi=0.5,
                                          doc="motion_blur: exposure time, centred on the frame time")
    motion_blur_max_samples: int = param(16, unit="", lo=2, hi=64,
                                         doc="motion_blur: most sub-exposure samples averaged (a power of two, "
                                             "one per pixel of motion; a value between powers counts as the lower)")
    noise_amplitude_dn: float = param(20.0, unit="DN", lo=0.0, hi=128.0,
                                      doc="noise: amplitude a of uniform noise U(-a, a) in 8-bit levels "
                                          "(variance a**2 / 3)")
    schedule: ScheduleParams = group(ScheduleParams)
    scene: SceneParams = group(SceneParams)

    def validate(self) -> None:
        _check_rgb(self.occluder_rgb, "imaging.occluder_rgb")
        if len(set(self.occluded_markers)) != len(self.occluded_markers):
            raise ParamError("imaging.occluded_markers: a marker index appears twice; list each marker once")
