"""Guidance and control parameters: the `[guidance]` table of a scenario.

Defaults are tuned for the project UAV (``autoland_uav``); the c172p scenarios
set their own speeds and heights.  Gains are named ``<loop>_<term>_<output>_per_<input>``.
"""
from __future__ import annotations

from dataclasses import dataclass

from sim.params import param


@dataclass(frozen=True)
class GuidanceParams:
    """Approach, flare, touchdown and rollout: speeds, geometry, gains and limits."""

    # --- approach geometry and speeds --------------------------------------------------------------
    approach_airspeed_mps: float = param(17.0, unit="m/s", lo=5.0, hi=100.0, doc="airspeed held on final")
    glide_slope_deg: float = param(6.0, unit="deg", lo=1.0, hi=15.0, doc="glide path angle")
    aim_point_m: float = param(30.0, unit="m", lo=0.0, hi=2000.0,
                               doc="where the glide path meets the runway, beyond the threshold")
    flaps_norm: float = param(1.0, unit="", lo=0.0, hi=1.0, doc="flap setting on final")
    max_bank_deg: float = param(25.0, unit="deg", lo=5.0, hi=45.0, doc="bank limit")
    max_pitch_deg: float = param(15.0, unit="deg", lo=5.0, hi=30.0, doc="pitch command limit (both signs)")
    course_inf_deg: float = param(40.0, unit="deg", lo=5.0, hi=90.0,
                                  doc="intercept course far from the centreline (Beard & McLain chi_inf)")
    path_k_per_m: float = param(0.03, unit="1/m", lo=0.0001, hi=1.0,
                                doc="how sharply the intercept course turns in near the centreline")
    min_airspeed_mps: float = param(14.5, unit="m/s", lo=1.0, hi=100.0,
                                    doc="stall protection: below it the pitch command is pushed down (about 1.07 Vs with flaps)")
    stall_push_rad_per_mps: float = param(0.05, unit="rad/(m/s)", lo=0.0, hi=1.0,
                                          doc="pitch command reduction per m/s below min_airspeed_mps")
    # --- outer loops -------------------------------------------------------------------------------
    course_kp_rad_per_rad: float = param(1.6, unit="rad/rad", lo=0.0, hi=10.0, doc="bank command per course error")
    course_ki_rad_per_rad_s: float = param(0.05, unit="rad/(rad s)", lo=0.0, hi=5.0, doc="integral of course error")
    height_kp_mps_per_m: float = param(0.35, unit="1/s", lo=0.0, hi=5.0,
                                       doc="sink-rate correction per metre below/above the glide path")
    sink_kp_rad_per_mps: float = param(0.15, unit="rad/(m/s)", lo=0.0, hi=1.0, doc="pitch command per sink-rate error")
    sink_ki_rad_per_m: float = param(0.04, unit="rad/m", lo=0.0, hi=1.0, doc="integral of sink-rate error")
    airspeed_kp_norm_per_mps: float = param(0.08, unit="1/(m/s)", lo=0.0, hi=2.0, doc="throttle per airspeed error")
    airspeed_ki_norm_per_m: float = param(0.04, unit="1/m", lo=0.0, hi=2.0, doc="integral of airspeed error")
    throttle_trim_norm: float = param(0.35, unit="", lo=0.0, hi=1.0, doc="throttle feed-forward on final")
    # --- inner loops -------------------------------------------------------------------------------
    gain_ref_airspeed_mps: float = param(17.0, unit="m/s", lo=1.0, hi=150.0,
                                         doc="inner-loop gains are scheduled by (this / airspeed)^2, clamped to 0.4..1.5")
    pitch_kp_norm_per_rad: float = param(5.0, unit="1/rad", lo=0.0, hi=20.0, doc="elevator per pitch error")
    pitch_kd_norm_per_radps: float = param(0.12, unit="s/rad", lo=0.0, hi=5.0, doc="elevator per pitch rate")
    pitch_ki_norm_per_rad_s: float = param(3.0, unit="1/(rad s)", lo=0.0, hi=20.0, doc="integral of pitch error")
    roll_kp_norm_per_rad: float = param(2.5, unit="1/rad", lo=0.0, hi=20.0, doc="aileron per bank error")
    roll_kd_norm_per_radps: float = param(0.2, unit="s/rad", lo=0.0, hi=5.0, doc="aileron per roll rate")
    yaw_damper_norm_per_radps: float = param(0.4, unit="s/rad", lo=0.0, hi=5.0, doc="rudder per washed-out yaw rate")
    yaw_damper_washout_s: float = param(1.0, unit="s", lo=0.05, hi=20.0, doc="yaw damper washout time constant")
    # --- flare and touchdown -----------------------------------------------------------------------
    flare_height_m: float = param(5.0, unit="m", lo=0.3, hi=30.0, doc="wheel height above the runway where the flare starts")
    touchdown_sink_mps: float = param(0.35, unit="m/s", lo=0.0, hi=3.0, doc="sink rate aimed for at touchdown")
    flare_throttle_s: float = param(1.5, unit="s", lo=0.1, hi=10.0, doc="time over which the throttle is retarded in the flare")
    flare_min_pitch_deg: float = param(1.0, unit="deg", lo=-10.0, hi=15.0,
                                       doc="pitch command floor in the last part of the flare, so that the mains touch first")
    flare_min_pitch_below_m: float = param(1.0, unit="m", lo=0.0, hi=30.0,
                                           doc="wheel height below which flare_min_pitch_deg applies")
    flare_power_hold: bool = param(True, unit="", doc="keep the airspeed loop on the throttle in the flare, scaled "
                                   "down with wheel height (false: retard linearly over flare_throttle_s)")
    decrab_height_m: float = param(1.2, unit="m", lo=0.0, hi=10.0,
                                   doc="wheel height below which the crab is taken out with rudder")
    decrab_kp_norm_per_rad: float = param(1.5, unit="1/rad", lo=0.0, hi=10.0, doc="rudder per heading error in the decrab")
    drift_kp_rad_per_mps: float = param(0.08, unit="rad/(m/s)", lo=0.0, hi=2.0,
                                        doc="bank into wind per m/s of lateral drift, below the decrab height")
    decrab_centreline_k_per_s: float = param(0.3, unit="1/s", lo=0.0, hi=5.0,
                                             doc="below the decrab height, metres off the centreline count as this many "
                                                 "m/s of drift in the bank-into-wind law")
    # --- rollout -----------------------------------------------------------------------------------
    derotate_pitch_rate_dps: float = param(3.0, unit="deg/s", lo=0.1, hi=30.0, doc="nose lowering rate after touchdown")
    steer_kp_norm_per_m: float = param(0.08, unit="1/m", lo=0.0, hi=5.0, doc="nose-wheel steering per metre off centreline")
    steer_kp_norm_per_rad: float = param(1.5, unit="1/rad", lo=0.0, hi=10.0, doc="nose-wheel steering per heading error")
    ground_roll_kp_norm_per_rad: float = param(6.0, unit="1/rad", lo=0.0, hi=50.0,
                                               doc="aileron per bank error on the ground (holds the upwind wing down)")
    steer_kd_norm_per_radps: float = param(0.3, unit="s/rad", lo=0.0, hi=10.0, doc="nose-wheel steering per yaw rate")
    brake_norm: float = param(0.4, unit="", lo=0.0, hi=1.0, doc="brake pressure on the rollout")
    brake_delay_s: float = param(1.0, unit="s", lo=0.0, hi=10.0, doc="delay from main-gear touchdown to braking")
    stop_speed_mps: float = param(0.3, unit="m/s", lo=0.01, hi=5.0, doc="groundspeed below which the aircraft has stopped")
    # --- go-around -------------------------------------------------------------------------------
    decision_height_m: float = param(15.0, unit="m", lo=0.0, hi=300.0,
                                     doc="below this height an unstable approach triggers a go-around")
    max_height_error_m: float = param(6.0, unit="m", lo=0.1, hi=200.0,
                                      doc="largest glide-path error tolerated below the decision height")
    max_lateral_error_m: float = param(6.0, unit="m", lo=0.1, hi=500.0,
                                       doc="largest centreline error tolerated below the decision height")
    max_float_m: float = param(45.0, unit="m", lo=1.0, hi=3000.0,
                               doc="a flare still airborne this far beyond the aim point is abandoned for a go-around")
    nav_max_fix_age_s: float = param(1.0, unit="s", lo=0.05, hi=60.0,
                                     doc="vision navigation: below the decision height, a go-around if no fix was "
                                         "accepted for this long (markers lost)")
    nav_max_sigma_m: float = param(2.0, unit="m", lo=0.01, hi=100.0,
                                   doc="vision navigation: below the decision height, a go-around if the estimate's "
                                       "horizontal 1-sigma exceeds this")
    go_around_climb_m: float = param(30.0, unit="m", lo=5.0, hi=500.0,
                                     doc="height gained in the go-around before the run ends as go_around")
