"""The only adapter to JSBSim: initial conditions, stepping, state and controls in SI units.

Every JSBSim property string of the project lives in this module.  Outside it,
the aircraft is an :class:`sim.messages.AircraftState` coming out and a
:class:`sim.messages.ControlCommand` going in.

Runway frame: origin at the threshold centre, x along the landing direction, y
to the right, z down.  Horizontal coordinates are those of the WGS-84 local
tangent plane at the threshold, rotated by the runway heading; z is minus the
geodetic height above the runway elevation, so that z = -h_agl over JSBSim's
(ellipsoidal) ground at the runway elevation.
"""
from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import jsbsim
import numpy as np

from sim.frames import R_body_to_level_flat, wrap_pi
from sim.messages import AircraftState, ControlCommand

FT_TO_M = 0.3048
LBF_TO_N = 4.4482216152605
SLUG_TO_KG = 14.593902937
IN_TO_M = 0.0254
MPS_TO_FPS = 1.0 / FT_TO_M

PROJECT_ROOT = Path(__file__).resolve().parent / "jsbsim"



@dataclass(frozen=True)
class ModelInfo:
    """Where a model's files are and the few properties that differ between models."""

    root: Path | None               # directory holding aircraft/ and engine/; None = JSBSim's own data
    aileron_pos_property: str       # the surface position reported as aileron_pos_rad
    flap_full_deg: float            # flap deflection at flap-cmd-norm = 1
    # JSBSim's trim cannot trim throttle with a brushless motor: its steady-state
    # loop does not refresh FCS-tied engine inputs (JSBSim issue #1440), so such
    # models start untrimmed at ic_alpha_deg and the autopilot settles them.
    jsbsim_trim: bool
    ic_alpha_deg: float             # angle of attack set at the start when not trimmed


MODELS: dict[str, ModelInfo] = {
    "autoland_uav": ModelInfo(root=PROJECT_ROOT, aileron_pos_property="fcs/aileron-pos-rad", flap_full_deg=30.0,
                              jsbsim_trim=False, ic_alpha_deg=4.0),
    "c172p": ModelInfo(root=None, aileron_pos_property="fcs/left-aileron-pos-rad", flap_full_deg=30.0,
                       jsbsim_trim=True, ic_alpha_deg=4.0),
}

# MIL-F-8785C low-altitude turbulence: wind speed at 20 ft (kt) for light,
# moderate and severe turbulence, and JSBSim's probability-of-exceedance index
# (3: 1e-2, 4: 1e-3, 6: 1e-5) for the high-altitude part of the model.
TURBULENCE_MILSPEC = {"light": (15.0, 3), "moderate": (30.0, 4), "severe": (45.0, 6)}
TURB_TYPE_MILSPEC = 3  # JSBSim 1.3 FGWinds::ttMilspec (Dryden spectra; 4 is ttTustin)
KT_TO_FPS = 1.6878098571

# WGS-84 ellipsoid.
WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3


class AircraftError(RuntimeError):
    """The flight model could not be set up; the message says what to change."""


def geodetic_to_ecef(lat_rad: float, lon_rad: float, h_m: float) -> np.ndarray:
    n = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * math.sin(lat_rad) ** 2)
    return np.array([(n + h_m) * math.cos(lat_rad) * math.cos(lon_rad),
                     (n + h_m) * math.cos(lat_rad) * math.sin(lon_rad),
                     (n * (1.0 - WGS84_E2) + h_m) * math.sin(lat_rad)])


@dataclass(frozen=True)
class RunwayFrame:
    """Conversion between the runway frame and geodetic coordinates."""

    lat_rad: float
    lon_rad: float
    elevation_m: float
    heading_rad: float

    @classmethod
    def from_params(cls, runway) -> "RunwayFrame":
        return cls(lat_rad=math.radians(runway.lat_deg), lon_rad=math.radians(runway.lon_deg),
                   elevation_m=runway.elevation_m, heading_rad=math.radians(runway.heading_deg))

    @cached_property
    def R_ned_to_runway(self) -> np.ndarray:
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])

    @cached_property
    def _R_ecef_to_runway_xy(self) -> np.ndarray:
        """Rows: the runway x and y axes in ECEF (the local tangent plane at the threshold)."""
        sl, cl = math.sin(self.lat_rad), math.cos(self.lat_rad)
        so, co = math.sin(self.lon_rad), math.cos(self.lon_rad)
        R_ecef_to_ned = np.array([[-sl * co, -sl * so, cl], [-so, co, 0.0], [-cl * co, -cl * so, -sl]])
        return (self.R_ned_to_runway @ R_ecef_to_ned)[:2]

    @cached_property
    def _origin_ecef_m(self) -> np.ndarray:
        return geodetic_to_ecef(self.lat_rad, self.lon_rad, self.elevation_m)

    @cached_property
    def cos_heading(self) -> float:
        return math.cos(self.heading_rad)

    @cached_property
    def sin_heading(self) -> float:
        return math.sin(self.heading_rad)

    @cached_property
    def _ecef_to_runway_xy_floats(self) -> tuple[float, ...]:
        """The rows of ``_R_ecef_to_runway_xy`` and the origin, as plain floats for the per-tick conversion."""
        return (*self._R_ecef_to_runway_xy.ravel().tolist(), *self._origin_ecef_m.tolist())

    def runway_from_geodetic_xyz(self, *, lat_rad: float, lon_rad: float, h_m: float) -> tuple[float, float, float]:
        """Runway-frame (x, y, z) of a geodetic point: its ECEF offset from the threshold, projected on the
        runway axes of the tangent plane (x, y); z is the height difference (down)."""
        a0, a1, a2, b0, b1, b2, ox, oy, oz = self._ecef_to_runway_xy_floats
        sl, cl = math.sin(lat_rad), math.cos(lat_rad)
        n = WGS84_A_M / math.sqrt(1.0 - WGS84_E2 * sl * sl)
        dx = (n + h_m) * cl * math.cos(lon_rad) - ox
        dy = (n + h_m) * cl * math.sin(lon_rad) - oy
        dz = (n * (1.0 - WGS84_E2) + h_m) * sl - oz
        return a0 * dx + a1 * dy + a2 * dz, b0 * dx + b1 * dy + b2 * dz, self.elevation_m - h_m

    def runway_from_geodetic(self, *, lat_rad: float, lon_rad: float, h_m: float) -> np.ndarray:
        return np.array(self.runway_from_geodetic_xyz(lat_rad=lat_rad, lon_rad=lon_rad, h_m=h_m))

    def geodetic_from_runway(self, p_runway_m: np.ndarray) -> tuple[float, float, float]:
        """(lat_rad, lon_rad, h_m) of a runway-frame point (Newton iterations on the exact forward map)."""
        h = self.elevation_m - float(p_runway_m[2])
        target = np.asarray(p_runway_m[:2], dtype=float)
        lat, lon = self.lat_rad, self.lon_rad
        for _ in range(6):
            err = target - self.runway_from_geodetic(lat_rad=lat, lon_rad=lon, h_m=h)[:2]
            if float(np.hypot(*err)) < 1e-6:
                break
            d = 1e-7
            j = np.column_stack([
                (self.runway_from_geodetic(lat_rad=lat + d, lon_rad=lon, h_m=h)[:2]
                 - self.runway_from_geodetic(lat_rad=lat, lon_rad=lon, h_m=h)[:2]) / d,
                (self.runway_from_geodetic(lat_rad=lat, lon_rad=lon + d, h_m=h)[:2]
                 - self.runway_from_geodetic(lat_rad=lat, lon_rad=lon, h_m=h)[:2]) / d])
            dlat, dlon = np.linalg.solve(j, err)
            lat, lon = lat + dlat, lon + dlon
        return lat, lon, h


def _contact_names(model_root: Path, model: str) -> tuple[list[str], list[str]]:
    """Names of the BOGEY and STRUCTURE contacts, in JSBSim's order, from the model's XML."""
    tree = ET.parse(model_root / "aircraft" / model / f"{model}.xml")
    bogeys, structure = [], []
    for contact in tree.getroot().iter("contact"):
        name = contact.get("name", f"unit{len(bogeys) + len(structure)}")
        (bogeys if contact.get("type", "BOGEY").upper() == "BOGEY" else structure).append(name)
    return bogeys, structure


class JSBSimAircraft:
    """One JSBSim aircraft flying over a runway.

    Call :meth:`reset` once, then alternately :meth:`apply` a command and
    :meth:`step` the model; :meth:`state` reads the true state.
    """

    def __init__(self, *, aircraft: str, runway, rate_hz: int):
        if aircraft not in MODELS:
            raise AircraftError(f"aircraft {aircraft!r} is unknown; choose one of {', '.join(MODELS)}")
        self.model = MODELS[aircraft]
        root = self.model.root
        root = Path(jsbsim.get_default_root_dir()) if root is None else root
        self.name = aircraft
        self.rate_hz = rate_hz
        self.frame = RunwayFrame.from_params(runway)
        os.environ.setdefault("JSBSIM_DEBUG", "0")  # silences JSBSim's start-up banner on stdout
        fdm = jsbsim.FGFDMExec(str(root))
        fdm.set_debug_level(0)
        fdm.set_aircraft_path(str(root / "aircraft"))
        fdm.set_engine_path(str(root / "engine"))
        fdm.set_systems_path(str(root / "systems"))
        if not fdm.load_model(aircraft):
            raise AircraftError(f"JSBSim could not load the model {aircraft!r} from {root}; reinstall the package")
        fdm.set_dt(1.0 / rate_hz)
        self.fdm = fdm
        bogeys, structure = _contact_names(root, aircraft)
        self.gear_names = tuple(bogeys)
        self.structure_names = tuple(structure)
        self._gear_units = [fdm.get_ground_reactions().get_gear_unit(i) for i in range(len(bogeys))]
        self._bind_nodes()
        self._rng: np.random.Generator | None = None
        self._wind = None
        self._next_gust_s = math.inf

    # ------------------------------------------------------------------------------------------------
    @property
    def wing_area_m2(self) -> float:
        return self.fdm["metrics/Sw-sqft"] * FT_TO_M ** 2

    @property
    def wingspan_m(self) -> float:
        return self.fdm["metrics/bw-ft"] * FT_TO_M

    @property
    def gear_positions_body_m(self) -> np.ndarray:
        """Gear contact points relative to the CG, body axes (FRD), m."""
        cg = np.array([self.fdm["inertia/cg-x-in"], self.fdm["inertia/cg-y-in"], self.fdm["inertia/cg-z-in"]])
        rows = []
        for i in range(len(self.gear_names)):
            p = np.array([self.fdm[f"gear/unit[{i}]/x-position"], self.fdm[f"gear/unit[{i}]/y-position"],
                          self.fdm[f"gear/unit[{i}]/z-position"]])
            d = (p - cg) * IN_TO_M  # structural frame: x aft, y right, z up
            rows.append([-d[0], d[1], -d[2]])
        return np.array(rows)

    @property
    def sim_time_s(self) -> float:
        return self.fdm.get_sim_time()

    # ------------------------------------------------------------------------------------------------
    def reset(self, *, initial, wind, flaps_norm: float, glide_slope_deg: float, throttle_norm: float,
              rng: np.random.Generator) -> bool:
        """Place the aircraft on the approach, set the atmosphere, and trim. Returns True if trimmed.

        ``rng`` (the run's generator) seeds JSBSim's turbulence and draws the gust times.
        """
        fdm = self.fdm
        fdm["simulation/randomseed"] = int(rng.integers(0, 2**31 - 1))
        self._rng = rng
        self._wind = wind
        self._next_gust_s = self._draw_gust_gap_s() if wind.gust_mps > 0.0 else math.inf
        heading = self.frame.heading_rad + math.radians(initial.heading_error_deg)
        p0 = np.array([-initial.distance_m, initial.lateral_offset_m, -initial.altitude_m])
        lat, lon, h = self.frame.geodetic_from_runway(p0)
        fdm["ic/terrain-elevation-ft"] = self.frame.elevation_m / FT_TO_M
        fdm["ic/lat-geod-rad"] = lat
        fdm["ic/long-gc-rad"] = lon
        fdm["ic/h-sl-ft"] = h / FT_TO_M
        fdm["ic/psi-true-rad"] = heading
        self._set_wind(wind)
        fdm["ic/vt-fps"] = initial.airspeed_mps * MPS_TO_FPS
        fdm["ic/gamma-deg"] = -glide_slope_deg
        fdm["ic/phi-rad"] = 0.0
        fdm["ic/alpha-deg"] = self.model.ic_alpha_deg
        fdm["fcs/flap-cmd-norm"] = flaps_norm
        fdm["fcs/mixture-cmd-norm"] = 1.0
        fdm["fcs/throttle-cmd-norm"] = throttle_norm
        if not fdm.run_ic():
            raise AircraftError("JSBSim rejected the initial conditions; check initial.altitude_m and airspeed")
        fdm["propulsion/set-running"] = -1
        self._set_wind(wind)  # run_ic resets the atmosphere's wind
        # Settle the flap actuator at its commanded position before trimming.
        fdm["fcs/flap-pos-deg"] = flaps_norm * self.model.flap_full_deg
        fdm["fcs/flap-pos-norm"] = flaps_norm
        trimmed = False
        if self.model.jsbsim_trim:
            try:
                fdm["simulation/do_simple_trim"] = 1
                trimmed = True
            except jsbsim.TrimFailureError:
                fdm.run_ic()
                fdm["propulsion/set-running"] = -1
        self._turbulence(wind)
        return trimmed

    def _set_wind(self, wind) -> None:
        fdm = self.fdm
        frm = math.radians(wind.from_deg)
        fdm["atmosphere/wind-north-fps"] = -wind.speed_mps * math.cos(frm) * MPS_TO_FPS
        fdm["atmosphere/wind-east-fps"] = -wind.speed_mps * math.sin(frm) * MPS_TO_FPS
        fdm["atmosphere/wind-down-fps"] = 0.0

    def set_steady_wind(self, *, north_mps: float, east_mps: float) -> None:
        """Change the steady wind during the run (the velocity the air moves WITH, NED, m/s); gusts and
        turbulence add to it as before.  Used by the wind-shear fault (sim/faults.py)."""
        fdm = self.fdm
        fdm["atmosphere/wind-north-fps"] = north_mps * MPS_TO_FPS
        fdm["atmosphere/wind-east-fps"] = east_mps * MPS_TO_FPS

    def _turbulence(self, wind) -> None:
        fdm = self.fdm
        if wind.turbulence == "none":
            fdm["atmosphere/turb-type"] = 0
            return
        w20_kt, severity = TURBULENCE_MILSPEC[wind.turbulence]
        fdm["atmosphere/turb-type"] = TURB_TYPE_MILSPEC
        fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = w20_kt * KT_TO_FPS
        fdm["atmosphere/turbulence/milspec/severity"] = severity

    def _draw_gust_gap_s(self) -> float:
        return float(self._rng.exponential(self._wind.gust_interval_s))

    def _maybe_gust(self) -> None:
        """Start a 1-cosine gust when the next seeded gust time has come (Poisson arrivals)."""
        if self.sim_time_s < self._next_gust_s:
            return
        self.start_gust(magnitude_mps=self._wind.gust_mps, direction_from_deg=float(self._rng.uniform(0.0, 360.0)),
                        rise_s=1.0, hold_s=1.0, decay_s=1.0)
        self._next_gust_s = self.sim_time_s + 3.0 + self._draw_gust_gap_s()

    def start_gust(self, *, magnitude_mps: float, direction_from_deg: float, rise_s: float, hold_s: float,
                   decay_s: float) -> None:
        """Start a JSBSim 1-cosine gust, horizontal, blowing from ``direction_from_deg`` (true)."""
        fdm = self.fdm
        frm = math.radians(direction_from_deg)
        fdm["atmosphere/cosine-gust/startup-duration-sec"] = rise_s
        fdm["atmosphere/cosine-gust/steady-duration-sec"] = hold_s
        fdm["atmosphere/cosine-gust/end-duration-sec"] = decay_s
        fdm["atmosphere/cosine-gust/magnitude-ft_sec"] = magnitude_mps * MPS_TO_FPS
        fdm["atmosphere/cosine-gust/frame"] = 3  # local NED frame
        fdm["atmosphere/cosine-gust/X-velocity-ft_sec"] = -math.cos(frm)
        fdm["atmosphere/cosine-gust/Y-velocity-ft_sec"] = -math.sin(frm)
        fdm["atmosphere/cosine-gust/Z-velocity-ft_sec"] = 0.0
        fdm["atmosphere/cosine-gust/start"] = 1

    # ------------------------------------------------------------------------------------------------
    # The per-tick reads and writes go through JSBSim property nodes looked up once (``_bind_nodes``): a
    # node's get/set is a tenth of the cost of a lookup by name (``fdm[name]``), and they run every tick.
    _COMMAND_PROPERTIES = ("fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm",
                           "fcs/throttle-cmd-norm", "fcs/flap-cmd-norm", "fcs/left-brake-cmd-norm",
                           "fcs/right-brake-cmd-norm", "fcs/steer-cmd-norm")

    # The properties read for every state, in the order state() unpacks them.
    _STATE_PROPERTIES = (
        "position/lat-geod-rad", "position/long-gc-rad", "position/h-sl-meters",
        "velocities/v-north-fps", "velocities/v-east-fps", "velocities/v-down-fps",
        "atmosphere/total-wind-north-fps", "atmosphere/total-wind-east-fps", "atmosphere/total-wind-down-fps",
        # forces/fb*-total excludes gravity: divided by the mass it is the specific force an accelerometer reads.
        "forces/fbx-total-lbs", "forces/fby-total-lbs", "forces/fbz-total-lbs",
        "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec",
        "inertia/mass-slugs", "attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad",
        "velocities/vt-fps", "aero/alpha-rad", "aero/beta-rad", "position/h-agl-ft",
        "fcs/elevator-pos-rad", "fcs/rudder-pos-rad", "fcs/flap-pos-deg", "fcs/throttle-pos-norm",
    )

    def _bind_nodes(self) -> None:
        pm = self.fdm.get_property_manager()

        def node(name: str):
            found = pm.get_node(name)
            if found is None:
                raise AircraftError(f"the JSBSim model {self.name!r} has no property {name!r}; check its XML")
            return found

        self._set_command = tuple(node(name).set_double_value for name in self._COMMAND_PROPERTIES)
        self._get_state = tuple(node(name).get_double_value
                                for name in self._STATE_PROPERTIES + (self.model.aileron_pos_property,))
        n_gear = len(self.gear_names)
        self._get_wow = tuple(node(f"gear/unit[{i}]/WOW").get_double_value for i in range(n_gear))
        self._get_structure_wow = tuple(node(f"contact/unit[{n_gear + j}]/WOW").get_double_value
                                        for j in range(len(self.structure_names)))
        self._gear_z_force = tuple(unit.get_body_z_force for unit in self._gear_units)

    def apply(self, cmd: ControlCommand) -> None:
        (elevator, aileron, rudder, throttle, flaps, left_brake, right_brake, steer) = self._set_command
        elevator(cmd.elevator_norm)
        aileron(cmd.aileron_norm)
        rudder(cmd.rudder_norm)
        throttle(cmd.throttle_norm)
        flaps(cmd.flaps_norm)
        left_brake(cmd.brake_norm)
        right_brake(cmd.brake_norm)
        steer(cmd.steering_norm)

    def step(self, n_ticks: int) -> None:
        """Advance the model by ``n_ticks`` base ticks."""
        self._maybe_gust()
        run = self.fdm.run
        for _ in range(n_ticks):
            if not run():
                raise AircraftError("JSBSim stopped the simulation; check the scenario's initial conditions")

    def state(self, *, tick: int, t_s: float) -> AircraftState:
        (lat, lon, h_sl_m, vn, ve, vd, wn, we, wd, fx, fy, fz, p, q, r, mass_slug, roll, pitch, yaw,
         vt_fps, alpha, beta, h_agl_ft, elevator, rudder, flap_deg, throttle, aileron) = \
            [get() for get in self._get_state]
        frame = self.frame
        x_m, y_m, z_m = frame.runway_from_geodetic_xyz(lat_rad=lat, lon_rad=lon, h_m=h_sl_m)
        c, s = frame.cos_heading, frame.sin_heading       # R_ned_to_runway = Rz(-heading)
        mass_kg = mass_slug * SLUG_TO_KG
        f_scale = LBF_TO_N / mass_kg
        yaw_runway = wrap_pi(yaw - frame.heading_rad)
        # One read-only block holds every vector of the state; the fields are views into it.
        # R_body_to_runway = R_ned_to_runway R_body_to_ned = Rz(-heading) Rz(yaw) Ry(pitch) Rx(roll).
        block = np.array((x_m, y_m, z_m,
                          (c * vn + s * ve) * FT_TO_M, (c * ve - s * vn) * FT_TO_M, vd * FT_TO_M,
                          (c * wn + s * we) * FT_TO_M, (c * we - s * wn) * FT_TO_M, wd * FT_TO_M,
                          fx * f_scale, fy * f_scale, fz * f_scale,
                          p, q, r, *R_body_to_level_flat(roll_rad=roll, pitch_rad=pitch, yaw_rad=yaw_runway)))
        block.flags.writeable = False
        return AircraftState(
            tick=tick, t_s=t_s,
            p_runway_m=block[0:3], v_runway_mps=block[3:6], R_body_to_runway=block[15:24].reshape(3, 3),
            roll_rad=roll, pitch_rad=pitch, yaw_runway_rad=yaw_runway,
            omega_body_radps=block[12:15], accel_body_mps2=block[9:12],
            airspeed_mps=vt_fps * FT_TO_M, alpha_rad=alpha, beta_rad=beta, alt_agl_m=h_agl_ft * FT_TO_M,
            wind_runway_mps=block[6:9],
            gear_names=self.gear_names, weight_on_wheels=tuple([get() != 0.0 for get in self._get_wow]),
            gear_force_body_N=tuple([-force() * LBF_TO_N for force in self._gear_z_force]),
            structure_contacts=tuple([name for name, get in zip(self.structure_names, self._get_structure_wow)
                                      if get() != 0.0]),
            elevator_pos_rad=elevator, aileron_pos_rad=aileron, rudder_pos_rad=rudder, flap_pos_deg=flap_deg,
            throttle_norm=throttle, mass_kg=mass_kg,
        )

