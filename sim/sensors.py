"""Navigation sensors simulated from the true :class:`AircraftState`.

Each sensor runs at its own rate (a divisor of the control rate, so it is
due on control ticks only), reads the true state and returns a frozen
measurement carrying its capture time ``t_s``, or None when it is not due or
has no output (GPS outage, GPS-denied run, vision beyond range).  All random
draws come from the ``numpy.random.Generator`` the caller passes in; the
suite spawns one child stream per sensor so that changing one sensor's rate
does not change another's noise.

Noise models (parameters in ``sim/sensor_params.py``, the sources of their
typical values there):

* IMU, per axis, at sample k (dt = 1 / rate):
  ``f_meas = f_true + b_a + n``, ``n ~ N(0, N_a^2 / dt)`` (a white-noise
  density N averaged over one sample period), ``b_a(0) ~ N(0, sigma_ba^2)``,
  ``b_a(k+1) = b_a(k) + sigma_rw sqrt(dt) w`` (random walk); the gyro the same.
* Attitude (the IMU unit's AHRS output, one sample with each IMU sample):
  ``angle_meas = angle_true + bias + n``, bias drawn once per run.
* Barometer: ``h_meas = -p_z + b + n``, ``b(0) ~ N(0, sigma_b0^2)``, ``b`` a
  random walk (slow drift).  The height is that of the CG above the runway
  plane (the altimeter set to the runway's pressure).
* Airspeed: ``V_meas = V_true + n`` (never below zero).
* GPS, per axis: ``p_meas = p_true + b + n``, ``b`` a first-order
  Gauss-Markov process ``b(k+1) = phi b(k) + sigma_s sqrt(1 - phi^2) w``,
  ``phi = exp(-dt / tau)``, started from its stationary distribution
  ``N(0, sigma_s^2)``.  The bias keeps wandering through an outage.
* Synthetic vision fix (the stand-in for the vision block's :class:`PoseFix`):
  ``p_fix = p_true + n``, ``n ~ N(0, sigma(r)^2 I)``,
  ``sigma(r) = sigma_0 + k r`` with ``r`` the range to the threshold centre;
  no fix beyond ``synthetic_max_range_m``.

Vision latency: a fix keeps its capture time ``t_s``; :class:`FixDelayLine`
hands it over ``vision.latency_s`` later, and the estimator applies it at
its capture time (``guidance/estimator.py``).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from sim.clock import Clock
from sim.frames import wrap_pi
from sim.messages import AircraftState, PoseFix, Vec3, frozen_array
from sim.params import ParamError
from sim.sensor_params import (AirspeedParams, AttitudeParams, BaroParams, GpsParams, ImuParams, SensorParams,
                               VisionParams)


# ---------------------------------------------------------------------------------------------------
# Measurements
@dataclass(frozen=True, slots=True)
class ImuSample:
    """One IMU output: specific force, body rates and the AHRS attitude, all at ``t_s``."""

    t_s: float
    accel_body_mps2: Vec3           # specific force, body axes (at rest: (0, 0, -g)), m/s^2
    omega_body_radps: Vec3          # body rates p, q, r, rad/s
    roll_rad: float
    pitch_rad: float
    yaw_runway_rad: float           # heading relative to the runway heading, rad


@dataclass(frozen=True, slots=True)
class BaroSample:
    t_s: float
    height_m: float                 # barometric height of the CG above the runway, m


@dataclass(frozen=True, slots=True)
class AirspeedSample:
    t_s: float
    airspeed_mps: float             # true airspeed, m/s


@dataclass(frozen=True, slots=True)
class GpsFix:
    t_s: float
    p_runway_m: Vec3                # antenna (= CG) position converted to the runway frame, m


@dataclass(frozen=True, slots=True)
class PositionPrior:
    """Where the estimator starts: the first GPS fix, or a planned position in a GPS-denied run."""

    t_s: float
    p_runway_m: Vec3
    cov_runway_m2: np.ndarray       # (3, 3), m^2
    source: str                     # "gps" or "prior"


@dataclass(frozen=True, slots=True)
class SensorReadings:
    """What the sensors deliver on one control tick; None for each sensor that is not due or has no output."""

    t_s: float
    imu: ImuSample | None
    baro: BaroSample | None
    airspeed: AirspeedSample | None
    gps: GpsFix | None
    weight_on_wheels: bool          # any gear switch closed (the switches are read every tick, noise-free)


# ---------------------------------------------------------------------------------------------------
# Sensors
class _Periodic:
    """Due on the ticks that are multiples of its period (the rate must divide the control rate)."""

    def __init__(self, *, rate_hz: int, clock: Clock, control_rate_hz: int, name: str):
        if rate_hz <= 0 or control_rate_hz % rate_hz:
            divisors = [d for d in range(1, control_rate_hz + 1) if control_rate_hz % d == 0]
            raise ParamError(f"{name}: {rate_hz} Hz does not divide the {control_rate_hz} Hz control rate; "
                             f"choose one of {divisors}")
        self.rate_hz = rate_hz
        self.dt_s = 1.0 / rate_hz
        self.period_ticks = clock.period_ticks(rate_hz=rate_hz, name=name)

    def due(self, tick: int) -> bool:
        return tick % self.period_ticks == 0


class Imu(_Periodic):
    """Accelerometer and gyro (white noise + turn-on bias + random-walk bias) with the AHRS attitude."""

    def __init__(self, *, params: ImuParams, attitude: AttitudeParams, clock: Clock, control_rate_hz: int,
                 rng: np.random.Generator):
        super().__init__(rate_hz=params.rate_hz, clock=clock, control_rate_hz=control_rate_hz,
                         name="sensors.imu.rate_hz")
        self.params, self.attitude, self.rng = params, attitude, rng
        # sigma_d = N / sqrt(dt): white noise of density N averaged over one sample period [Kalibr].
        self.accel_sigma_mps2 = params.accel_noise_density_mps2_per_rthz / math.sqrt(self.dt_s)
        self.gyro_sigma_radps = params.gyro_noise_density_radps_per_rthz / math.sqrt(self.dt_s)
        self.accel_bias_mps2 = rng.normal(0.0, params.accel_bias_sigma_mps2, 3)
        self.gyro_bias_radps = rng.normal(0.0, params.gyro_bias_sigma_radps, 3)
        self.attitude_bias_rad = rng.normal(0.0, 1.0, 3) * np.array(
            [attitude.roll_pitch_bias_sigma_rad, attitude.roll_pitch_bias_sigma_rad, attitude.yaw_bias_sigma_rad])
        self._attitude_sigma_rad = np.array([attitude.roll_pitch_noise_rad, attitude.roll_pitch_noise_rad,
                                             attitude.yaw_noise_rad])

    def measure(self, state: AircraftState) -> ImuSample | None:
        if not self.due(state.tick):
            return None
        p, rng = self.params, self.rng
        accel = state.accel_body_mps2 + self.accel_bias_mps2 + rng.normal(0.0, self.accel_sigma_mps2, 3)
        gyro = state.omega_body_radps + self.gyro_bias_radps + rng.normal(0.0, self.gyro_sigma_radps, 3)
        att = self.attitude_bias_rad + rng.normal(0.0, 1.0, 3) * self._attitude_sigma_rad
        # b(k+1) = b(k) + sigma_rw sqrt(dt) w: the bias drifts as a random walk between samples.
        self.accel_bias_mps2 = self.accel_bias_mps2 + rng.normal(0.0, p.accel_bias_walk_mps2_per_rts
                                                                 * math.sqrt(self.dt_s), 3)
        self.gyro_bias_radps = self.gyro_bias_radps + rng.normal(0.0, p.gyro_bias_walk_radps_per_rts
                                                                 * math.sqrt(self.dt_s), 3)
        return ImuSample(t_s=state.t_s, accel_body_mps2=frozen_array(accel, (3,)),
                         omega_body_radps=frozen_array(gyro, (3,)),
                         roll_rad=wrap_pi(state.roll_rad + att[0]), pitch_rad=state.pitch_rad + att[1],
                         yaw_runway_rad=wrap_pi(state.yaw_runway_rad + att[2]))


class Barometer(_Periodic):
    """Barometric height above the runway: white noise and a random-walk offset."""

    def __init__(self, *, params: BaroParams, clock: Clock, control_rate_hz: int, rng: np.random.Generator):
        super().__init__(rate_hz=params.rate_hz, clock=clock, control_rate_hz=control_rate_hz,
                         name="sensors.baro.rate_hz")
        self.params, self.rng = params, rng
        self.bias_m = float(rng.normal(0.0, params.bias_sigma_m))

    def measure(self, state: AircraftState) -> BaroSample | None:
        if not self.due(state.tick):
            return None
        p = self.params
        h = -float(state.p_runway_m[2]) + self.bias_m + float(self.rng.normal(0.0, p.noise_m))
        self.bias_m += float(self.rng.normal(0.0, p.bias_walk_m_per_rts * math.sqrt(self.dt_s)))
        return BaroSample(t_s=state.t_s, height_m=h)


class AirspeedSensor(_Periodic):
    """Pitot-static true airspeed with white noise."""

    def __init__(self, *, params: AirspeedParams, clock: Clock, control_rate_hz: int, rng: np.random.Generator):
        super().__init__(rate_hz=params.rate_hz, clock=clock, control_rate_hz=control_rate_hz,
                         name="sensors.airspeed.rate_hz")
        self.params, self.rng = params, rng

    def measure(self, state: AircraftState) -> AirspeedSample | None:
        if not self.due(state.tick):
            return None
        v = state.airspeed_mps + float(self.rng.normal(0.0, self.params.noise_mps))
        return AirspeedSample(t_s=state.t_s, airspeed_mps=max(0.0, v))


class Gps(_Periodic):
    """GNSS position: white noise plus a Gauss-Markov bias; None during an outage and in a GPS-denied run."""

    def __init__(self, *, params: GpsParams, clock: Clock, control_rate_hz: int, rng: np.random.Generator):
        super().__init__(rate_hz=params.rate_hz, clock=clock, control_rate_hz=control_rate_hz,
                         name="sensors.gps.rate_hz")
        self.params, self.rng = params, rng
        self.bias_sigma_m = np.array([params.bias_horizontal_m, params.bias_horizontal_m, params.bias_vertical_m])
        self.noise_sigma_m = np.array([params.noise_horizontal_m, params.noise_horizontal_m, params.noise_vertical_m])
        # phi = exp(-dt / tau): the Gauss-Markov bias decays towards zero over the correlation time.
        self.phi = math.exp(-self.dt_s / params.bias_time_constant_s)
        self.bias_m = rng.normal(0.0, 1.0, 3) * self.bias_sigma_m    # stationary start

    def in_outage(self, state: AircraftState) -> bool:
        p = self.params
        if p.denied:
            return True
        if p.outage_start_s <= state.t_s < p.outage_end_s:
            return True
        return state.alt_agl_m < p.outage_below_height_m

    def measure(self, state: AircraftState) -> GpsFix | None:
        if self.params.denied or not self.due(state.tick):
            return None
        p_meas = state.p_runway_m + self.bias_m + self.rng.normal(0.0, 1.0, 3) * self.noise_sigma_m
        # b(k+1) = phi b(k) + sigma_s sqrt(1 - phi^2) w keeps the stationary sigma_s; it wanders through outages.
        self.bias_m = self.phi * self.bias_m + (self.bias_sigma_m * math.sqrt(1.0 - self.phi ** 2)
                                                * self.rng.normal(0.0, 1.0, 3))
        if self.in_outage(state):
            return None
        return GpsFix(t_s=state.t_s, p_runway_m=frozen_array(p_meas, (3,)))


class SyntheticVisionFix:
    """A stand-in for the vision block: the true position plus noise whose sigma grows with range.

    Call :meth:`measure` on the ticks the camera captures a frame; it returns
    None beyond ``synthetic_max_range_m`` from the threshold centre.
    """

    def __init__(self, *, params: VisionParams, mount_body_m: Vec3, rng: np.random.Generator):
        self.params, self.rng = params, rng
        self.mount_body_m = np.asarray(mount_body_m, dtype=float).reshape(3)

    def sigma_m(self, range_m: float) -> float:
        # sigma(r) = sigma_0 + k r: a marker's apparent size, hence the fix's precision, falls with range.
        return self.params.synthetic_sigma_m + self.params.synthetic_sigma_per_m * range_m

    def measure(self, state: AircraftState) -> PoseFix | None:
        range_m = float(np.linalg.norm(state.p_runway_m))
        if range_m > self.params.synthetic_max_range_m:
            return None
        sigma = self.sigma_m(range_m)
        p = state.p_runway_m + self.rng.normal(0.0, sigma, 3)
        p_cam = p + state.R_body_to_runway @ self.mount_body_m
        return PoseFix(t_s=state.t_s, p_body_runway_m=frozen_array(p, (3,)), p_cam_runway_m=frozen_array(p_cam, (3,)),
                       cov_runway_m2=frozen_array(np.eye(3) * sigma ** 2, (3, 3)), n_markers=4, method="synthetic")


class FixDelayLine:
    """Holds vision fixes until ``latency_s`` after their capture time, as the vision pipeline would."""

    def __init__(self, *, latency_s: float):
        self.latency_s = latency_s
        self._queue: deque[PoseFix] = deque()

    def push(self, fix: PoseFix | None) -> None:
        if fix is not None:
            self._queue.append(fix)

    def pop_due(self, t_s: float) -> tuple[PoseFix, ...]:
        """The fixes whose capture time + latency is at or before ``t_s`` (1 us tolerance for tick rounding)."""
        out = []
        while self._queue and self._queue[0].t_s + self.latency_s <= t_s + 1e-6:
            out.append(self._queue.popleft())
        return tuple(out)


# ---------------------------------------------------------------------------------------------------
class SensorSuite:
    """The navigation sensors of one run; :meth:`measure` once per control tick.

    ``rng`` is the run's generator for the sensors; each sensor draws from its own spawned child.
    """

    def __init__(self, *, params: SensorParams, clock: Clock, control_rate_hz: int, rng: np.random.Generator):
        if clock.base_rate_hz % control_rate_hz:
            raise ParamError(f"sim.control_rate_hz: {control_rate_hz} Hz does not divide the {clock.base_rate_hz} Hz "
                             f"base rate; choose a divisor")
        self.params = params
        rng_imu, rng_baro, rng_air, rng_gps, rng_prior = rng.spawn(5)
        common = {"clock": clock, "control_rate_hz": control_rate_hz}
        self.imu = Imu(params=params.imu, attitude=params.attitude, rng=rng_imu, **common)
        self.baro = Barometer(params=params.baro, rng=rng_baro, **common)
        self.airspeed = AirspeedSensor(params=params.airspeed, rng=rng_air, **common)
        self.gps = Gps(params=params.gps, rng=rng_gps, **common)
        self._rng_prior = rng_prior

    def measure(self, state: AircraftState) -> SensorReadings:
        return SensorReadings(t_s=state.t_s, imu=self.imu.measure(state), baro=self.baro.measure(state),
                              airspeed=self.airspeed.measure(state), gps=self.gps.measure(state),
                              weight_on_wheels=state.any_weight_on_wheels)

    def initial_prior(self, state: AircraftState) -> PositionPrior:
        """The estimator's starting position: a GPS fix, or (GPS denied or in outage) a planned position.

        GPS: the fix with the covariance of its noise plus its bias.  Denied:
        the true position moved ``denied_initial_error_m`` horizontally in a
        random direction, with ``denied_initial_sigma_m`` per horizontal axis
        and the barometer's sigma (noise and offset) vertically.
        """
        g = self.params.gps
        if not self.gps.in_outage(state):
            p = state.p_runway_m + self.gps.bias_m + self._rng_prior.normal(0.0, 1.0, 3) * self.gps.noise_sigma_m
            cov = np.diag(self.gps.bias_sigma_m ** 2 + self.gps.noise_sigma_m ** 2)
            return PositionPrior(t_s=state.t_s, p_runway_m=frozen_array(p, (3,)),
                                 cov_runway_m2=frozen_array(cov, (3, 3)), source="gps")
        b = self.params.baro
        heading = float(self._rng_prior.uniform(0.0, 2.0 * math.pi))
        sigma_z = math.hypot(b.noise_m, b.bias_sigma_m)
        error = np.array([g.denied_initial_error_m * math.cos(heading), g.denied_initial_error_m * math.sin(heading),
                          float(self._rng_prior.normal(0.0, sigma_z))])
        cov = np.diag([g.denied_initial_sigma_m ** 2, g.denied_initial_sigma_m ** 2, sigma_z ** 2])
        return PositionPrior(t_s=state.t_s, p_runway_m=frozen_array(state.p_runway_m + error, (3,)),
                             cov_runway_m2=frozen_array(cov, (3, 3)), source="prior")
