"""The runway's circular colour markers: one layout for the renderer and for vision.

Layout (after the seed paper, four markers extendable to 6 or 8): the markers
stand in pairs, one on each side of the centreline near the runway edges, in
the touchdown zone.  Pair k lies ``marker_first_x_m + k * marker_spacing_m``
beyond the threshold; each marker's outer rim is ``marker_edge_inset_m`` inside
the paved edge.  Colours run yellow, blue, green, red, repeating, left marker
of a pair first (left = -y in the runway frame).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim.params import ParamError

COLORS = ("yellow", "blue", "green", "red")


@dataclass(frozen=True)
class Marker:
    index: int
    color: str
    p_runway_m: tuple[float, float, float]  # centre, on the runway surface (z = 0)
    diameter_m: float


@dataclass(frozen=True)
class MarkerLayout:
    markers: tuple[Marker, ...]

    @classmethod
    def from_runway(cls, runway) -> "MarkerLayout":
        """Build the layout from a scenario's ``RunwayParams``."""
        n_pairs = runway.markers // 2
        y_abs = runway.width_m / 2.0 - runway.marker_edge_inset_m - runway.marker_diameter_m / 2.0
        if y_abs <= runway.marker_diameter_m / 2.0:
            raise ParamError(f"runway.marker_diameter_m: {runway.marker_diameter_m} m markers do not fit twice across "
                             f"a {runway.width_m} m runway; use smaller markers or a wider runway")
        last_x = runway.marker_first_x_m + (n_pairs - 1) * runway.marker_spacing_m
        if last_x + runway.marker_diameter_m / 2.0 > runway.length_m:
            raise ParamError(f"runway.marker_spacing_m: the last marker pair at {last_x:.1f} m lies beyond the "
                             f"{runway.length_m} m runway; reduce the spacing or the number of markers")
        markers = []
        for k in range(n_pairs):
            x = runway.marker_first_x_m + k * runway.marker_spacing_m
            for side, y in enumerate((-y_abs, y_abs)):
                i = 2 * k + side
                markers.append(Marker(index=i, color=COLORS[i % len(COLORS)], p_runway_m=(x, y, 0.0),
                                      diameter_m=runway.marker_diameter_m))
        return cls(markers=tuple(markers))

    @property
    def positions_runway_m(self) -> np.ndarray:
        return np.array([m.p_runway_m for m in self.markers], dtype=np.float64)

    @property
    def colors(self) -> tuple[str, ...]:
        return tuple(m.color for m in self.markers)
