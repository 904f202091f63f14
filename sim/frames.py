"""Rotations shared by the blocks (frames as in sim.messages)."""
from __future__ import annotations

import math

import numpy as np


def R_body_to_level_flat(*, roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, ...]:
    """R = Rz(yaw) Ry(pitch) Rx(roll), row by row as 9 floats (the per-tick form of :func:`R_body_to_level`)."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    return (cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy,
            cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy,
            -sp, sr * cp, cr * cp)


def R_body_to_level(*, roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll): body FRD to a z-down level frame whose x is yaw's zero (north, or the runway)."""
    return np.array(R_body_to_level_flat(roll_rad=roll_rad, pitch_rad=pitch_rad, yaw_rad=yaw_rad)).reshape(3, 3)


def wrap_pi(angle_rad: float) -> float:
    """The angle in [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi
