"""How well navigation did: the estimate's error against the truth at fixed heights and at touchdown,
and how the markers were seen.  Scoring only: nothing here feeds back into the loop."""
from __future__ import annotations

import math

import numpy as np

ERROR_HEIGHTS_M = (50.0, 10.0)   # true heights of the CG above the runway where the error is recorded


def _r(value: float) -> float | None:
    return None if value is None or not math.isfinite(value) else float(round(value, 4))


class NavigationStats:
    def __init__(self, *, runway_length_m: float):
        self.runway_length_m = runway_length_m
        self.error_at_height: dict[float, np.ndarray] = {}
        self.error_at_touchdown: np.ndarray | None = None
        self.frames = 0
        self.frames_with_detections = 0
        self.fixes = 0
        self.acquisition_range_m = math.nan
        self.acquisition_t_s = math.nan
        self.max_error_m = 0.0

    def observe(self, *, state, nav, acquired: bool) -> None:
        """Once per control tick."""
        (nx, ny, nz), (x, y, z) = nav.p_runway_m.tolist(), state.p_runway_m.tolist()
        error = (nx - x, ny - y, nz - z)
        self.max_error_m = max(self.max_error_m, math.hypot(*error))
        for h in ERROR_HEIGHTS_M:
            if h not in self.error_at_height and state.alt_agl_m <= h:
                self.error_at_height[h] = np.array(error)
        if self.error_at_touchdown is None and state.any_weight_on_wheels:
            self.error_at_touchdown = np.array(error)
        if acquired and not math.isfinite(self.acquisition_range_m) and nav.source == "vision":
            self.acquisition_range_m = float(np.linalg.norm(state.p_runway_m))
            self.acquisition_t_s = state.t_s

    def on_frame(self, *, vision) -> None:
        """A camera frame handled: ``vision`` its VisionResult, None where vision did not process it (truth
        navigation, or a stale frame)."""
        self.frames += 1
        if vision is not None:
            self.frames_with_detections += bool(vision.detections)
            self.fixes += vision.fix is not None

    def summary(self, *, source: str, navigation) -> dict:
        def err(e):
            return None if e is None else {"norm_m": _r(float(np.linalg.norm(e))), "x_m": _r(e[0]), "y_m": _r(e[1]),
                                           "z_m": _r(e[2])}
        out = {
            "source": source,
            "error_at_50m": err(self.error_at_height.get(50.0)),
            "error_at_10m": err(self.error_at_height.get(10.0)),
            "error_at_touchdown": err(self.error_at_touchdown),
            "error_at_touchdown_m": None if self.error_at_touchdown is None
            else _r(float(np.linalg.norm(self.error_at_touchdown))),
            "max_error_m": _r(self.max_error_m),
            "frames": self.frames,
            "frames_with_detections": self.frames_with_detections,
            "fixes": self.fixes,
            "acquisition_range_m": _r(self.acquisition_range_m),
            "acquisition_t_s": _r(self.acquisition_t_s),
            "rejected_fixes": getattr(navigation, "rejected_fixes", 0),
        }
        return out
