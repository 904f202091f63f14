"""Small discrete controllers shared by the guidance laws."""
from __future__ import annotations

from dataclasses import dataclass


def clamp(value: float, lo: float, hi: float) -> float:
    return lo if value < lo else hi if value > hi else value


@dataclass
class PI:
    """u = kp e + ki integral(e dt), output clamped to [lo, hi].

    Anti-windup by conditional integration: the integral only grows while the
    output is not saturated in the direction the error pushes it.
    """

    kp: float
    ki: float
    lo: float
    hi: float
    integral: float = 0.0

    def update(self, *, error: float, dt_s: float, feedforward: float = 0.0) -> float:
        u_unsat = feedforward + self.kp * error + self.ki * self.integral
        saturated_high = u_unsat >= self.hi and error > 0.0
        saturated_low = u_unsat <= self.lo and error < 0.0
        if not (saturated_high or saturated_low):
            self.integral += error * dt_s
        return clamp(feedforward + self.kp * error + self.ki * self.integral, self.lo, self.hi)

    def preset(self, *, output: float, error: float = 0.0, feedforward: float = 0.0) -> None:
        """Set the integral so that the current output equals ``output`` (bumpless start)."""
        if self.ki > 0.0:
            self.integral = (output - feedforward - self.kp * error) / self.ki


@dataclass
class Washout:
    """First-order high-pass filter y = s tau / (1 + s tau) x, discretised by backward Euler."""

    tau_s: float
    low_pass: float = 0.0

    def update(self, *, value: float, dt_s: float) -> float:
        a = dt_s / (self.tau_s + dt_s)
        self.low_pass += a * (value - self.low_pass)
        return value - self.low_pass
