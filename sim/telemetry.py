"""MAVLink telemetry of a run: DIR/telemetry.tlog always, and optionally a live UDP stream.

The loop feeds a :class:`TelemetryWriter` once per control tick, after guidance
(``on_control_tick``), with the guidance transitions (``on_transitions``), and,
once the camera and vision are in the loop, with each frame's detections
(``on_detections``).  The writer encodes MAVLink 2 messages with pymavlink (the
``common`` dialect) as a simulated fixed-wing autopilot would send them:

=======================  ==========================================  =================
message                  content                                     default rate
=======================  ==========================================  =================
HEARTBEAT                MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_GENERIC,  1 Hz (+1 at close)
                         custom_mode = :class:`CustomMode` of phase
SYS_STATUS               navigation source and control loops         2 Hz
ATTITUDE                 true roll, pitch, yaw (NED), body rates     20 Hz
GLOBAL_POSITION_INT      true position (WGS-84) and NED velocity     10 Hz
LOCAL_POSITION_NED       true position, NED frame at the threshold   10 Hz
VFR_HUD                  airspeed, groundspeed, heading, throttle    10 Hz
LOCAL_POSITION_NED_COV   the NavEstimate and its covariance (NED)    5 Hz
ESTIMATOR_STATUS         the NavEstimate's 1-sigma accuracy          5 Hz
STATUSTEXT               each phase transition, marker acquisition   on event
                         and marker lock lost
LANDING_TARGET           each detected marker, MAV_FRAME_BODY_FRD    per camera frame
=======================  ==========================================  =================

Every time comes from the simulation clock: ``time_boot_ms``/``time_usec`` are
the simulation time, and the tlog timestamp of a packet is
``telemetry.tlog_start_unix_s`` plus the simulation time at which it was sent.
A tlog is the usual QGroundControl/MAVProxy format: each packet preceded by
its 8-byte big-endian timestamp in microseconds.

The live stream never breaks a run: a refused or missing listener makes sends
fail, which are counted (``outcome.json`` ``telemetry.live.send_errors``) and
reported once on stderr.
"""
from __future__ import annotations

import functools
import ipaddress
import math
import socket
import struct
import sys
import time
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path
from typing import Callable, Protocol, Sequence

import numpy as np
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mavlink
from pymavlink.quaternion import QuaternionBase

from aircraft.adapter import RunwayFrame, wrap_pi
from guidance.autoland import Phase, Transition
from sim.messages import AircraftState, ControlCommand, MarkerDetection, NavEstimate
from sim.params import ParamError
from sim.telemetry_params import TelemetryParams, check_rates
from vision.camera_model import PinholeCamera
from vision.layout import COLORS

TLOG_NAME = "telemetry.tlog"
DEFAULT_LIVE_URL = "udpout:127.0.0.1:14550"
LIVE_SCHEME = "udpout:"
STATUSTEXT_CHARS = 50           # length of STATUSTEXT.text; longer texts go out in chunks sharing an id
UINT16_MAX = 65535
NAV_COV_STATES = 9              # LOCAL_POSITION_NED_COV: x, y, z, vx, vy, vz, ax, ay, az


class TelemetryError(ParamError):
    """The telemetry output cannot be set up as asked; the message says what to change."""


class CustomMode(IntEnum):
    """HEARTBEAT.custom_mode for each guidance phase (MAV_AUTOPILOT_GENERIC, CUSTOM_MODE_ENABLED).

    Numbered from 101 so that tools which name every fixed-wing custom mode
    after ArduPlane's (pymavlink's ``mode_string_v10``, MAVProxy) show
    ``Mode(101)`` instead of a wrong ArduPlane mode name.
    """

    APPROACH = 101
    FLARE = 102
    TOUCHDOWN = 103
    ROLLOUT = 104
    STOPPED = 105
    GO_AROUND = 106

    @classmethod
    def for_phase(cls, phase: Phase) -> "CustomMode":
        return cls[phase.name]


def phase_for_custom_mode(mode: int) -> Phase:
    """The guidance phase a HEARTBEAT.custom_mode stands for (the inverse of :meth:`CustomMode.for_phase`)."""
    return Phase[CustomMode(mode).name]


class Sink(Protocol):
    def write(self, *, t_us: int, packet: bytes) -> None: ...
    def close(self) -> None: ...
    def summary(self) -> dict: ...


# ----------------------------------------------------------------------------------------------------
# Sinks
# ----------------------------------------------------------------------------------------------------
class TlogSink:
    """A .tlog file: each packet preceded by its timestamp, 8 bytes big-endian, microseconds."""

    def __init__(self, path: Path):
        self.path = Path(path)
        try:
            self._file = open(self.path, "wb")
        except OSError as exc:
            raise TelemetryError(f"cannot write the telemetry log {str(self.path)!r} ({exc.strerror}); "
                                 f"pass a writable --out") from None
        self.packets = 0
        self.bytes = 0

    def write(self, *, t_us: int, packet: bytes) -> None:
        self._file.write(struct.pack(">Q", t_us))
        self._file.write(packet)
        self.packets += 1
        self.bytes += len(packet)

    def close(self) -> None:
        self._file.close()

    def summary(self) -> dict:
        return {"file": self.path.name, "packets": self.packets, "bytes": self.bytes}


def parse_live_url(url: str, *, allow_remote: bool) -> tuple[str, int]:
    """(host, port) of a ``udpout:HOST:PORT`` URL; refuses hosts beyond loopback unless ``allow_remote``."""
    if not url.startswith(LIVE_SCHEME) or url.count(":") != 2:
        raise TelemetryError(f"--mavlink {url!r}: expected udpout:HOST:PORT, for example {DEFAULT_LIVE_URL}")
    host, port_text = url[len(LIVE_SCHEME):].rsplit(":", 1)
    if not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise TelemetryError(f"--mavlink {url!r}: the port must be a number from 1 to 65535, for example 14550")
    try:
        address = socket.gethostbyname(host)
    except (socket.gaierror, UnicodeError):
        raise TelemetryError(f"--mavlink {url!r}: cannot resolve host {host!r}; use an IPv4 address such as "
                             f"127.0.0.1") from None
    if not allow_remote and not ipaddress.ip_address(address).is_loopback:
        raise TelemetryError(f"--mavlink {url!r}: {host} is not this machine; the live stream goes to loopback "
                             f"only unless you also pass --mavlink-remote")
    return address, int(port_text)


class UdpSink:
    """A live MAVLink stream through a pymavlink ``udpout`` connection.

    The socket is connected, so that a refused listener (ICMP port unreachable)
    shows up as a send error; every failed send (refused, buffer full) is
    counted, the first is reported on ``stderr`` once, and the run goes on.
    """

    def __init__(self, url: str, *, allow_remote: bool = False, warn: Callable[[str], None] | None = None):
        address, port = parse_live_url(url, allow_remote=allow_remote)
        self.url = url
        self._warn = warn if warn is not None else (lambda text: print(text, file=sys.stderr, flush=True))
        self._conn = mavutil.mavlink_connection(f"{LIVE_SCHEME}{address}:{port}")
        self._sock = self._conn.port
        try:
            self._sock.connect((address, port))
        except OSError as exc:
            self._conn.close()
            raise TelemetryError(f"--mavlink {url!r}: cannot open the UDP socket ({exc}); check the address") from None
        self.sent = 0
        self.send_errors = 0
        self.first_error: str | None = None

    def write(self, *, t_us: int, packet: bytes) -> None:
        try:
            self._sock.send(packet)
            self.sent += 1
        except OSError as exc:
            self.send_errors += 1
            if self.first_error is None:
                self.first_error = f"{type(exc).__name__}: {exc}"
                self._warn(f"autoland: warning: MAVLink stream {self.url}: {self.first_error}; the run goes on, "
                           f"failed sends are counted in outcome.json (telemetry.live.send_errors)")

    def close(self) -> None:
        self._conn.close()

    def summary(self) -> dict:
        return {"url": self.url, "sent": self.sent, "send_errors": self.send_errors, "first_error": self.first_error}


class RealTimePacer:
    """Holds each control tick back until its simulation time has come on the wall clock."""

    def __init__(self, *, monotonic_s: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        self._monotonic_s = monotonic_s
        self._sleep = sleep
        self._wall_at_t0_s: float | None = None

    def wait_until(self, t_s: float) -> None:
        now = self._monotonic_s()
        if self._wall_at_t0_s is None:
            self._wall_at_t0_s = now - t_s
        delay_s = self._wall_at_t0_s + t_s - now
        if delay_s > 0.0:
            self._sleep(delay_s)


class _Fanout:
    """The ``file`` of pymavlink's encoder: every packet goes to every sink with the current timestamp."""

    def __init__(self, sinks: Sequence[Sink]):
        self.sinks = tuple(sinks)
        self.t_us = 0

    def write(self, packet: bytes) -> None:
        for sink in self.sinks:
            sink.write(t_us=self.t_us, packet=bytes(packet))


@dataclass(frozen=True)
class TelemetryOptions:
    """How a run sends telemetry besides DIR/telemetry.tlog (the CLI's --mavlink, --realtime, --mavlink-remote)."""

    live_url: str | None = None     # udpout:HOST:PORT, or None for the tlog only
    realtime: bool = False          # pace the run to the wall clock
    allow_remote: bool = False      # let live_url name a host other than loopback

    def __post_init__(self) -> None:
        if self.live_url is not None:
            parse_live_url(self.live_url, allow_remote=self.allow_remote)


# ----------------------------------------------------------------------------------------------------
# Geometry
# ----------------------------------------------------------------------------------------------------
class GeodeticTracker:
    """``RunwayFrame.geodetic_from_runway`` for a point that moves a little between calls, in fewer steps.

    The same Newton inversion of the adapter's exact forward map
    (``runway_from_geodetic``) to the same 1e-6 m, but started from the
    previous fix and with the Jacobian taken once at the first fix (it changes
    by about distance / Earth radius, so each step gains about four digits).
    Falls back to the adapter's own inversion if it has not converged.
    """

    TOLERANCE_M = 1e-6          # the adapter's own convergence threshold
    MAX_STEPS = 4
    FD_STEP_RAD = 1e-7          # the adapter's finite-difference step

    def __init__(self, frame: RunwayFrame):
        self.frame = frame
        self._last_lat_lon: tuple[float, float] | None = None
        self._J_inv: np.ndarray | None = None

    def _xy(self, lat_rad: float, lon_rad: float, h_m: float) -> np.ndarray:
        return self.frame.runway_from_geodetic(lat_rad=lat_rad, lon_rad=lon_rad, h_m=h_m)[:2]

    def __call__(self, p_runway_m: np.ndarray) -> tuple[float, float, float]:
        if self._last_lat_lon is None:
            lat, lon, h = self.frame.geodetic_from_runway(p_runway_m)
            d = self.FD_STEP_RAD
            xy = self._xy(lat, lon, h)
            J = np.column_stack([(self._xy(lat + d, lon, h) - xy) / d, (self._xy(lat, lon + d, h) - xy) / d])
            self._J_inv = tuple(np.linalg.inv(J).ravel().tolist())
            self._last_lat_lon = (lat, lon)
            return lat, lon, h
        x_m, y_m, z_m = np.asarray(p_runway_m, dtype=float).tolist()
        h = self.frame.elevation_m - z_m
        j00, j01, j10, j11 = self._J_inv
        forward = self.frame.runway_from_geodetic_xyz
        lat, lon = self._last_lat_lon
        for _ in range(self.MAX_STEPS):
            x_now, y_now, _ = forward(lat_rad=lat, lon_rad=lon, h_m=h)
            ex, ey = x_m - x_now, y_m - y_now
            if math.hypot(ex, ey) < self.TOLERANCE_M:
                self._last_lat_lon = (lat, lon)
                return lat, lon, h
            lat, lon = lat + (j00 * ex + j01 * ey), lon + (j10 * ex + j11 * ey)
        lat, lon, h = self.frame.geodetic_from_runway(p_runway_m)
        self._last_lat_lon = (lat, lon)
        return lat, lon, h


@functools.lru_cache(maxsize=None)
def _upper_triangle_index(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(n)


def _cov_upper_triangle(cov: np.ndarray) -> list[float]:
    """Row-major upper triangle (diagonal included) of a square matrix, as MAVLink covariance fields want."""
    return cov[_upper_triangle_index(cov.shape[0])].tolist()


def _nav_cov_upper_triangle(cov_p_ned_m2: np.ndarray) -> list[float]:
    """LOCAL_POSITION_NED_COV.covariance: the position block of the 9 x 9 (position, velocity, acceleration)
    covariance, its other entries NaN (not estimated), as the row-major upper triangle."""
    cov = np.full((NAV_COV_STATES, NAV_COV_STATES), np.nan)
    cov[:3, :3] = cov_p_ned_m2
    return _cov_upper_triangle(cov)


@dataclass(frozen=True)
class LandingTargetFix:
    """What LANDING_TARGET reports for one detected marker."""

    angle_x_rad: float              # image x (right) offset of the centre from the optical axis
    angle_y_rad: float              # image y (down) offset from the optical axis
    distance_m: float               # camera to marker centre, from the marker's apparent size
    size_rad: float                 # apparent diameter
    p_body_m: np.ndarray            # marker centre relative to the CG, body FRD axes


def landing_target_fix(*, detection: MarkerDetection, camera: PinholeCamera, marker_diameter_m: float
                       ) -> LandingTargetFix:
    """Angles, range and body-frame position of a detected marker.

    The range assumes the marker disc faces the camera: its semi-major axis
    (``radius_px``) is not foreshortened, so ``distance = fx * (D / 2) / radius_px``.
    """
    if detection.radius_px <= 0.0:
        raise ValueError(f"marker detection with radius {detection.radius_px} px: a detection needs a positive "
                         f"radius; drop it before telemetry")
    cx, cy = camera.width_px / 2.0, camera.height_px / 2.0
    ray_cam = np.array([(detection.u_px - cx) / camera.fx_px, (detection.v_px - cy) / camera.fy_px, 1.0])
    distance_m = camera.fx_px * 0.5 * marker_diameter_m / detection.radius_px
    p_cam = ray_cam / np.linalg.norm(ray_cam) * distance_m
    p_body = np.asarray(camera.p_cam_body_m) + camera.R_cam_to_body @ p_cam
    return LandingTargetFix(angle_x_rad=math.atan(ray_cam[0]), angle_y_rad=math.atan(ray_cam[1]),
                            distance_m=distance_m, size_rad=2.0 * math.atan(detection.radius_px / camera.fx_px),
                            p_body_m=p_body)


# ----------------------------------------------------------------------------------------------------
# The writer
# ----------------------------------------------------------------------------------------------------
class TelemetryWriter:
    """Encodes the run as MAVLink and sends every packet to every sink."""

    def __init__(self, *, runway_frame: RunwayFrame, sinks: Sequence[Sink], control_rate_hz: int,
                 params: TelemetryParams | None = None, camera: PinholeCamera | None = None,
                 marker_diameter_m: float | None = None, pacer: RealTimePacer | None = None):
        self.params = params if params is not None else TelemetryParams()
        check_rates(self.params, control_rate_hz=control_rate_hz)
        self.frame = runway_frame
        self.control_rate_hz = control_rate_hz
        self._periods = {name: control_rate_hz // rate for name, rate in self.params.rates_hz().items()}
        # No periodic stream is due on a control tick that is not a multiple of this (the periods' gcd).
        self._any_due_period = math.gcd(*self._periods.values())
        self._R_runway_to_ned = runway_frame.R_ned_to_runway.T
        self._geodetic = GeodeticTracker(runway_frame)
        self.camera = camera
        self.marker_diameter_m = marker_diameter_m
        self._pacer = pacer
        self._out = _Fanout(sinks)
        self._mav = mavlink.MAVLink(self._out, srcSystem=self.params.system_id,
                                    srcComponent=self.params.component_id)
        self._epoch_us = self.params.tlog_start_unix_s * 1_000_000
        self.messages_by_type: dict[str, int] = {}
        self._transitions_sent = 0
        self._statustext_id = 0
        self._last: tuple[float, Phase, str] | None = None   # t_s, phase, nav source of the last tick
        self._last_heartbeat_t_s: float | None = None
        self._markers_in_view = False
        self._markers_last_seen_t_s = -math.inf
        self._closed = False

    @classmethod
    def for_run(cls, *, scenario, runway_frame: RunwayFrame, out_dir: Path,
                options: TelemetryOptions | None = None) -> "TelemetryWriter":
        """The writer of one run: DIR/telemetry.tlog, plus the live stream and pacing that ``options`` ask for."""
        options = options if options is not None else TelemetryOptions()
        sinks: list[Sink] = [TlogSink(Path(out_dir) / TLOG_NAME)]
        try:
            if options.live_url is not None:
                sinks.append(UdpSink(options.live_url, allow_remote=options.allow_remote))
            return cls(runway_frame=runway_frame, sinks=sinks, control_rate_hz=scenario.sim.control_rate_hz,
                       params=scenario.telemetry, camera=PinholeCamera.from_params(scenario.camera),
                       marker_diameter_m=scenario.runway.marker_diameter_m,
                       pacer=RealTimePacer() if options.realtime else None)
        except Exception:
            for sink in sinks:
                sink.close()
            raise

    # ------------------------------------------------------------------------------------------------
    def _send(self, msg, *, t_s: float) -> None:
        t_us = self._epoch_us + int(round(t_s * 1e6))
        self._out.t_us = max(t_us, self._out.t_us)   # the tlog clock never runs backwards
        self._mav.send(msg)
        name = msg.get_type()
        self.messages_by_type[name] = self.messages_by_type.get(name, 0) + 1

    def _due(self, name: str, *, control_tick: int) -> bool:
        return control_tick % self._periods[name] == 0

    def on_control_tick(self, *, state: AircraftState, nav: NavEstimate, cmd: ControlCommand, phase: Phase) -> None:
        """The periodic streams of one control tick (call after guidance, with the phase it left)."""
        if self._pacer is not None:
            self._pacer.wait_until(state.t_s)
        k = int(round(state.t_s * self.control_rate_hz))
        t_s = state.t_s
        self._last = (t_s, phase, nav.source)
        if k % self._any_due_period:
            return
        if self._due("heartbeat_rate_hz", control_tick=k):
            self._heartbeat(t_s=t_s, phase=phase)
        if self._due("sys_status_rate_hz", control_tick=k):
            self._sys_status(t_s=t_s, phase=phase, nav_source=nav.source)
        if self._due("attitude_rate_hz", control_tick=k):
            self._attitude(state)
        if self._due("global_position_rate_hz", control_tick=k):
            self._global_position(state)
        if self._due("local_position_rate_hz", control_tick=k):
            self._local_position(state)
        if self._due("vfr_hud_rate_hz", control_tick=k):
            self._vfr_hud(state=state, cmd=cmd)
        if self._due("nav_cov_rate_hz", control_tick=k):
            self._nav_cov(nav=nav, t_s=t_s)
        if self._due("estimator_status_rate_hz", control_tick=k):
            self._estimator_status(nav=nav, t_s=t_s)

    def on_transition(self, transition: Transition) -> None:
        """STATUSTEXT for one guidance phase transition, at its time."""
        text = f"{transition.to_phase.name}: {transition.condition}"
        if transition.detail:
            text += f", {transition.detail}"
        severity = (mavlink.MAV_SEVERITY_WARNING if transition.to_phase is Phase.GO_AROUND
                    else mavlink.MAV_SEVERITY_NOTICE)
        self.on_event(t_s=transition.t_s, text=text, severity=severity)

    def on_transitions(self, transitions: Sequence[Transition]) -> None:
        """STATUSTEXT for each transition of ``transitions`` (the guidance's growing list) not yet sent."""
        for transition in transitions[self._transitions_sent:]:
            self.on_transition(transition)
        self._transitions_sent = len(transitions)

    def on_event(self, *, t_s: float, text: str, severity: int) -> None:
        """A STATUSTEXT; a text longer than 50 characters goes out in chunks sharing one id (MAVLink 2)."""
        raw = text.encode("ascii", "replace")
        if len(raw) <= STATUSTEXT_CHARS:
            self._send(self._mav.statustext_encode(severity, raw), t_s=t_s)
            return
        self._statustext_id = self._statustext_id % UINT16_MAX + 1
        chunks = [raw[i:i + STATUSTEXT_CHARS] for i in range(0, len(raw), STATUSTEXT_CHARS)]
        if len(chunks[-1]) == STATUSTEXT_CHARS:
            chunks.append(b"")  # a full last chunk needs an empty one to end the text
        for seq, chunk in enumerate(chunks):
            self._send(self._mav.statustext_encode(severity, chunk, id=self._statustext_id, chunk_seq=seq), t_s=t_s)

    def on_detections(self, *, t_s: float, detections: Sequence[MarkerDetection],
                      R_body_to_runway: np.ndarray) -> None:
        """LANDING_TARGET for each marker detected in one camera frame (call for every frame, empty or not).

        ``R_body_to_runway`` is the attitude the marker orientation ``q`` is
        reported against (the markers lie flat, aligned with the runway axes).
        Also reports, as STATUSTEXT, the first frame with markers after none
        (acquisition) and ``marker_lock_lost_s`` without any (lock lost).
        """
        if self.camera is None or self.marker_diameter_m is None:
            raise TelemetryError("LANDING_TARGET needs the camera geometry and the marker diameter; build the "
                                 "TelemetryWriter with camera= and marker_diameter_m= (for_run does)")
        if detections:
            self._markers_last_seen_t_s = t_s
            if not self._markers_in_view:
                self._markers_in_view = True
                self.on_event(t_s=t_s, text=f"MARKERS ACQUIRED: {len(detections)} in view",
                              severity=mavlink.MAV_SEVERITY_INFO)
        elif self._markers_in_view and t_s - self._markers_last_seen_t_s >= self.params.marker_lock_lost_s:
            self._markers_in_view = False
            self.on_event(t_s=t_s, text=f"MARKER LOCK LOST: none for {t_s - self._markers_last_seen_t_s:.1f} s",
                          severity=mavlink.MAV_SEVERITY_WARNING)
        q_target_to_body = [float(v) for v in QuaternionBase(np.asarray(R_body_to_runway).T).q]
        time_usec = int(round(t_s * 1e6))
        for det in detections:
            fix = landing_target_fix(detection=det, camera=self.camera, marker_diameter_m=self.marker_diameter_m)
            target_num = COLORS.index(det.color) if det.color in COLORS else len(COLORS)
            self._send(self._mav.landing_target_encode(
                time_usec, target_num, mavlink.MAV_FRAME_BODY_FRD, fix.angle_x_rad, fix.angle_y_rad,
                fix.distance_m, fix.size_rad, fix.size_rad, float(fix.p_body_m[0]), float(fix.p_body_m[1]),
                float(fix.p_body_m[2]), q_target_to_body, mavlink.LANDING_TARGET_TYPE_VISION_OTHER, 1), t_s=t_s)

    def close(self) -> None:
        """A last HEARTBEAT with the final phase (unless one went out on the last tick), then close the sinks."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._last is not None and self._last_heartbeat_t_s != self._last[0]:
                self._heartbeat(t_s=self._last[0], phase=self._last[1])
        finally:
            for sink in self._out.sinks:
                sink.close()

    def summary(self) -> dict:
        """For outcome.json: what each sink got, and the messages by type."""
        tlog = next((s for s in self._out.sinks if isinstance(s, TlogSink)), None)
        live = next((s for s in self._out.sinks if isinstance(s, UdpSink)), None)
        return {"tlog": None if tlog is None else tlog.summary(), "live": None if live is None else live.summary(),
                "messages": dict(sorted(self.messages_by_type.items()))}

    # ------------------------------------------------------------------------------------------------
    def _heartbeat(self, *, t_s: float, phase: Phase) -> None:
        stopped = phase is Phase.STOPPED
        base_mode = (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_AUTO_ENABLED
                     | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED)
        if not stopped:
            base_mode |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        self._send(self._mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_GENERIC, base_mode,
                                              int(CustomMode.for_phase(phase)),
                                              mavlink.MAV_STATE_STANDBY if stopped else mavlink.MAV_STATE_ACTIVE),
                   t_s=t_s)
        self._last_heartbeat_t_s = t_s

    def _sys_status(self, *, t_s: float, phase: Phase, nav_source: str) -> None:
        nav_sensor = (mavlink.MAV_SYS_STATUS_SENSOR_EXTERNAL_GROUND_TRUTH if nav_source == "truth"
                      else mavlink.MAV_SYS_STATUS_SENSOR_VISION_POSITION)
        loops = (mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                 | mavlink.MAV_SYS_STATUS_SENSOR_YAW_POSITION | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
                 | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
        present = nav_sensor | loops
        enabled = nav_sensor | (0 if phase is Phase.STOPPED else loops)
        # No battery or processor load is modelled: voltage UINT16_MAX, current -1 and remaining -1 mean unknown.
        self._send(self._mav.sys_status_encode(present, enabled, present, 0, UINT16_MAX, -1, -1, 0, 0, 0, 0, 0, 0),
                   t_s=t_s)

    def _heading_ned_rad(self, yaw_runway_rad: float) -> float:
        return wrap_pi(yaw_runway_rad + self.frame.heading_rad)

    def _attitude(self, state: AircraftState) -> None:
        p, q, r = (float(v) for v in state.omega_body_radps)
        self._send(self._mav.attitude_encode(int(round(state.t_s * 1000)), state.roll_rad, state.pitch_rad,
                                             self._heading_ned_rad(state.yaw_runway_rad), p, q, r), t_s=state.t_s)

    def _global_position(self, state: AircraftState) -> None:
        lat_rad, lon_rad, h_m = self._geodetic(state.p_runway_m)
        v_ned = self._R_runway_to_ned @ state.v_runway_mps
        hdg_cdeg = int(round(math.degrees(self._heading_ned_rad(state.yaw_runway_rad)) * 100.0)) % 36000
        self._send(self._mav.global_position_int_encode(
            int(round(state.t_s * 1000)), int(round(math.degrees(lat_rad) * 1e7)),
            int(round(math.degrees(lon_rad) * 1e7)), int(round(h_m * 1000.0)),
            int(round((h_m - self.frame.elevation_m) * 1000.0)),
            *(int(round(v * 100.0)) for v in v_ned), hdg_cdeg), t_s=state.t_s)

    def _local_position(self, state: AircraftState) -> None:
        p_ned = self._R_runway_to_ned @ state.p_runway_m
        v_ned = self._R_runway_to_ned @ state.v_runway_mps
        self._send(self._mav.local_position_ned_encode(int(round(state.t_s * 1000)), *(float(v) for v in p_ned),
                                                       *(float(v) for v in v_ned)), t_s=state.t_s)

    def _vfr_hud(self, *, state: AircraftState, cmd: ControlCommand) -> None:
        heading_deg = int(round(math.degrees(self._heading_ned_rad(state.yaw_runway_rad)))) % 360
        self._send(self._mav.vfr_hud_encode(state.airspeed_mps, state.groundspeed_mps, heading_deg,
                                            int(round(100.0 * cmd.throttle_norm)),
                                            self.frame.elevation_m - float(state.p_runway_m[2]),
                                            -float(state.v_runway_mps[2])), t_s=state.t_s)

    def _nav_ned(self, nav: NavEstimate) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        R = self._R_runway_to_ned
        return R @ nav.p_runway_m, R @ nav.v_runway_mps, R @ nav.cov_p_runway_m2 @ R.T

    def _nav_cov(self, *, nav: NavEstimate, t_s: float) -> None:
        p_ned, v_ned, cov_p_ned = self._nav_ned(nav)
        estimator = mavlink.MAV_ESTIMATOR_TYPE_MOCAP if nav.source == "truth" else mavlink.MAV_ESTIMATOR_TYPE_VISION
        nan = float("nan")
        self._send(self._mav.local_position_ned_cov_encode(
            int(round(nav.t_s * 1e6)), estimator, *(float(v) for v in p_ned), *(float(v) for v in v_ned),
            nan, nan, nan, _nav_cov_upper_triangle(cov_p_ned)), t_s=t_s)

    def _estimator_status(self, *, nav: NavEstimate, t_s: float) -> None:
        _p, _v, cov_p_ned = self._nav_ned(nav)
        # The larger eigenvalue of the symmetric 2 x 2 horizontal block [[a, b], [b, c]], in closed form.
        a, b, c = float(cov_p_ned[0, 0]), float(cov_p_ned[0, 1]), float(cov_p_ned[1, 1])
        horiz_sigma_m = math.sqrt(max(0.0, 0.5 * (a + c) + math.hypot(0.5 * (a - c), b)))
        vert_sigma_m = math.sqrt(max(0.0, float(cov_p_ned[2, 2])))
        flags = (mavlink.ESTIMATOR_ATTITUDE | mavlink.ESTIMATOR_VELOCITY_HORIZ | mavlink.ESTIMATOR_VELOCITY_VERT
                 | mavlink.ESTIMATOR_POS_HORIZ_REL | mavlink.ESTIMATOR_POS_HORIZ_ABS | mavlink.ESTIMATOR_POS_VERT_ABS
                 | mavlink.ESTIMATOR_POS_VERT_AGL)
        # No innovation tests exist yet (truth navigation): the test ratios are 0.
        self._send(self._mav.estimator_status_encode(int(round(nav.t_s * 1e6)), flags, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
                                                     horiz_sigma_m, vert_sigma_m), t_s=t_s)


# ----------------------------------------------------------------------------------------------------
# Reading a tlog back
# ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TlogRecord:
    t_s: float                      # the packet's tlog timestamp, s
    msg: object                     # the decoded pymavlink message


def read_tlog(path: Path) -> list[TlogRecord]:
    """Every message of a tlog, decoded by pymavlink's own log reader, with its timestamp."""
    conn = mavutil.mavlink_connection(str(path), robust_parsing=False)
    records = []
    try:
        while (msg := conn.recv_match()) is not None:
            records.append(TlogRecord(t_s=msg._timestamp, msg=msg))
    finally:
        conn.close()
    return records


def statustext_events(records: Sequence[TlogRecord]) -> list[tuple[float, int, str]]:
    """(t_s, severity, text) of each STATUSTEXT of ``records``, chunked texts (one nonzero id) joined."""
    events, pending = [], {}
    for rec in records:
        msg = rec.msg
        if msg.get_type() != "STATUSTEXT":
            continue
        if msg.id == 0:
            events.append((rec.t_s, msg.severity, msg.text))
            continue
        t_s, severity, parts = pending.setdefault(msg.id, (rec.t_s, msg.severity, []))
        if msg.chunk_seq != len(parts):
            raise ValueError(f"STATUSTEXT id {msg.id}: chunk {msg.chunk_seq} arrived after {len(parts)} chunks; "
                             f"the log lost a chunk")
        parts.append(msg.text)
        if len(msg.text) < STATUSTEXT_CHARS:
            events.append((t_s, severity, "".join(parts)))
            del pending[msg.id]
    if pending:
        raise ValueError(f"STATUSTEXT ids {sorted(pending)} never ended; the log is cut short")
    return events
