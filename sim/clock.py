"""The one simulation clock: an integer tick at the base rate; every component runs every N ticks."""
from __future__ import annotations

from dataclasses import dataclass

from sim.params import ParamError


@dataclass(frozen=True)
class Clock:
    base_rate_hz: int

    def period_ticks(self, *, rate_hz: int, name: str) -> int:
        """Ticks between two runs of a component at ``rate_hz``; rejects rates that do not divide the base rate."""
        if rate_hz <= 0 or self.base_rate_hz % rate_hz:
            divisors = [d for d in range(1, self.base_rate_hz + 1) if self.base_rate_hz % d == 0]
            raise ParamError(f"{name}: {rate_hz} Hz does not divide the {self.base_rate_hz} Hz base rate; "
                             f"choose one of {divisors}")
        return self.base_rate_hz // rate_hz

    def time_s(self, tick: int) -> float:
        """Time of a tick, computed from the integer tick (no float accumulation)."""
        return tick / self.base_rate_hz

    def ticks(self, seconds: float) -> int:
        return int(round(seconds * self.base_rate_hz))
