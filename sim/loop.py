"""The closed loop.

One control tick, in a fixed order: read the aircraft; on camera ticks begin the frame (submit its draws);
sensors; vision; finish the frame; navigation; guidance, apply the command; log; advance the aircraft.
Everything else (building the blocks, writing the outcome) happens outside the loop body.

Vision runs one camera frame behind (``Simulation.pipelined``) wherever the fix latency allows it: on a
camera tick it processes the previous camera tick's frame, with the attitude and estimate of that frame's
capture tick, while Mesa's software rasteriser draws this tick's frame on its own threads (between
``camera.begin`` and ``camera.finish``).  A fix reaches the filter ``sensors.vision.latency_s`` after its
capture, so with a latency of at least one camera period the filter gets every fix at the same tick as
when vision runs in the frame's own tick, and the run is the same: outcome, step log (the rows from a
capture tick on are held until its frame is processed) and LANDING_TARGETs (sent later, stamped with the
capture time).  On 2 cores this hides most of the rasterisation (about 4 ms of a 640x480 frame).
"""
from __future__ import annotations

import json
import math
import os
import signal
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from aircraft.adapter import JSBSimAircraft
from guidance.autoland import AutolandGuidance, Phase
from guidance.navigation import TruthNavigation
from sim.clock import Clock
from sim.faults import FaultInjector
from sim.frames import R_body_to_level
from sim.messages import CameraFrame, NavEstimate
from sim.navstats import NavigationStats
from sim.outcome import LandingMonitor, Outcome, OutcomeLimits, classify
from sim.params import ParamError
from sim.scenario import Scenario, scenario_dict
from sim.sensors import SensorSuite
from sim.steplog import StepLog
from vision.block import VisionBlock
from vision.camera_model import PinholeCamera
from vision.layout import MarkerLayout
from sim.telemetry import TelemetryOptions, TelemetryWriter


class OutputError(RuntimeError):
    """The output directory cannot be used; the message says what to do."""


@dataclass(frozen=True)
class _Captured:
    """A camera frame with what vision processes it with, as they were at its capture tick."""

    frame: CameraFrame | None                   # None where a camera fault dropped it
    R_body_to_runway: np.ndarray | None         # measured attitude at capture (the orientation sensor's roll,
                                                # pitch and yaw; None on truth navigation: no sensors)
    nav_before: NavEstimate | None = None       # the estimate before the capture tick's update (vision's hint)
    nav_after: NavEstimate | None = None        # the estimate after it (drawn on the video frame)


@dataclass(frozen=True)
class RunResult:
    outcome: Outcome
    out_dir: Path
    summary: dict


def _no_lap(name: str) -> None:
    """The lap of a StageTimer that is off."""


class StageTimer:
    """Wall time spent in each block of the loop (for the benchmarks: a perf_counter call per lap; when not
    ``enabled``, every lap is a no-op and ``seconds`` stays empty)."""

    def __init__(self, *, enabled: bool = True) -> None:
        self.enabled = enabled
        self.seconds: dict[str, float] = {}

    def start(self):
        if not self.enabled:
            return _no_lap
        last = [time.perf_counter()]
        seconds = self.seconds

        def lap(name: str) -> None:
            now = time.perf_counter()
            seconds[name] = seconds.get(name, 0.0) + now - last[0]
            last[0] = now
        return lap


class StopFlag:
    """Set by SIGINT/SIGTERM; the loop ends the run as ``aborted`` at the next control tick."""

    def __init__(self) -> None:
        self.signal_name: str | None = None

    def __bool__(self) -> bool:
        return self.signal_name is not None


@contextmanager
def stop_on_signals(flag: StopFlag):
    """Route SIGINT and SIGTERM to ``flag`` for the duration of a run (main thread only)."""
    def handler(signum, _frame):
        flag.signal_name = signal.Signals(signum).name

    previous = {}
    try:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    except ValueError:  # not the main thread: signals stay with the caller
        previous = {}
    try:
        yield flag
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def prepare_out_dir(out_dir: Path) -> Path:
    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()):
        raise OutputError(f"output directory {str(out_dir)!r} already exists and is not empty; "
                          f"pass another --out or remove it")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"cannot write to output directory {str(out_dir)!r} ({exc.strerror}); "
                          f"pass a writable --out") from None
    return out_dir


def _write_json_atomic(path: Path, data: dict) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)   # never leave a half-written file behind (disk full)
        raise


def _close_all(*closers) -> None:
    """Call every closer even when one raises (a full disk fails the log; the telemetry still closes),
    then raise the first error."""
    first = None
    for close in closers:
        try:
            close()
        except Exception as exc:  # noqa: BLE001 - re-raised below, after the others have closed
            first = first or exc
    if first is not None:
        raise first


def _round(value: float, digits: int = 4) -> float:
    return float(round(value, digits))


class Simulation:
    """The blocks of one run, wired in the order of the block diagram."""

    def __init__(self, scenario: Scenario, *, out_dir: Path, telemetry: TelemetryOptions | None = None,
                 video: bool = False, renderer_pool=None, time_stages: bool = False,
                 pipeline_vision: bool | None = None):
        """``renderer_pool``: a :class:`sim.camera.pool.RendererPool` to take the camera renderer from (and
        leave it open in) instead of building one for this run alone.  ``time_stages``: record the wall time
        of each block of the loop in ``self.timer.seconds`` (the benchmarks do).  ``pipeline_vision``: run
        vision one camera frame behind, while the next frame rasterises (None: wherever the vision latency
        allows it, see below; the run is the same either way, tests/test_landing.py compares)."""
        self.scenario = scenario
        self.out_dir = out_dir
        self.rng = np.random.default_rng(scenario.seed)
        # Independent streams for the blocks that draw random numbers, all from the run's one seed.
        rng_aircraft, rng_camera, rng_sensors, rng_faults = self.rng.spawn(4)  # faults: the 4th stream
        on_vision = scenario.navigation.source == "vision"  # faults: hook (3 lines)
        self.faults = FaultInjector(params=scenario.faults, rng=rng_faults, wind=scenario.wind,
                                    camera_flown=scenario.camera.enabled or video or on_vision, sensors_flown=on_vision)
        self.clock = Clock(base_rate_hz=scenario.sim.rate_hz)
        self.control_period = self.clock.period_ticks(rate_hz=scenario.sim.control_rate_hz,
                                                      name="sim.control_rate_hz")
        g = scenario.guidance
        self.aircraft = JSBSimAircraft(aircraft=scenario.aircraft, runway=scenario.runway,
                                       rate_hz=scenario.sim.rate_hz)
        self.trimmed = self.aircraft.reset(initial=scenario.initial, wind=scenario.wind, flaps_norm=g.flaps_norm,
                                           glide_slope_deg=g.glide_slope_deg, throttle_norm=g.throttle_trim_norm,
                                           rng=rng_aircraft)
        gear = self.aircraft.gear_positions_body_m
        mains = gear[gear[:, 0] <= np.median(gear[:, 0])] if len(gear) > 2 else gear
        self.vision_nav = scenario.navigation.source == "vision"
        if self.vision_nav:
            # Imported here: the estimator's filterpy pulls in scipy.stats, 0.65 s of start-up that a run on
            # truth navigation (and every sweep worker flying one) does not need.
            from guidance.vision_navigation import VisionNavigation
            self.sensors = SensorSuite(params=self.faults.sensor_params(scenario.sensors), clock=self.clock,  # faults
                                       control_rate_hz=scenario.sim.control_rate_hz, rng=rng_sensors)
            self.navigation = VisionNavigation(sensors=scenario.sensors)
            att = scenario.sensors.attitude
            self.vision = VisionBlock(camera=PinholeCamera.from_params(scenario.camera),
                                      layout=MarkerLayout.from_runway(scenario.runway),
                                      attitude_noise_sigma_rad=np.array([att.roll_pitch_noise_rad,
                                                                         att.roll_pitch_noise_rad, att.yaw_noise_rad]))
        else:
            self.sensors, self.vision = None, None
            self.navigation = TruthNavigation()
        self.guidance = AutolandGuidance(params=g, dt_s=self.control_period / self.clock.base_rate_hz,
                                         main_gear_body_m=mains)
        state0 = self.aircraft.state(tick=0, t_s=0.0)
        self.limits = OutcomeLimits.for_run(aim_point_m=g.aim_point_m, runway_length_m=scenario.runway.length_m,
                                            runway_width_m=scenario.runway.width_m, mass_kg=state0.mass_kg,
                                            wing_area_m2=self.aircraft.wing_area_m2)
        self.monitor = LandingMonitor(limits=self.limits, wheel_half_track_m=float(np.max(np.abs(mains[:, 1]))))
        self.log = StepLog(out_dir / "steps")
        self.camera, self.camera_period, self.video = None, 0, None
        self._own_camera = True
        if scenario.camera.enabled or video or self.vision_nav:
            self.camera_period = self.clock.period_ticks(rate_hz=scenario.camera.rate_hz, name="camera.rate_hz")
            if self.camera_period % self.control_period:
                raise ParamError(f"camera.rate_hz: {scenario.camera.rate_hz} Hz is not a divisor of the "
                                 f"{scenario.sim.control_rate_hz} Hz control rate; pick one that is")
            from sim.camera.renderer import CameraRenderer  # OpenGL is loaded only when a camera is flown
            self._own_camera = renderer_pool is None
            self.camera = (CameraRenderer.from_scenario(scenario, rng=rng_camera) if renderer_pool is None
                           else renderer_pool.get(scenario, rng=rng_camera))
            if video:
                from sim.camera.video import VideoWriter
                self.video = VideoWriter(out_dir / "camera.mp4", fps=scenario.camera.rate_hz,
                                         width_px=scenario.camera.width, height_px=scenario.camera.height,
                                         overlay=self._draw_overlay)
        self.frames_rendered = 0
        self.nav_stats = NavigationStats(runway_length_m=scenario.runway.length_m)
        self._vision_result = None   # the latest frame's VisionResult
        self._last_frame_t_s = -math.inf  # capture time of the latest frame vision processed
        self._captured = None        # pipelined: the latest frame, for vision at the next camera tick
        self._held: list[dict] = []  # pipelined: step-log rows from the latest frame's capture tick on
        self._overlay_nav = None     # the estimate drawn on the frame being filmed (that of its capture tick)
        # Vision one camera frame behind, overlapping the next frame's rasterisation, where that changes
        # nothing: a fix reaches the filter sensors.vision.latency_s after capture, so a frame's fix is needed
        # no sooner than the next camera tick when the latency is at least a camera period.
        camera_period_s = self.camera_period / self.clock.base_rate_hz if self.camera_period else math.inf
        latency_s = scenario.sensors.vision.latency_s
        self.pipelined = (self.vision_nav and latency_s >= camera_period_s - 1e-9 if pipeline_vision is None
                          else bool(pipeline_vision) and self.vision_nav)
        if self.pipelined and latency_s < camera_period_s - 1e-9:
            raise ParamError(f"pipelined vision needs sensors.vision.latency_s ({latency_s} s) of at least a camera "
                             f"period ({camera_period_s} s); raise the latency or leave pipeline_vision unset")
        self.timer = StageTimer(enabled=time_stages)
        self._nav = None             # the latest NavEstimate
        self.telemetry = TelemetryWriter.for_run(scenario=scenario, runway_frame=self.aircraft.frame, out_dir=out_dir,
                                                 options=telemetry)

    def run(self, *, stop: StopFlag) -> RunResult:
        wall0 = time.perf_counter()
        clock, aircraft, nav_block, guidance = self.clock, self.aircraft, self.navigation, self.guidance
        max_tick = clock.ticks(self.scenario.sim.max_time_s)
        tick = 0
        ended_by = "timeout"
        state = aircraft.state(tick=0, t_s=0.0)
        try:
            while tick <= max_tick:
                lap = self.timer.start()
                t_s = clock.time_s(tick)
                state = aircraft.state(tick=tick, t_s=t_s)
                lap("aircraft")
                camera_tick = self.camera is not None and tick % self.camera_period == 0
                if camera_tick:
                    self.camera.begin(state)   # rasterised on Mesa's own threads until camera.finish
                    self.frames_rendered += 1
                    lap("camera")
                # seen: the frame vision handled this tick, with its result (None: none handled this tick)
                if self.vision_nav:
                    nav, seen = self._vision_navigation(state=state, camera_tick=camera_tick, tick=tick, lap=lap)
                else:
                    seen = None
                    if camera_tick:
                        seen = (_Captured(frame=self._finish_frame(state), R_body_to_runway=None), None)
                    nav = nav_block.update(state)
                    lap("navigation")
                self._nav = nav
                cmd = guidance.update(nav)
                aircraft.apply(cmd)
                lap("guidance")
                self.monitor.observe(state)
                self.nav_stats.observe(state=state, nav=nav, acquired=getattr(nav_block, "acquired", True))
                self._count(seen)
                self._log(self._row(state=state, nav=nav, cmd=cmd), seen=seen, camera_tick=camera_tick)
                self.telemetry.on_transitions(guidance.transitions)
                self.telemetry.on_control_tick(state=state, nav=nav, cmd=cmd, phase=guidance.phase)
                self._show(seen)
                lap("logging")
                if stop:
                    ended_by = "aborted"
                    break
                if guidance.finished or state.structure_contact:
                    ended_by = ("go_around" if guidance.phase is Phase.GO_AROUND
                                else "stopped" if guidance.phase is Phase.STOPPED else "crashed")
                    break
                self.faults.before_step(state=state, aircraft=aircraft)  # faults: hook
                aircraft.step(self.control_period)
                tick += self.control_period
                lap("aircraft")
            if self.pipelined:               # the last frame, still waiting for the next camera tick
                last = None if self._captured is None else self._see(self._captured)
                self._count(last)
                self._show(last)
                self._log(None, seen=last, camera_tick=True)
        finally:
            own_camera = self.camera if self._own_camera else None
            _close_all(self._write_held, self.log.close, self.telemetry.close,
                       *(c.close for c in (self.video, own_camera) if c is not None))
        if guidance.phase is Phase.STOPPED:
            self.monitor.record_stop(state)
        outcome = classify(monitor=self.monitor, ended_by=ended_by)
        summary = self._summary(outcome=outcome, state=state, wall_s=time.perf_counter() - wall0,
                                stop=stop)
        _write_json_atomic(self.out_dir / "outcome.json", summary)
        return RunResult(outcome=outcome, out_dir=self.out_dir, summary=summary)

    def _vision_navigation(self, *, state, camera_tick: bool, tick: int, lap):
        """Sensors, then (on camera ticks) the vision block, then the estimator: the estimate never sees the truth.

        Returns the estimate and ``(captured, result)`` for the frame vision handled this tick (``result`` None
        for a stale frame: a frozen frame is skipped, so its predecessor's detections are never counted, sent
        or applied twice), or None.  With ``pipelined`` vision a camera tick handles the previous camera
        tick's frame while Mesa rasterises this one (between ``camera.begin`` and ``camera.finish``)."""
        nav_before = self._nav
        readings = self.faults.sensor_readings(self.sensors.measure(state))  # faults: hook
        if tick == 0:
            self.navigation.initialise(prior=self.sensors.initial_prior(state), readings=readings)
        if readings.imu is not None:
            self._imu = readings.imu
        lap("sensors")
        seen = None
        if camera_tick and self.pipelined and self._captured is not None:
            seen = self._see(self._captured)
            lap("vision")
        captured = None
        if camera_tick:
            imu = self._imu
            captured = _Captured(frame=self._finish_frame(state), nav_before=nav_before,
                                 R_body_to_runway=R_body_to_level(roll_rad=imu.roll_rad, pitch_rad=imu.pitch_rad,
                                                                  yaw_rad=imu.yaw_runway_rad))
            lap("camera")
            if not self.pipelined:
                seen = self._see(captured)
                lap("vision")
        fix = None if seen is None or seen[1] is None else seen[1].fix
        nav = self.navigation.update(readings=readings, fix=fix)
        if captured is not None:
            captured = replace(captured, nav_after=nav)
            if self.pipelined:
                self._captured = captured
            else:
                seen = (captured, seen[1])
        lap("estimator")
        return nav, seen

    def _finish_frame(self, state):
        """This camera tick's frame, begun at the top of the tick, through the camera fault hook."""
        return self.faults.camera_frame(self.camera.finish(), state=state)  # faults: hook

    def _see(self, captured: "_Captured"):
        """Vision on a captured frame with the attitude and estimate of its capture tick: ``(captured, result)``,
        the result None for a stale (frozen) frame."""
        self._captured = None
        frame = captured.frame
        if frame is None or frame.t_s <= self._last_frame_t_s:
            return captured, None   # a stale (frozen) frame carries no new information: never re-apply its fix
        self._last_frame_t_s = frame.t_s
        result = self.vision.process(frame, R_body_to_runway=captured.R_body_to_runway, nav=captured.nav_before)
        return captured, result

    def _log(self, row: dict | None, *, seen, camera_tick: bool) -> None:
        """Append this tick's step-log row (None: only write what is held), with the detections of its frame.

        Pipelined, a frame's detections are known a camera period after its capture, so the rows from a
        capture tick on are held until then and written as the sequential loop writes them: the log is the
        same either way."""
        result = None if seen is None else seen[1]
        if result is not None:
            target = self._held[0] if self.pipelined else row
            target["detections"], target["fix"] = len(result.detections), result.fix is not None
        if not self.pipelined:
            self.log.append(row)
            return
        if camera_tick:       # the held rows' frame is handled: write them; this tick's frame waits for the next
            self._write_held()
        if row is not None:
            self._held.append(row)

    def _write_held(self) -> None:
        """Write the rows still held (a run cut short by an error; the held frame's detections stay -1)."""
        for held in self._held:
            self.log.append(held)
        self._held.clear()

    def _count(self, seen) -> None:
        """Score a frame handled this tick (vision's, or on truth navigation the rendered one)."""
        if seen is not None and seen[0].frame is not None:
            self.nav_stats.on_frame(vision=seen[1])

    def _show(self, seen) -> None:
        """Send a handled frame's detections and film it with its overlay."""
        if seen is None or seen[0].frame is None:
            return
        (captured, result), frame = seen, seen[0].frame
        if result is not None:
            self._vision_result = result
            self.telemetry.on_detections(t_s=frame.t_s, detections=result.detections,
                                         R_body_to_runway=captured.R_body_to_runway)
        if self.video is not None:
            self._overlay_nav = self._nav if captured.nav_after is None else captured.nav_after
            self.video.write(frame)

    def _draw_overlay(self, image_bgr, frame) -> None:
        """The video's overlay: this run's latest vision result, estimate and phase (sim/camera/video.py)."""
        from sim.camera.video import draw_navigation_overlay

        draw_navigation_overlay(image_bgr, frame, vision_result=self._vision_result, nav=self._overlay_nav,
                                camera=None if self.vision is None else self.vision.camera,
                                phase=self.guidance.phase.value)

    def _row(self, *, state, nav, cmd) -> dict:
        last = self.guidance.last
        x, y, z = state.p_runway_m.tolist()
        vx, vy, vz = state.v_runway_mps.tolist()
        p, q, r = state.omega_body_radps.tolist()
        wx, wy, wz = state.wind_runway_mps.tolist()
        nx, ny, nz = nav.p_runway_m.tolist()
        cov = nav.cov_p_runway_m2
        return {
            "tick": state.tick, "t_s": state.t_s, "phase": self.guidance.phase.value,
            "x_m": x, "y_m": y, "z_m": z, "vx_mps": vx, "vy_mps": vy, "vz_mps": vz,
            "roll_deg": math.degrees(state.roll_rad), "pitch_deg": math.degrees(state.pitch_rad),
            "yaw_runway_deg": math.degrees(state.yaw_runway_rad),
            "p_radps": p, "q_radps": q, "r_radps": r,
            "airspeed_mps": state.airspeed_mps, "alpha_deg": math.degrees(state.alpha_rad),
            "beta_deg": math.degrees(state.beta_rad), "alt_agl_m": state.alt_agl_m,
            "wind_x_mps": wx, "wind_y_mps": wy, "wind_z_mps": wz,
            "weight_on_wheels": state.any_weight_on_wheels, "structure_contact": state.structure_contact,
            "nav_source": nav.source, "nav_x_m": nx, "nav_y_m": ny, "nav_z_m": nz, "nav_alt_agl_m": nav.alt_agl_m,
            "nav_sigma_x_m": math.sqrt(cov[0, 0]), "nav_sigma_y_m": math.sqrt(cov[1, 1]),
            "nav_sigma_z_m": math.sqrt(cov[2, 2]),
            "wheel_height_m": last["h_wheel_m"], "glide_path_error_m": last["h_path_err_m"],
            "vz_cmd_mps": last["vz_cmd_mps"], "pitch_cmd_deg": math.degrees(last["pitch_cmd_rad"]),
            "roll_cmd_deg": math.degrees(last["roll_cmd_rad"]),
            "cmd_elevator_norm": cmd.elevator_norm, "cmd_aileron_norm": cmd.aileron_norm,
            "cmd_rudder_norm": cmd.rudder_norm, "cmd_throttle_norm": cmd.throttle_norm,
            "cmd_flaps_norm": cmd.flaps_norm, "cmd_brake_norm": cmd.brake_norm,
            "cmd_steering_norm": cmd.steering_norm,
            "elevator_pos_rad": state.elevator_pos_rad, "aileron_pos_rad": state.aileron_pos_rad,
            "rudder_pos_rad": state.rudder_pos_rad, "flap_pos_deg": state.flap_pos_deg,
            "throttle_pos_norm": state.throttle_norm,
            # detections on this tick's frame; -1 on ticks without a new frame (0 is a frame without markers);
            # set by _log once vision has processed the frame
            "detections": -1,
            "fix": False,
        }

    def _summary(self, *, outcome: Outcome, state, wall_s: float, stop: StopFlag) -> dict:
        td = self.monitor.touchdown
        st = self.monitor.stop
        return {
            "outcome": outcome.value,
            "touchdown": None if td is None else {k: _round(v) for k, v in asdict(td).items()},
            "stop": None if st is None else {k: _round(v) for k, v in asdict(st).items()},
            "sim_time_s": _round(state.t_s),
            "wall_time_s": _round(wall_s, 3),
            "seed": self.scenario.seed,
            "aircraft": {"name": self.scenario.aircraft, "trimmed_by_jsbsim": self.trimmed},
            "limits": {k: _round(v) for k, v in asdict(self.limits).items()},
            "phases": [{"t_s": _round(tr.t_s), "from": tr.from_phase.value, "to": tr.to_phase.value,
                        "condition": tr.condition, "detail": tr.detail} for tr in self.guidance.transitions],
            "aborted_by": stop.signal_name,
            "navigation": self.nav_stats.summary(source=self.scenario.navigation.source,
                                                 navigation=self.navigation),
            "camera": {"frames": self.frames_rendered,
                       "video": "camera.mp4" if self.video is not None else None},
            "structure_contact": list(self.monitor.structure_contact_parts),
            "faults": self.faults.summary(),  # faults: hook
            "log": {"steps": "steps", "rows": self.log.rows_written},
            "telemetry": self.telemetry.summary(),
            "scenario": scenario_dict(self.scenario),
        }


def run_scenario(scenario: Scenario, *, out_dir: Path, video: bool = False,
                 telemetry: TelemetryOptions | None = None) -> RunResult:
    """Run one scenario headless, writing DIR/outcome.json, DIR/steps/ (Parquet parts), DIR/telemetry.tlog
    and, with ``video``, DIR/camera.mp4."""
    out_dir = prepare_out_dir(out_dir)
    # The handlers go in before the Simulation is built: a signal that arrives while JSBSim trims or the
    # renderer starts (the step log already exists then) ends the run as ``aborted`` at its first tick.
    with stop_on_signals(StopFlag()) as stop:
        sim = Simulation(scenario, out_dir=out_dir, telemetry=telemetry, video=video)
        return sim.run(stop=stop)
