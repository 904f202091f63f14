"""A synthetic truth trajectory and a driver that feeds the sensors and the estimator from it.

The truth is the discrete process the filter models exactly: the
acceleration ``a_k`` at each 60 Hz tick is held over the tick
(``v' = v + a dt``, ``p' = p + v dt + a dt^2/2``), and the specific force the
IMU reads is ``f_k = R_k^T (a_k - g e_z)``.  A straight 6 degree glide at
17 m/s with gentle sinusoidal weaving, bobbing and surging, in a steady wind.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from guidance.estimator import MarkerNavEstimator
from guidance.estimator_params import EstimatorParams
from sim.clock import Clock
from sim.frames import R_body_to_level, wrap_pi
from sim.messages import AircraftState, frozen_array
from sim.sensor_params import SensorParams
from sim.sensors import FixDelayLine, SensorSuite, SyntheticVisionFix

BASE_HZ, CONTROL_HZ, CAMERA_HZ = 120, 60, 20
CLOCK = Clock(base_rate_hz=BASE_HZ)
MOUNT_BODY_M = np.array([0.3, 0.0, 0.05])


def make_state(*, tick: int, p, v, a, wind, gravity_mps2: float, alpha_rad: float = math.radians(4.0),
               on_ground: bool = False) -> AircraftState:
    """An AircraftState whose attitude follows the velocity (coordinated flight) and whose IMU reads a - g."""
    vh = math.hypot(v[0], v[1])
    yaw = math.atan2(v[1], v[0])
    pitch = math.atan2(-v[2], vh) + alpha_rad
    # Coordinated turn: bank so that the lateral acceleration comes from tilting the lift.
    a_lat = -math.sin(yaw) * a[0] + math.cos(yaw) * a[1]
    roll = math.atan2(a_lat, gravity_mps2)
    R = R_body_to_level(roll_rad=roll, pitch_rad=pitch, yaw_rad=yaw)
    f_body = R.T @ (np.asarray(a) - np.array([0.0, 0.0, gravity_mps2]))
    v_air = np.asarray(v) - np.asarray(wind)
    return AircraftState(
        tick=tick, t_s=CLOCK.time_s(tick), p_runway_m=frozen_array(p, (3,)), v_runway_mps=frozen_array(v, (3,)),
        R_body_to_runway=frozen_array(R, (3, 3)), roll_rad=roll, pitch_rad=pitch, yaw_runway_rad=wrap_pi(yaw),
        omega_body_radps=frozen_array(np.zeros(3), (3,)), accel_body_mps2=frozen_array(f_body, (3,)),
        airspeed_mps=float(np.linalg.norm(v_air)), alpha_rad=alpha_rad, beta_rad=0.0, alt_agl_m=-float(p[2]),
        wind_runway_mps=frozen_array(wind, (3,)), gear_names=("nose", "left", "right"),
        weight_on_wheels=(on_ground,) * 3, gear_force_body_N=(0.0, 0.0, 0.0), structure_contacts=(),
        elevator_pos_rad=0.0, aileron_pos_rad=0.0, rudder_pos_rad=0.0, flap_pos_deg=0.0, throttle_norm=0.3,
        mass_kg=11.0)


def glide_truth(*, duration_s: float, gravity_mps2: float, x0_m: float = -400.0,
                wind=(-3.0, 1.5, 0.0)) -> list[AircraftState]:
    """The synthetic approach, one state per 60 Hz control tick."""
    gamma = math.radians(6.0)
    speed = 17.0
    p = np.array([x0_m, 2.0, x0_m * math.tan(gamma)])
    v = np.array([speed * math.cos(gamma), 0.0, speed * math.sin(gamma)])
    dt = 1.0 / CONTROL_HZ
    step = BASE_HZ // CONTROL_HZ
    states = []
    for k in range(int(round(duration_s * CONTROL_HZ)) + 1):
        t = k * dt
        a = np.array([0.15 * math.sin(2 * math.pi * t / 10.0),
                      0.6 * math.sin(2 * math.pi * t / 8.0),
                      0.15 * math.sin(2 * math.pi * t / 6.0)])
        states.append(make_state(tick=k * step, p=p.copy(), v=v.copy(), a=a, wind=np.asarray(wind, float),
                                 gravity_mps2=gravity_mps2))
        p = p + v * dt + 0.5 * a * dt ** 2
        v = v + a * dt
    return states


@dataclass
class Run:
    """Per-tick truth and estimate of one run."""

    t_s: list = field(default_factory=list)
    err_m: list = field(default_factory=list)      # estimate - truth, position
    P_m2: list = field(default_factory=list)       # position covariance
    nees: list = field(default_factory=list)
    estimator: MarkerNavEstimator | None = None
    states: list = field(default_factory=list)


def run_filter(*, states, sensors: SensorParams, params: EstimatorParams, seed: int,
               fix_filter=None, vision=True, ground_ray_lever=None) -> Run:
    """Drive SensorSuite + synthetic vision + MarkerNavEstimator over ``states`` (control ticks).

    ``fix_filter(fix) -> fix | None`` may drop or alter a fix before it enters the delay line.
    ``ground_ray_lever(state) -> J`` (3x3, m/rad) makes every fix a ground-ray fix: moved by J b, b the
    attitude sensor's own bias in this run, and carrying J (``J_p_attitude_m_per_rad``).
    """
    rng = np.random.default_rng(seed)
    rng_sensors, rng_vision = rng.spawn(2)
    suite = SensorSuite(params=sensors, clock=CLOCK, control_rate_hz=CONTROL_HZ, rng=rng_sensors)
    camera = SyntheticVisionFix(params=sensors.vision, mount_body_m=MOUNT_BODY_M, rng=rng_vision)
    delay = FixDelayLine(latency_s=sensors.vision.latency_s)
    camera_period = CLOCK.period_ticks(rate_hz=CAMERA_HZ, name="camera")
    est = MarkerNavEstimator(sensors=sensors, params=params)
    out = Run(estimator=est, states=states)
    for k, state in enumerate(states):
        r = suite.measure(state)
        if k == 0:
            est.initialise(prior=suite.initial_prior(state), imu=r.imu, airspeed=r.airspeed)
        if vision and state.tick % camera_period == 0:
            fix = camera.measure(state)
            if fix is not None and ground_ray_lever is not None:
                J = ground_ray_lever(state)
                moved = np.asarray(fix.p_body_runway_m) + J @ suite.imu.attitude_bias_rad
                fix = replace(fix, p_body_runway_m=frozen_array(moved, (3,)), method="ground_rays",
                              J_p_attitude_m_per_rad=frozen_array(J, (3, 3)))
            if fix is not None and fix_filter is not None:
                fix = fix_filter(fix)
            delay.push(fix)
        nav = est.update(t_s=state.t_s, imu=r.imu, gps=r.gps, baro=r.baro, airspeed=r.airspeed,
                         fixes=delay.pop_due(state.t_s), weight_on_wheels=r.weight_on_wheels)
        e = np.asarray(nav.p_runway_m) - state.p_runway_m
        P = np.asarray(nav.cov_p_runway_m2)
        out.t_s.append(state.t_s)
        out.err_m.append(e)
        out.P_m2.append(P)
        out.nees.append(float(e @ np.linalg.solve(P, e)))
    out.t_s, out.err_m, out.P_m2, out.nees = (np.array(out.t_s), np.array(out.err_m), np.array(out.P_m2),
                                              np.array(out.nees))
    return out


def matched_params(*, gravity_mps2: float = 9.80665) -> tuple[SensorParams, EstimatorParams]:
    """Sensor and filter parameters where the filter's models are exactly the simulated ones."""
    return SensorParams(), EstimatorParams(accel_model_noise_mps2_per_rthz=0.0, wind_walk_mps_per_rts=1e-3,
                                           attitude_bias_walk_rad_per_rts=0.0, gravity_mps2=gravity_mps2)


__all__ = ["glide_truth", "run_filter", "matched_params", "make_state", "Run", "CLOCK", "CONTROL_HZ"]
