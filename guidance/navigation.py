"""Navigation sources: what guidance is allowed to know.

``TruthNavigation`` passes the true state through (the reference against which
the vision estimator of the closed-loop issue is compared); it has no
uncertainty, so its covariance is zero.
"""
from __future__ import annotations

import numpy as np

from sim.messages import AircraftState, NavEstimate, frozen_array


class TruthNavigation:
    """NavEstimate = the true state, at the time it was read."""

    source = "truth"

    def __init__(self) -> None:
        self._zero_cov = frozen_array(np.zeros((3, 3)), (3, 3))   # read-only, so one array serves every estimate

    def update(self, state: AircraftState) -> NavEstimate:
        return NavEstimate(
            t_s=state.t_s, p_runway_m=state.p_runway_m, v_runway_mps=state.v_runway_mps,
            roll_rad=state.roll_rad, pitch_rad=state.pitch_rad, yaw_runway_rad=state.yaw_runway_rad,
            omega_body_radps=state.omega_body_radps, airspeed_mps=state.airspeed_mps, alt_agl_m=state.alt_agl_m,
            weight_on_wheels=state.any_weight_on_wheels, cov_p_runway_m2=self._zero_cov,
            source=self.source)
