"""Scene faults as real geometry: false colour objects, and where the scene draws each marker.

Everything is in the runway frame (x along the runway, y right, z down, metres), like
``sim/camera/scene.py``, and lit the same way (sun and sky light baked into the vertex colours
with :func:`sim.camera.scene.lambert_gain`), so an object's faces are as bright as real paint or
fabric of that colour would be under the scenario's sun.

Objects (``faults.objects``), each at its ``faults.<name>_x_m`` / ``_y_m``:

* ``red_car``: a 4.4 x 1.8 m car, 1.45 m tall: a body box (0.25 to 0.85 m above the ground) in
  RAL 3000 flame red (sRGB #AF2B1E, a common vehicle red), dark wheels under it and a cabin of
  dark glass (sRGB #181B1E) with a red roof; parked on its ground (it stands on the terrain
  plane, so beside the runway it stands on the grass).
* ``blue_tarpaulin``: a flat polyethylene tarpaulin (default 4 x 3 m) in RAL 5005 signal blue
  (sRGB #154889), lying 2 cm above the marker plane (a crumpled sheet), so on a marker it hides it.
* ``yellow_sign``: a 1.2 x 0.9 m panel in RAL 1003 signal yellow (sRGB #F9A800) facing the
  approach (its face normal along -x), its lower edge 0.6 m above the ground on a grey post.

The hex values are the usual sRGB renderings of those RAL colours (RAL publishes no sRGB
values; conversions in the common tables differ by a few levels).

Markers: ``faults.missing_markers`` are not drawn, ``faults.moved_marker`` is drawn moved by
``faults.moved_marker_offset_m``; vision's :class:`vision.layout.MarkerLayout` is not changed,
so vision still expects them where they were surveyed.
"""
from __future__ import annotations

import math

import numpy as np

from sim.fault_params import FaultParams

RED_CAR_SRGB = (0xAF / 255, 0x2B / 255, 0x1E / 255)         # RAL 3000 flame red
CAR_GLASS_SRGB = (0x18 / 255, 0x1B / 255, 0x1E / 255)       # tinted glass seen from outside
TYRE_SRGB = (0.05, 0.05, 0.05)
BLUE_TARP_SRGB = (0x15 / 255, 0x48 / 255, 0x89 / 255)       # RAL 5005 signal blue
YELLOW_SIGN_SRGB = (0xF9 / 255, 0xA8 / 255, 0x00 / 255)     # RAL 1003 signal yellow
POST_SRGB = (0.55, 0.55, 0.55)                              # galvanised steel
TARP_Z_M = -0.02                                            # 2 cm above the marker plane (z down)


def _box_faces(*, center_xy_m, size_m, z_bottom_m: float, z_top_m: float, heading_rad: float):
    """The 5 visible faces (top, 4 sides) of a box as (4, 3) corner arrays with their outward normals."""
    L, W = size_m
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    ax, ay = np.array([c, s]), np.array([-s, c])
    cxy = np.asarray(center_xy_m, float)
    foot = np.array([cxy - ax * L / 2 - ay * W / 2, cxy + ax * L / 2 - ay * W / 2,
                     cxy + ax * L / 2 + ay * W / 2, cxy - ax * L / 2 + ay * W / 2])
    lo = np.column_stack([foot, np.full(4, z_bottom_m)])
    hi = np.column_stack([foot, np.full(4, z_top_m)])
    faces = [(hi, np.array([0.0, 0.0, -1.0]))]
    for i in range(4):
        j = (i + 1) % 4
        quad = np.array([lo[i], lo[j], hi[j], hi[i]])
        mid = 0.5 * (foot[i] + foot[j]) - cxy
        n = np.array([mid[0], mid[1], 0.0])
        faces.append((quad, n / np.linalg.norm(n)))
    return faces


def _shaded(*, faces_rgb, sun_dir_runway, ambient_fraction: float):
    """Vertices, triangles and baked-light colours of faces given as ((4, 3) quad, normal, sRGB albedo)."""
    from sim.camera.scene import lambert_gain, linear_to_srgb, srgb_to_linear

    pos, idx, col = [], [], []
    for quad, normal, rgb in faces_rgb:
        gain = lambert_gain(normal_runway=normal, sun_dir_runway=sun_dir_runway, ambient_fraction=ambient_fraction)
        c = linear_to_srgb(srgb_to_linear(np.asarray(rgb, float)) * gain)
        n = 4 * len(pos)
        pos.append(quad)
        idx.append(np.array([[0, 1, 2], [0, 2, 3]]) + n)
        col.append(np.tile(c, (4, 1)))
    return np.vstack(pos), np.vstack(idx), np.vstack(col)


def _car(*, x_m: float, y_m: float, heading_rad: float, ground_z_m: float):
    g = ground_z_m
    out = []
    for quad, n in _box_faces(center_xy_m=(x_m, y_m), size_m=(3.6, 1.6), z_bottom_m=g, z_top_m=g - 0.25,
                              heading_rad=heading_rad):
        out.append((quad, n, TYRE_SRGB))
    for quad, n in _box_faces(center_xy_m=(x_m, y_m), size_m=(4.4, 1.8), z_bottom_m=g - 0.25, z_top_m=g - 0.85,
                              heading_rad=heading_rad):
        out.append((quad, n, RED_CAR_SRGB))
    cab = (x_m - 0.2 * math.cos(heading_rad), y_m - 0.2 * math.sin(heading_rad))
    for k, (quad, n) in enumerate(_box_faces(center_xy_m=cab, size_m=(2.4, 1.6), z_bottom_m=g - 0.85,
                                             z_top_m=g - 1.45, heading_rad=heading_rad)):
        out.append((quad, n, RED_CAR_SRGB if k == 0 else CAR_GLASS_SRGB))
    return out


def _tarpaulin(*, x_m: float, y_m: float, size_m):
    L, W = size_m
    quad = np.array([[x_m - L / 2, y_m - W / 2, TARP_Z_M], [x_m + L / 2, y_m - W / 2, TARP_Z_M],
                     [x_m + L / 2, y_m + W / 2, TARP_Z_M], [x_m - L / 2, y_m + W / 2, TARP_Z_M]])
    return [(quad, np.array([0.0, 0.0, -1.0]), BLUE_TARP_SRGB)]


def _sign(*, x_m: float, y_m: float, ground_z_m: float):
    g = ground_z_m
    out = [(quad, n, POST_SRGB) for quad, n in _box_faces(center_xy_m=(x_m + 0.05, y_m), size_m=(0.06, 0.06),
                                                          z_bottom_m=g, z_top_m=g - 0.6, heading_rad=0.0)]
    out += [(quad, n, YELLOW_SIGN_SRGB) for quad, n in _box_faces(center_xy_m=(x_m, y_m), size_m=(0.04, 1.2),
                                                                  z_bottom_m=g - 0.6, z_top_m=g - 1.5,
                                                                  heading_rad=0.0)]
    return out


def fault_object_arrays(*, faults: FaultParams, ground_z_m: float, sun_dir_runway: np.ndarray,
                        ambient_fraction: float) -> list[tuple[str, np.ndarray, np.ndarray, np.ndarray]]:
    """(name, positions (N, 3), triangles (M, 3), sRGB colours (N, 3)) of every false object, names ``distractor_*``."""
    out = []
    for name in faults.objects:
        if name == "red_car":
            faces = _car(x_m=faults.red_car_x_m, y_m=faults.red_car_y_m,
                         heading_rad=math.radians(faults.red_car_heading_deg), ground_z_m=ground_z_m)
        elif name == "blue_tarpaulin":
            faces = _tarpaulin(x_m=faults.blue_tarpaulin_x_m, y_m=faults.blue_tarpaulin_y_m,
                               size_m=faults.blue_tarpaulin_size_m)
        else:
            faces = _sign(x_m=faults.yellow_sign_x_m, y_m=faults.yellow_sign_y_m, ground_z_m=ground_z_m)
        pos, idx, col = _shaded(faces_rgb=faces, sun_dir_runway=sun_dir_runway, ambient_fraction=ambient_fraction)
        out.append((f"distractor_{name}", pos, idx, col))
    return out


def drawn_marker_xy_m(*, marker, faults: FaultParams | None) -> np.ndarray | None:
    """Where the scene draws ``marker`` (x, y), or None when the fault removes it."""
    xy = np.asarray(marker.p_runway_m[:2], float)
    if faults is None:
        return xy
    if marker.index in faults.missing_markers:
        return None
    if marker.index == faults.moved_marker:
        return xy + np.asarray(faults.moved_marker_offset_m, float)
    return xy
