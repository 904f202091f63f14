"""Fault parameters: the `[faults]` table of a scenario (what ``sim/faults.py`` and the scene builder inject).

Every default is "no fault": a scenario without a ``[faults]`` table flies exactly as before.
Times are simulation time from the start of the run; heights are above the runway plane (the
true state's: a fault happens to the aircraft, whatever its navigation believes).

Camera faults act between the camera and the vision block (``sim/faults.py``):

* dropped frame: the frame never reaches vision (a missing update, logged as no frame);
* frozen frame: the camera re-delivers the last frame it delivered, with that frame's OLD capture
  time and image, for ``camera_freeze_duration_s``; nothing is re-stamped, so a receiver that
  checks capture times can tell, and one that does not sees the same measurement again;
* black burst: frames read out black (all zeros) with their true capture time;
* lens smear: a blurred, desaturated disc at a fixed image position, applied after the imaging
  conditions (dirt or a raindrop on the lens).

Scene faults are real geometry in the rendered scene (``sim/camera/fault_objects.py``): false
colour objects, and markers missing or moved in the scene while the layout vision uses stays
the surveyed one.
"""
from __future__ import annotations

from dataclasses import dataclass

from sim.params import ParamError, param

OBJECT_CHOICES = ("red_car", "blue_tarpaulin", "yellow_sign")
AXIS_CHOICES = ("x", "y", "z")
NEVER_S = 3600.0     # a start time that never comes within a run (sim.max_time_s is at most 3600 s)


@dataclass(frozen=True)
class FaultParams:
    """Injected faults (camera, scene, sensors, weather); every default is no fault."""

    # --- camera -------------------------------------------------------------------------------
    camera_drop_probability: float = param(0.0, unit="1/frame", lo=0.0, hi=1.0,
                                           doc="probability that a camera frame never reaches vision")
    camera_freeze_probability: float = param(0.0, unit="1/frame", lo=0.0, hi=1.0,
                                             doc="probability that a frame starts a freeze (the last delivered "
                                                 "frame is delivered again, old capture time and all)")
    camera_freeze_duration_s: float = param(0.5, unit="s", lo=0.0, hi=60.0, doc="length of one freeze")
    black_start_s: float = param(NEVER_S, unit="s", lo=0.0, hi=NEVER_S,
                                 doc="start of a burst of black frames (3600 = never, unless black_start_height_m)")
    black_start_height_m: float = param(0.0, unit="m", lo=0.0, hi=3000.0,
                                        doc="start the black burst when the height first drops below this "
                                            "(0 = use black_start_s)")
    black_duration_s: float = param(0.0, unit="s", lo=0.0, hi=600.0, doc="length of the black burst (0 = none)")
    smear_radius_frac: float = param(0.0, unit="image width", lo=0.0, hi=1.0,
                                     doc="radius of the lens smear as a fraction of the image width (0 = none)")
    smear_center_u_frac: float = param(0.5, unit="image width", lo=0.0, hi=1.0,
                                       doc="smear centre column as a fraction of the image width")
    smear_center_v_frac: float = param(0.6, unit="image height", lo=0.0, hi=1.0,
                                       doc="smear centre row as a fraction of the image height")
    smear_blur_sigma_px: float = param(6.0, unit="px", lo=0.5, hi=100.0, doc="Gaussian blur inside the smear")
    smear_desaturation: float = param(0.7, unit="", lo=0.0, hi=1.0,
                                      doc="saturation removed at the smear centre (1 = grey)")
    # --- scene --------------------------------------------------------------------------------
    objects: tuple[str, ...] = param((), unit="", choices=OBJECT_CHOICES,
                                     doc="false colour objects placed in the scene")
    red_car_x_m: float = param(50.0, unit="m", lo=-2000.0, hi=5000.0, doc="red car centre, along the runway")
    red_car_y_m: float = param(16.0, unit="m", lo=-2000.0, hi=2000.0,
                               doc="red car centre, across the runway (+ right)")
    red_car_heading_deg: float = param(90.0, unit="deg", lo=-360.0, hi=360.0,
                                       doc="car's long axis from the runway x axis")
    blue_tarpaulin_x_m: float = param(30.0, unit="m", lo=-2000.0, hi=5000.0, doc="tarpaulin centre, along the runway")
    blue_tarpaulin_y_m: float = param(-3.0, unit="m", lo=-2000.0, hi=2000.0, doc="tarpaulin centre, across")
    blue_tarpaulin_size_m: tuple[float, ...] = param((4.0, 3.0), unit="m", lo=0.1, hi=50.0,
                                                     doc="tarpaulin length (along x) and width")
    yellow_sign_x_m: float = param(20.0, unit="m", lo=-2000.0, hi=5000.0, doc="sign position, along the runway")
    yellow_sign_y_m: float = param(-14.0, unit="m", lo=-2000.0, hi=2000.0, doc="sign position, across")
    missing_markers: tuple[int, ...] = param((), unit="", lo=0, hi=7,
                                             doc="markers not drawn in the scene (still in vision's layout)")
    moved_marker: int = param(-1, unit="", lo=-1, hi=7, doc="marker drawn at an offset (-1 = none)")
    moved_marker_offset_m: tuple[float, ...] = param((0.0, 0.0), unit="m", lo=-100.0, hi=100.0,
                                                     doc="(x, y) offset of the moved marker in the scene")
    # --- sensors ------------------------------------------------------------------------------
    accel_bias_step_t_s: float = param(NEVER_S, unit="s", lo=0.0, hi=NEVER_S,
                                       doc="time of an accelerometer bias step (3600 = never)")
    accel_bias_step_mps2: float = param(0.0, unit="m/s^2", lo=-50.0, hi=50.0, doc="size of the bias step")
    accel_bias_step_axis: str = param("x", unit="", choices=AXIS_CHOICES, doc="body axis of the bias step")
    gps_loss_start_s: float = param(0.0, unit="s", lo=0.0, hi=NEVER_S,
                                    doc="start of a GPS loss (the GPS outage interval of sim/sensors.py)")
    gps_loss_end_s: float = param(0.0, unit="s", lo=0.0, hi=NEVER_S,
                                  doc="end of the GPS loss (equal to the start: none)")
    baro_drift_start_s: float = param(0.0, unit="s", lo=0.0, hi=NEVER_S, doc="time the barometer starts drifting")
    baro_drift_mps: float = param(0.0, unit="m/s", lo=-10.0, hi=10.0,
                                  doc="rate of the barometric height error from then on (+ = reads high)")
    attitude_bias_step_t_s: float = param(NEVER_S, unit="s", lo=0.0, hi=NEVER_S,
                                          doc="time of an attitude (AHRS) bias step (3600 = never)")
    attitude_bias_step_rad: tuple[float, ...] = param((0.0, 0.0, 0.0), unit="rad", lo=-0.5, hi=0.5,
                                                      doc="(roll, pitch, yaw) bias added from then on")
    # --- weather ------------------------------------------------------------------------------
    shear_below_height_m: float = param(0.0, unit="m", lo=0.0, hi=3000.0,
                                        doc="wind shear: the steady wind changes below this height (0 = none)")
    shear_depth_m: float = param(5.0, unit="m", lo=0.0, hi=1000.0,
                                 doc="layer over which the wind changes linearly to the shear wind")
    shear_speed_mps: float = param(0.0, unit="m/s", lo=0.0, hi=30.0, doc="steady wind speed below the layer")
    shear_from_deg: float = param(0.0, unit="deg", lo=0.0, hi=360.0,
                                  doc="direction the wind below the layer blows from, degrees true")
    flare_gust_height_m: float = param(0.0, unit="m", lo=0.0, hi=100.0,
                                       doc="start a 1-cosine gust when the wheel height first drops below this "
                                           "(0 = none)")
    flare_gust_mps: float = param(3.0, unit="m/s", lo=0.0, hi=20.0, doc="peak of the flare gust")
    flare_gust_from_deg: float = param(90.0, unit="deg", lo=0.0, hi=360.0,
                                       doc="direction the flare gust blows from, degrees true")
    flare_gust_rise_s: float = param(0.5, unit="s", lo=0.05, hi=30.0, doc="rise time of the flare gust")
    flare_gust_hold_s: float = param(1.0, unit="s", lo=0.0, hi=30.0, doc="time at the peak")
    flare_gust_decay_s: float = param(1.0, unit="s", lo=0.05, hi=30.0, doc="decay time")

    def validate(self) -> None:
        if self.gps_loss_end_s < self.gps_loss_start_s:
            raise ParamError(f"faults.gps_loss_end_s: {self.gps_loss_end_s} s is before gps_loss_start_s "
                             f"{self.gps_loss_start_s} s; make the loss end after it starts")
        if len(self.blue_tarpaulin_size_m) != 2:
            raise ParamError(f"faults.blue_tarpaulin_size_m: expected [length, width], found "
                             f"{list(self.blue_tarpaulin_size_m)}")
        if len(self.moved_marker_offset_m) != 2:
            raise ParamError(f"faults.moved_marker_offset_m: expected [dx, dy], found "
                             f"{list(self.moved_marker_offset_m)}")
        if len(self.attitude_bias_step_rad) != 3:
            raise ParamError(f"faults.attitude_bias_step_rad: expected [roll, pitch, yaw], found "
                             f"{list(self.attitude_bias_step_rad)}")
        if len(set(self.objects)) != len(self.objects):
            raise ParamError(f"faults.objects: {list(self.objects)} names an object twice; name each once")

    # Which blocks the faults need: the loop refuses faults that would silently do nothing.
    @property
    def camera_faults(self) -> bool:
        return (self.camera_drop_probability > 0.0 or self.camera_freeze_probability > 0.0
                or self.black_duration_s > 0.0 or self.smear_radius_frac > 0.0)

    @property
    def scene_faults(self) -> bool:
        return bool(self.objects or self.missing_markers or self.moved_marker >= 0)

    @property
    def sensor_faults(self) -> bool:
        return (self.accel_bias_step_mps2 != 0.0 or self.gps_loss_end_s > self.gps_loss_start_s
                or self.baro_drift_mps != 0.0 or any(v != 0.0 for v in self.attitude_bias_step_rad))

    @property
    def gps_loss(self) -> bool:
        return self.gps_loss_end_s > self.gps_loss_start_s


def validate_faults(scenario) -> None:
    """Checks across groups: marker indices against the runway, the GPS loss against the sensors' own outage."""
    f = scenario.faults
    n = scenario.runway.markers
    for key, idx in [("missing_markers", i) for i in f.missing_markers] + [("moved_marker", f.moved_marker)]:
        if idx >= n:
            raise ParamError(f"faults.{key}: marker {idx} does not exist; the runway has {n} markers "
                             f"(indices 0 to {n - 1})")
    g = scenario.sensors.gps
    if f.gps_loss and g.outage_end_s > g.outage_start_s:
        raise ParamError("faults.gps_loss_start_s: the scenario already has a GPS outage interval "
                         "(sensors.gps.outage_start_s/outage_end_s); use one of the two")
