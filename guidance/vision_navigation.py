"""Vision navigation: the estimator fed by the sensors and the vision fixes, with the GPS policy.

GPS helps until the markers are acquired (the first vision fix the filter
accepts) and is not used from then on, as if the approach below the
acquisition point were GPS-denied; with ``sensors.gps.denied`` it is never
there at all.  The fixes reach the filter ``sensors.vision.latency_s`` after
their capture time and are applied at that capture time.

It never sees the true state: only :class:`SensorReadings` and ``PoseFix``es.
"""
from __future__ import annotations

import math
from dataclasses import replace

from guidance.estimator import MarkerNavEstimator
from guidance.estimator_params import EstimatorParams
from sim.messages import NavEstimate, PoseFix
from sim.sensor_params import SensorParams
from sim.sensors import FixDelayLine, PositionPrior, SensorReadings


class VisionNavigation:
    source = "vision"

    def __init__(self, *, sensors: SensorParams, params: EstimatorParams = EstimatorParams()):
        self.estimator = MarkerNavEstimator(sensors=sensors, params=params)
        self.delay = FixDelayLine(latency_s=sensors.vision.latency_s)
        self.t_acquired_s = math.nan      # capture time of the first accepted fix
        self.t_last_fix_s = math.nan      # capture time of the latest accepted fix
        self.fixes_offered = 0

    @property
    def acquired(self) -> bool:
        return math.isfinite(self.t_acquired_s)

    def initialise(self, *, prior: PositionPrior, readings: SensorReadings) -> None:
        self.estimator.initialise(prior=prior, imu=readings.imu, airspeed=readings.airspeed)

    def update(self, *, readings: SensorReadings, fix: PoseFix | None) -> NavEstimate:
        """One control tick: ``fix`` is this tick's new fix (None on ticks without a camera frame or a fix)."""
        if fix is not None:
            self.delay.push(fix)
            self.fixes_offered += 1
        due = self.delay.pop_due(readings.t_s)
        gps = None if self.acquired else readings.gps
        nav = self.estimator.update(t_s=readings.t_s, imu=readings.imu, gps=gps, baro=readings.baro,
                                    airspeed=readings.airspeed, fixes=due, weight_on_wheels=readings.weight_on_wheels)
        for inn in self.estimator.last_innovations:
            if inn.sensor == "vision" and inn.accepted:
                t_fix = inn.t_s
                if not self.acquired:
                    self.t_acquired_s = t_fix
                self.t_last_fix_s = max(t_fix, self.t_last_fix_s) if math.isfinite(self.t_last_fix_s) else t_fix
        return replace(nav, t_last_fix_s=self.t_last_fix_s)

    @property
    def rejected_fixes(self) -> int:
        return sum(1 for r in self.estimator.rejections if r.sensor == "vision")
