"""The messages that the blocks of the closed loop pass to each other.

Every block (aircraft, camera, vision, navigation, guidance) talks to the
others only through these small frozen dataclasses, in the order of the block
diagram::

    aircraft --AircraftState--> camera --CameraFrame--> vision
        --MarkerDetection/PoseFix--> navigation --NavEstimate--> guidance
        --ControlCommand--> aircraft

Frames used in field names:

* ``runway``: origin at the centre of the runway threshold, x along the
  runway in the landing direction, y to the right of the centreline, z down
  (right-handed, like NED rotated by the runway heading).  Height above the
  runway is ``-z``.
* ``body``: x out of the nose, y out of the right wing, z down (FRD).
* ``cam``: the OpenCV camera frame, x right in the image, y down in the
  image, z along the optical axis.

Every sample carries ``t_s``, the simulation time at which it was captured,
derived from the integer tick of :class:`sim.clock.Clock`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Vec3 = np.ndarray  # shape (3,), float64
Mat3 = np.ndarray  # shape (3, 3), float64


def frozen_array(values, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``values`` as a read-only float64 array of ``shape``.

    Messages are immutable; a writeable array inside a frozen dataclass would
    let a consumer change what another block sees.
    """
    if isinstance(values, np.ndarray) and values.dtype == np.float64 and values.shape == shape:
        arr = values.view()  # a read-only view; the caller's array itself stays as it was
    else:
        arr = np.array(values, dtype=np.float64).reshape(shape)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, slots=True)
class AircraftState:
    """The true state of the aircraft, read from the flight dynamics model."""

    tick: int                       # simulation tick at capture
    t_s: float                      # capture time, s
    p_runway_m: Vec3                # CG position in the runway frame, m
    v_runway_mps: Vec3              # inertial velocity in the runway frame, m/s
    R_body_to_runway: Mat3          # rotation taking body vectors to runway vectors
    roll_rad: float                 # Euler roll relative to the runway frame, rad
    pitch_rad: float                # Euler pitch, rad
    yaw_runway_rad: float           # heading relative to the runway heading, rad (+ = right of centreline direction)
    omega_body_radps: Vec3          # body rates p, q, r, rad/s
    accel_body_mps2: Vec3           # specific force at the CG in body axes (what an accelerometer reads), m/s^2
    airspeed_mps: float             # true airspeed, m/s
    alpha_rad: float                # angle of attack, rad
    beta_rad: float                 # sideslip angle, rad
    alt_agl_m: float                # height of the CG above the runway surface, m
    wind_runway_mps: Vec3           # total wind (steady + gust + turbulence) in the runway frame, m/s (velocity of the air)
    gear_names: tuple[str, ...]     # names of the landing-gear contact points
    weight_on_wheels: tuple[bool, ...]  # per gear, True while the tyre touches the ground
    gear_force_body_N: tuple[float, ...]  # per gear, force along body -z (up when level), N
    structure_contacts: tuple[str, ...]  # names of the non-gear parts (wingtip, tail, propeller...) touching the ground
    elevator_pos_rad: float         # surface deflection, rad (+ = trailing edge down)
    aileron_pos_rad: float          # rad (+ = rolls right)
    rudder_pos_rad: float           # rad (+ = trailing edge left, yaws nose left)
    flap_pos_deg: float             # deg
    throttle_norm: float            # applied throttle, 0..1
    mass_kg: float                  # current total mass, kg

    @property
    def structure_contact(self) -> bool:
        return bool(self.structure_contacts)

    @property
    def any_weight_on_wheels(self) -> bool:
        return any(self.weight_on_wheels)

    @property
    def groundspeed_mps(self) -> float:
        return float(np.hypot(self.v_runway_mps[0], self.v_runway_mps[1]))

    @property
    def sink_rate_mps(self) -> float:
        """Downward speed, m/s (+ = descending)."""
        return float(self.v_runway_mps[2])


@dataclass(frozen=True, slots=True)
class CameraFrame:
    """One image from the onboard camera."""

    tick: int
    t_s: float                      # capture time (middle of the exposure), s
    image_rgb: np.ndarray           # (H, W, 3) uint8, RGB
    p_cam_runway_m: Vec3            # true camera position in the runway frame, m (for logging and scoring only)
    R_cam_to_runway: Mat3           # true camera orientation, OpenCV camera axes to runway axes


DETECTION_SOURCES = ("blob", "split", "merged", "surround", "frame_surround", "paper",
                     "tinted")   # MarkerDetection.source
RESCUE_SOURCES = ("surround", "frame_surround", "tinted")   # ... of the rescue searches (score 0.3)


@dataclass(frozen=True, slots=True)
class MarkerDetection:
    """A colour marker found in one camera frame."""

    color: str                      # "yellow", "blue", "green" or "red"
    u_px: float                     # centre column, pixels (0 = left edge of the first pixel)
    v_px: float                     # centre row, pixels
    radius_px: float                # apparent radius (semi-major axis for an ellipse), pixels
    score: float                    # detector confidence, 0..1
    t_s: float = float("nan")       # capture time of the frame it came from, s (nan for a plain photograph)
    # How far the centre may sit off the marker's because part of the marker is hidden or cut, from the blob's
    # shape against the ground disc expected at its pixel (needs the camera and attitude; nan: not assessed):
    # 1-sigma along the blob's major and minor image axes, px, and the major axis's image angle from +u toward
    # +v, rad.  The pixel noise of an unhidden centre is not in it (vision.pose adds its own floor).
    shape_sigma_major_px: float = float("nan")
    shape_sigma_minor_px: float = float("nan")
    major_axis_angle_rad: float = float("nan")
    # Which of the detector's searches found it (one of DETECTION_SOURCES): "blob", a colour blob of the masks;
    # "split", the high-chroma core of a blob that failed a test; "merged", the core of a marker that passed
    # merged with a weaker patch of its hue; "surround", the tracked search relative to the surround in a
    # predicted window; "frame_surround", the whole-frame search relative to the surround next to markers found;
    # "tinted", a blob between the colours' hue ranges classified by its difference from its ring (paint under
    # coloured light); "paper", the seed paper's Hough pipeline.  The two surround searches and the tinted one
    # are rescues: they score 0.3.
    source: str = "blob"

    def __post_init__(self) -> None:
        if self.source not in DETECTION_SOURCES:
            raise ValueError(f"MarkerDetection.source {self.source!r}: use one of {', '.join(DETECTION_SOURCES)}")

    # Short names required by the detector API (``d.u``, ``d.v``, ``d.radius``).
    @property
    def u(self) -> float:
        return self.u_px

    @property
    def v(self) -> float:
        return self.v_px

    @property
    def radius(self) -> float:
        return self.radius_px


@dataclass(frozen=True, slots=True)
class PoseFix:
    """A position fix computed from the markers of one frame."""

    t_s: float                      # capture time of the frame, s
    p_body_runway_m: Vec3           # aircraft CG position in the runway frame, m
    p_cam_runway_m: Vec3            # camera position in the runway frame, m
    cov_runway_m2: Mat3             # covariance of the position, runway frame, m^2
    n_markers: int                  # markers used
    method: str                     # "pnp" or "ground_rays"
    # d p_body_runway_m / d (roll, pitch, yaw) of the measured attitude the fix was computed with, m/rad (runway
    # frame); zero where the fix does not use the attitude (PnP: only through the 0.3 m camera lever, neglected).  The filter models the attitude sensor's bias
    # as a state and this is how a fix sees it; cov_runway_m2 then holds the attitude's white noise only.
    J_p_attitude_m_per_rad: Mat3 = field(default_factory=lambda: frozen_array(np.zeros((3, 3)), (3, 3)))


@dataclass(frozen=True, slots=True)
class NavEstimate:
    """What guidance is allowed to know about the aircraft."""

    t_s: float                      # time of validity, s
    p_runway_m: Vec3                # CG position, runway frame, m
    v_runway_mps: Vec3              # velocity, runway frame, m/s
    roll_rad: float
    pitch_rad: float
    yaw_runway_rad: float           # heading relative to the runway heading, rad
    omega_body_radps: Vec3          # body rates, rad/s
    airspeed_mps: float
    alt_agl_m: float                # height of the CG above the runway, m
    weight_on_wheels: bool          # any gear on the ground (from the gear switches)
    cov_p_runway_m2: Mat3 = field(default_factory=lambda: frozen_array(np.zeros((3, 3)), (3, 3)))
    source: str = "truth"           # "truth" or "vision"
    t_last_fix_s: float = float("nan")  # capture time of the last vision fix the estimate accepted, s (nan: none yet)

    @property
    def sink_rate_mps(self) -> float:
        return float(self.v_runway_mps[2])

    @property
    def groundspeed_mps(self) -> float:
        return float(np.hypot(self.v_runway_mps[0], self.v_runway_mps[1]))


@dataclass(frozen=True, slots=True)
class ControlCommand:
    """Normalised commands to the aircraft.

    Signs follow JSBSim's and Beard & McLain's convention, the same for every
    aircraft: + elevator is trailing edge down (nose down), + aileron rolls
    right, + rudder is trailing edge left (nose left).
    """

    t_s: float                      # time the command was computed, s
    elevator_norm: float            # -1..1
    aileron_norm: float             # -1..1
    rudder_norm: float              # -1..1
    throttle_norm: float            # 0..1
    flaps_norm: float = 0.0         # 0..1 (0 = retracted, 1 = full)
    brake_norm: float = 0.0         # 0..1, both main wheels
    steering_norm: float = 0.0      # -1..1 nose/tail wheel, + steers right
