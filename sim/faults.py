"""Fault injection around the loop's blocks: camera, sensors and weather (parameters: ``sim/fault_params.py``).

The loop calls one :class:`FaultInjector` at four places (each hook line in ``sim/loop.py`` is
marked ``# faults:``):

* ``sensor_params(params)`` when it builds the sensors: a GPS loss becomes the GPS outage
  interval the sensor model already has (``sensors.gps.outage_start_s``/``outage_end_s``);
* ``camera_frame(frame, state=...)`` after each render, between the camera and vision;
* ``sensor_readings(readings)`` after the sensors measure, before the estimator;
* ``before_step(state=..., aircraft=...)`` before the aircraft advances (wind shear, flare gust,
  both through the adapter: ``set_steady_wind``, ``start_gust``).

Scene faults are drawn by the scene builder (``sim/camera/fault_objects.py``).

Honesty rules kept here:

* A dropped frame is ``None`` (no frame reached vision), never a substitute.
* A frozen frame is the previously delivered :class:`CameraFrame` object itself: its image AND its
  capture time ``t_s`` are the old ones.  Nothing is re-stamped, so whatever vision makes of it
  carries the old capture time; a consumer that checks that capture times advance can reject it,
  and one that does not applies the same measurement a second time at its (old) epoch, which is
  exactly what such a fault does to a real pipeline.  ``summary()['camera']['stale_frames']``
  counts these deliveries.  (The estimator at present re-applies such fixes; see README, Faults.)
* A black frame is a real new frame (true capture time) whose pixels read out zero.
* Sensor faults change the measured values only; capture times stay the sensors' own.
* Weather faults act on the physics (JSBSim's atmosphere), triggered by the TRUE state (the
  height of the CG or of the lowest wheel above the runway), never by the navigation estimate.

Random draws (dropped and frozen frames) come from the run's fault stream (the 4th child of
``Simulation.rng``), spawned into one child per fault, and both are drawn on every frame, so
changing one probability does not move the other's draws.
"""
from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np

from sim.fault_params import AXIS_CHOICES, FaultParams
from sim.frames import wrap_pi
from sim.messages import AircraftState, CameraFrame, frozen_array
from sim.params import ParamError
from sim.sensor_params import SensorParams

MAX_EVENTS = 40     # fault events kept for outcome.json (counts are always complete)


def _wind_ned_mps(*, speed_mps: float, from_deg: float) -> np.ndarray:
    """The velocity the air moves with (north, east), for a wind blowing FROM ``from_deg`` true."""
    frm = math.radians(from_deg)
    return np.array([-speed_mps * math.cos(frm), -speed_mps * math.sin(frm)])


class LensSmear:
    """A blurred, desaturated soft disc at a fixed image position: dirt or a drop of water on the lens."""

    def __init__(self, *, params: FaultParams):
        self.p = params
        self._shape: tuple | None = None

    def _prepare(self, shape) -> None:
        h, w = shape[:2]
        p = self.p
        r = p.smear_radius_frac * w
        cu, cv = p.smear_center_u_frac * w, p.smear_center_v_frac * h
        pad = int(math.ceil(3.0 * p.smear_blur_sigma_px))
        u0, u1 = max(0, int(cu - r) - pad), min(w, int(math.ceil(cu + r)) + pad + 1)
        v0, v1 = max(0, int(cv - r) - pad), min(h, int(math.ceil(cv + r)) + pad + 1)
        vv, uu = np.mgrid[v0:v1, u0:u1]
        d = np.hypot(uu + 0.5 - cu, vv + 0.5 - cv) / max(r, 1e-6)
        # full strength inside 0.6 r, a cosine edge out to r
        weight = np.where(d <= 0.6, 1.0, np.where(d >= 1.0, 0.0, 0.5 + 0.5 * np.cos(math.pi * (d - 0.6) / 0.4)))
        self._roi = (v0, v1, u0, u1)
        self._weight = weight.astype(np.float32)[..., None]
        self._shape = shape

    def apply(self, image_rgb: np.ndarray) -> np.ndarray:
        if self._shape != image_rgb.shape:
            self._prepare(image_rgb.shape)
        v0, v1, u0, u1 = self._roi
        out = image_rgb.copy()
        if v1 <= v0 or u1 <= u0:
            return out
        # blur a padded window so the blur inside the disc sees real neighbours
        roi = image_rgb[v0:v1, u0:u1].astype(np.float32)
        blur = cv2.GaussianBlur(roi, (0, 0), sigmaX=self.p.smear_blur_sigma_px)
        grey = blur @ np.array([0.299, 0.587, 0.114], dtype=np.float32)
        w = self._weight
        smeared = blur + (grey[..., None] - blur) * (self.p.smear_desaturation * w)
        mixed = roi + (smeared - roi) * w
        out[v0:v1, u0:u1] = np.clip(mixed + 0.5, 0, 255).astype(np.uint8)
        return out


class CameraFaults:
    """Dropped, frozen and black frames and the lens smear, between the camera and vision."""

    def __init__(self, *, params: FaultParams, rng: np.random.Generator):
        self.p = params
        self._rng_drop, self._rng_freeze = rng.spawn(2)
        self._smear = LensSmear(params=params) if params.smear_radius_frac > 0.0 else None
        self._last: CameraFrame | None = None        # the last frame delivered to vision
        self._freeze_until_s = -math.inf
        self._frozen: CameraFrame | None = None
        self._black_t0_s = params.black_start_s if params.black_start_height_m <= 0.0 else math.inf
        self.counts = {"frames": 0, "delivered": 0, "dropped": 0, "stale_frames": 0, "freezes": 0, "black": 0,
                       "smeared": 0}
        self.events: list[dict] = []

    def _event(self, **kw) -> None:
        if len(self.events) < MAX_EVENTS:
            self.events.append({k: (round(v, 4) if isinstance(v, float) else v) for k, v in kw.items()})

    def process(self, frame: CameraFrame, *, state: AircraftState) -> CameraFrame | None:
        p, t = self.p, frame.t_s
        self.counts["frames"] += 1
        u_drop, u_freeze = float(self._rng_drop.random()), float(self._rng_freeze.random())
        if (p.black_start_height_m > 0.0 and not math.isfinite(self._black_t0_s)
                and state.alt_agl_m < p.black_start_height_m):
            self._black_t0_s = t
            self._event(kind="black_burst_start", t_s=t, height_m=float(state.alt_agl_m))
        stale = False
        if t < self._freeze_until_s and self._frozen is not None:
            out, stale = self._frozen, True                      # still frozen: the same old frame
        elif self._last is not None and u_freeze < p.camera_freeze_probability:
            self._frozen = self._last                            # freeze: the last delivered frame again
            self._freeze_until_s = t + p.camera_freeze_duration_s
            self.counts["freezes"] += 1
            stale = True
            self._event(kind="freeze", t_s=t, stale_capture_t_s=self._frozen.t_s,
                        until_s=self._freeze_until_s)
            out = self._frozen
        else:
            image = frame.image_rgb
            if p.black_duration_s > 0.0 and self._black_t0_s <= t < self._black_t0_s + p.black_duration_s:
                image = np.zeros_like(image)
                self.counts["black"] += 1
            elif self._smear is not None:
                image = self._smear.apply(image)
                self.counts["smeared"] += 1
            if image is not frame.image_rgb:
                image.flags.writeable = False
                frame = replace(frame, image_rgb=image)
            out = frame
        if u_drop < p.camera_drop_probability:
            self.counts["dropped"] += 1
            if self.counts["dropped"] <= 5:
                self._event(kind="drop", t_s=t)
            return None
        self._last = out
        self.counts["delivered"] += 1
        self.counts["stale_frames"] += stale
        return out

    def summary(self) -> dict:
        return {**self.counts, "black_burst_start_s": (round(self._black_t0_s, 4)
                                                       if math.isfinite(self._black_t0_s)
                                                       and self.p.black_duration_s > 0.0 else None)}


class SensorFaults:
    """Accelerometer bias step, barometer drift and attitude bias step on the measured values."""

    def __init__(self, *, params: FaultParams):
        self.p = params
        self._accel_step = np.zeros(3)
        self._accel_step[AXIS_CHOICES.index(params.accel_bias_step_axis)] = params.accel_bias_step_mps2
        self._att_step = np.asarray(params.attitude_bias_step_rad, float)
        self.counts = {"imu_samples_biased": 0, "baro_samples_drifted": 0}

    def process(self, readings):
        p = self.p
        imu, baro = readings.imu, readings.baro
        changed = {}
        if imu is not None:
            accel_on = p.accel_bias_step_mps2 != 0.0 and imu.t_s >= p.accel_bias_step_t_s
            att_on = bool(np.any(self._att_step != 0.0)) and imu.t_s >= p.attitude_bias_step_t_s
            if accel_on or att_on:
                kw = {}
                if accel_on:
                    kw["accel_body_mps2"] = frozen_array(np.asarray(imu.accel_body_mps2) + self._accel_step, (3,))
                if att_on:
                    b = self._att_step
                    kw.update(roll_rad=wrap_pi(imu.roll_rad + b[0]), pitch_rad=imu.pitch_rad + b[1],
                              yaw_runway_rad=wrap_pi(imu.yaw_runway_rad + b[2]))
                changed["imu"] = replace(imu, **kw)
                self.counts["imu_samples_biased"] += 1
        if baro is not None and p.baro_drift_mps != 0.0 and baro.t_s >= p.baro_drift_start_s:
            drift_m = p.baro_drift_mps * (baro.t_s - p.baro_drift_start_s)
            changed["baro"] = replace(baro, height_m=baro.height_m + drift_m)
            self.counts["baro_samples_drifted"] += 1
        return replace(readings, **changed) if changed else readings


class WeatherFaults:
    """Wind shear below a height and a 1-cosine gust when the lowest wheel first drops below a height."""

    def __init__(self, *, params: FaultParams, wind):
        self.p = params
        self._base_ne = _wind_ned_mps(speed_mps=wind.speed_mps, from_deg=wind.from_deg)
        self._shear_ne = _wind_ned_mps(speed_mps=params.shear_speed_mps, from_deg=params.shear_from_deg)
        self._shear_fraction = 0.0
        self.shear_entered_t_s: float | None = None
        self.shear_entered_height_m: float | None = None
        self.gust_t_s: float | None = None
        self.gust_wheel_height_m: float | None = None
        self._gear_body_m: np.ndarray | None = None

    def before_step(self, *, state: AircraftState, aircraft) -> None:
        p = self.p
        if p.shear_below_height_m > 0.0:
            h = float(state.alt_agl_m)
            depth = p.shear_depth_m
            f = (1.0 if h < p.shear_below_height_m - depth else 0.0 if h >= p.shear_below_height_m
                 else (p.shear_below_height_m - h) / depth)
            if f != self._shear_fraction:
                if self.shear_entered_t_s is None and f > 0.0:
                    self.shear_entered_t_s, self.shear_entered_height_m = float(state.t_s), h
                ne = self._base_ne + (self._shear_ne - self._base_ne) * f
                aircraft.set_steady_wind(north_mps=float(ne[0]), east_mps=float(ne[1]))
                self._shear_fraction = f
        if p.flare_gust_height_m > 0.0 and self.gust_t_s is None:
            if self._gear_body_m is None:
                self._gear_body_m = np.asarray(aircraft.gear_positions_body_m, float)
            z_wheels = state.p_runway_m[2] + self._gear_body_m @ np.asarray(state.R_body_to_runway)[2]
            h_wheel = -float(np.max(z_wheels))        # z down: the lowest wheel has the largest z
            if h_wheel < p.flare_gust_height_m:
                aircraft.start_gust(magnitude_mps=p.flare_gust_mps, direction_from_deg=p.flare_gust_from_deg,
                                    rise_s=p.flare_gust_rise_s, hold_s=p.flare_gust_hold_s,
                                    decay_s=p.flare_gust_decay_s)
                self.gust_t_s, self.gust_wheel_height_m = float(state.t_s), h_wheel

    def summary(self) -> dict:
        r = lambda v: None if v is None else round(v, 4)  # noqa: E731
        return {"shear_entered_t_s": r(self.shear_entered_t_s),
                "shear_entered_height_m": r(self.shear_entered_height_m),
                "flare_gust_t_s": r(self.gust_t_s), "flare_gust_wheel_height_m": r(self.gust_wheel_height_m)}


class FaultInjector:
    """All of one run's faults; built by the loop from ``scenario.faults`` and the run's fault stream."""

    def __init__(self, *, params: FaultParams, rng: np.random.Generator, wind, camera_flown: bool,
                 sensors_flown: bool):
        if params.camera_faults and not camera_flown:
            raise ParamError("faults: camera faults need a camera in the loop; set navigation.source = \"vision\" "
                             "or camera.enabled = true")
        if params.scene_faults and not camera_flown:
            raise ParamError("faults: scene faults (objects, missing or moved markers) need a camera in the loop; "
                             "set navigation.source = \"vision\" or camera.enabled = true")
        if params.sensor_faults and not sensors_flown:
            raise ParamError("faults: sensor faults act on the navigation sensors, which only vision navigation "
                             "flies; set navigation.source = \"vision\"")
        self.params = params
        self.camera = CameraFaults(params=params, rng=rng) if params.camera_faults else None
        self.sensors = SensorFaults(params=params) if params.sensor_faults else None
        self.weather = WeatherFaults(params=params, wind=wind)

    def sensor_params(self, params: SensorParams) -> SensorParams:
        """The sensors' parameters with the GPS loss as their outage interval."""
        p = self.params
        if not p.gps_loss:
            return params
        return replace(params, gps=replace(params.gps, outage_start_s=p.gps_loss_start_s,
                                           outage_end_s=p.gps_loss_end_s))

    def camera_frame(self, frame: CameraFrame | None, *, state: AircraftState) -> CameraFrame | None:
        if frame is None or self.camera is None:
            return frame
        return self.camera.process(frame, state=state)

    def sensor_readings(self, readings):
        return readings if self.sensors is None else self.sensors.process(readings)

    def before_step(self, *, state: AircraftState, aircraft) -> None:
        self.weather.before_step(state=state, aircraft=aircraft)

    def summary(self) -> dict:
        """The faults that were set and what they did (outcome.json ``faults``)."""
        out = {"camera": None if self.camera is None else self.camera.summary(),
               "camera_events": [] if self.camera is None else self.camera.events,
               "sensors": None if self.sensors is None else dict(self.sensors.counts),
               "weather": self.weather.summary()}
        return out
