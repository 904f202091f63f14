"""Scenario files: TOML documents loaded into validated, typed parameter groups.

Every field carries its unit, range and default (see :func:`sim.params.param`);
``autoland describe`` prints them all as a table.  A scenario file may hold any
subset of the keys; missing keys take their defaults.  ``--set KEY=VALUE``
overrides go through exactly the same validation.
"""
from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from guidance.params import GuidanceParams
from sim.camera_params import CameraParams, ImagingParams
from sim.fault_params import FaultParams, validate_faults
from sim.params import ParamError, build, display_key, group, param, to_dict
from sim.sensor_params import SensorParams
from sim.telemetry_params import TelemetryParams

AIRCRAFT_CHOICES = ("autoland_uav", "c172p")
TURBULENCE_CHOICES = ("none", "light", "moderate", "severe")
NAV_SOURCES = ("truth", "vision")


@dataclass(frozen=True)
class InitialParams:
    """Where the approach starts, relative to the runway threshold."""

    distance_m: float = param(600.0, unit="m", lo=50.0, hi=20000.0,
                              doc="distance before the threshold, along the extended centreline")
    altitude_m: float = param(60.0, unit="m", lo=2.0, hi=3000.0, doc="height of the CG above the runway")
    lateral_offset_m: float = param(0.0, unit="m", lo=-2000.0, hi=2000.0,
                                    doc="offset from the extended centreline, + = right of it (looking along the runway)")
    heading_error_deg: float = param(0.0, unit="deg", lo=-90.0, hi=90.0,
                                     doc="initial heading minus runway heading, + = nose right")
    airspeed_mps: float = param(19.0, unit="m/s", lo=5.0, hi=120.0, doc="initial true airspeed")


@dataclass(frozen=True)
class WindParams:
    """Steady wind, discrete gusts and continuous turbulence (JSBSim's own models)."""

    speed_mps: float = param(0.0, unit="m/s", lo=0.0, hi=30.0, doc="steady wind speed")
    from_deg: float = param(0.0, unit="deg", lo=0.0, hi=360.0,
                            doc="direction the wind blows from, degrees true (clockwise from north)")
    gust_mps: float = param(0.0, unit="m/s", lo=0.0, hi=15.0,
                            doc="peak of JSBSim 1-cosine gusts, at seeded random times (0 = none)")
    gust_interval_s: float = param(8.0, unit="s", lo=1.0, hi=600.0,
                                   doc="mean time between the starts of two gusts")
    turbulence: str = param("none", unit="", choices=TURBULENCE_CHOICES,
                            doc="JSBSim MIL-F-8785C (Dryden) turbulence severity, seeded from the run's seed")


@dataclass(frozen=True)
class RunwayParams:
    """The runway, its location and its colour markers."""

    length_m: float = param(250.0, unit="m", lo=40.0, hi=5000.0, doc="paved length from the threshold")
    width_m: float = param(20.0, unit="m", lo=5.0, hi=100.0, doc="paved width")
    heading_deg: float = param(0.0, unit="deg", lo=0.0, hi=360.0, doc="true heading of the landing direction")
    lat_deg: float = param(47.0, unit="deg", lo=-80.0, hi=80.0, doc="geodetic latitude of the threshold centre")
    lon_deg: float = param(8.0, unit="deg", lo=-180.0, hi=180.0, doc="longitude of the threshold centre")
    elevation_m: float = param(400.0, unit="m", lo=-400.0, hi=5000.0, doc="runway elevation above mean sea level")
    markers: int = param(4, unit="", choices=(4, 6, 8), doc="number of circular colour markers")
    marker_diameter_m: float = param(5.0, unit="m", lo=0.2, hi=20.0, doc="diameter of each marker")
    marker_first_x_m: float = param(10.0, unit="m", lo=-100.0, hi=2000.0,
                                    doc="distance of the first marker pair beyond the threshold")
    marker_spacing_m: float = param(40.0, unit="m", lo=1.0, hi=2000.0, doc="distance between marker pairs along the runway")
    marker_edge_inset_m: float = param(0.5, unit="m", lo=0.0, hi=50.0,
                                       doc="gap between a marker's outer rim and the runway edge")


@dataclass(frozen=True)
class NavigationParams:
    """Which state guidance flies on."""

    source: str = param("truth", unit="", choices=NAV_SOURCES,
                        doc="truth: the true state; vision: the estimator fed by the camera")


@dataclass(frozen=True)
class SimParams:
    """The simulation clock and limits."""

    rate_hz: int = param(120, unit="Hz", lo=100, hi=1200, doc="flight-dynamics base rate (one tick)")
    control_rate_hz: int = param(60, unit="Hz", lo=10, hi=1200,
                                 doc="navigation, guidance and logging rate; must divide rate_hz")
    max_time_s: float = param(180.0, unit="s", lo=1.0, hi=3600.0, doc="simulated time after which the run times out")


@dataclass(frozen=True)
class Scenario:
    """One approach-and-landing run."""

    seed: int = param(1, unit="", lo=0, hi=2**63 - 1, doc="seed of the run's numpy Generator and of JSBSim")
    aircraft: str = param("autoland_uav", unit="", choices=AIRCRAFT_CHOICES, doc="aircraft model")
    initial: InitialParams = group(InitialParams)
    wind: WindParams = group(WindParams)
    runway: RunwayParams = group(RunwayParams)
    camera: CameraParams = group(CameraParams)
    imaging: ImagingParams = group(ImagingParams)
    navigation: NavigationParams = group(NavigationParams)
    sensors: SensorParams = group(SensorParams)
    guidance: GuidanceParams = group(GuidanceParams)
    sim: SimParams = group(SimParams)
    telemetry: TelemetryParams = group(TelemetryParams)
    faults: FaultParams = group(FaultParams)

    def validate(self) -> None:
        if self.sim.rate_hz % self.sim.control_rate_hz:
            raise ParamError(f"sim.control_rate_hz: {self.sim.control_rate_hz} Hz does not divide sim.rate_hz "
                             f"{self.sim.rate_hz} Hz; choose a divisor such as {self.sim.rate_hz // 2}")
        if self.sim.rate_hz % self.camera.rate_hz:
            raise ParamError(f"camera.rate_hz: {self.camera.rate_hz} Hz does not divide sim.rate_hz "
                             f"{self.sim.rate_hz} Hz; choose a divisor such as 20 or 30")
        if self.guidance.aim_point_m >= self.runway.length_m:
            raise ParamError(f"guidance.aim_point_m: {self.guidance.aim_point_m} m lies beyond the runway end "
                             f"(runway.length_m = {self.runway.length_m} m); aim inside the first third")
        validate_faults(self)


def _parse_value(text: str) -> Any:
    """A --set value: a TOML value if it parses as one, else a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(data: dict, assignment: str) -> None:
    """Apply one ``KEY=VALUE`` override (dotted key) to the raw scenario dict, in place."""
    if "=" not in assignment:
        raise ParamError(f"--set {assignment!r}: expected KEY=VALUE, for example wind.speed_mps=6")
    key, text = assignment.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if not all(parts):
        raise ParamError(f"--set {assignment!r}: empty part in key {key!r}")
    node = data
    for part in parts[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ParamError(f"--set {display_key(key)}: {part!r} is a value, not a table")
        node = child
    node[parts[-1]] = _parse_value(text.strip())


BASE_KEY = "base"   # a scenario file may name another scenario file (relative to itself) that it amends


def _merge(base: dict, over: dict) -> dict:
    """``over`` on top of ``base``: tables merge key by key, anything else is replaced."""
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _read_scenario_file(path: Path, *, chain: tuple[Path, ...] = ()) -> dict:
    where = f" (named as base by {chain[-1]})" if chain else ""
    try:
        if not path.is_file():
            raise ParamError(f"scenario file {str(path)!r} not found{where}; pass a TOML file such as "
                             f"scenarios/nominal.toml")
        if path.resolve() in chain:
            raise ParamError(f"{path}: base files form a loop ({' -> '.join(str(p) for p in chain)}); remove one base")
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:  # a name too long, no permission, ...
        raise ParamError(f"scenario file {str(path)!r}{where} cannot be read ({exc.strerror or exc}); "
                         f"pass a readable TOML file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParamError(f"{path}: not valid TOML ({exc}); fix the syntax") from None
    except UnicodeDecodeError:
        raise ParamError(f"{path}: not a UTF-8 text file; pass a TOML scenario file") from None
    base = data.pop(BASE_KEY, None)
    if base is None:
        return data
    if not isinstance(base, str):
        raise ParamError(f"{path}: {BASE_KEY}: expected the path of a scenario file, found {base!r}")
    return _merge(_read_scenario_file(path.parent / base, chain=chain + (path.resolve(),)), data)


def load_scenario(path: str | Path | None, *, overrides: tuple[str, ...] = (), seed: int | None = None) -> Scenario:
    """Load and validate a scenario file (None: all defaults), then apply overrides and seed.

    A file may start with ``base = "other.toml"``: the other file is read first (relative to this
    one) and this file's keys amend it.
    """
    data: dict = {} if path is None else _read_scenario_file(Path(path))
    for assignment in overrides:
        apply_override(data, assignment)
    if seed is not None:
        data["seed"] = seed
    return build(Scenario, data)


def scenario_dict(scenario: Scenario) -> dict:
    """The fully resolved scenario as plain data (for outcome.json and logs)."""
    return to_dict(scenario)

