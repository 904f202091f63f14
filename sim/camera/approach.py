"""Camera frames on the nominal approach path, without flying (for the CLI, tests and benchmarks)."""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from sim.frames import R_body_to_level
from sim.messages import AircraftState, CameraFrame, frozen_array
from sim.params import ParamError
from vision.camera_model import PinholeCamera


def rotation_body_to_runway(*, roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Body FRD to runway (z down), yaw measured from the runway heading."""
    return R_body_to_level(roll_rad=roll_rad, pitch_rad=pitch_rad, yaw_rad=yaw_rad)


def make_state(*, p_runway_m, R_body_to_runway, v_runway_mps=(0.0, 0.0, 0.0), omega_body_radps=(0.0, 0.0, 0.0),
               t_s: float = 0.0, tick: int = 0, roll_rad: float = 0.0, pitch_rad: float = 0.0,
               yaw_rad: float = 0.0) -> AircraftState:
    """An airborne AircraftState with the given pose and motion (other fields neutral)."""
    v = np.asarray(v_runway_mps, dtype=np.float64)
    p = np.asarray(p_runway_m, dtype=np.float64)
    return AircraftState(
        tick=tick, t_s=t_s, p_runway_m=frozen_array(p, (3,)), v_runway_mps=frozen_array(v, (3,)),
        R_body_to_runway=frozen_array(R_body_to_runway, (3, 3)), roll_rad=roll_rad, pitch_rad=pitch_rad,
        yaw_runway_rad=yaw_rad, omega_body_radps=frozen_array(omega_body_radps, (3,)),
        accel_body_mps2=frozen_array([0.0, 0.0, -9.80665], (3,)), airspeed_mps=float(np.linalg.norm(v)),
        alpha_rad=0.0, beta_rad=0.0, alt_agl_m=float(-p[2]), wind_runway_mps=frozen_array(np.zeros(3), (3,)),
        gear_names=(), weight_on_wheels=(), gear_force_body_N=(), structure_contacts=(), elevator_pos_rad=0.0, aileron_pos_rad=0.0,
        rudder_pos_rad=0.0, flap_pos_deg=0.0, throttle_norm=0.0, mass_kg=0.0)


def approach_state(scenario, *, distance_m: float, roll_deg: float = 0.0, extra_pitch_deg: float = 0.0,
                   lateral_offset_m: float = 0.0) -> AircraftState:
    """The aircraft with its camera on the glide path ``distance_m`` before the threshold.

    Glide path: scenario.guidance.glide_slope_deg down to scenario.guidance.aim_point_m
    beyond the threshold.  Wings level (unless ``roll_deg``), on the centreline
    (unless ``lateral_offset_m``), body x axis along the glide path (pitch =
    -glide slope, plus ``extra_pitch_deg``), flying at the approach airspeed.
    """
    gs = math.radians(scenario.guidance.glide_slope_deg)
    height_m = (scenario.guidance.aim_point_m + distance_m) * math.tan(gs)
    if height_m <= 0.3:
        raise ParamError(f"distance_m: {distance_m} m puts the camera at or below the runway on the glide path "
                         f"(aim point {scenario.guidance.aim_point_m} m); use a distance above "
                         f"{-scenario.guidance.aim_point_m + 0.3 / math.tan(gs):.1f} m")
    pitch = -gs + math.radians(extra_pitch_deg)
    roll = math.radians(roll_deg)
    R = rotation_body_to_runway(roll_rad=roll, pitch_rad=pitch, yaw_rad=0.0)
    p_cam = np.array([-distance_m, lateral_offset_m, -height_m])
    cam = PinholeCamera.from_params(scenario.camera)
    p_body = cam.body_position_from_camera(R_body_to_runway=R, p_cam_runway_m=p_cam)
    V = scenario.guidance.approach_airspeed_mps
    v = V * np.array([math.cos(gs), 0.0, math.sin(gs)])
    return make_state(p_runway_m=p_body, R_body_to_runway=R, v_runway_mps=v, roll_rad=roll, pitch_rad=pitch)


def write_png(path: str | Path, image_rgb: np.ndarray) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), cv2.cvtColor(np.ascontiguousarray(image_rgb), cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {path}; check that the folder is writable and the name ends in .png")
    return path


def render_approach_frame(scenario, *, distance_m: float, out_path: str | Path) -> CameraFrame:
    """Render the scenario's camera view from the glide path ``distance_m`` before the threshold to a PNG.

    Uses the scenario's imaging conditions (and schedule) and a Generator seeded
    with ``scenario.seed``; returns the frame that was written.
    """
    from sim.camera.renderer import CameraRenderer   # lazy: needs OpenGL

    state = approach_state(scenario, distance_m=distance_m)
    with CameraRenderer.from_scenario(scenario, rng=np.random.default_rng(scenario.seed)) as renderer:
        frame = renderer.render(state)
    write_png(out_path, frame.image_rgb)
    return frame
