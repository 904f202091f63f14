"""An independent photograph synthesiser for scoring the marker detector.

This is deliberately NOT the project's pyrender renderer: it ray-casts a
pinhole camera onto a textured ground plane in numpy, with its own camera
maths, so that the detector is scored on images it was not developed against
by the same code that renders the closed loop.

Two scene families:

* ``paper``: the seed paper's experiment, four painted circular markers
  (yellow, blue, green, red; 0.3-0.6 m) on a gray concrete floor about 6 m
  from the camera, with stains, white tape lines and shadows.
* ``approach``: a 20 m wide asphalt runway with 5 m markers at the project's
  layout (pairs at x = 10 m and 50 m, y = +-7 m), seen from 20 to 300 m on a
  3-6 degree glide path, so the markers are ellipses flattened by
  sin(elevation) and can be only 2-5 px tall.

Every image gets a camera model (shot and read noise, gamma, 8-bit
quantisation, JPEG or lens blur) and one of the paper's imaging conditions
(Table I), optionally with occluding objects over markers.  Ground truth:
every marker's colour, projected centre, its full (unoccluded) pixel mask
and the visible fraction of its area.

Frames: world = floor, x forward, y right, z down (like the runway frame);
camera = OpenCV (x right, y down, z forward).  All randomness comes from the
``numpy.random.Generator`` passed in.
"""
from __future__ import annotations

import colorsys
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

COLORS = ("yellow", "blue", "green", "red")
MIN_REQUIRED_PX = 4.0   # a marker with fewer pixels (in all, or visible) is not required of a detector

# The imaging conditions of the paper's Table I, and its image counts
# (without occlusion, with occlusion).  Total 300 images.
CONDITIONS = ("normal", "dim", "glare", "high_exposure", "low_exposure", "dark_gradient", "light_gradient",
              "lens_flare", "motion_blur", "noise")
PAPER_IMAGE_COUNTS = {
    "normal": (3, 13), "dim": (3, 2), "glare": (4, 5), "high_exposure": (20, 40), "low_exposure": (20, 40),
    "dark_gradient": (10, 20), "light_gradient": (10, 20), "lens_flare": (10, 20), "motion_blur": (10, 20),
    "noise": (10, 20),
}
# Paper's Table I: detected markers per colour over the 300 images (accuracy in percent).
PAPER_ACCURACY_PCT = {"yellow": 74.333, "blue": 87.0, "green": 72.0, "red": 75.0}
PAPER_DETECTED_BY_CONDITION = {  # (condition, occluded) -> detected (yellow, blue, green, red)
    ("normal", False): (3, 3, 3, 3), ("normal", True): (12, 10, 12, 13),
    ("dim", False): (3, 3, 3, 3), ("dim", True): (0, 2, 2, 2),
    ("glare", False): (4, 4, 4, 4), ("glare", True): (2, 4, 4, 5),
    ("high_exposure", False): (10, 20, 2, 9), ("high_exposure", True): (16, 35, 5, 17),
    ("low_exposure", False): (20, 20, 20, 20), ("low_exposure", True): (29, 32, 36, 39),
    ("dark_gradient", False): (10, 10, 10, 10), ("dark_gradient", True): (15, 16, 19, 17),
    ("light_gradient", False): (10, 10, 10, 10), ("light_gradient", True): (18, 17, 16, 18),
    ("lens_flare", False): (9, 9, 10, 6), ("lens_flare", True): (16, 15, 17, 7),
    ("motion_blur", False): (10, 10, 10, 10), ("motion_blur", True): (19, 16, 18, 20),
    ("noise", False): (0, 10, 2, 6), ("noise", True): (17, 15, 13, 6),
}

# Paint colours, sampled per image: (hue range deg, saturation range, value range) in sRGB HSV.
PAINT_HSV = {
    "yellow": ((42.0, 60.0), (0.70, 0.95), (0.72, 0.95)),
    "blue": ((205.0, 232.0), (0.60, 0.92), (0.42, 0.80)),
    "green": ((108.0, 150.0), (0.55, 0.90), (0.40, 0.75)),
    "red": ((-8.0, 8.0), (0.70, 0.95), (0.55, 0.90)),
}


@dataclass(frozen=True)
class SynthCamera:
    width_px: int = 640
    height_px: int = 480
    fov_h_deg: float = 60.0

    @property
    def fx_px(self) -> float:
        return 0.5 * self.width_px / math.tan(math.radians(self.fov_h_deg) / 2.0)

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx_px, 0, self.width_px / 2.0], [0, self.fx_px, self.height_px / 2.0], [0, 0, 1.0]])


@dataclass(frozen=True)
class MarkerTruth:
    color: str
    p_world_m: tuple[float, float, float]
    u_px: float                     # projection of the marker centre
    v_px: float
    semi_major_px: float            # of the (unoccluded) image ellipse, from its pixel moments
    semi_minor_px: float
    visible_fraction: float         # visible area / full area (1 = not occluded)
    bbox: tuple[int, int, int, int]  # x0, y0, x1, y1 of the full mask (exclusive end)
    mask: np.ndarray = field(repr=False)  # bool crop of the full (unoccluded) marker, bbox-sized
    scored: bool = True             # False if cut by the image border, or under 4 px of it (in all or visible)


@dataclass(frozen=True)
class SynthPhoto:
    image_rgb: np.ndarray
    markers: tuple[MarkerTruth, ...]
    condition: str
    occluded: bool
    scene: str
    range_m: float                  # camera to the centroid of the markers
    K: np.ndarray
    R_cam_to_world: np.ndarray
    p_cam_world_m: np.ndarray


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def sample_paint_linear(color: str, rng: np.random.Generator) -> np.ndarray:
    (h0, h1), (s0, s1), (v0, v1) = PAINT_HSV[color]
    h = (rng.uniform(h0, h1) % 360.0) / 360.0
    rgb = colorsys.hsv_to_rgb(h, rng.uniform(s0, s1), rng.uniform(v0, v1))
    return srgb_to_linear(np.array(rgb))


def look_at(p_cam: np.ndarray, target: np.ndarray, roll_rad: float = 0.0) -> np.ndarray:
    """R_cam_to_world for a camera at p_cam looking at target (world z down)."""
    z = target - p_cam
    z = z / np.linalg.norm(z)
    up = np.array([0.0, 0.0, -1.0])
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.column_stack([x, y, z])
    c, s = math.cos(roll_rad), math.sin(roll_rad)
    Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return R @ Rz


def _noise_texture(rng: np.random.Generator, size: int, smooth_px: float) -> np.ndarray:
    tex = rng.standard_normal((size, size)).astype(np.float32)
    if smooth_px > 0:
        pad = int(3 * smooth_px) + 1  # periodic smoothing: blur a wrapped copy, keep the centre
        big = np.pad(tex, pad, mode="wrap")
        tex = cv2.GaussianBlur(big, (0, 0), smooth_px)[pad:-pad, pad:-pad]
    return tex / (tex.std() + 1e-6)


def _sample_tex(tex: np.ndarray, gx: np.ndarray, gy: np.ndarray, texel_m: float) -> np.ndarray:
    n = tex.shape[0]
    mx = np.mod(gx / texel_m, n).astype(np.float32)
    my = np.mod(gy / texel_m, n).astype(np.float32)
    return cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)


def _coverage(sdist_m: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Anti-aliased coverage of the region sdist < 0, from the signed distance and its image gradient.

    ``valid``: pixels whose ground point is trustworthy (not at or beyond the horizon).
    """
    gy, gx = np.gradient(sdist_m)
    m_per_px = np.sqrt(gx * gx + gy * gy) + 1e-9
    cov = np.clip(0.5 - sdist_m / m_per_px, 0.0, 1.0).astype(np.float32)
    if valid is not None:
        cov[~valid] = 0.0
    return cov


class _Ground:
    """Per-pixel ray/ground intersection for one camera pose."""

    def __init__(self, cam: SynthCamera, R: np.ndarray, p: np.ndarray):
        u = np.arange(cam.width_px, dtype=np.float64) + 0.5
        v = np.arange(cam.height_px, dtype=np.float64) + 0.5
        uu, vv = np.meshgrid(u, v)
        dc = np.stack([(uu - cam.width_px / 2) / cam.fx_px, (vv - cam.height_px / 2) / cam.fx_px,
                       np.ones_like(uu)], axis=-1)
        dw = dc @ R.T
        self.hit = dw[..., 2] > 1e-6
        t = np.where(self.hit, -p[2] / np.where(self.hit, dw[..., 2], 1.0), 1e9)
        self.x = p[0] + t * dw[..., 0]
        self.y = p[1] + t * dw[..., 1]
        far = 1e7
        self.x = np.where(self.hit, self.x, far)
        self.y = np.where(self.hit, self.y, far)
        self.dist = t
        # ground points well below the horizon (the gradient of a ground function is meaningful there)
        self.valid = cv2.erode(self.hit.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool) & (t < 5e4)

    def disc_sdist(self, cx: float, cy: float, r: float) -> np.ndarray:
        return np.hypot(self.x - cx, self.y - cy) - r


def _blend(img: np.ndarray, alpha: np.ndarray, color) -> None:
    a = alpha[..., None]
    img *= 1.0 - a
    img += a * np.asarray(color, dtype=np.float32)


def _soft_poly_mask(shape, pts: np.ndarray, blur_px: float) -> np.ndarray:
    m = np.zeros(shape, np.float32)
    cv2.fillPoly(m, [np.round(pts * 8).astype(np.int32)], 1.0, lineType=cv2.LINE_AA, shift=3)
    if blur_px > 0:
        m = cv2.GaussianBlur(m, (0, 0), blur_px)
    return m


def _gray_tint(rng, level, sat=0.04):
    tint = 1.0 + rng.uniform(-sat, sat, 3)
    return (level * tint).astype(np.float32)


def _scene_paper(rng: np.random.Generator, cam: SynthCamera):
    """Markers on a gray floor about 6 m away."""
    diam = rng.uniform(0.30, 0.60)
    spacing_x = rng.uniform(2.2, 3.5) * diam
    spacing_y = rng.uniform(2.2, 3.5) * diam
    colors = list(COLORS)
    rng.shuffle(colors)
    centres = []
    for i in range(4):
        cx = (i // 2 - 0.5) * spacing_x + rng.normal(0, 0.05 * diam)
        cy = (i % 2 - 0.5) * spacing_y + rng.normal(0, 0.05 * diam)
        centres.append((cx, cy))
    rng_m = rng.uniform(5.0, 7.0)
    elev = math.radians(rng.uniform(25.0, 75.0))
    az = rng.uniform(-math.pi, math.pi)
    p = np.array([-rng_m * math.cos(elev) * math.cos(az), -rng_m * math.cos(elev) * math.sin(az),
                  -rng_m * math.sin(elev)])
    target = np.array([rng.normal(0, 0.3), rng.normal(0, 0.3), 0.0])
    R = look_at(p, target, roll_rad=rng.normal(0, 0.15))
    return dict(diam=diam, centres=centres, colors=colors, p=p, R=R, scene="paper",
                floor_texels=(0.004, 0.08, 0.6), extent_m=4.0)


def _scene_approach(rng: np.random.Generator, cam: SynthCamera, range_m: float):
    """Runway markers (5 m, project layout) seen from range_m on a 3-6 deg glide path."""
    diam = 5.0
    colors = ["yellow", "blue", "green", "red"]
    centres = [(10.0, -7.0), (10.0, 7.0), (50.0, -7.0), (50.0, 7.0)]
    mid = np.array([30.0, 0.0])
    glide = math.radians(rng.uniform(3.0, 6.0))
    lat = rng.normal(0, 0.04 * range_m)
    p = np.array([mid[0] - range_m * math.cos(glide), lat, -range_m * math.sin(glide)])
    target = np.array([mid[0] + rng.normal(0, 0.03 * range_m), rng.normal(0, 0.02 * range_m), 0.0])
    R = look_at(p, target, roll_rad=rng.normal(0, 0.08))
    return dict(diam=diam, centres=centres, colors=colors, p=p, R=R, scene="approach",
                floor_texels=(0.05, 0.8, 6.0), extent_m=60.0)


def _albedo(rng, cam, g: _Ground, sc) -> tuple[np.ndarray, list[np.ndarray]]:
    H, W = cam.height_px, cam.width_px
    t_fine, t_mid, t_coarse = sc["floor_texels"]
    tex_a = _noise_texture(rng, 256, 0.7)
    tex_b = _noise_texture(rng, 128, 2.0)
    tex_c = _noise_texture(rng, 64, 3.0)
    n = (0.06 * _sample_tex(tex_a, g.x, g.y, t_fine) + 0.05 * _sample_tex(tex_b, g.x, g.y, t_mid)
         + 0.07 * _sample_tex(tex_c, g.x, g.y, t_coarse))
    if sc["scene"] == "paper":
        base = _gray_tint(rng, rng.uniform(0.14, 0.32))
    else:
        base = _gray_tint(rng, rng.uniform(0.07, 0.16))
    img = (base[None, None, :] * (1.0 + n[..., None])).astype(np.float32)
    if sc["scene"] == "approach":
        # dry grass / soil outside the paved width, low saturation
        grass = np.array(colorsys.hsv_to_rgb(rng.uniform(0.12, 0.24), rng.uniform(0.2, 0.38),
                                             rng.uniform(0.35, 0.55)))
        grass = srgb_to_linear(grass).astype(np.float32)
        off = _coverage(-(np.abs(g.y) - 10.0), g.valid)  # 1 outside the runway
        gtex = 1.0 + 0.15 * _sample_tex(tex_b, g.x, g.y, 1.5)[..., None]
        img = img * (1 - off[..., None]) + off[..., None] * grass * gtex
        # white centreline dashes and threshold bars
        white = _gray_tint(rng, rng.uniform(0.55, 0.8), 0.02)
        dash = np.mod(g.x - 70.0, 30.0) - 15.0  # 15 m dashes
        sd = np.maximum(np.abs(g.y) - 0.45, np.maximum(dash, -g.x + 65.0))
        _blend(img, _coverage(sd, g.valid), white)
        for k in range(8):
            yk = -8.5 + k * (17.0 / 7.0)
            sd = np.maximum(np.abs(g.y - yk) - 0.6, np.abs(g.x + 3.0) - 3.0)
            _blend(img, _coverage(sd, g.valid), white)
    else:
        # white tape lines
        for _ in range(rng.integers(0, 3)):
            ang = rng.uniform(0, math.pi)
            off = rng.uniform(-2.5, 2.5)
            w = rng.uniform(0.03, 0.1)
            sd = np.abs(math.cos(ang) * g.x + math.sin(ang) * g.y - off) - w
            _blend(img, _coverage(sd, g.valid), _gray_tint(rng, rng.uniform(0.6, 0.85), 0.02))
    # stains: dark gray, some marker-sized and round, some irregular
    ext = sc["extent_m"]
    for _ in range(rng.integers(1, 5)):
        cx, cy = rng.uniform(-ext / 2, ext / 2) + (30.0 if sc["scene"] == "approach" else 0.0), rng.uniform(-ext / 4, ext / 4)
        r = sc["diam"] * rng.uniform(0.3, 1.5)
        wob = _sample_tex(tex_c, g.x, g.y, r / 6.0) * rng.uniform(0.0, 0.25) * r
        sd = g.disc_sdist(cx, cy, r) + wob
        a = _coverage(sd, g.valid) * rng.uniform(0.3, 0.7)
        tint = _gray_tint(rng, float(np.mean(base)) * rng.uniform(0.3, 0.7), 0.12)
        _blend(img, a, tint)
    # markers
    full = []
    for (cx, cy), color in zip(sc["centres"], sc["colors"]):
        paint = sample_paint_linear(color, rng).astype(np.float32)
        cov = _coverage(g.disc_sdist(cx, cy, sc["diam"] / 2.0), g.valid)
        wear = 1.0 + 0.05 * _sample_tex(tex_a, g.x, g.y, t_fine * 2)[..., None]
        a = cov[..., None]
        img = img * (1 - a) + a * paint[None, None, :] * wear
        full.append(cov)
    return np.maximum(img, 0.0), full


def _illumination(rng, cam, g: _Ground, sc) -> np.ndarray:
    H, W = cam.height_px, cam.width_px
    sun = (1.0 + rng.uniform(-0.06, 0.06, 3)).astype(np.float32)
    E = np.ones((H, W, 3), np.float32) * sun
    # cast shadows: polygons in the floor plane, filled by bluish sky light
    for _ in range(rng.integers(0, 3)):
        ang = rng.uniform(0, math.pi)
        off = rng.uniform(-0.5, 0.5) * sc["extent_m"] + (30.0 if sc["scene"] == "approach" else 0.0) * math.cos(ang)
        w = rng.uniform(0.1, 0.4) * sc["extent_m"]
        sd = np.abs(math.cos(ang) * g.x + math.sin(ang) * g.y - off) - w
        s = _coverage(sd, g.valid)
        s = cv2.GaussianBlur(s, (0, 0), 1.5)
        shade = np.array([0.35, 0.4, 0.5], np.float32) * rng.uniform(0.7, 1.1)
        E = E * (1 - s[..., None]) + s[..., None] * shade
    return E


def _occlude(rng, cam, full_covs, target_idx: list[int], fractions: list[float]):
    """Image-space occluders covering the given fraction of each target marker. Returns (alpha, colour image)."""
    H, W = cam.height_px, cam.width_px
    occ = np.zeros((H, W), np.float32)
    for idx, frac in zip(target_idx, fractions):
        cov = full_covs[idx]
        ys, xs = np.nonzero(cov > 0.01)
        if len(xs) == 0:
            continue
        wts = cov[ys, xs]
        cx, cy = np.average(xs, weights=wts) + 0.5, np.average(ys, weights=wts) + 0.5
        ext = max(xs.max() - xs.min(), ys.max() - ys.min()) + 2
        ang = rng.uniform(0, 2 * math.pi)
        n = np.array([math.cos(ang), math.sin(ang)])
        proj = (xs + 0.5 - cx) * n[0] + (ys + 0.5 - cy) * n[1]
        # cut position k such that the covered weight (proj > k) is frac
        order = np.argsort(proj)[::-1]
        cum = np.cumsum(wts[order]) / wts.sum()
        j = int(np.searchsorted(cum, frac))
        k = proj[order[min(j, len(order) - 1)]] if frac > 0 else proj.max() + 1
        t = np.array([-n[1], n[0]])
        c0 = np.array([cx, cy]) + n * k
        L, Wd = 0.6 * ext + 3, 0.7 * ext + 3
        pts = np.array([c0 - t * Wd, c0 + t * Wd, c0 + t * Wd + n * 2 * L, c0 - t * Wd + n * 2 * L])
        occ = np.maximum(occ, _soft_poly_mask((H, W), pts, 0.0))
    return occ


def _flare(rng, cam, E: np.ndarray) -> np.ndarray:
    H, W = cam.height_px, cam.width_px
    centre = np.array([W / 2, H / 2])
    src = np.array([rng.uniform(-0.2, 1.2) * W, rng.uniform(-0.3, 0.4) * H])
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
    # bloom around the source
    r2 = (xx - src[0]) ** 2 + (yy - src[1]) ** 2
    bloom = rng.uniform(1.0, 3.0) * np.exp(-r2 / (2 * (0.08 * W) ** 2)) + 0.25 * np.exp(-r2 / (2 * (0.3 * W) ** 2))
    E = E + bloom[..., None] * np.array([1.0, 0.95, 0.85], np.float32)
    # ghosts on the line through the source and the image centre
    ghost_cols = [(1.0, 0.15, 0.08), (1.0, 0.35, 0.1), (0.3, 1.0, 0.3), (0.5, 0.3, 1.0), (1.0, 0.2, 0.5), (0.9, 0.1, 0.05)]
    n_ghost = rng.integers(4, 8)
    for i in range(n_ghost):
        tpos = rng.uniform(-1.2, 0.9)
        c = centre + tpos * (src - centre)
        rad = rng.uniform(8, 60)
        col = np.array(ghost_cols[0] if i < 2 else ghost_cols[rng.integers(0, len(ghost_cols))], np.float32)
        amp = rng.uniform(0.05, 0.35)
        d = np.sqrt((xx - c[0]) ** 2 + (yy - c[1]) ** 2)
        if rng.random() < 0.3:  # ring ghost
            prof = np.exp(-((d - rad) ** 2) / (2 * (0.15 * rad) ** 2))
        else:  # soft disc ghost
            prof = 1.0 / (1.0 + np.exp(np.minimum((d - rad) / (0.12 * rad), 50.0)))
        E = E + (amp * prof)[..., None] * col
    return E


def _motion_blur(rng, E):
    L = int(rng.integers(7, 26))
    ang = rng.uniform(0, 180)
    k = np.zeros((L, L), np.float32)
    k[L // 2, :] = 1.0
    M = cv2.getRotationMatrix2D((L / 2 - 0.5, L / 2 - 0.5), ang, 1.0)
    k = cv2.warpAffine(k, M, (L, L))
    k /= k.sum()
    return cv2.filter2D(E, -1, k, borderType=cv2.BORDER_REFLECT)


def _apply_condition(rng, cam, E: np.ndarray, condition: str) -> tuple[np.ndarray, float]:
    """Apply an imaging condition in linear light. Returns (E, extra gain for the sensor noise)."""
    H, W = cam.height_px, cam.width_px
    gain_noise = 1.0
    if condition == "dim":
        tint = np.array([1.15, 1.0, 0.75], np.float32)
        level = rng.uniform(0.08, 0.18)
        gain = rng.uniform(0.25, 0.6) / level  # camera gain partly recovers the brightness
        E = E * tint * level * gain
        gain_noise = gain
    elif condition == "glare":
        yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
        c = np.array([rng.uniform(0.15, 0.85) * W, rng.uniform(0.15, 0.85) * H])
        s = rng.uniform(0.12, 0.35) * W
        blob = np.exp(-((xx - c[0]) ** 2 + (yy - c[1]) ** 2) / (2 * s * s))
        E = E * (1 + 0.5 * blob[..., None]) + rng.uniform(0.4, 1.5) * blob[..., None] * np.array([1.0, 0.97, 0.9], np.float32)
        # a specular streak (sun reflected on a glossy floor)
        ang = rng.uniform(0, math.pi)
        d = np.abs(math.cos(ang) * (xx - c[0]) + math.sin(ang) * (yy - c[1]))
        E = E + rng.uniform(0.3, 1.0) * np.exp(-(d ** 2) / (2 * (0.03 * W) ** 2))[..., None] * blob[..., None]
    elif condition == "high_exposure":
        E = E * rng.uniform(2.5, 4.5)
    elif condition == "low_exposure":
        E = E * rng.uniform(0.12, 0.3)
    elif condition in ("dark_gradient", "light_gradient"):
        yy, xx = np.mgrid[0:H, 0:W].astype(np.float32)
        ang = rng.uniform(0, 2 * math.pi)
        ramp = (math.cos(ang) * (xx - W / 2) + math.sin(ang) * (yy - H / 2))
        ramp = (ramp - ramp.min()) / (ramp.max() - ramp.min())
        if condition == "dark_gradient":
            E = E * (1.0 - rng.uniform(0.7, 0.92) * ramp)[..., None]
        else:
            E = E * (1.0 + rng.uniform(1.0, 2.5) * ramp)[..., None] + rng.uniform(0.1, 0.4) * ramp[..., None]
    elif condition == "lens_flare":
        E = _flare(rng, cam, E)
    elif condition == "motion_blur":
        E = _motion_blur(rng, E)
    return E, gain_noise


def _sensor(rng, E: np.ndarray, gain_noise: float) -> np.ndarray:
    full_well = rng.uniform(1500, 6000)
    Ec = np.clip(E, 0, 4.0)
    shot = np.sqrt(Ec / full_well * gain_noise) * rng.standard_normal(E.shape).astype(np.float32)
    read = (rng.uniform(0.001, 0.004) * gain_noise) * rng.standard_normal(E.shape).astype(np.float32)
    out = np.clip(Ec + shot + read, 0, 1)
    return (linear_to_srgb(out) * 255.0 + 0.5).astype(np.uint8)


def _finish(rng, img8: np.ndarray, condition: str) -> np.ndarray:
    if condition == "noise":
        amp = rng.uniform(25, 60)
        noisy = img8.astype(np.float32) + rng.uniform(-amp, amp, img8.shape).astype(np.float32)
        img8 = np.clip(noisy + 0.5, 0, 255).astype(np.uint8)
    if rng.random() < 0.7:
        q = int(rng.integers(60, 95))
        ok, buf = cv2.imencode(".jpg", cv2.cvtColor(img8, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, q])
        img8 = cv2.cvtColor(cv2.imdecode(buf, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    else:
        img8 = cv2.GaussianBlur(img8, (0, 0), rng.uniform(0.4, 0.8))
    return img8


def _ellipse_axes(cov: np.ndarray) -> tuple[float, float]:
    ys, xs = np.nonzero(cov > 0.0)
    w = cov[ys, xs]
    if w.sum() < 1e-6:
        return 0.0, 0.0
    mx, my = np.average(xs, weights=w), np.average(ys, weights=w)
    C = np.cov(np.vstack([xs - mx, ys - my]), aweights=w) + np.eye(2) / 12.0
    ev = np.linalg.eigvalsh(C)
    return 2 * math.sqrt(max(ev[1], 0)), 2 * math.sqrt(max(ev[0], 0))


def synth_photo(rng: np.random.Generator, *, condition: str = "normal", occluded: bool = False,
                scene: str = "paper", range_m: float | None = None, camera: SynthCamera = SynthCamera(),
                occlusion_fraction: float | None = None, with_markers: bool = True) -> SynthPhoto:
    """One synthetic photograph with ground truth.

    ``occluded``: one to four markers are partly covered by objects, each by a
    fraction drawn uniformly from 0.05-0.9 (or ``occlusion_fraction``).
    ``scene="approach"`` needs ``range_m`` (20-300 m) or draws it.
    ``with_markers=False``: the same scene without the markers (distractors only:
    stains, lines, shadows, glare, flare ghosts); ground truth is empty.
    """
    if condition not in CONDITIONS:
        raise ValueError(f"condition {condition!r} unknown; choose one of {', '.join(CONDITIONS)}")
    cam = camera
    if scene == "paper":
        sc = _scene_paper(rng, cam)
    elif scene == "approach":
        sc = _scene_approach(rng, cam, rng.uniform(20, 300) if range_m is None else range_m)
    else:
        raise ValueError(f"scene {scene!r} unknown; use 'paper' or 'approach'")
    if not with_markers:
        sc["centres"], sc["colors"] = [], []
        occluded = False
    g = _Ground(cam, sc["R"], sc["p"])
    albedo, full = _albedo(rng, cam, g, sc)
    E = albedo * _illumination(rng, cam, g, sc)
    if sc["scene"] == "approach":  # sky above the horizon
        sky = srgb_to_linear(np.array(colorsys.hsv_to_rgb(rng.uniform(0.55, 0.62), rng.uniform(0.1, 0.45),
                                                          rng.uniform(0.7, 0.95)))).astype(np.float32)
        skym = (~g.hit).astype(np.float32)[..., None]
        E = E * (1 - skym) + skym * sky
    occ = np.zeros(E.shape[:2], np.float32)
    if occluded:
        k = int(rng.integers(1, 5))
        idx = list(rng.choice(4, size=k, replace=False))
        fr = [occlusion_fraction if occlusion_fraction is not None else rng.uniform(0.05, 0.9) for _ in idx]
        occ = _occlude(rng, cam, full, idx, fr)
        hsv = (rng.uniform(0, 1), rng.uniform(0.0, 0.3), rng.uniform(0.1, 0.6))
        ocol = srgb_to_linear(np.array(colorsys.hsv_to_rgb(*hsv))).astype(np.float32)
        otex = 1.0 + 0.1 * _noise_texture(rng, 64, 2.0)
        otex = cv2.resize(otex, (cam.width_px, cam.height_px))[..., None]
        E = E * (1 - occ[..., None]) + occ[..., None] * ocol * otex
    # auto exposure: put the median ground luminance at a mid-gray
    lum = E[g.hit].mean(axis=-1) if g.hit.any() else E.mean(axis=-1).ravel()
    E = E * (0.18 / max(float(np.median(lum)), 1e-4)) * rng.uniform(0.85, 1.2)
    E, gn = _apply_condition(rng, cam, E, condition)
    img8 = _finish(rng, _sensor(rng, E, gn), condition)

    truths = []
    H, W = cam.height_px, cam.width_px
    for (cx, cy), color, cov in zip(sc["centres"], sc["colors"], full):
        pc = (np.array([cx, cy, 0.0]) - sc["p"]) @ sc["R"]
        if pc[2] <= 0:
            continue
        u = cam.fx_px * pc[0] / pc[2] + W / 2
        v = cam.fx_px * pc[1] / pc[2] + H / 2
        m = cov > 0.5
        ys, xs = np.nonzero(m)
        if len(xs) == 0:
            continue
        x0, x1, y0, y1 = xs.min(), xs.max() + 1, ys.min(), ys.max() + 1
        total = float(cov.sum())
        vis = float((cov * (1 - occ)).sum()) / total
        a, b = _ellipse_axes(cov)
        cut = x0 == 0 or y0 == 0 or x1 == W or y1 == H
        # required only if at least MIN_REQUIRED_PX of it can be seen (two occluders can hide one completely)
        scored = (not cut) and total >= MIN_REQUIRED_PX and vis * total >= MIN_REQUIRED_PX
        truths.append(MarkerTruth(color=color, p_world_m=(cx, cy, 0.0), u_px=float(u), v_px=float(v),
                                  semi_major_px=a, semi_minor_px=b, visible_fraction=vis,
                                  bbox=(int(x0), int(y0), int(x1), int(y1)), mask=m[y0:y1, x0:x1].copy(),
                                  scored=scored))
    centroid = np.mean([[cx, cy, 0.0] for cx, cy in sc["centres"]], axis=0) if sc["centres"] else np.zeros(3)
    rng_m = float(np.linalg.norm(centroid - sc["p"]))
    return SynthPhoto(image_rgb=img8, markers=tuple(truths), condition=condition, occluded=occluded,
                      scene=sc["scene"], range_m=rng_m, K=cam.K, R_cam_to_world=sc["R"], p_cam_world_m=sc["p"])
