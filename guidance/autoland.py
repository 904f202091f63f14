"""Autoland guidance: approach, flare, touchdown, rollout and go-around as an explicit state machine.

The law reads only a :class:`NavEstimate` (the true state or the estimator's
output, never both) and returns a :class:`ControlCommand`.

Outer loops (after Beard & McLain, ch. 6 and 10):

* glide path: the commanded sink rate is the glide path's own,
  ``vz_cmd = V_g tan(gamma) - k_h (h_path - h)``; pitch follows a PI on the
  sink-rate error, elevator a PID on the pitch error;
* speed: throttle follows a PI on the airspeed error;
* centreline: straight-line path following, ``chi_cmd = -chi_inf (2/pi)
  atan(k_path y)``; bank follows a PI on the course error, so the aircraft
  crabs into a crosswind by itself; aileron a PD on the bank error; the rudder
  damps yaw through a washout.

Flare: the sink-rate command falls linearly with wheel height from its value
at flare entry to ``touchdown_sink_mps`` (an exponential flare), the throttle
is retarded, and below ``decrab_height_m`` the rudder takes out the crab while
the wings bank into the wind to stop the drift.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from guidance.control import PI, Washout, clamp
from guidance.params import GuidanceParams
from sim.frames import wrap_pi
from sim.messages import ControlCommand, NavEstimate


class Phase(Enum):
    APPROACH = "approach"
    FLARE = "flare"
    TOUCHDOWN = "touchdown"   # main wheels on, nose coming down
    ROLLOUT = "rollout"
    STOPPED = "stopped"
    GO_AROUND = "go_around"


@dataclass(frozen=True)
class Transition:
    t_s: float
    from_phase: Phase
    to_phase: Phase
    condition: str            # the named condition that fired
    detail: str = ""


# The named conditions of the state machine.
COND_FLARE_HEIGHT = "wheel_height_below_flare_height"
COND_MAIN_GEAR_CONTACT = "weight_on_wheels"
COND_DEROTATED = "brake_delay_elapsed"
COND_STOPPED = "groundspeed_below_stop_speed"
COND_UNSTABLE = "unstable_below_decision_height"
COND_CLIMBED = "go_around_climb_complete"
COND_NAV_UNHEALTHY = "navigation_unhealthy_below_decision_height"
COND_FLOATED = "float_beyond_touchdown_zone"


@dataclass
class _Integrators:
    pitch: PI
    sink: PI
    speed: PI
    course: PI
    yaw_washout: Washout


def wheel_height_m(*, nav: NavEstimate, main_gear_body_m) -> float:
    """Height of the lowest main wheel above the runway, from the estimated attitude.

    ``main_gear_body_m``: the main-gear contact points relative to the CG, body axes (FRD), m, one (x, y, z)
    row each."""
    cr, sr = math.cos(nav.roll_rad), math.sin(nav.roll_rad)
    cp, sp = math.cos(nav.pitch_rad), math.sin(nav.pitch_rad)
    # z (down) component of R_body_to_level @ p for each gear point.
    lowest_z = max([-sp * x + sr * cp * y + cr * cp * z for x, y, z in main_gear_body_m])
    return nav.alt_agl_m - lowest_z


@dataclass
class AutolandGuidance:
    """The guidance and control law; call :meth:`update` at the control rate."""

    params: GuidanceParams
    dt_s: float
    main_gear_body_m: np.ndarray          # main-gear contact points relative to the CG, body axes, m
    phase: Phase = Phase.APPROACH
    transitions: list[Transition] = field(default_factory=list)
    finished: bool = False                # STOPPED or go-around complete: the run may end
    _i: _Integrators | None = None
    _flare_entry_sink_mps: float = 0.0
    _flare_entry_t_s: float = 0.0
    _flare_entry_throttle: float = 0.0
    _touchdown_t_s: float = 0.0
    _touchdown_pitch_rad: float = 0.0
    _go_around_start_h_m: float = 0.0
    _last_throttle: float = 0.0
    # Quantities of the last update, for the log.
    last: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        p = self.params
        max_pitch = math.radians(p.max_pitch_deg)
        self._i = _Integrators(
            pitch=PI(kp=p.pitch_kp_norm_per_rad, ki=p.pitch_ki_norm_per_rad_s, lo=-1.0, hi=1.0),
            sink=PI(kp=p.sink_kp_rad_per_mps, ki=p.sink_ki_rad_per_m, lo=-max_pitch, hi=max_pitch),
            speed=PI(kp=p.airspeed_kp_norm_per_mps, ki=p.airspeed_ki_norm_per_m, lo=0.0, hi=1.0),
            course=PI(kp=p.course_kp_rad_per_rad, ki=p.course_ki_rad_per_rad_s,
                      lo=-math.radians(p.max_bank_deg), hi=math.radians(p.max_bank_deg)),
            yaw_washout=Washout(tau_s=p.yaw_damper_washout_s),
        )
        self._initialised = False
        # Angles of the parameters, converted once.
        self._tan_glide_slope = math.tan(math.radians(p.glide_slope_deg))
        self._course_inf_rad = math.radians(p.course_inf_deg)
        self._max_bank_rad = math.radians(p.max_bank_deg)
        self._main_gear_rows = tuple(tuple(row) for row in np.asarray(self.main_gear_body_m, dtype=float).tolist())

    # ------------------------------------------------------------------------------------------------
    def _enter(self, *, to: Phase, t_s: float, condition: str, detail: str = "") -> None:
        self.transitions.append(Transition(t_s=t_s, from_phase=self.phase, to_phase=to, condition=condition,
                                           detail=detail))
        self.phase = to

    def _path_height_m(self, x_m: float) -> float:
        """Wheel height of the glide path at along-track position x."""
        p = self.params
        return max(0.0, (p.aim_point_m - x_m) * self._tan_glide_slope)

    def _nav_problem(self, nav: NavEstimate) -> str:
        """Why the vision estimate cannot be landed on ('' when it can)."""
        p = self.params
        if not math.isfinite(nav.t_last_fix_s):
            return "markers not acquired"
        age = nav.t_s - nav.t_last_fix_s
        if age > p.nav_max_fix_age_s:
            return f"markers lost for {age:.1f} s"
        sigma = math.sqrt(max(nav.cov_p_runway_m2[0, 0], nav.cov_p_runway_m2[1, 1]))
        if sigma > p.nav_max_sigma_m:
            return f"estimate 1-sigma {sigma:.1f} m"
        return ""

    # ------------------------------------------------------------------------------------------------
    def update(self, nav: NavEstimate) -> ControlCommand:
        p = self.params
        i = self._i
        dt = self.dt_s
        t = nav.t_s
        x, y, _ = nav.p_runway_m.tolist()
        h_wheel = wheel_height_m(nav=nav, main_gear_body_m=self._main_gear_rows)
        vx, vy, vz = nav.v_runway_mps.tolist()
        p_radps, q_radps, r_radps = nav.omega_body_radps.tolist()
        v_ground = max(1.0, math.hypot(vx, vy))
        tan_gamma = self._tan_glide_slope
        if not self._initialised:
            i.sink.preset(output=nav.pitch_rad)
            i.speed.preset(output=p.throttle_trim_norm)
            self._last_throttle = p.throttle_trim_norm
            self._initialised = True

        # --- phase transitions ---------------------------------------------------------------------
        h_err = self._path_height_m(x) - h_wheel
        nav_problem = self._nav_problem(nav) if nav.source == "vision" else ""
        if self.phase is Phase.APPROACH and nav.alt_agl_m < p.decision_height_m and nav_problem:
            self._go_around_start_h_m = nav.alt_agl_m
            self._enter(to=Phase.GO_AROUND, t_s=t, condition=COND_NAV_UNHEALTHY, detail=nav_problem)
        if self.phase is Phase.APPROACH:
            if nav.alt_agl_m < p.decision_height_m and (abs(h_err) > p.max_height_error_m
                                                        or abs(y) > p.max_lateral_error_m):
                self._go_around_start_h_m = nav.alt_agl_m
                self._enter(to=Phase.GO_AROUND, t_s=t, condition=COND_UNSTABLE,
                            detail=f"height error {h_err:+.1f} m, lateral error {y:+.1f} m")
            elif h_wheel < p.flare_height_m:
                self._flare_entry_sink_mps = max(vz, p.touchdown_sink_mps)
                self._flare_entry_t_s = t
                self._flare_entry_throttle = self._last_throttle
                self._enter(to=Phase.FLARE, t_s=t, condition=COND_FLARE_HEIGHT, detail=f"wheel height {h_wheel:.2f} m")
        if (self.phase in (Phase.APPROACH, Phase.FLARE) and not nav.weight_on_wheels
                and x > p.aim_point_m + p.max_float_m):
            self._go_around_start_h_m = nav.alt_agl_m
            self._enter(to=Phase.GO_AROUND, t_s=t, condition=COND_FLOATED, detail=f"x {x:.1f} m, wheel height {h_wheel:.2f} m")
        if self.phase in (Phase.APPROACH, Phase.FLARE) and nav.weight_on_wheels:
            self._touchdown_t_s = t
            self._touchdown_pitch_rad = nav.pitch_rad
            self._enter(to=Phase.TOUCHDOWN, t_s=t, condition=COND_MAIN_GEAR_CONTACT)
        elif self.phase is Phase.TOUCHDOWN and t - self._touchdown_t_s >= p.brake_delay_s:
            self._enter(to=Phase.ROLLOUT, t_s=t, condition=COND_DEROTATED)
        if self.phase in (Phase.TOUCHDOWN, Phase.ROLLOUT) and nav.groundspeed_mps < p.stop_speed_mps:
            self._enter(to=Phase.STOPPED, t_s=t, condition=COND_STOPPED)
            self.finished = True
        if self.phase is Phase.GO_AROUND and nav.alt_agl_m > self._go_around_start_h_m + p.go_around_climb_m:
            self._enter(to=Phase.GO_AROUND, t_s=t, condition=COND_CLIMBED)
            self.finished = True

        # --- laws per phase ------------------------------------------------------------------------
        phase = self.phase
        flaps = p.flaps_norm
        brake = 0.0
        steering = 0.0
        yaw_rate_hp = i.yaw_washout.update(value=r_radps, dt_s=dt)
        rudder = p.yaw_damper_norm_per_radps * yaw_rate_hp
        course = math.atan2(vy, vx) if v_ground > 2.0 else nav.yaw_runway_rad
        chi_inf = self._course_inf_rad
        chi_cmd = -chi_inf * (2.0 / math.pi) * math.atan(p.path_k_per_m * y)
        roll_cmd = i.course.update(error=wrap_pi(chi_cmd - course), dt_s=dt)

        if phase in (Phase.APPROACH, Phase.GO_AROUND):
            if phase is Phase.APPROACH:
                vz_cmd = v_ground * tan_gamma - p.height_kp_mps_per_m * h_err
                vz_cmd = clamp(vz_cmd, 0.0, 2.5 * v_ground * tan_gamma + 1.0)
                pitch_cmd = i.sink.update(error=vz - vz_cmd, dt_s=dt)
                throttle = i.speed.update(error=p.approach_airspeed_mps - nav.airspeed_mps, dt_s=dt,
                                          feedforward=0.0)
            else:
                vz_cmd = -3.0
                pitch_cmd = math.radians(min(10.0, p.max_pitch_deg))
                throttle = 1.0
                roll_cmd = clamp(roll_cmd, -math.radians(10.0), math.radians(10.0))
        elif phase is Phase.FLARE:
            frac = clamp(h_wheel / p.flare_height_m, 0.0, 1.0)
            vz_cmd = p.touchdown_sink_mps + (self._flare_entry_sink_mps - p.touchdown_sink_mps) * frac
            pitch_cmd = i.sink.update(error=vz - vz_cmd, dt_s=dt)
            if h_wheel < p.flare_min_pitch_below_m:
                pitch_cmd = max(pitch_cmd, math.radians(p.flare_min_pitch_deg))
            # Power stays on the airspeed loop and is taken out in proportion to the wheel height, and
            # no slower than over flare_throttle_s: a downdraft in the flare is met with power.
            ramp = clamp((t - self._flare_entry_t_s) / p.flare_throttle_s, 0.0, 1.0)
            speed_throttle = i.speed.update(error=p.approach_airspeed_mps - nav.airspeed_mps, dt_s=dt)
            keep = 1.0 if nav.airspeed_mps < p.min_airspeed_mps else max(frac, 1.0 - ramp)  # never cut power near the stall
            throttle = speed_throttle * keep if p.flare_power_hold else self._flare_entry_throttle * (1.0 - ramp)
            if h_wheel < p.decrab_height_m:
                rudder += p.decrab_kp_norm_per_rad * nav.yaw_runway_rad
                drift = vy + p.decrab_centreline_k_per_s * y
                roll_cmd = clamp(-p.drift_kp_rad_per_mps * drift, -math.radians(8.0), math.radians(8.0))
        else:  # TOUCHDOWN, ROLLOUT, STOPPED: on the ground
            vz_cmd = 0.0
            elapsed = t - self._touchdown_t_s
            pitch_cmd = max(0.0, self._touchdown_pitch_rad - math.radians(p.derotate_pitch_rate_dps) * elapsed)
            throttle = 0.0
            roll_cmd = 0.0
            track = (p.steer_kp_norm_per_m * y + p.steer_kp_norm_per_rad * nav.yaw_runway_rad
                     + p.steer_kd_norm_per_radps * r_radps)
            steering = clamp(-track, -1.0, 1.0)
            rudder = clamp(track, -1.0, 1.0)
            if phase is not Phase.TOUCHDOWN:
                brake = p.brake_norm
            if phase is Phase.STOPPED:
                brake = 1.0
        if phase is Phase.GO_AROUND:
            flaps = min(flaps, 0.5)

        if phase in (Phase.APPROACH, Phase.FLARE) and nav.airspeed_mps < p.min_airspeed_mps:
            pitch_cmd -= p.stall_push_rad_per_mps * (p.min_airspeed_mps - nav.airspeed_mps)
        # Control power grows with dynamic pressure: schedule the inner loops by (V_ref / V)^2.
        schedule = clamp((p.gain_ref_airspeed_mps / max(nav.airspeed_mps, 1.0)) ** 2, 0.4, 1.5)
        pitch_err = pitch_cmd - nav.pitch_rad
        elevator = schedule * (-i.pitch.update(error=pitch_err, dt_s=dt)
                               + p.pitch_kd_norm_per_radps * q_radps)
        roll_cmd = clamp(roll_cmd, -self._max_bank_rad, self._max_bank_rad)
        roll_kp = p.ground_roll_kp_norm_per_rad if phase in (Phase.TOUCHDOWN, Phase.ROLLOUT, Phase.STOPPED) \
            else p.roll_kp_norm_per_rad
        aileron = schedule * (roll_kp * (roll_cmd - nav.roll_rad) - p.roll_kd_norm_per_radps * p_radps)
        self._last_throttle = throttle
        self.last = {"h_wheel_m": h_wheel, "h_path_err_m": h_err, "vz_cmd_mps": vz_cmd, "pitch_cmd_rad": pitch_cmd,
                     "roll_cmd_rad": roll_cmd, "course_cmd_rad": chi_cmd}
        return ControlCommand(t_s=t, elevator_norm=clamp(elevator, -1.0, 1.0), aileron_norm=clamp(aileron, -1.0, 1.0),
                              rudder_norm=clamp(rudder, -1.0, 1.0), throttle_norm=clamp(throttle, 0.0, 1.0),
                              flaps_norm=flaps, brake_norm=brake, steering_norm=steering)

