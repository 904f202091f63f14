"""The runway scene as plain numpy geometry (no OpenGL here).

Everything is in the runway frame (x along the runway, y right, z DOWN), in
metres.  The renderer turns these primitives into pyrender meshes once.

Layers, from the bottom up (z down, so larger z is lower), chosen so that the
markers lie exactly where :class:`vision.layout.MarkerLayout` says (z = 0)
and the depth buffer can separate every layer out to about 1 km on the glide
path (24-bit depth, near plane 0.5 m):

=====================  ==========
grass terrain          z = +0.10 m
asphalt pavement       z = +0.03 m
white markings         z = +0.015 m
colour markers         z =  0.0 m
=====================  ==========

Lighting: the sun is a directional light of elevation/azimuth from
``[imaging]``, plus sky (ambient) light.  The scene is static and the surfaces
are Lambertian, so the diffuse shading is view-independent and is baked into
the vertex colours here (exact for diffuse surfaces); the renderer then draws
with flat (unlit) shading, which is much faster on a software rasteriser.
The camera's exposure is set for sunlit horizontal ground, so horizontal
surfaces (pavement, paint, markers) appear in their paint colour and only the
occluder boxes' vertical faces are shaded.  View-dependent light (the sun's
specular reflection) is the ``glare`` condition, added in
``sim/camera/conditions.py``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sim.camera_params import CameraParams, ImagingParams, SceneParams
from sim.params import ParamError
from vision.layout import MarkerLayout

Z_TERRAIN_M = 0.10
Z_PAVEMENT_M = 0.03
Z_PAINT_M = 0.015
Z_MARKER_M = 0.0
DISC_SEGMENTS = 96          # polygon sides of a marker disc (area-matched to the circle)
SKY_SEGMENTS = 48           # sky sphere longitude steps
GRASS_TILE_PX = 1024
GRASS_M_PER_PX = 0.1
SKY_RADIUS_FRACTION = 0.95  # sky sphere radius as a fraction of the far plane
SUN_DISTANCE_FRACTION = 0.9
MIN_SUN_SINE = math.sin(math.radians(3.0))  # keeps the sun term finite when the sun is on the horizon


@dataclass(frozen=True)
class Primitive:
    """One triangle set: either textured (uv + texture name) or vertex-coloured (colors_srgb)."""

    name: str
    positions_runway_m: np.ndarray          # (N, 3) float
    indices: np.ndarray                     # (M, 3) int
    colors_srgb: np.ndarray | None = None   # (N, 3) float 0..1, per vertex
    uv: np.ndarray | None = None            # (N, 2) texture coordinates (repeat)
    texture: str | None = None              # key into SceneGeometry.textures


@dataclass(frozen=True)
class Occluder:
    """A box standing on a marker, covering the circular segment beyond a chord."""

    marker_index: int
    corners_runway_m: np.ndarray            # (8, 3) box corners
    chord_offset_m: float                   # signed distance of the box's inner face from the marker centre
    side_runway: np.ndarray                 # (2,) unit vector (x, y) from the centre towards the box
    hidden_fraction_from_above: float       # area of the marker under the box / marker area


@dataclass(frozen=True)
class SceneGeometry:
    static: tuple[Primitive, ...]           # runway, terrain, markings, markers, occluders
    sky: tuple[Primitive, ...]              # sky sphere and sun, centred on the origin; follows the camera
    textures: dict                          # name -> (H, W, 3) uint8 sRGB
    occluders: tuple[Occluder, ...]
    sun_dir_runway: np.ndarray              # unit vector towards the sun, runway frame
    layout: MarkerLayout


# --- colour ------------------------------------------------------------------------------------

def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1.0 / 2.4) - 0.055)


# --- sun ---------------------------------------------------------------------------------------

def sun_direction_runway(*, elevation_deg: float, azimuth_deg: float, runway_heading_deg: float) -> np.ndarray:
    """Unit vector towards the sun in the runway frame (z down, so an elevated sun has z < 0)."""
    rel = math.radians(azimuth_deg - runway_heading_deg)
    el = math.radians(elevation_deg)
    return np.array([math.cos(el) * math.cos(rel), math.cos(el) * math.sin(rel), -math.sin(el)])


def lambert_gain(*, normal_runway: np.ndarray, sun_dir_runway: np.ndarray, ambient_fraction: float) -> float:
    """Linear irradiance of a surface relative to sunlit horizontal ground (which gets 1.0).

    Sky light reaches a surface in proportion to the part of the sky it sees,
    (1 + n_up) / 2; sunlight in proportion to max(0, n . s).
    """
    n_up = -float(normal_runway[2])
    sun_sine = max(-float(sun_dir_runway[2]), MIN_SUN_SINE)
    sun_scale = (1.0 - ambient_fraction) / sun_sine
    sky = ambient_fraction * (1.0 + n_up) / 2.0
    sun = sun_scale * max(0.0, float(np.dot(normal_runway, sun_dir_runway)))
    return sky + sun


# --- textures ----------------------------------------------------------------------------------

def periodic_noise(rng: np.random.Generator, *, size_px: int, scale_px: float) -> np.ndarray:
    """Tileable Gaussian noise of unit standard deviation with correlation length ``scale_px``.

    White noise filtered in the Fourier domain is periodic, so the texture
    repeats without seams.
    """
    white = rng.standard_normal((size_px, size_px))
    f = np.fft.fftfreq(size_px)
    fx, fy = np.meshgrid(f, f)
    kernel = np.exp(-2.0 * (math.pi * scale_px) ** 2 * (fx ** 2 + fy ** 2))
    field = np.real(np.fft.ifft2(np.fft.fft2(white) * kernel))
    std = field.std()
    return field / std if std > 0 else field


def asphalt_texture(rng: np.random.Generator, *, scene: SceneParams, size_px: int) -> np.ndarray:
    """Asphalt: fine grain, aggregate speckle and faint large-scale wear, around the mean colour."""
    grain = (0.55 * periodic_noise(rng, size_px=size_px, scale_px=0.7)
             + 0.30 * periodic_noise(rng, size_px=size_px, scale_px=4.0)
             + 0.35 * periodic_noise(rng, size_px=size_px, scale_px=40.0))
    speckle = (rng.random((size_px, size_px)) < 0.01) * 2.5
    rel = scene.asphalt_grain * (grain / 0.75 + speckle)
    tint = 0.02 * periodic_noise(rng, size_px=size_px, scale_px=60.0)
    base = np.asarray(scene.asphalt_rgb)
    img = base[None, None, :] * (1.0 + rel[..., None]) + tint[..., None] * np.array([1.0, 0.9, 0.6])
    return (np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def grass_texture(rng: np.random.Generator, *, scene: SceneParams, size_px: int) -> np.ndarray:
    """Grass: large lighter/darker patches (mowing, soil) with a yellow-green tint variation and fine grain."""
    patches = periodic_noise(rng, size_px=size_px, scale_px=60.0)
    hue = periodic_noise(rng, size_px=size_px, scale_px=120.0)
    tufts = periodic_noise(rng, size_px=size_px, scale_px=3.0)
    fine = periodic_noise(rng, size_px=size_px, scale_px=0.8)
    base = np.asarray(scene.grass_rgb)
    gain = 1.0 + scene.grass_patchiness * patches + 0.07 * tufts + 0.08 * fine
    img = base[None, None, :] * gain[..., None]
    img[..., 0] += 0.015 * hue     # drier, yellower patches
    img[..., 2] -= 0.008 * hue
    return (np.clip(img, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


# --- primitives --------------------------------------------------------------------------------

def _quad(*, name: str, x0: float, x1: float, y0: float, y1: float, z: float, rgb=None, tile_m: float | None = None,
          texture: str | None = None) -> Primitive:
    pos = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], dtype=np.float64)
    idx = np.array([[0, 1, 2], [0, 2, 3]])
    if texture is not None:
        uv = pos[:, :2] / tile_m
        return Primitive(name=name, positions_runway_m=pos, indices=idx, uv=uv, texture=texture)
    return Primitive(name=name, positions_runway_m=pos, indices=idx, colors_srgb=np.tile(np.asarray(rgb, float), (4, 1)))


def _merge(name: str, prims: list[Primitive]) -> Primitive:
    """One vertex-coloured primitive from several (fewer draw calls)."""
    pos, idx, col, n = [], [], [], 0
    for p in prims:
        pos.append(p.positions_runway_m)
        idx.append(p.indices + n)
        col.append(p.colors_srgb)
        n += len(p.positions_runway_m)
    return Primitive(name=name, positions_runway_m=np.vstack(pos), indices=np.vstack(idx), colors_srgb=np.vstack(col))


def disc(*, name: str, center_runway_m, radius_m: float, z: float, rgb) -> Primitive:
    """A flat polygonal disc whose area equals that of the circle of ``radius_m``."""
    n = DISC_SEGMENTS
    r_poly = radius_m * math.sqrt(2.0 * math.pi / (n * math.sin(2.0 * math.pi / n)))
    a = np.arange(n) * 2.0 * math.pi / n
    ring = np.column_stack([center_runway_m[0] + r_poly * np.cos(a), center_runway_m[1] + r_poly * np.sin(a),
                            np.full(n, z)])
    pos = np.vstack([[center_runway_m[0], center_runway_m[1], z], ring])
    idx = np.column_stack([np.zeros(n, int), 1 + np.arange(n), 1 + (np.arange(n) + 1) % n])
    return Primitive(name=name, positions_runway_m=pos, indices=idx, colors_srgb=np.tile(np.asarray(rgb, float), (n + 1, 1)))


def runway_markings(*, runway, scene: SceneParams) -> list[Primitive]:
    """White threshold line, threshold bars, dashed centreline and edge lines."""
    white = scene.paint_white_rgb
    half_w = runway.width_m / 2.0
    out = [_quad(name="threshold_line", x0=0.0, x1=0.6, y0=-half_w, y1=half_w, z=Z_PAINT_M, rgb=white)]
    if scene.threshold_bars > 0:
        per_side = max(1, scene.threshold_bars // 2)
        x0 = scene.threshold_offset_m
        x1 = x0 + scene.threshold_bar_length_m
        # bars fill each half between a 1.5 m central gap and the edge line
        inner, outer = 1.5, half_w - scene.edge_line_width_m - 0.5
        if outer - inner < scene.threshold_bar_width_m:
            raise ParamError(f"imaging.scene.threshold_bar_width_m: {scene.threshold_bar_width_m} m bars do not fit on "
                             f"a {runway.width_m} m runway; set imaging.scene.threshold_bars = 0 or narrower bars")
        centres = np.linspace(inner + scene.threshold_bar_width_m / 2, outer - scene.threshold_bar_width_m / 2, per_side)
        for side in (-1.0, 1.0):
            for k, yc in enumerate(centres):
                y0, y1 = side * yc - scene.threshold_bar_width_m / 2, side * yc + scene.threshold_bar_width_m / 2
                out.append(_quad(name=f"threshold_bar_{k}", x0=x0, x1=x1, y0=y0, y1=y1, z=Z_PAINT_M, rgb=white))
    if scene.centreline_width_m > 0:
        x = scene.threshold_offset_m + scene.threshold_bar_length_m + 3.0
        hw = scene.centreline_width_m / 2.0
        while x + scene.centreline_dash_m < runway.length_m - 2.0:
            out.append(_quad(name="centreline", x0=x, x1=x + scene.centreline_dash_m, y0=-hw, y1=hw, z=Z_PAINT_M,
                             rgb=white))
            x += scene.centreline_dash_m + scene.centreline_gap_m
    if scene.edge_line_width_m > 0:
        ew = scene.edge_line_width_m
        for y0, y1 in ((-half_w, -half_w + ew), (half_w - ew, half_w)):
            out.append(_quad(name="edge_line", x0=0.0, x1=runway.length_m, y0=y0, y1=y1, z=Z_PAINT_M, rgb=white))
    return out


def segment_fraction(chord_offset_over_r: float) -> float:
    """Area fraction of a disc beyond a chord at signed distance d = ``chord_offset_over_r`` * r from the centre."""
    d = min(1.0, max(-1.0, chord_offset_over_r))
    return (math.acos(d) - d * math.sqrt(1.0 - d * d)) / math.pi


def chord_offset_for_fraction(fraction: float) -> float:
    """Inverse of :func:`segment_fraction` (bisection; the fraction falls monotonically with d)."""
    lo, hi = -1.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if segment_fraction(mid) > fraction:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def occluder_side_vector(*, side: str, marker_y_m: float) -> np.ndarray:
    outward = 1.0 if marker_y_m >= 0 else -1.0
    return {"far": np.array([1.0, 0.0]), "near": np.array([-1.0, 0.0]),
            "outer": np.array([0.0, outward]), "inner": np.array([0.0, -outward])}[side]


def make_occluder(*, marker, fraction: float, side: str, height_m: float) -> Occluder:
    """A box whose footprint covers exactly ``fraction`` of the marker's area (the segment beyond a chord).

    The box's inner face is the chord; the box reaches 0.3 m beyond the rim on
    every other side.  Seen from straight above, the hidden fraction is exactly
    ``fraction``.  Seen from any camera on the other side of the chord's
    vertical plane (for side = "far": any camera before the box, i.e. every
    camera on the approach), no line of sight to the uncovered part of the disc
    enters the box, so the hidden share of the marker's ground area is exactly
    ``fraction`` too; its share of the marker's image area differs only by the
    perspective foreshortening across the disc.  From other viewpoints (e.g.
    side = "near" seen from the approach) the box's faces hide more.
    """
    r = marker.diameter_m / 2.0
    s = occluder_side_vector(side=side, marker_y_m=marker.p_runway_m[1])
    t = np.array([-s[1], s[0]])
    c = np.asarray(marker.p_runway_m[:2])
    d = chord_offset_for_fraction(fraction) * r
    margin = 0.3
    near_pt, far_pt = c + d * s, c + (r + margin) * s
    half = (r + margin) * t
    foot = np.array([near_pt - half, far_pt - half, far_pt + half, near_pt + half])
    corners = np.vstack([np.column_stack([foot, np.full(4, Z_MARKER_M)]),
                         np.column_stack([foot, np.full(4, Z_MARKER_M - height_m)])])
    return Occluder(marker_index=marker.index, corners_runway_m=corners, chord_offset_m=d, side_runway=s,
                    hidden_fraction_from_above=segment_fraction(d / r))


def box_primitive(*, occ: Occluder, rgb, sun_dir_runway: np.ndarray, ambient_fraction: float) -> Primitive:
    """The box's top and four side faces, each flat-shaded with the baked sun and sky light."""
    c = occ.corners_runway_m
    centre = c.mean(axis=0)
    faces = [(4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
    albedo_lin = srgb_to_linear(np.asarray(rgb))
    prims = []
    for f in faces:
        quad = c[list(f)]
        n = np.cross(quad[1] - quad[0], quad[2] - quad[0])
        n /= np.linalg.norm(n)
        if np.dot(n, quad.mean(axis=0) - centre) < 0:
            n = -n
        gain = lambert_gain(normal_runway=n, sun_dir_runway=sun_dir_runway, ambient_fraction=ambient_fraction)
        col = linear_to_srgb(albedo_lin * gain)
        prims.append(Primitive(name="face", positions_runway_m=quad, indices=np.array([[0, 1, 2], [0, 2, 3]]),
                               colors_srgb=np.tile(col, (4, 1))))
    return _merge(f"occluder_{occ.marker_index}", prims)


def sky_primitives(*, scene: SceneParams, radius_m: float, sun_dir_runway: np.ndarray) -> list[Primitive]:
    """Sky dome (zenith-to-horizon gradient) and the sun disc.

    Below the horizon, beyond the modelled terrain, the renderer's clear colour
    (``haze_rgb``) shows; an extra bowl of geometry there cost 3 ms a frame.

    Centred on the origin; the renderer moves it with the camera (like a
    skybox), so the sky-ground boundary is the true horizon wherever the
    camera is.
    """
    zen, hor = (np.asarray(v, float) for v in (scene.sky_zenith_rgb, scene.sky_horizon_rgb))
    az = np.arange(SKY_SEGMENTS) * 2.0 * math.pi / SKY_SEGMENTS

    def band(elevations_deg, colors):
        rows = []
        for el_deg in elevations_deg:
            el = math.radians(el_deg)
            rows.append(np.column_stack([radius_m * math.cos(el) * np.cos(az), radius_m * math.cos(el) * np.sin(az),
                                         np.full(SKY_SEGMENTS, -radius_m * math.sin(el))]))
        pos = np.vstack(rows)
        col = np.vstack([np.tile(c, (SKY_SEGMENTS, 1)) for c in colors])
        idx = []
        for i in range(len(elevations_deg) - 1):
            for j in range(SKY_SEGMENTS):
                a, b = i * SKY_SEGMENTS + j, i * SKY_SEGMENTS + (j + 1) % SKY_SEGMENTS
                idx += [[a, b, b + SKY_SEGMENTS], [a, b + SKY_SEGMENTS, a + SKY_SEGMENTS]]
        return pos, np.array(idx), col

    els = [0.0, 2.0, 6.0, 12.0, 22.0, 35.0, 50.0, 70.0, 89.0]
    cols = [hor + (zen - hor) * math.sqrt(e / 89.0) for e in els]
    p, i, c = band(els, cols)
    dome = Primitive(name="sky", positions_runway_m=p, indices=i, colors_srgb=c)
    sun_centre = sun_dir_runway * radius_m * SUN_DISTANCE_FRACTION
    e1 = np.cross(sun_dir_runway, [0.0, 0.0, 1.0])
    if np.linalg.norm(e1) < 1e-6:
        e1 = np.array([1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(sun_dir_runway, e1)
    r_sun = radius_m * SUN_DISTANCE_FRACTION * math.tan(math.radians(scene.sun_disc_radius_deg))
    a = np.arange(32) * 2.0 * math.pi / 32
    ring = sun_centre + r_sun * (np.outer(np.cos(a), e1) + np.outer(np.sin(a), e2))
    pos = np.vstack([sun_centre, ring])
    idx = np.column_stack([np.zeros(32, int), 1 + np.arange(32), 1 + (np.arange(32) + 1) % 32])
    sun = Primitive(name="sun", positions_runway_m=pos, indices=idx, colors_srgb=np.tile([1.0, 0.98, 0.92], (33, 1)))
    return [dome, sun]


def build_scene_geometry(*, runway, imaging: ImagingParams, camera: CameraParams,
                         rng: np.random.Generator, faults=None) -> SceneGeometry:
    """All static geometry of a scenario's runway scene, its textures and the occluders.

    ``faults`` (a :class:`sim.fault_params.FaultParams`) adds the scene faults: false colour objects,
    markers missing or moved in the drawing (``layout`` stays the surveyed one); see
    ``sim/camera/fault_objects.py``.
    """
    from sim.camera.fault_objects import drawn_marker_xy_m, fault_object_arrays
    scene = imaging.scene
    layout = MarkerLayout.from_runway(runway)
    sun = sun_direction_runway(elevation_deg=imaging.sun_elevation_deg, azimuth_deg=imaging.sun_azimuth_deg,
                               runway_heading_deg=runway.heading_deg)
    asphalt_px = 512
    textures = {"asphalt": asphalt_texture(rng, scene=scene, size_px=asphalt_px),
                "grass": grass_texture(rng, scene=scene, size_px=GRASS_TILE_PX)}
    cx = runway.length_m / 2.0
    t = scene.terrain_half_size_m
    static = [
        _quad(name="terrain", x0=cx - t, x1=cx + t, y0=-t, y1=t, z=Z_TERRAIN_M, texture="grass",
              tile_m=GRASS_TILE_PX * GRASS_M_PER_PX),
        _quad(name="pavement", x0=0.0, x1=runway.length_m, y0=-runway.width_m / 2, y1=runway.width_m / 2,
              z=Z_PAVEMENT_M, texture="asphalt", tile_m=asphalt_px * scene.texture_m_per_px),
    ]
    static.append(_merge("markings", runway_markings(runway=runway, scene=scene)))
    drawn = [(m, drawn_marker_xy_m(marker=m, faults=faults)) for m in layout.markers]  # faults: missing, moved
    discs = [disc(name=f"marker_{m.index}", center_runway_m=xy, radius_m=m.diameter_m / 2.0, z=Z_MARKER_M,
                  rgb=scene.marker_rgb(m.color)) for m, xy in drawn if xy is not None]
    if discs:
        static.append(_merge("markers", discs))
    occluders = []
    if imaging.occlusion > 0.0:
        for i in imaging.occluded_markers:
            if i >= len(layout.markers):
                raise ParamError(f"imaging.occluded_markers: marker {i} does not exist; the runway has "
                                 f"{len(layout.markers)} markers (indices 0 to {len(layout.markers) - 1})")
            occ = make_occluder(marker=layout.markers[i], fraction=imaging.occlusion, side=imaging.occluder_side,
                                height_m=imaging.occluder_height_m)
            occluders.append(occ)
            static.append(box_primitive(occ=occ, rgb=imaging.occluder_rgb, sun_dir_runway=sun,
                                        ambient_fraction=scene.ambient_fraction))
    if faults is not None:  # faults: false colour objects
        for name, pos, idx, col in fault_object_arrays(faults=faults, ground_z_m=Z_TERRAIN_M, sun_dir_runway=sun,
                                                       ambient_fraction=scene.ambient_fraction):
            static.append(Primitive(name=name, positions_runway_m=pos, indices=idx, colors_srgb=col))
    sky = sky_primitives(scene=scene, radius_m=camera.far_m * SKY_RADIUS_FRACTION, sun_dir_runway=sun)
    return SceneGeometry(static=tuple(static), sky=tuple(sky), textures=textures, occluders=tuple(occluders),
                         sun_dir_runway=sun, layout=layout)
