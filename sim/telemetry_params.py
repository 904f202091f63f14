"""MAVLink telemetry parameters: the `[telemetry]` table of a scenario.

Every stream rate must divide ``sim.control_rate_hz`` (telemetry is emitted on
control ticks); :func:`check_rates` says which rates are allowed when one does
not.  The defaults are those of a typical autopilot telemetry link.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from sim.params import ParamError, param


@dataclass(frozen=True)
class TelemetryParams:
    """MAVLink telemetry streams (DIR/telemetry.tlog, and --mavlink live): rates and identity."""

    heartbeat_rate_hz: int = param(1, unit="Hz", lo=1, hi=1200, doc="HEARTBEAT rate (flight mode = guidance phase)")
    sys_status_rate_hz: int = param(1, unit="Hz", lo=1, hi=1200, doc="SYS_STATUS rate")
    attitude_rate_hz: int = param(10, unit="Hz", lo=1, hi=1200, doc="ATTITUDE rate")
    global_position_rate_hz: int = param(5, unit="Hz", lo=1, hi=1200, doc="GLOBAL_POSITION_INT rate (true state)")
    local_position_rate_hz: int = param(5, unit="Hz", lo=1, hi=1200,
                                        doc="LOCAL_POSITION_NED rate (true state, NED at the threshold)")
    vfr_hud_rate_hz: int = param(5, unit="Hz", lo=1, hi=1200, doc="VFR_HUD rate")
    nav_cov_rate_hz: int = param(2, unit="Hz", lo=1, hi=1200,
                                 doc="LOCAL_POSITION_NED_COV rate (the navigation estimate and its covariance)")
    estimator_status_rate_hz: int = param(2, unit="Hz", lo=1, hi=1200,
                                          doc="ESTIMATOR_STATUS rate (the navigation estimate's accuracy)")
    marker_lock_lost_s: float = param(1.0, unit="s", lo=0.0, hi=60.0,
                                      doc="time without any detected marker after which STATUSTEXT reports the lock lost")
    system_id: int = param(1, unit="", lo=1, hi=255, doc="MAVLink system id of the simulated aircraft")
    component_id: int = param(1, unit="", lo=1, hi=255, doc="MAVLink component id (1 = MAV_COMP_ID_AUTOPILOT1)")
    tlog_start_unix_s: int = param(0, unit="s", lo=0, hi=2**32 - 1,
                                   doc="Unix time stamped in the tlog at simulation time 0 (the tlog clock is "
                                       "the simulation clock)")

    def rates_hz(self) -> dict[str, int]:
        """Every stream rate, by parameter name."""
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name.endswith("_rate_hz")}


def check_rates(params: TelemetryParams, *, control_rate_hz: int) -> None:
    """Raise a :class:`ParamError` naming the first rate that does not divide the control rate."""
    for name, rate_hz in params.rates_hz().items():
        if control_rate_hz % rate_hz:
            allowed = ", ".join(str(d) for d in range(1, control_rate_hz + 1) if control_rate_hz % d == 0)
            raise ParamError(f"telemetry.{name}: {rate_hz} Hz does not divide sim.control_rate_hz "
                             f"{control_rate_hz} Hz; choose one of {allowed}")
