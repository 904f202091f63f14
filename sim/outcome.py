"""Landing outcomes and the one place their thresholds are defined.

Every run ends in exactly one :class:`Outcome`.  The thresholds come from two
stated references, scaled to the aircraft and the runway:

* Touchdown box: FAA AC 120-28D (Criteria for Approval of Category III
  Weather Minima), autoland touchdown: no earlier than 200 ft and no later
  than 2700 ft from the threshold with the glide path aimed 1000 ft beyond
  it, and within 27 ft of the centreline on a 150 ft wide runway.  Scaled
  here by the aim point (box = 0.2 to 2.7 aim-point distances) and by the
  runway half-width (|y| <= 27/75 of the half-width).
* Descent velocity: 14 CFR 23.473(d), limit descent velocity
  V = 4.4 (W/S)^(1/4) ft/s with W/S in lb/ft^2, not less than 7 ft/s and not
  more than 10 ft/s; above it the landing is hard.  The landing gear must
  absorb 1.2 times the limit (14 CFR 23.723(b), reserve energy): above that
  the gear is taken to fail and the run is a crash.

Priority when several apply: aborted, timeout, go_around, crashed,
hard_landing, excursion, short, long, landed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from sim.messages import AircraftState

FT_TO_M = 0.3048
N_PER_M2_TO_LB_PER_FT2 = 0.0208854342

# AC 120-28D touchdown box, ft, for a glide path aimed 1000 ft beyond the threshold on a 150 ft wide runway.
AC120_28D_AIM_FT = 1000.0
AC120_28D_BOX_START_FT = 200.0
AC120_28D_BOX_END_FT = 2700.0
AC120_28D_LATERAL_FT = 27.0
AC120_28D_HALF_WIDTH_FT = 75.0
RESERVE_ENERGY_FACTOR = 1.2  # 14 CFR 23.723(b)


class Outcome(str, Enum):
    LANDED = "landed"
    HARD_LANDING = "hard_landing"
    SHORT = "short"
    LONG = "long"
    EXCURSION = "excursion"
    CRASHED = "crashed"
    GO_AROUND = "go_around"
    TIMEOUT = "timeout"
    ABORTED = "aborted"


def part23_limit_sink_mps(*, mass_kg: float, wing_area_m2: float) -> float:
    """14 CFR 23.473(d) limit descent velocity, m/s."""
    wing_loading_psf = mass_kg * 9.80665 / wing_area_m2 * N_PER_M2_TO_LB_PER_FT2
    v_fps = min(10.0, max(7.0, 4.4 * wing_loading_psf ** 0.25))
    return v_fps * FT_TO_M


@dataclass(frozen=True)
class OutcomeLimits:
    """Thresholds of the outcome classes, in this aircraft's and runway's units."""

    box_start_m: float           # earliest acceptable touchdown, beyond the threshold
    box_end_m: float             # latest acceptable touchdown
    lateral_m: float             # largest acceptable |y| at touchdown
    runway_length_m: float
    runway_half_width_m: float   # a main wheel beyond this |y| is off the paved surface
    limit_sink_mps: float        # above: hard landing
    crash_sink_mps: float        # above: the gear fails

    @classmethod
    def for_run(cls, *, aim_point_m: float, runway_length_m: float, runway_width_m: float, mass_kg: float,
                wing_area_m2: float) -> "OutcomeLimits":
        aim = max(aim_point_m, 1.0)
        limit = part23_limit_sink_mps(mass_kg=mass_kg, wing_area_m2=wing_area_m2)
        return cls(box_start_m=aim * AC120_28D_BOX_START_FT / AC120_28D_AIM_FT,
                   box_end_m=aim * AC120_28D_BOX_END_FT / AC120_28D_AIM_FT,
                   lateral_m=runway_width_m / 2.0 * AC120_28D_LATERAL_FT / AC120_28D_HALF_WIDTH_FT,
                   runway_length_m=runway_length_m, runway_half_width_m=runway_width_m / 2.0,
                   limit_sink_mps=limit, crash_sink_mps=RESERVE_ENERGY_FACTOR * limit)


@dataclass(frozen=True)
class Touchdown:
    x_m: float
    y_m: float
    sink_rate_mps: float
    airspeed_mps: float
    pitch_deg: float
    roll_deg: float
    time_s: float


@dataclass(frozen=True)
class Stop:
    x_m: float
    y_m: float


class LandingMonitor:
    """Watches the true state and remembers the touchdown, the stop and any excursion or crash."""

    def __init__(self, *, limits: OutcomeLimits, wheel_half_track_m: float):
        self.limits = limits
        self.wheel_half_track_m = wheel_half_track_m
        self.touchdown: Touchdown | None = None
        self.stop: Stop | None = None
        self.structure_contact = False
        self.structure_contact_parts: tuple[str, ...] = ()
        self.left_paved_surface = False
        self.max_abs_y_on_ground_m = 0.0

    def observe(self, state: AircraftState) -> None:
        if state.structure_contact and not self.structure_contact:
            self.structure_contact = True
            self.structure_contact_parts = state.structure_contacts
        if state.any_weight_on_wheels:
            if self.touchdown is None:
                self.touchdown = Touchdown(
                    x_m=float(state.p_runway_m[0]), y_m=float(state.p_runway_m[1]),
                    sink_rate_mps=float(state.v_runway_mps[2]), airspeed_mps=state.airspeed_mps,
                    pitch_deg=math.degrees(state.pitch_rad), roll_deg=math.degrees(state.roll_rad),
                    time_s=state.t_s)
            y = abs(float(state.p_runway_m[1]))
            self.max_abs_y_on_ground_m = max(self.max_abs_y_on_ground_m, y)
            x = float(state.p_runway_m[0])
            if (y + self.wheel_half_track_m > self.limits.runway_half_width_m or x > self.limits.runway_length_m
                    or x < 0.0):
                self.left_paved_surface = True

    def record_stop(self, state: AircraftState) -> None:
        self.stop = Stop(x_m=float(state.p_runway_m[0]), y_m=float(state.p_runway_m[1]))


def classify(*, monitor: LandingMonitor, ended_by: str) -> Outcome:
    """The one outcome of a run.  ``ended_by`` is how the loop ended: stopped, go_around, timeout or aborted."""
    if ended_by == "aborted":
        return Outcome.ABORTED
    lim = monitor.limits
    td = monitor.touchdown
    if monitor.structure_contact or (td is not None and td.sink_rate_mps > lim.crash_sink_mps):
        return Outcome.CRASHED
    if ended_by == "go_around":
        # A touch-and-go is still a go-around, unless the touch itself was hard.
        if td is not None and td.sink_rate_mps > lim.limit_sink_mps:
            return Outcome.HARD_LANDING
        return Outcome.GO_AROUND
    if ended_by == "timeout" or td is None:
        return Outcome.TIMEOUT
    if td.sink_rate_mps > lim.limit_sink_mps:
        return Outcome.HARD_LANDING
    if monitor.left_paved_surface and td.x_m >= 0.0:
        return Outcome.EXCURSION
    if td.x_m < lim.box_start_m:
        return Outcome.SHORT
    if abs(td.y_m) > lim.lateral_m:
        return Outcome.EXCURSION
    if td.x_m > lim.box_end_m:
        return Outcome.LONG
    return Outcome.LANDED
