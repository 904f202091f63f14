"""Tuning of the navigation filter (``guidance/estimator.py``) beyond the sensor noise models.

The sensor noise the filter assumes comes from :class:`sim.sensor_params.SensorParams`
(the same numbers the sensors are simulated with); this group holds what is
the filter's own: the gate, the model-error process noise, the priors of the
states no sensor parameter describes, and the length of the state history
used to apply late vision fixes at their capture time.
"""
from __future__ import annotations

from dataclasses import dataclass

from sim.params import param


@dataclass(frozen=True)
class EstimatorParams:
    """The vision/inertial navigation filter: gating, process-noise tuning, priors and delayed-fix history."""

    gate_probability: float = param(0.999, unit="", lo=0.5, hi=0.999999,
                                    doc="chi-square gate: a measurement whose NIS exceeds chi2.ppf(p, dof) is "
                                        "rejected and recorded (0.999: 16.3 for a 3-D fix, 10.8 for a scalar)")
    accel_model_noise_mps2_per_rthz: float = param(
        0.05, unit="m/s^2/sqrt(Hz)", lo=0.0, hi=10.0,
        doc="continuous white acceleration added to the IMU noise for what the sampled-IMU model misses "
            "(specific force held between samples, gear impacts); 0 for a filter that trusts its model")
    wind_walk_mps_per_rts: float = param(0.1, unit="m/s/sqrt(s)", lo=0.0, hi=10.0,
                                         doc="random walk of the horizontal wind states")
    attitude_bias_walk_rad_per_rts: float = param(
        1e-4, unit="rad/sqrt(s)", lo=0.0, hi=0.1,
        doc="random walk of the attitude-bias states (the simulated bias is constant; a little walk lets the "
            "filter follow a slow drift or settle after a step instead of locking onto its first estimate)")
    wind_sigma_mps: float = param(3.0, unit="m/s", lo=0.01, hi=30.0, doc="prior sigma of each horizontal wind component")
    initial_velocity_sigma_mps: float = param(2.5, unit="m/s", lo=0.01, hi=50.0,
                                              doc="prior sigma per axis of the air-relative velocity taken as the "
                                                  "airspeed along the nose (angle of attack and sideslip unknown)")
    airspeed_min_mps: float = param(8.0, unit="m/s", lo=0.0, hi=100.0,
                                    doc="airspeed samples below this are not used (pitot unreliable when slow)")
    gravity_mps2: float = param(9.80665, unit="m/s^2", lo=9.7, hi=9.9, doc="gravity added to the rotated specific force")
    history_s: float = param(0.5, unit="s", lo=0.0, hi=5.0,
                             doc="state history kept to apply a late measurement at its capture time; "
                                 "older ones are dropped and recorded; must exceed sensors.vision.latency_s")
    ground_lateral_sigma_mps: float = param(0.3, unit="m/s", lo=0.001, hi=10.0,
                                            doc="on the wheels: velocity across the heading is zero to this sigma "
                                                "(tyres do not slide sideways; the non-holonomic constraint)")
    ground_vertical_sigma_mps: float = param(0.1, unit="m/s", lo=0.001, hi=10.0,
                                             doc="on the wheels: vertical velocity is zero to this sigma")
    zupt_window_s: float = param(0.5, unit="s", lo=0.05, hi=10.0,
                                 doc="zero-velocity update: the IMU must look stationary for this long")
    zupt_gyro_max_radps: float = param(0.02, unit="rad/s", lo=0.0, hi=1.0,
                                       doc="stationary: every body rate below this over the window")
    zupt_accel_tolerance_mps2: float = param(0.15, unit="m/s^2", lo=0.0, hi=5.0,
                                             doc="stationary: every specific-force axis within this of its value at the window's start")
    zupt_speed_max_mps: float = param(3.0, unit="m/s", lo=0.0, hi=30.0,
                                      doc="zero-velocity update only while the estimated ground speed is below this")
    zupt_rest_tolerance_mps2: float = param(0.5, unit="m/s^2", lo=0.01, hi=5.0,
                                            doc="zero-velocity update only while the bias-corrected specific force is "
                                                "gravity's at the measured attitude to this, per axis (braking is not)")
    zupt_sigma_mps: float = param(0.02, unit="m/s", lo=0.001, hi=1.0, doc="zero-velocity update: sigma per axis")
