"""Imaging conditions of the seed paper, applied to rendered frames.

Each condition is a function of the image, the camera pose (and, for motion
blur, the aircraft's motion), deterministic given the run's
``numpy.random.Generator``.  They are applied in the order listed in
``imaging.conditions``.  Physical ones work on linear radiance (sRGB decoded
exactly with a look-up table, re-encoded through a 16-bit one); the
pipeline converts between the encoded 8-bit image and a float32 linear image
only when the domain changes, and clips at 1.0 (the sensor's full well) only
when it re-encodes, so stacked linear conditions combine as light does before
the sensor.  motion_blur of a frame still encoded (no linear value above 1)
works on 16-bit linear levels instead, decoded and encoded by table.  A run
of consecutive linear conditions (dim, exposures, gradients, glare,
lens_flare) is one affine map of the radiance, collected as the conditions
come and applied in three passes over the frame (:class:`_AffineRun`).
What does not need the image (the overlays, gain maps, motion-blur maps and
noise words of the camera pose) is done first, by :meth:`ImagingPipeline.prepare`,
which the renderer calls while the rasteriser draws; :meth:`ImagingPipeline.execute`
then makes the passes over the pixels.

========================  ===================================================================
condition                 what it does (parameters in ``[imaging]``)
========================  ===================================================================
normal                    nothing
high_exposure             radiance x 2**high_exposure_ev, then clip (sensor saturates)
low_exposure              radiance x 2**low_exposure_ev (negative EV)
dim                       radiance x dim_light_fraction, saturation reduced by dim_desaturation
glare                     the sun's specular reflection off the ground: a lobe of
                          glare_strength x white around the mirror direction of the sun
                          (angular 1/e radius glare_lobe_deg), on ground pixels only,
                          plus glare_veil everywhere; washes out white markings inside it
dark_gradient             radiance x 2**(dark_gradient_ev * r), r = 0..1 across the image
light_gradient            the same with light_gradient_ev; direction gradient_direction_deg
lens_flare                ghosts on the line through the sun's image and the image centre,
                          coloured by flare_palette (red by default), plus a halo at the sun;
                          fades out once the sun is flare_falloff_deg outside the view.
                          Ghost positions, sizes and colours are drawn once from the Generator
motion_blur               average of the image warped to the camera poses during an exposure of
                          motion_blur_exposure_s centred on the frame time, extrapolated from
                          the aircraft's true body rates and velocity; the warp treats the
                          scene as the ground plane z = 0 (and the sky as infinitely far),
                          exact for everything but the occluder boxes; per row 2**L
                          sub-exposures at most 1 px apart, summed by recursive doubling in
                          L + 1 resamplings along ground / sky homographies; rows that move
                          less than MIN_BLUR_PX stay sharp
noise                     uniform noise U(-a, a), a = noise_amplitude_dn in 8-bit levels, added
                          independently to every pixel and channel of the encoded image
                          (variance a**2/3, plus the 1/12 of rounding), then rounded and clipped;
                          drawn as 16-bit integers (the bit generator's raw words), the centres of
                          65536 equal bins of [-a, a)
occlusion                 real geometry (boxes) in the scene, see sim/camera/scene.py
========================  ===================================================================
"""
from __future__ import annotations

import colorsys
import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from sim.camera_params import ImagingParams
from vision.camera_model import PinholeCamera, srgb_decode_lut

SRGB_KNEE_LINEAR = 0.0031308
LINEAR_LEVELS = 65535        # linear radiance is quantised to 16 bits before the 8-bit sRGB encode
ENCODE_STRIP_VALUES = 1 << 16  # values per table look-up of the encode: their int64 indices (512 KiB) stay in L2
GLARE_TINT = np.array([1.0, 0.97, 0.90], dtype=np.float32)   # the sun's reflection is slightly warm
HALO_TINT = np.array([1.0, 0.95, 0.85], dtype=np.float32)
OVERLAY_GRID_PX = 4          # glare and flare radiance added on a grid of 4 px cells, interpolated (smooth)
GLARE_GRID_PX = 8            # glare lobe computed every 8 px and interpolated onto the overlay grid (it is smoother)
MOTION_GRID_PX = 8           # warp maps computed every 8 px (smooth except at the horizon, where both agree)
MOTION_GRID_PAD_CELLS = 1    # the warp grid reaches one cell past the image: its interpolation never clamps
HALO_REACH = 4.0             # flare halo computed out to 4 radii (exp(-16): 1e-7 of its peak)
NOISE_LEVELS = 1 << 16       # uniform noise drawn as this many equal bins across [-a, a)
LINEAR_CONDITIONS = frozenset({"dim", "high_exposure", "low_exposure", "dark_gradient", "light_gradient", "glare",
                               "lens_flare"})    # affine in the linear radiance: collected into one _AffineRun
MIN_BLUR_PX = 0.25           # below this much image motion the frame is left sharp

FLARE_PALETTES = {
    "red": ((1.0, 0.12, 0.08), (1.0, 0.30, 0.10), (0.95, 0.10, 0.30), (1.0, 0.45, 0.20), (0.35, 0.55, 1.0)),
    "white": ((1.0, 1.0, 1.0), (0.95, 0.95, 1.0)),
    "red_blue": ((1.0, 0.15, 0.10), (0.20, 0.35, 1.0)),
}


def _pixel_shift(dx: float, dy: float) -> np.ndarray:
    """The 3x3 homogeneous translation of pixel coordinates by (dx, dy)."""
    return np.array([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]])


def skew(w: np.ndarray) -> np.ndarray:
    """[w]x of a vector (3,) or a stack of them (..., 3): (..., 3, 3)."""
    w = np.asarray(w, dtype=np.float64)
    out = np.zeros(w.shape + (3,))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return out


def rotation_from_vector(w: np.ndarray) -> np.ndarray:
    """exp([w]x), Rodrigues' formula, of a rotation vector (3,) or a stack of them (..., 3): (..., 3, 3).

        R = I + sin(th) [k]x + (1 - cos(th)) [k]x^2,   th = |w|, k = w / th

    (below th = 1e-12 the first order, I + [w]x)."""
    w = np.asarray(w, dtype=np.float64)
    th = np.linalg.norm(w, axis=-1)[..., None, None]
    small = th < 1e-12
    k = skew(w / np.where(small, 1.0, th)[..., 0])
    return np.where(small, np.eye(3) + skew(w), np.eye(3) + np.sin(th) * k + (1.0 - np.cos(th)) * (k @ k))


def srgb_encode_codes(lin: np.ndarray) -> np.ndarray:
    """uint8 sRGB codes of float64 linear values in [0, 1], exact piecewise curve (IEC 61966-2-1:
    12.92 x below the knee, 1.055 x**(1/2.4) - 0.055 above it)."""
    enc = np.where(lin <= SRGB_KNEE_LINEAR, 12.92 * lin, 1.055 * lin ** (1.0 / 2.4) - 0.055)
    return np.clip(np.round(enc * 255.0), 0, 255).astype(np.uint8)


def gain_lut(gain: float) -> np.ndarray:
    """8-bit LUT: decode sRGB, multiply linear radiance by ``gain``, clip at full scale, re-encode."""
    return srgb_encode_codes(np.minimum(srgb_decode_lut().astype(np.float64) * gain, 1.0))


@functools.lru_cache(maxsize=1)
def srgb_encode_lut16() -> np.ndarray:
    """(65536,) uint8: the 8-bit sRGB code of each 16-bit linear level k / 65535."""
    return srgb_encode_codes(np.arange(LINEAR_LEVELS + 1, dtype=np.float64) / LINEAR_LEVELS)


def srgb_decode_lut16() -> np.ndarray:
    """(256,) uint16: the 16-bit linear level round(65535 x decode(c)) of each sRGB code, as :func:`encode_linear`
    quantises the float32 decode (so ``encode_levels`` of these gives the codes back)."""
    return np.round(srgb_decode_lut().astype(np.float64) * LINEAR_LEVELS).astype(np.uint16)


def encode_levels(levels: np.ndarray) -> np.ndarray:
    """uint16 linear levels k (radiance k / 65535) -> 8-bit sRGB codes, LUT16[k] (:func:`srgb_encode_lut16`).

    ``cv2.LUT`` on the 16-bit image where OpenCV has it (5.0 on: a fifth of numpy's time, 0.15 against
    0.7 ms at 640x480); before 5.0 numpy's ``take``, ENCODE_STRIP_VALUES at a time: numpy copies the indices
    to int64 first, and a strip's copy stays in the cache where the whole image's (8 bytes a value) would go
    out to memory and back.
    """
    lut = srgb_encode_lut16()
    out = np.empty(levels.shape, dtype=np.uint8)
    if cv2_lut_takes_16bit():
        return cv2.LUT(levels, lut, dst=out)
    flat, dst = levels.reshape(-1), out.reshape(-1)
    for i in range(0, flat.size, ENCODE_STRIP_VALUES):
        # mode='clip': every uint16 is in range, and numpy's bounds-checked 'raise' mode costs a third more
        np.take(lut, flat[i:i + ENCODE_STRIP_VALUES], mode="clip", out=dst[i:i + ENCODE_STRIP_VALUES])
    return out


@functools.lru_cache(maxsize=1)
def cv2_lut_takes_16bit() -> bool:
    """Whether this OpenCV's ``cv2.LUT`` looks up 16-bit images in a 65536-entry table (OpenCV 5.0 on)."""
    try:
        probe = cv2.LUT(np.array([[0, 65535]], dtype=np.uint16), np.arange(65536, dtype=np.uint16).astype(np.uint8))
    except cv2.error:
        return False
    return probe.dtype == np.uint8 and probe.tolist() == [[0, 255]]


def encode_linear(lin: np.ndarray, *, factor: float | np.ndarray = 1.0,
                  scratch: np.ndarray | None = None) -> np.ndarray:
    """float32 linear radiance (H, W, 3), times ``factor`` (a number or an array of lin's shape), -> 8-bit sRGB,
    clipping at 0 and 1.

    code = LUT16[round(clip(factor x lin, 0, 1) x 65535)]

    The radiance is quantised to 16 bits first, as a sensor's ADC would, then
    encoded through the exact curve by table look-up (a third of the time of
    evaluating the power law per pixel).  The 16-bit step moves a code only
    where the radiance lies within 1/131070 of a rounding boundary of the
    8-bit code: by one level, on a few pixels in a thousand near black.
    ``scratch``, a uint16 array of the image's shape, holds the 16-bit levels
    if given (a caller encoding every frame keeps one).
    """
    flat = np.ascontiguousarray(lin).reshape(lin.shape[0], -1)
    dst = None if scratch is None else scratch.reshape(flat.shape)
    if isinstance(factor, np.ndarray):          # the multiply rounds and saturates at 0 and 65535
        levels = cv2.multiply(flat, np.ascontiguousarray(factor, dtype=np.float32).reshape(flat.shape), dst=dst,
                              scale=float(LINEAR_LEVELS), dtype=cv2.CV_16U)
    else:
        levels = cv2.multiply(flat, float(LINEAR_LEVELS) * float(factor), dst=dst, dtype=cv2.CV_16U)
    return encode_levels(levels).reshape(lin.shape)


@dataclass(frozen=True)
class Ghost:
    t_along: float         # position on the line centre -> sun: 0 = image centre, 1 = the sun's image
    radius_frac: float     # radius as a fraction of the image diagonal
    ring: bool             # a ring instead of a filled disc
    weight: float          # relative brightness
    rgb: tuple[float, float, float]


def draw_ghosts(*, rng: np.random.Generator, count: int, palette: str) -> tuple[Ghost, ...]:
    """Lens ghosts, drawn once per run (a lens's ghosts are fixed by its design)."""
    ghosts = []
    for k in range(count):
        t = float(rng.uniform(-1.6, 1.4))
        if abs(t - 1.0) < 0.15:          # keep ghosts off the sun's own halo
            t -= 0.3
        if palette == "rainbow":
            rgb = colorsys.hsv_to_rgb(k / count, 0.8, 1.0)
        else:
            colours = FLARE_PALETTES[palette]
            base = colours[0] if (palette == "red" and k % 3 != 2) else colours[int(rng.integers(len(colours)))]
            rgb = tuple(float(np.clip(c + rng.normal(0.0, 0.05), 0.0, 1.0)) for c in base)
        ghosts.append(Ghost(t_along=t, radius_frac=float(rng.uniform(0.015, 0.08)), ring=bool(rng.random() < 0.3),
                            weight=float(rng.uniform(0.35, 1.0)), rgb=tuple(rgb)))
    return tuple(ghosts)


class _AffineRun:
    """A run of linear conditions not yet applied to the frame, as one affine map of the linear radiance:

        out(x) = f(x) C lin(x) + o(x),    f(x) = gain x prod_k 2**(ev_k r(x))

    C (3 x 3, ``matrix``; None for the identity) is dim's colour mix, f the exposures' gain and the gradient
    maps (a scalar field, so it commutes with C), o the added radiance of glare and lens_flare, on the overlay
    grid.  Each condition updates the parts (a gain g after the run multiplies f and o, a mix M gives M C and
    M o, an overlay adds to o), so the run is exact in the order listed.  It is applied as
    f (C lin + o / f): one colour transform, one upsampled add and one multiply, the last one inside the
    encode's quantisation.  Only o is interpolated (from OVERLAY_GRID_PX cells, as each overlay alone was):
    o / f there instead of o and f apart, a difference of the second order in the cell size (the product of
    the changes of o and of 1 / f across a cell): against each condition applied in turn to the upsampled
    overlays, at most 2 codes on 6 of 230400 values and 1 code on 0.5 % of them (320x240, sun and glare in view,
    tests/test_camera_conditions.py).
    """

    __slots__ = ("matrix", "gain", "evs", "overlay")

    def __init__(self) -> None:
        self.matrix: np.ndarray | None = None     # (3, 3) float64
        self.gain = 1.0
        self.evs: tuple[float, ...] = ()
        self.overlay: np.ndarray | None = None    # (hc, wc, 3) float32

    @property
    def empty(self) -> bool:
        return self.matrix is None and self.gain == 1.0 and not self.evs and self.overlay is None


@dataclass(frozen=True)
class _RunParts:
    """An :class:`_AffineRun` ready for the pixels: out = f (C lin + o / f)."""

    matrix: np.ndarray | None          # C (3, 3) float32 with the uniform gain folded in, None for the identity
    factor: np.ndarray | float         # f: an (H, W, 3) float32 map or a number
    overlay: np.ndarray | None         # o / f, (H, W, 3) float32 linear radiance, None for none


@dataclass(frozen=True)
class BlurPlan:
    """A frame's motion blur as resamplings (:meth:`ImagingPipeline._blur_plan`): the image rows [start, stop) of
    each level (:meth:`ImagingPipeline.blur_levels`); the first level's runs of rows (r0, r1, homographies into
    the accumulator, into the other half; rows of the outer band) and each finer level's (r0, r1, homographies);
    each a (ground, sky) pair of 3x3 float64 matrices from the band's pixel-index coordinates to the read
    image's; the band's rows as runs (lo, hi, "ground" / "sky" / "mixed") and the sky pixels of the mixed run,
    (rows, W, 1) bool, or None (:meth:`ImagingPipeline._horizon_rows`)."""

    bands: tuple[tuple[int, int], ...]
    first: tuple[tuple[int, int, tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]], ...]
    finer: tuple[tuple[int, int, tuple[np.ndarray, np.ndarray]], ...]
    split: tuple[tuple[int, int, str], ...]
    sky_mask: np.ndarray | None


@dataclass(frozen=True)
class FramePlan:
    """A frame's imaging conditions as passes over its pixels (:meth:`ImagingPipeline.prepare`): each step is
    (kind, *arguments), kind one of "lut" (8-bit table), "blur_levels" / "blur_linear" (motion blur of the
    encoded / linear frame, a :class:`BlurPlan`), "to_linear", "concrete" / "encode" (an affine run's
    :class:`_RunParts`, applied in linear light / in the encode) and "noise" (the frame's 16-bit words)."""

    steps: tuple[tuple, ...]


class ImagingPipeline:
    """Applies the imaging conditions of one run to rendered frames.

    One instance per run: it holds the Generator (noise), the lens ghosts and
    per-size caches (look-up tables, gradient maps, pixel grids).
    """

    def __init__(self, *, imaging: ImagingParams, camera: PinholeCamera, sun_dir_runway: np.ndarray,
                 rng: np.random.Generator):
        self.imaging = imaging
        self.camera = camera
        self.sun_dir_runway = np.asarray(sun_dir_runway, dtype=np.float64)
        self.rng = rng
        self.ghosts = draw_ghosts(rng=rng, count=imaging.flare_ghosts, palette=imaging.flare_palette)
        self._decode = srgb_decode_lut()
        self._decode16 = srgb_decode_lut16()
        self._luts: dict[float, np.ndarray] = {}
        self._gradients: dict[float, np.ndarray] = {}
        self._gain_maps: dict[tuple[float, tuple[float, ...]], np.ndarray] = {}
        self._buffers: dict[str, np.ndarray] = {}      # work arrays and grids kept between frames
        self._K_inv = camera.K_inv
        h, w = camera.height_px, camera.width_px
        self.shape = (h, w, 3)

    # --- schedule ------------------------------------------------------------------------------

    def conditions_at(self, *, p_cam_runway_m: np.ndarray, t_s: float) -> tuple[str, ...]:
        """The conditions in force for a camera at ``p_cam_runway_m`` at time ``t_s`` (imaging.schedule)."""
        base = tuple(self.imaging.conditions)
        sch = self.imaging.schedule
        if not sch.enabled:
            return base
        height_m = -float(p_cam_runway_m[2])
        dist_m = float(np.linalg.norm(p_cam_runway_m))
        if height_m < sch.below_height_m and dist_m < sch.within_distance_m and t_s >= sch.after_time_s:
            return tuple(sch.conditions) if sch.mode == "replace" else base + tuple(sch.conditions)
        return base

    # --- the chain -----------------------------------------------------------------------------

    def apply(self, image_rgb: np.ndarray, *, conditions: tuple[str, ...], R_cam_to_runway: np.ndarray,
              p_cam_runway_m: np.ndarray, state=None) -> np.ndarray:
        """The image under ``conditions`` (uint8 RGB in, uint8 RGB out): :meth:`prepare` then :meth:`execute`.

        ``state`` (an :class:`sim.messages.AircraftState`) supplies the motion for
        motion_blur; without it motion_blur leaves the frame sharp.
        """
        plan = self.prepare(conditions=conditions, R_cam_to_runway=R_cam_to_runway, p_cam_runway_m=p_cam_runway_m,
                            state=state)
        return self.execute(image_rgb, plan)

    def prepare(self, *, conditions: tuple[str, ...], R_cam_to_runway: np.ndarray, p_cam_runway_m: np.ndarray,
                state=None) -> FramePlan:
        """Everything of a frame's conditions that does not need its image: the overlays, gain maps, motion-blur
        fields and noise words of the camera pose, as the steps :meth:`execute` applies to the image.

        The renderer calls it while Mesa's threads rasterise the frame (:meth:`CameraRenderer.begin`), so this
        work overlaps the rasterisation.  The Generator is drawn here, once per frame in frame order, as
        :meth:`apply` always drew it.  Plans must be executed in the order they were prepared, each before the
        next is prepared (they share the pipeline's kept buffers).

        The steps follow the domain the frame is in: encoded 8-bit, 16-bit linear levels (motion_blur of an
        encoded frame) or float32 linear radiance.  The linear conditions (dim, exposures and gradients on the
        linear image, glare, lens_flare) are affine in the radiance: a run of them is collected as one map
        (:class:`_AffineRun`) and applied in three passes over the frame at the next other condition or at the
        encode, whatever their number.
        """
        steps: list[tuple] = []
        domain = "encoded"                             # "encoded", "levels" (16-bit linear) or "linear" (float32)
        run = _AffineRun()
        for cond in conditions:
            if cond == "normal":
                continue
            if cond == "motion_blur":
                blur = None if state is None else self._blur_plan(state=state)
                if domain == "encoded":
                    # still encoded, so no linear value exceeds 1: blurred on 16-bit levels (_motion_blur_encoded)
                    if blur is not None:
                        steps.append(("blur_levels", blur))
                        domain = "levels"
                    continue
                if state is not None:
                    if domain != "linear":
                        steps.append(("to_linear",))
                    if not run.empty:
                        steps.append(("concrete", self._run_parts(run, slot=len(steps))))
                    if blur is not None:
                        steps.append(("blur_linear", blur))
                    domain, run = "linear", _AffineRun()
                continue
            if cond == "noise":
                if domain != "encoded":
                    steps.append(("encode", self._run_parts(run, slot=len(steps))))
                domain, run = "encoded", _AffineRun()
                words = self._noise_words()
                if words is not None:
                    steps.append(("noise", words))
                continue
            if cond in ("high_exposure", "low_exposure") and domain == "encoded":
                steps.append(("lut", self._gain_lut(2.0 ** self._ev(cond))))    # on the encoded frame: clips here
                continue
            if cond not in LINEAR_CONDITIONS:
                raise ValueError(f"unknown imaging condition {cond!r}; choose from sim.camera_params.CONDITION_CHOICES")
            if domain != "linear":
                steps.append(("to_linear",))
                domain = "linear"
            if cond == "dim":
                self._add_matrix(run, self._dim_matrix())
            elif cond in ("high_exposure", "low_exposure"):
                self._add_gain(run, 2.0 ** self._ev(cond))
            elif cond in ("dark_gradient", "light_gradient"):
                self._add_gradient(run, self._ev(cond))
            elif cond == "glare":
                self._add_overlay(run, self.glare_overlay(R_cam_to_runway=R_cam_to_runway))
            elif cond == "lens_flare":
                self._add_overlay(run, self.flare_overlay(R_cam_to_runway=R_cam_to_runway))
        if domain != "encoded":
            steps.append(("encode", self._run_parts(run, slot=len(steps))))
        return FramePlan(steps=tuple(steps))

    def execute(self, image_rgb: np.ndarray, plan: FramePlan) -> np.ndarray:
        """The image (uint8 RGB, the camera's shape) under a :meth:`prepare`-d plan: the passes over the pixels."""
        if image_rgb.shape != self.shape or image_rgb.dtype != np.uint8:
            raise ValueError(f"expected a {self.shape} uint8 image, got {image_rgb.shape} {image_rgb.dtype}; "
                             f"render at the camera's resolution")
        img, lin, levels = image_rgb, None, None      # levels: 16-bit linear image of motion_blur on the encoded one
        for kind, *args in plan.steps:
            if kind == "lut":
                img = cv2.LUT(img, args[0])
            elif kind == "blur_levels":
                levels = self._motion_blur_encoded(img, plan=args[0])
            elif kind == "to_linear":
                lin, levels = self._linear(img, lin=lin, levels=levels), None
            elif kind == "concrete":
                lin = self._concrete(lin, args[0])
            elif kind == "blur_linear":
                lin = self._motion_blur(lin, plan=args[0])
            elif kind == "encode":
                img, lin, levels = self._encoded(img, lin=lin, levels=levels, parts=args[0]), None, None
            elif kind == "noise":
                img = self._noise(img, words=args[0])
        return img

    def _ev(self, cond: str) -> float:
        """The exposure value (EV, stops) of a multiplicative condition (exposures, gradients)."""
        im = self.imaging
        return {"high_exposure": im.high_exposure_ev, "low_exposure": im.low_exposure_ev,
                "dark_gradient": im.dark_gradient_ev, "light_gradient": im.light_gradient_ev}[cond]

    # --- the linear run: out = f(x) (C lin + o(x) / f(x)), f(x) = gain x prod(gradient maps) ----------------

    def _linear(self, img: np.ndarray, *, lin: np.ndarray | None, levels: np.ndarray | None) -> np.ndarray:
        """The float32 linear radiance of whichever domain holds the frame, in a kept buffer (the linear image
        never leaves the pipeline, so the conditions may work on it in place: fresh 4-15 MB arrays cost page
        faults every frame)."""
        if lin is not None:
            return lin
        if levels is not None:
            # float32 radiance of the 16-bit blur (as a single channel: cv2 would take a scalar as (s, 0, 0, 0))
            flat = levels.reshape(levels.shape[0], -1)
            return cv2.multiply(flat, 1.0 / LINEAR_LEVELS, dtype=cv2.CV_32F,
                                dst=self._buffer("linear", channels=3).reshape(flat.shape)).reshape(levels.shape)
        return cv2.LUT(img, self._decode, dst=self._buffer("linear", channels=3))

    def _add_matrix(self, run: _AffineRun, M: np.ndarray) -> None:
        """A colour mix M after the run: C <- M C, o <- M o."""
        run.matrix = M if run.matrix is None else M @ run.matrix
        if run.overlay is not None:
            run.overlay = cv2.transform(run.overlay, M.astype(np.float32))

    def _add_gain(self, run: _AffineRun, gain: float) -> None:
        """A uniform gain after the run: f <- gain f, o <- gain o."""
        run.gain *= gain
        if run.overlay is not None:
            run.overlay *= np.float32(gain)

    def _add_gradient(self, run: _AffineRun, ev: float) -> None:
        """A gradient after the run: f <- g f, o <- g o (g = :meth:`gradient_map`, on the overlay grid for o)."""
        run.evs += (ev,)
        if run.overlay is not None:
            run.overlay *= self._coarse_gradient(ev)[..., None]

    def _add_overlay(self, run: _AffineRun, overlay: np.ndarray | None) -> None:
        """Radiance added after the run (on the overlay grid): o <- o + overlay."""
        if overlay is not None:
            run.overlay = overlay if run.overlay is None else cv2.add(run.overlay, overlay)

    def _run_parts(self, run: _AffineRun, *, slot: int) -> _RunParts:
        """The run as (matrix or None, factor f: a full-resolution map or a number, o / f full-resolution or
        None), with the uniform gain folded into the matrix where there is one and into f otherwise; f's
        maps are kept per (gain, EVs), o / f in a kept buffer per ``slot`` (the step's place in the plan: a
        plan holds several runs' overlays at once)."""
        matrix, gain = run.matrix, run.gain
        if matrix is not None:
            matrix, gain = (gain * matrix).astype(np.float32), 1.0
        factor: np.ndarray | float = gain
        coarse = np.float32(gain)
        if run.evs:
            key = (gain, run.evs)
            if key not in self._gain_maps:
                m = np.full(self.shape, gain, dtype=np.float64)
                for ev in run.evs:
                    m *= self._gradient(ev)
                self._gain_maps[key] = m.astype(np.float32)
            factor = self._gain_maps[key]
            coarse = gain * np.prod([self._coarse_gradient(ev) for ev in run.evs], axis=0)[..., None]
        overlay = None
        if run.overlay is not None:
            h, w = self.camera.height_px, self.camera.width_px
            small = (run.overlay / coarse).astype(np.float32)
            overlay = cv2.resize(small, (w, h), dst=self._buffer(f"overlay_{slot}", channels=3),
                                 interpolation=cv2.INTER_LINEAR)
        return _RunParts(matrix=matrix, factor=factor, overlay=overlay)

    def _mixed(self, lin: np.ndarray, matrix: np.ndarray | None) -> np.ndarray:
        """C lin, into the other of two kept buffers (lin itself when C is None)."""
        if matrix is None:
            return lin
        other = "mixed" if lin is not self._buffers.get("mixed") else "linear"
        return cv2.transform(lin, matrix, dst=self._buffer(other, channels=3))

    def _before_factor(self, lin: np.ndarray, parts: _RunParts) -> tuple[np.ndarray, np.ndarray | float]:
        """C lin + o / f (in a kept buffer) and the factor f still to apply (:meth:`_run_parts`)."""
        lin = self._mixed(lin, parts.matrix)
        if parts.overlay is not None:
            lin = cv2.add(lin, parts.overlay, dst=lin)
        return lin, parts.factor

    def _concrete(self, lin: np.ndarray, parts: _RunParts) -> np.ndarray:
        """The linear image with the run applied: f (C lin + o / f)."""
        lin, factor = self._before_factor(lin, parts)
        if isinstance(factor, np.ndarray):
            return cv2.multiply(lin, factor, dst=lin)
        if factor != 1.0:
            lin *= np.float32(factor)
        return lin

    def _encoded(self, img: np.ndarray, *, lin: np.ndarray | None, levels: np.ndarray | None,
                 parts: _RunParts) -> np.ndarray:
        """The 8-bit image of whichever domain holds the frame (float32 ``lin`` with the run's ``parts`` still to
        apply, 16-bit ``levels`` or ``img``); the run's factor f goes into the encode's quantising multiply."""
        if lin is None:
            return img if levels is None else encode_levels(levels)
        lin, factor = self._before_factor(lin, parts)
        return encode_linear(lin, factor=factor, scratch=self._buffer("levels16", channels=3, dtype=np.uint16))

    def _gain_lut(self, gain: float) -> np.ndarray:
        if gain not in self._luts:
            self._luts[gain] = gain_lut(gain)
        return self._luts[gain]

    # --- conditions ----------------------------------------------------------------------------

    def _dim_matrix(self) -> np.ndarray:
        """dim's colour mix on linear light: f ((1 - d) I + d 1 w^T), w the Rec. 709 luminance of linear sRGB."""
        f, d = self.imaging.dim_light_fraction, self.imaging.dim_desaturation
        w = np.array([0.2126, 0.7152, 0.0722])
        return f * ((1.0 - d) * np.eye(3) + d * np.outer(np.ones(3), w))

    def _gradient_at(self, ev: float, *, u_px: np.ndarray, v_px: np.ndarray) -> np.ndarray:
        """(len(v), len(u)) float64 gain 2**(ev * r) at the continuous pixel coordinates u, v; r = 0 at one image
        edge and 1 at the opposite one."""
        h, w = self.camera.height_px, self.camera.width_px
        th = math.radians(self.imaging.gradient_direction_deg)
        proj = np.cos(th) * (u_px[None, :] - w / 2.0) + np.sin(th) * (v_px[:, None] - h / 2.0)
        extent = abs(np.cos(th)) * w / 2.0 + abs(np.sin(th)) * h / 2.0
        return 2.0 ** (ev * (proj / extent + 1.0) / 2.0)

    def gradient_map(self, ev: float) -> np.ndarray:
        """(H, W, 3) float32 gain 2**(ev * r) at the pixel centres (:meth:`_gradient_at`)."""
        h, w = self.camera.height_px, self.camera.width_px
        g = self._gradient_at(ev, u_px=np.arange(w) + 0.5, v_px=np.arange(h) + 0.5).astype(np.float32)
        return np.repeat(g[:, :, None], 3, axis=2)

    def _gradient(self, ev: float) -> np.ndarray:
        if ev not in self._gradients:
            self._gradients[ev] = self.gradient_map(ev)
        return self._gradients[ev]

    def _coarse_gradient(self, ev: float) -> np.ndarray:
        """(hc, wc) float32 :meth:`_gradient_at` on the overlay grid, kept."""
        key = f"coarse_gradient_{ev!r}"
        if key not in self._buffers:
            uc, vc = self._coarse_centres(step_px=OVERLAY_GRID_PX)
            self._buffers[key] = self._gradient_at(ev, u_px=uc, v_px=vc).astype(np.float32)
        return self._buffers[key]

    def _coarse_centres(self, *, step_px: int, pad_cells: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Coarse-grid pixel centres 8i+4 (for step 8) along u (wc,) and v (hc,), continuous coordinates.

        Sampled so that ``cv2.resize(coarse, (W, H), INTER_LINEAR)`` interpolates
        a function of them back onto the full-resolution pixel centres.
        ``pad_cells`` more cells on every side (i = -pad_cells .. wc + pad_cells - 1)
        reach past the image border (see :meth:`blur_row_bound_px`).
        """
        hc, wc = self.camera.height_px // step_px, self.camera.width_px // step_px
        return ((np.arange(-pad_cells, wc + pad_cells) + 0.5) * step_px,
                (np.arange(-pad_cells, hc + pad_cells) + 0.5) * step_px)

    def _coarse_pixels(self, *, step_px: int, pad_cells: int = 0) -> np.ndarray:
        """(hc, wc, 3) homogeneous :meth:`_coarse_centres`, kept per step and padding."""
        key = f"coarse_pixels_{step_px}_{pad_cells}"
        if key not in self._buffers:
            uu, vv = np.meshgrid(*self._coarse_centres(step_px=step_px, pad_cells=pad_cells))
            self._buffers[key] = np.stack([uu, vv, np.ones_like(uu)], axis=-1)
        return self._buffers[key]

    def _coarse_pixel_columns(self, *, step_px: int, pad_cells: int) -> np.ndarray:
        """(3, hc wc) :meth:`_coarse_pixels` as contiguous columns (the grid in row-major order), kept: one product
        with a stack of 3 x 3 maps gives each map's rows as contiguous arrays."""
        key = f"coarse_pixel_columns_{step_px}_{pad_cells}"
        if key not in self._buffers:
            pix = self._coarse_pixels(step_px=step_px, pad_cells=pad_cells)
            self._buffers[key] = np.ascontiguousarray(pix.reshape(-1, 3).T)
        return self._buffers[key]

    def _coarse_ray_norms(self, *, step_px: int, pad_cells: int) -> np.ndarray:
        """(hc, wc) |K^-1 x| of :meth:`_coarse_pixels`: the length of each pixel's ray in any camera
        orientation (rotations keep lengths), kept."""
        key = f"coarse_ray_norms_{step_px}_{pad_cells}"
        if key not in self._buffers:
            pix = self._coarse_pixels(step_px=step_px, pad_cells=pad_cells)
            self._buffers[key] = np.linalg.norm(pix @ self._K_inv.T, axis=-1)
        return self._buffers[key]

    def _coarse_rays(self, *, step_px: int, R_cam_to_runway: np.ndarray) -> np.ndarray:
        """Unit ray directions (runway frame) at the pixel centres of :meth:`_coarse_pixels` (normalised by the
        kept :meth:`_coarse_ray_norms`: a rotation keeps each ray's length)."""
        d = self._coarse_pixels(step_px=step_px) @ (R_cam_to_runway @ self._K_inv).T
        d /= self._coarse_ray_norms(step_px=step_px, pad_cells=0)[..., None]
        return d

    def glare_overlay(self, *, R_cam_to_runway: np.ndarray) -> np.ndarray:
        """(hc, wc, 3) float32 linear radiance of the glare on the overlay grid (OVERLAY_GRID_PX), interpolated from
        the GLARE_GRID_PX grid (both grids' cells are centred on pixel centres: one bilinear resize maps one onto
        the other)."""
        im = self.imaging
        mirror = self.sun_dir_runway * np.array([1.0, 1.0, -1.0])      # the sun reflected in the ground plane
        d = self._coarse_rays(step_px=GLARE_GRID_PX, R_cam_to_runway=R_cam_to_runway)
        ang = np.arccos(np.clip(d @ mirror, -1.0, 1.0))
        ground = np.clip(d[..., 2] / 0.01, 0.0, 1.0)                    # only rays that hit the ground (z down)
        lobe = im.glare_strength * np.exp(-(ang / math.radians(im.glare_lobe_deg)) ** 2) * ground + im.glare_veil
        uc, vc = self._coarse_centres(step_px=OVERLAY_GRID_PX)
        return cv2.resize((lobe[..., None] * GLARE_TINT).astype(np.float32), (uc.size, vc.size),
                          interpolation=cv2.INTER_LINEAR)

    def sun_image_px(self, *, R_cam_to_runway: np.ndarray) -> tuple[np.ndarray | None, float]:
        """The sun's pixel position (None if behind the camera) and a flare visibility 0..1.

        Visibility is 1 with the sun inside the image and falls linearly to 0 as
        the sun's angular distance from the nearest image point reaches
        flare_falloff_deg.
        """
        s_cam = R_cam_to_runway.T @ self.sun_dir_runway
        if s_cam[2] <= 1e-3:
            return None, 0.0
        uv = (self.camera.K @ (s_cam / s_cam[2]))[:2]
        w, h = self.camera.width_px, self.camera.height_px
        nearest = np.array([min(max(uv[0], 0.0), w), min(max(uv[1], 0.0), h), 1.0])
        ray = self._K_inv @ nearest
        ang = math.degrees(math.acos(float(np.clip(ray @ s_cam / np.linalg.norm(ray), -1.0, 1.0))))
        return uv, max(0.0, 1.0 - ang / self.imaging.flare_falloff_deg)

    def flare_map(self, *, R_cam_to_runway: np.ndarray) -> np.ndarray | None:
        """(H, W, 3) float32 linear radiance of the flare, or None when the sun is too far out of view."""
        coarse = self.flare_overlay(R_cam_to_runway=R_cam_to_runway)
        if coarse is None:
            return None
        return cv2.resize(coarse, (self.camera.width_px, self.camera.height_px), interpolation=cv2.INTER_LINEAR)

    def flare_overlay(self, *, R_cam_to_runway: np.ndarray) -> np.ndarray | None:
        """(hc, wc, 3) float32 linear radiance of the flare on the overlay grid (OVERLAY_GRID_PX), or None when
        the sun is too far out of view."""
        sun_uv, vis = self.sun_image_px(R_cam_to_runway=R_cam_to_runway)
        if sun_uv is None or vis <= 0.0:
            return None
        h, w = self.camera.height_px, self.camera.width_px
        uc, vc = (c.astype(np.float32) for c in self._coarse_centres(step_px=OVERLAY_GRID_PX))
        diag = math.hypot(w, h)
        centre = np.array([w / 2.0, h / 2.0])
        acc = np.zeros((vc.size, uc.size, 3), dtype=np.float32)
        strength = self.imaging.flare_strength * vis

        step, half = float(OVERLAY_GRID_PX), OVERLAY_GRID_PX / 2.0

        def first_cell(x: float, n: int) -> int:
            """The first of the n cells whose centre (step i + half) is at or past x (n if none)."""
            return min(max(math.ceil((x - half) / step), 0), n)

        def window(p: np.ndarray, reach_px: float) -> tuple[slice, slice] | None:
            """The coarse cells within reach_px of p (a disc's bounding box), None if none."""
            i0, i1 = (first_cell(float(p[0]) + e, uc.size) for e in (-reach_px, reach_px))
            j0, j1 = (first_cell(float(p[1]) + e, vc.size) for e in (-reach_px, reach_px))
            return (slice(j0, j1), slice(i0, i1)) if i1 > i0 and j1 > j0 else None

        def add(win: tuple[slice, slice], profile: np.ndarray, rgb) -> None:
            acc[win] += profile[..., None] * np.asarray(rgb, dtype=np.float32)

        # the halo: 2 s exp(-r**2 / r_h**2), cut where it is below 1e-7 of its peak (r > 4 r_h)
        halo_r = 0.06 * diag
        win = window(sun_uv, HALO_REACH * halo_r)
        if win is not None:
            rr2 = (uc[win[1]][None, :] - sun_uv[0]) ** 2 + (vc[win[0]][:, None] - sun_uv[1]) ** 2
            add(win, np.float32(2.0 * strength) * np.exp(rr2 * np.float32(-1.0 / halo_r ** 2)), HALO_TINT)
        for g in self.ghosts:
            p = centre + g.t_along * (sun_uv - centre)
            rad = g.radius_frac * diag
            win = window(p, rad)                  # both profiles are zero beyond r = 1
            if win is None:
                continue
            r = np.sqrt((uc[win[1]][None, :] - p[0]) ** 2 + (vc[win[0]][:, None] - p[1]) ** 2) * np.float32(1.0 / rad)
            if g.ring:
                prof = np.clip(1.0 - np.abs(r - 0.85) / 0.15, 0.0, 1.0)
            else:
                prof = np.clip((1.0 - r) / 0.25, 0.0, 1.0) * (0.6 + 0.4 * np.clip(r, 0.0, 1.0))
            add(win, np.float32(strength * g.weight) * prof.astype(np.float32), g.rgb)
        return acc

    def _camera_poses_at(self, *, state, dts_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Camera poses ``dts_s`` (n,) after the state's time, extrapolated at constant body rates and velocity:
        (n, 3, 3) R_cam_to_runway and (n, 3) p_cam_runway_m, all in one pass (a plan needs a dozen)."""
        dts_s = np.asarray(dts_s, dtype=np.float64)
        R_body = np.asarray(state.R_body_to_runway) @ rotation_from_vector(
            dts_s[:, None] * np.asarray(state.omega_body_radps))
        p_body = np.asarray(state.p_runway_m) + dts_s[:, None] * np.asarray(state.v_runway_mps)
        return self.camera.pose_in_runway(R_body_to_runway=R_body, p_body_runway_m=p_body)

    def _warp_homographies(self, *, state, dts_s: np.ndarray, mid: tuple[np.ndarray, np.ndarray] | None = None
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """H_ground, H_sky (continuous pixel coordinates) and the ray matrix R_k K^-1 of
        :meth:`warp_to_mid_exposure`'s equations, each (n, 3, 3), for the cameras ``dts_s`` (n,) off
        mid-exposure; ``mid``: the mid-exposure camera's pose (R_0, p_0), where the caller has it."""
        if mid is None:             # the mid-exposure camera in the same batch, first
            R, p = self._camera_poses_at(state=state, dts_s=np.concatenate([[0.0], dts_s]))
            (R0, Rk), (p0, pk) = (R[0], R[1:]), (p[0], p[1:])
        else:
            (R0, p0), (Rk, pk) = mid, self._camera_poses_at(state=state, dts_s=dts_s)
        ray = Rk @ self._K_inv
        plane = np.zeros_like(Rk)
        plane[:, :, 2] = pk - p0                      # (p_k - p_0) e_z^T
        plane[:, np.arange(3), np.arange(3)] -= pk[:, 2:3]
        project = self.camera.K @ R0.T
        return project @ plane @ ray, project @ ray, ray

    def warp_to_mid_exposure(self, *, state, dt_s: float, pad_cells: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Where each pixel of the image ``dt_s`` off mid-exposure looks in the mid-exposure image, on the
        coarse grid of :meth:`_coarse_pixels` (pixel-index units): pixel (i, j) of the image at mid + dt sees
        what the mid image shows at (u[j, i], v[j, i]).  Ground plane z = 0 below the horizon, points at
        infinity above it.  ``pad_cells``: the grid extends that many cells past every image border.

        Both are homographies of the pixel x (homogeneous, continuous coordinates), with the ray
        d = R_k K^-1 x of camera k (position p_k, z down, above the ground: p_k,z < 0) and the mid-exposure
        camera (R_0, p_0):

            ground (d_z > 0):  x_0 ~ K R_0^T [(p_k - p_0) e_z^T - p_k,z I] R_k K^-1 x
            sky:               x_0 ~ K R_0^T R_k K^-1 x

        (the ground point p_k + t d, t = -p_k,z / d_z, seen from camera 0, scaled by d_z > 0).
        """
        (u, v), = self._grid_warps(state=state, dts_s=np.array([dt_s]), pad_cells=pad_cells)
        return u, v

    def _grid_warps(self, *, state, dts_s: np.ndarray, pad_cells: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """:meth:`warp_to_mid_exposure` for each of ``dts_s``: one product of the grid with the stacked
        [H_ground; H_sky; d_z row] of every camera gives both images of x and the ray's height component;
        |d| = |K^-1 x| is kept per grid."""
        H_ground, H_sky, ray = self._warp_homographies(state=state, dts_s=dts_s)
        columns = self._coarse_pixel_columns(step_px=MOTION_GRID_PX, pad_cells=pad_cells)
        stacked = np.concatenate([H_ground, H_sky, ray[:, 2:3]], axis=1)       # (n, 7, 3)
        ys = (stacked.reshape(-1, 3) @ columns).reshape(len(stacked), 7, -1)   # x_ground, x_sky, d_z
        norms = self._coarse_ray_norms(step_px=MOTION_GRID_PX, pad_cells=pad_cells)     # (hc, wc)
        min_dz = 1e-6 * norms.reshape(-1)
        out = []
        for y in ys:
            ground = y[6] > min_dz
            z = np.maximum(np.where(ground, y[2], y[5]), 1e-9)
            out.append(((np.where(ground, y[0], y[3]) / z - 0.5).reshape(norms.shape),
                        (np.where(ground, y[1], y[4]) / z - 0.5).reshape(norms.shape)))
        return out

    def blur_row_bound_px(self, *, state) -> np.ndarray:
        """(H,) bound on the exposure's sweep |D| = |B - A| per image row (pixels), where A and B are where a pixel
        looks at the start and at the end of the exposure (:meth:`warp_to_mid_exposure`), taken on the
        :meth:`_coarse_pixels` grid padded by MOTION_GRID_PAD_CELLS cells: the larger of the two coarse rows around
        the image row (interpolation between them does not exceed it).  It sets each row's levels
        (:meth:`blur_levels`) and the extent (:meth:`blur_extent_px`); the blur itself resamples along exact
        homographies (:meth:`_blur_plan`).
        """
        half = self.imaging.motion_blur_exposure_s / 2.0
        (ax, ay), (bx, by) = self._grid_warps(state=state, dts_s=np.array([-half, half]),
                                              pad_cells=MOTION_GRID_PAD_CELLS)
        s = MOTION_GRID_PX
        gy = self._coarse_centres(step_px=s, pad_cells=MOTION_GRID_PAD_CELLS)[1] - 0.5   # pixel-index units, padded
        h = self.camera.height_px
        dx, dy = (bx - ax).astype(np.float32), (by - ay).astype(np.float32)
        coarse_row = np.sqrt(np.max(dx ** 2 + dy ** 2, axis=1))
        below = np.searchsorted(gy, np.arange(h), side="right") - 1        # padded coarse row at or above
        return np.maximum(coarse_row[below], coarse_row[below + 1])

    def blur_extent_px(self, *, state) -> float:
        """Largest image motion (pixels) between the start and the end of the exposure."""
        return float(self.blur_row_bound_px(state=state).max())

    def _buffer(self, name: str, *, channels: int, dtype=np.float32) -> np.ndarray:
        """An (H, W, channels) work array of the image's size, kept between frames (fresh ones cost page faults)."""
        buf = self._buffers.get(name)
        if buf is None:
            buf = np.empty((self.camera.height_px, self.camera.width_px, channels), dtype=dtype)
            self._buffers[name] = buf
        return buf

    def blur_levels(self, row_bound_px: np.ndarray) -> list[tuple[int, int]]:
        """The rows [start, stop) that level l = 1, 2, ... of the doubling covers.

        A row needs L levels, the smallest with at most one pixel between its
        2**L samples (|D| / 2**L <= 1), at most log2(motion_blur_max_samples),
        none where |D| < MIN_BLUR_PX (left sharp).  Level l covers the rows from
        the first to the last that need l or more, so each level's rows lie
        inside the previous level's.
        """
        k_max = max(1, int(math.floor(math.log2(self.imaging.motion_blur_max_samples))))
        need = np.where(row_bound_px < MIN_BLUR_PX, 0,
                        np.clip(np.ceil(np.log2(np.maximum(row_bound_px, 1.0))), 1, k_max)).astype(int)
        bands = []
        for level in range(1, int(need.max(initial=0)) + 1):
            rows = np.flatnonzero(need >= level)
            bands.append((int(rows[0]), int(rows[-1]) + 1))
        return bands

    def _motion_blur(self, lin: np.ndarray, *, plan: BlurPlan) -> np.ndarray:
        """The mean of the mid-exposure image over the sweep, 2**L sub-exposures, by recursive doubling.

        out(x) = 2**-L sum_j I(H(s_j T) x),   s_j = (j + 1/2) 2**-L - 1/2,   j = 0 .. 2**L - 1

        (H(t): where the image t off mid-exposure sees the mid image, :meth:`warp_to_mid_exposure`; to the
        first order in the motion M(x) + s_j D(x): M = (A + B) / 2, D = B - A, :meth:`blur_row_bound_px`.)

        A box of 2**L samples is the convolution of L two-sample boxes with
        offsets D/2, D/4, ..., D/2**L: the first level averages two resamplings
        of the rendered frame (at the poses s_0 T and (s_0 + 1/2) T off
        mid-exposure, T the exposure), each further level averages the previous
        one with itself shifted by D / 2**l (the homography of T / 2**l), one
        resampling: L + 1 instead of 2**L (``cv2.warpPerspective`` along the
        homographies of :meth:`_blur_plan`, no per-pixel maps).  L varies with the row (:meth:`blur_levels`):
        on approach the near ground at the bottom of the frame sweeps 20 px
        while the far ground barely moves, so the finer levels cover a band of
        rows only.

        What it costs in fidelity: the inner levels are resampled once per
        outer level (each bilinear resampling softens sharp edges a little)
        and their shifts use D where the sample lands rather than where the
        pixel is (exact for a uniform sweep).  Against the direct average of 64
        samples the frame differs by 0.1-0.2 levels of 255 on average, up to a
        few levels at sharp edges (tests/test_camera_conditions.py); within a
        blur length of the image border the replicated border enters once per
        level.  Works on ``lin`` in place (the warps read an RGBA copy of it).  ``plan``: :meth:`_blur_plan`.
        """
        # OpenCV resamples 4-channel float images about 3x faster than 3-channel ones
        rgba = cv2.cvtColor(lin, cv2.COLOR_RGB2RGBA, dst=self._buffer("rgba", channels=4))
        acc = self._doubling(rgba, plan=plan)
        a, b = plan.bands[0]
        # in place: the warps read the RGBA copy; rows that move less than MIN_BLUR_PX stay as they are
        cv2.cvtColor(acc, cv2.COLOR_RGBA2RGB, dst=lin[a:b])
        return lin

    def _motion_blur_encoded(self, img: np.ndarray, *, plan: BlurPlan) -> np.ndarray:
        """:meth:`_motion_blur` of the encoded frame ``img`` on 16-bit linear levels: the (H, W, 3) uint16 levels
        k = 65535 x radiance of the blurred frame.

        k = round(65535 x decode(code)) by table (:func:`srgb_decode_lut16`, straight into 4 channels), the
        same doubling on the levels, and :func:`encode_levels` back without a float multiply: half the memory
        traffic of float32, and no float conversion either way.  The encoded frame's radiance is at most
        1 (65535), and so is any average of it; each warp and average rounds to the level, 0.5 / 65535 of
        full scale (against 1/255/12.92 between the darkest 8-bit codes): at most a code here and there
        moves by one against the float32 blur (tests/test_camera_conditions.py).
        """
        rgba8 = cv2.cvtColor(img, cv2.COLOR_RGB2RGBA, dst=self._buffer("rgba8", channels=4, dtype=np.uint8))
        rgba = cv2.LUT(rgba8, self._decode16, dst=self._buffer("rgba16", channels=4, dtype=np.uint16))
        acc = self._doubling(rgba, plan=plan)
        (a, b), h = plan.bands[0], self.camera.height_px
        levels = self._buffer("blurred16", channels=3, dtype=np.uint16)
        for rows in (slice(0, a), slice(b, h)):             # rows that move less than MIN_BLUR_PX
            if rows.stop > rows.start:
                cv2.LUT(img[rows], self._decode16, dst=levels[rows])
        cv2.cvtColor(acc, cv2.COLOR_RGBA2RGB, dst=levels[a:b])
        return levels

    def _blur_plan(self, *, state) -> BlurPlan | None:
        """The resamplings of :meth:`_doubling` for the state's sweep (:meth:`blur_row_bound_px`, :meth:`blur_levels`),
        None if nothing moves enough to blur.

        Each is a pair of homographies (ground, sky) from the pixel-index coordinates of the outer band's rows
        to those of the image it reads, from :meth:`warp_to_mid_exposure`'s equations: the first level over
        each run of rows with one s0 reads the frame at the poses s0 T and (s0 + 1/2) T off mid-exposure, level
        l >= 2 reads the accumulator (the band's own rows) at T / 2**l, where x + D(x) / 2**l lies to the first
        order in the motion.  Which of the two applies is the mid-exposure camera's ray through each pixel:
        its rows are ground, sky or both (the horizon crosses them: :class:`BlurPlan`).  Both homographies agree
        at the horizon (a ground point at infinity), so the seam is continuous.
        """
        exposure_s = self.imaging.motion_blur_exposure_s
        if exposure_s <= 0.0:
            return None
        bands = self.blur_levels(self.blur_row_bound_px(state=state))
        if not bands:
            return None
        (a, b) = bands[0]
        levels = np.zeros(b - a, dtype=np.float32)           # how many levels each row of the band gets
        for start, stop in bands:
            levels[start - a:stop - a] += 1.0
        s0 = 0.5 * np.exp2(-levels) - 0.5                  # per row of the band
        R0, p0 = (m[0] for m in self._camera_poses_at(state=state, dts_s=np.zeros(1)))
        # band pixel index (x, j) -> image pixel index (x, a + j) -> continuous -> the read image's index
        into = _pixel_shift(0.5, 0.5 + a)
        edges = np.flatnonzero(np.diff(s0)) + 1
        runs = list(zip([0, *edges.tolist()], [*edges.tolist(), b - a]))
        # every resampling's camera, one batch: each first-level run at s0 T and (s0 + 1/2) T, then each finer
        # level l at T / 2**l
        dts_s = [dt for r0, _ in runs for dt in (float(s0[r0]) * exposure_s, (float(s0[r0]) + 0.5) * exposure_s)]
        dts_s += [exposure_s * 0.5 ** level for level in range(2, len(bands) + 1)]
        H_ground, H_sky, _ = self._warp_homographies(state=state, dts_s=np.array(dts_s), mid=(R0, p0))
        n = 2 * len(runs)           # the first level reads the frame, the finer ones the band's own rows
        ground, sky = (np.concatenate([_pixel_shift(-0.5, -0.5) @ H[:n], _pixel_shift(-0.5, -0.5 - a) @ H[n:]]) @ into
                       for H in (H_ground, H_sky))
        pairs = list(zip(ground, sky))
        first = tuple((r0, r1, pairs[2 * k], pairs[2 * k + 1]) for k, (r0, r1) in enumerate(runs))
        finer = tuple((start - a, stop - a, pairs[n + k]) for k, (start, stop) in enumerate(bands[1:]))
        split, sky_mask = self._horizon_rows(a=a, b=b, R0=R0)
        return BlurPlan(bands=tuple(bands), first=first, finer=finer, split=split, sky_mask=sky_mask)

    def _horizon_rows(self, *, a: int, b: int, R0: np.ndarray
                      ) -> tuple[tuple[tuple[int, int, str], ...], np.ndarray | None]:
        """Image rows a..b-1 as runs (band rows lo, hi, "ground" / "sky" / "mixed") by the ray through each pixel of
        the mid-exposure camera (orientation ``R0``; ground where the ray points down, d_z > 0), and for the mixed
        rows (the horizon line crosses them: one run) a (rows, W, 1) bool mask of their sky pixels, else None.

        d_z is linear in the pixel, so a row's two end pixels decide whether it is all ground or all sky."""
        dz = (R0 @ self._K_inv)[2]
        w = self.camera.width_px
        v = np.arange(a, b) + 0.5
        ends = dz[0] * np.array([[0.5], [w - 0.5]]) + dz[1] * v + dz[2]           # (2, rows)
        kind = np.where((ends > 0.0).all(axis=0), 0, np.where((ends <= 0.0).all(axis=0), 1, 2))
        edges = [0, *(np.flatnonzero(np.diff(kind)) + 1).tolist(), b - a]
        split = tuple((lo, hi, ("ground", "sky", "mixed")[int(kind[lo])]) for lo, hi in zip(edges[:-1], edges[1:]))
        mixed = np.flatnonzero(kind == 2)
        if mixed.size == 0:
            return split, None
        u = np.arange(w) + 0.5
        rows = v[mixed[0]:mixed[-1] + 1]
        return split, (dz[0] * u[None, :] + dz[1] * rows[:, None] + dz[2] <= 0.0)[..., None]

    def _warp_rows(self, src: np.ndarray, dst: np.ndarray, *, rows: tuple[int, int],
                   homographies: tuple[np.ndarray, np.ndarray], plan: BlurPlan) -> None:
        """dst[r0:r1] (the band's rows r0..r1-1) = ``src`` resampled (bilinear, border replicated) at H x, H the
        ground homography for ground pixels and the sky one for sky pixels (:meth:`_horizon_rows`)."""
        r0, r1 = rows
        w = self.camera.width_px
        flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
        H_ground, H_sky = homographies
        for lo, hi, kind in plan.split:
            s, e = max(lo, r0), min(hi, r1)
            if s >= e:
                continue
            roi = _pixel_shift(0.0, float(s))              # the ROI's row 0 is band row s
            out = dst[s:e]
            cv2.warpPerspective(src, (H_sky if kind == "sky" else H_ground) @ roi, (w, e - s), dst=out, flags=flags,
                                borderMode=cv2.BORDER_REPLICATE)
            if kind == "mixed":
                sky = self._buffer(f"sky_{src.dtype.name}", channels=src.shape[2], dtype=src.dtype)[:e - s]
                cv2.warpPerspective(src, H_sky @ roi, (w, e - s), dst=sky, flags=flags,
                                    borderMode=cv2.BORDER_REPLICATE)
                np.copyto(out, sky, where=plan.sky_mask[s - lo:e - lo])     # the mask's row 0 is the mixed run's lo

    def _doubling(self, rgba: np.ndarray, *, plan: BlurPlan) -> np.ndarray:
        """The recursive doubling of :meth:`_motion_blur` on a 4-channel image of any depth (float32 radiance
        or 16-bit levels), along the homographies of :meth:`_blur_plan`: the blurred rows of the outer band,
        (b - a, W, 4), in a kept buffer of ``rgba``'s depth."""
        (a, b) = plan.bands[0]
        depth = rgba.dtype
        warped = self._buffer(f"warped_{depth.name}", channels=4, dtype=depth)
        acc = self._buffer(f"acc_{depth.name}", channels=4, dtype=depth)[:b - a]   # row j is image row a + j
        for r0, r1, into_acc, into_warped in plan.first:
            self._warp_rows(rgba, acc, rows=(r0, r1), homographies=into_acc, plan=plan)
            self._warp_rows(rgba, warped, rows=(r0, r1), homographies=into_warped, plan=plan)
        cv2.addWeighted(acc, 0.5, warped[:b - a], 0.5, 0.0, dst=acc)
        for r0, r1, shift in plan.finer:
            self._warp_rows(acc, warped, rows=(r0, r1), homographies=shift, plan=plan)
            cv2.addWeighted(acc[r0:r1], 0.5, warped[r0:r1], 0.5, 0.0, dst=acc[r0:r1])
        return acc

    def _noise_words(self) -> np.ndarray | None:
        """A frame's uniform 16-bit words k, (H, W, 3) uint16, for :meth:`_noise`; None without noise
        (noise_amplitude_dn 0: nothing is drawn)."""
        if self.imaging.noise_amplitude_dn <= 0.0:
            return None
        # each raw 64-bit output of the Generator's bit generator is four independent uniform 16-bit words
        # (0.44 ms a 640x480 frame, against 0.79 for Generator.integers and 1.3 for float32 uniforms)
        n = int(np.prod(self.shape))
        return self.rng.bit_generator.random_raw(-(-n // 4)).view(np.uint16)[:n].reshape(self.shape)

    def _noise(self, img: np.ndarray, *, words: np.ndarray) -> np.ndarray:
        """U(-a, a) added to the encoded frame: word k is the centre of bin k of 65536 across [-a, a), a step of
        2a / 65536 DN; added and rounded to 8 bits in one pass."""
        a = self.imaging.noise_amplitude_dn
        step = 2.0 * a / NOISE_LEVELS
        return cv2.addWeighted(words, step, img, 1.0, -a + 0.5 * step, dtype=cv2.CV_8U)
