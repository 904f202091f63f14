"""Colour-marker detector: the seed paper's pipeline and the improved blob pipeline.

Two pipelines share one calibration file (``vision/color_thresholds.json``,
written by ``python -m vision.calibrate``):

``paper``  (:func:`detect_markers_paper`): the seed paper, step by step:
    normalised RGB (nR = R / (R + G + B), ...), HSV of the normalised image, a
    threshold box (H, S, V ranges) per colour, a median filter, and the Hough
    circle transform on each binary image.

``blob``   (:func:`detect_markers`, the default): same idea, engineered for the
    approach geometry and for speed:

    * Hue and saturation of nRGB equal those of RGB (both are ratios, invariant
      to a common scale of R, G, B), so the costly normalisation is skipped and
      HSV is computed by one ``cv2.cvtColor`` on the 8-bit image (hue 0-255).
      Brightness enters only as a guard: hue is undefined for gray, white and
      very dark pixels, so each colour needs ``S >= sat_min`` and
      ``V >= val_min`` (calibrated, per colour, against background pixels).
    * No median filter (it erases markers 1-3 px tall); instead connected
      components (``cv2.connectedComponentsWithStats``) with shape tests: the
      second-moment ellipse of a filled ellipse or of a partly occluded disc
      has area ~ pi a b, so ``fill = area / (pi a b)`` must lie in a band;
      stripes (white markings, shadow edges) and ragged noise clusters fail it.
      Ellipses of any flattening pass, so markers seen from a 3-6 deg glide
      path (flattened by sin(elevation) ~ 0.1) are found where Hough circles
      are not.
    * Colour contrast guards against translucent things (lens-flare ghosts,
      veiling glare over paint): the blob's mean saturation must exceed the
      saturation of a ring around it by ``min_sat_contrast``.
    * With a :class:`DetectionHint` carrying predicted pixel positions, only
      windows around them are searched.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from sim.messages import MarkerDetection

COLORS = ("yellow", "blue", "green", "red")
DEFAULT_THRESHOLDS_PATH = Path(__file__).with_name("color_thresholds.json")


# ----------------------------------------------------------------------------- parameters

@dataclass(frozen=True)
class ColorRange:
    """One colour's acceptance box for the blob pipeline (OpenCV HSV_FULL, all 0-255).

    ``hue_lo > hue_hi`` means the range wraps through 0 (red).
    """

    hue_lo: int
    hue_hi: int
    sat_min: int
    val_min: int


@dataclass(frozen=True)
class PaperColorRange:
    """One colour's box in the paper's space: HSV of the normalised-RGB image (H deg, S and V 0-1)."""

    hue_lo_deg: float
    hue_hi_deg: float
    sat_lo: float
    sat_hi: float
    val_lo: float
    val_hi: float


@dataclass(frozen=True)
class ColorThresholds:
    blob: dict[str, ColorRange]
    paper: dict[str, PaperColorRange]
    source: str = ""

    @classmethod
    def load(cls, path: str | Path = DEFAULT_THRESHOLDS_PATH) -> "ColorThresholds":
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: colour thresholds missing; run `python -m vision.calibrate` to write them")
        data = json.loads(path.read_text(encoding="utf-8"))
        try:
            blob = {c: ColorRange(**{k: int(data["blob"][c][k]) for k in ("hue_lo", "hue_hi", "sat_min", "val_min")})
                    for c in COLORS}
            paper = {c: PaperColorRange(**{k: float(data["paper"][c][k]) for k in
                                           ("hue_lo_deg", "hue_hi_deg", "sat_lo", "sat_hi", "val_lo", "val_hi")})
                     for c in COLORS}
        except KeyError as exc:
            raise ValueError(f"{path}: missing key {exc}; regenerate it with `python -m vision.calibrate`") from None
        return cls(blob=blob, paper=paper, source=str(data.get("source", "")))


@dataclass(frozen=True)
class HoughParams:
    """cv2.HoughCircles (HOUGH_GRADIENT) settings of the paper pipeline."""

    dp: float = 1.0                 # accumulator resolution = image resolution / dp
    min_dist_px: float = 20.0       # minimum distance between circle centres
    canny_high: float = 100.0       # upper Canny threshold (binary input: any value in (0, 255))
    accumulator: float = 12.0       # accumulator threshold for centres (at 20 the bench recall fell to 2-10 %)
    min_radius_px: int = 3
    max_radius_px: int = 120


@dataclass(frozen=True)
class PaperParams:
    median_ksize: int = 5
    hough: HoughParams = field(default_factory=HoughParams)


@dataclass(frozen=True)
class BlobParams:
    """Shape and contrast tests of the blob pipeline."""

    min_area_px: int = 6            # smallest blob (a 5 m marker at ~300 m is ~10 px)
    max_area_frac: float = 0.15     # largest blob as a fraction of the image area
    fill_lo: float = 0.72           # area / (pi a b) of the moment ellipse: 1 for an ellipse,
    fill_hi: float = 1.12           # 0.95 for a half disc, 0.955 for a rectangle (see max_rect_like)
    min_axis_ratio: float = 0.04    # minor / major (a ground circle at 2.3 deg elevation)
    max_rect_like: float = 0.92     # reject if the blob fills its rotated bounding box more than this (stripes)
    min_rect_area_px: int = 60      # ... tested only on blobs of at least this area (tiny blobs are all boxy)
    ring_px: int = 3                # width of the ring around a blob for the contrast test
    min_sat_contrast: float = 20.0  # mean S (0-255) inside minus mean S of the ring
    border_margin_px: int = 1       # blobs touching the image border are cut; still reported if they pass


@dataclass(frozen=True)
class DetectorParams:
    blob: BlobParams = field(default_factory=BlobParams)
    features: "FeatureParams" = field(default_factory=lambda: FeatureParams())
    paper: PaperParams = field(default_factory=PaperParams)


@dataclass(frozen=True)
class PredictedMarker:
    color: str
    u_px: float
    v_px: float
    radius_px: float                # expected semi-major axis


@dataclass(frozen=True)
class DetectionHint:
    """Context a closed-loop caller may pass; every field is optional.

    ``predicted``: where the markers should appear (e.g. from the navigation
    filter's predicted pose projected with the camera model); only windows of
    ``search_radius_factor * radius + search_margin_px`` around them are searched.
    """

    predicted: tuple[PredictedMarker, ...] = ()
    search_radius_factor: float = 2.0
    search_margin_px: float = 12.0


# ----------------------------------------------------------------------------- helpers

def _as_rgb8(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"image: expected an RGB uint8 array of shape (H, W, 3), got {img.dtype} {img.shape}; "
                         "convert with np.asarray(img, dtype=np.uint8) and drop any alpha channel")
    return img


def _moment_ellipse(m: dict) -> tuple[float, float, float, float, float] | None:
    """(cx, cy, semi_major, semi_minor, angle_rad) of the second-moment ellipse of a binary blob."""
    area = m["m00"]
    if area <= 0:
        return None
    cx, cy = m["m10"] / area, m["m01"] / area
    # + 1/12: variance of a uniformly filled unit pixel
    a_xx = m["mu20"] / area + 1.0 / 12.0
    a_yy = m["mu02"] / area + 1.0 / 12.0
    a_xy = m["mu11"] / area
    tr, det = a_xx + a_yy, a_xx * a_yy - a_xy * a_xy
    disc = math.sqrt(max(tr * tr / 4.0 - det, 0.0))
    l1, l2 = tr / 2.0 + disc, max(tr / 2.0 - disc, 1e-9)
    angle = 0.5 * math.atan2(2.0 * a_xy, a_xx - a_yy)
    return cx, cy, 2.0 * math.sqrt(l1), 2.0 * math.sqrt(l2), angle


@dataclass(frozen=True)
class FeatureParams:
    """The colour features of the blob pipeline (see :func:`color_features`)."""

    bg_downsample: int = 8          # local brightness is estimated on an image this many times smaller
    bg_blur_px: float = 2.0         # ... then blurred by this sigma (in downsampled pixels)
    ref_level: float = 128.0        # chroma is rescaled as if the local brightness were this
    pre_blur_ksize: int = 3         # box filter before the features (sensor/uniform noise); 1 = none


def color_features(img: np.ndarray, params: FeatureParams = FeatureParams()) -> np.ndarray:
    """(H, C, V) uint8 image: hue (0-255), brightness-normalised chroma, value.

    Chroma ``max - min`` is unchanged by an additive white veil (glare, haze)
    where saturation ``(max - min) / max`` drops; dividing it by the local
    brightness (a blurred, downsampled V) makes it invariant to exposure and
    to brightness gradients.  Cost: ~1 ms for 640x480.
    """
    if params.pre_blur_ksize > 1:
        img = cv2.blur(img, (params.pre_blur_ksize, params.pre_blur_ksize))
    hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV_FULL)
    h, s, v = cv2.split(hsv)
    chroma = cv2.multiply(s, v, scale=1.0 / 255.0, dtype=cv2.CV_32F)
    H, W = v.shape
    k = params.bg_downsample
    small = cv2.resize(v, (max(W // k, 1), max(H // k, 1)), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small.astype(np.float32), (0, 0), params.bg_blur_px)
    bg = cv2.resize(small, (W, H), interpolation=cv2.INTER_LINEAR)
    cn = cv2.divide(chroma, cv2.max(bg, 16.0), scale=params.ref_level)
    cn8 = np.clip(cn, 0, 255).astype(np.uint8)
    return cv2.merge([h, cn8, v])


def _hue_mask(hsv: np.ndarray, rng_: ColorRange) -> np.ndarray:
    if rng_.hue_lo <= rng_.hue_hi:
        return cv2.inRange(hsv, (rng_.hue_lo, rng_.sat_min, rng_.val_min), (rng_.hue_hi, 255, 255))
    a = cv2.inRange(hsv, (rng_.hue_lo, rng_.sat_min, rng_.val_min), (255, 255, 255))
    b = cv2.inRange(hsv, (0, rng_.sat_min, rng_.val_min), (rng_.hue_hi, 255, 255))
    return cv2.bitwise_or(a, b)


# ----------------------------------------------------------------------------- blob pipeline

class MarkerDetector:
    """The blob pipeline with its loaded thresholds (immutable after construction)."""

    def __init__(self, *, thresholds: ColorThresholds | None = None, params: DetectorParams | None = None):
        self.thresholds = thresholds if thresholds is not None else ColorThresholds.load()
        self.params = params if params is not None else DetectorParams()

    def detect(self, image: np.ndarray, *, hint: DetectionHint | None = None, t_s: float = float("nan")
               ) -> list[MarkerDetection]:
        img = _as_rgb8(image)
        H, W = img.shape[:2]
        if hint is not None and hint.predicted:
            out: list[MarkerDetection] = []
            for win in _windows(hint, W, H):
                x0, y0, x1, y1 = win
                out.extend(self._detect_region(img[y0:y1, x0:x1], x0=x0, y0=y0, full_w=W, full_h=H, t_s=t_s))
            return _dedupe(out)
        return self._detect_region(img, x0=0, y0=0, full_w=W, full_h=H, t_s=t_s)

    def _detect_region(self, img: np.ndarray, *, x0: int, y0: int, full_w: int, full_h: int, t_s: float
                       ) -> list[MarkerDetection]:
        bp = self.params.blob
        hsv = color_features(img, self.params.features)
        sat = hsv[:, :, 1]
        h, w = img.shape[:2]
        max_area = bp.max_area_frac * full_w * full_h
        found: list[MarkerDetection] = []
        for color in COLORS:
            mask = _hue_mask(hsv, self.thresholds.blob[color])
            n, labels, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
            for i in range(1, n):
                area = int(stats[i, cv2.CC_STAT_AREA])
                if area < bp.min_area_px or area > max_area:
                    continue
                bx, by, bw, bh = (int(stats[i, k]) for k in (cv2.CC_STAT_LEFT, cv2.CC_STAT_TOP,
                                                             cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT))
                blob = (labels[by:by + bh, bx:bx + bw] == i).astype(np.uint8)
                ell = _moment_ellipse(cv2.moments(blob, binaryImage=True))
                if ell is None:
                    continue
                cx, cy, a, b, ang = ell
                fill = area / (math.pi * a * b)
                if not (bp.fill_lo <= fill <= bp.fill_hi) or b / a < bp.min_axis_ratio:
                    continue
                if area >= bp.min_rect_area_px:
                    pts = cv2.findNonZero(blob)
                    (_, _), (rw, rh), _ = cv2.minAreaRect(pts)
                    if area / max(rw * rh, 1.0) > bp.max_rect_like:
                        continue
                # saturation contrast against a ring around the blob
                r = bp.ring_px
                X0, Y0, X1, Y1 = max(bx - r, 0), max(by - r, 0), min(bx + bw + r, w), min(by + bh + r, h)
                inner = (labels[Y0:Y1, X0:X1] == i).astype(np.uint8)
                ring = cv2.dilate(inner, np.ones((2 * r + 1, 2 * r + 1), np.uint8)) - inner
                s_roi = sat[Y0:Y1, X0:X1]
                s_in = float(s_roi[inner > 0].mean())
                s_ring = float(s_roi[ring > 0].mean()) if ring.any() else 0.0
                contrast = s_in - s_ring
                if contrast < bp.min_sat_contrast:
                    continue
                shape_score = 1.0 - min(abs(fill - 1.0) / 0.3, 1.0)
                score = float(np.clip(0.5 * shape_score + 0.5 * min(contrast / 120.0, 1.0), 0.0, 1.0))
                found.append(MarkerDetection(color=color, u_px=float(cents[i, 0]) + 0.5 + x0,
                                             v_px=float(cents[i, 1]) + 0.5 + y0, radius_px=float(a), score=score,
                                             t_s=t_s))
        return found


def _windows(hint: DetectionHint, W: int, H: int) -> list[tuple[int, int, int, int]]:
    boxes = []
    for p in hint.predicted:
        r = hint.search_radius_factor * max(p.radius_px, 1.0) + hint.search_margin_px
        x0, y0 = int(max(p.u_px - r, 0)), int(max(p.v_px - r, 0))
        x1, y1 = int(min(p.u_px + r + 1, W)), int(min(p.v_px + r + 1, H))
        if x1 > x0 and y1 > y0:
            boxes.append([x0, y0, x1, y1])
    # merge overlapping windows so a blob is never cut by a window seam inside another window
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                    boxes[i] = [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3])]
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    return [tuple(b) for b in boxes]


def _dedupe(dets: list[MarkerDetection]) -> list[MarkerDetection]:
    out: list[MarkerDetection] = []
    for d in sorted(dets, key=lambda d: -d.score):
        if all(d.color != o.color or math.hypot(d.u_px - o.u_px, d.v_px - o.v_px) > 1.0 for o in out):
            out.append(d)
    return out


# ----------------------------------------------------------------------------- paper pipeline

def normalized_rgb(image: np.ndarray) -> np.ndarray:
    """nR = R / (R + G + B) etc., float32 in [0, 1] (black pixels map to 0)."""
    img = image.astype(np.float32)
    s = img.sum(axis=2, keepdims=True)
    return np.divide(img, s, out=np.zeros_like(img), where=s > 0)


def detect_markers_paper(image: np.ndarray, *, thresholds: ColorThresholds | None = None,
                         params: PaperParams | None = None, t_s: float = float("nan")) -> list[MarkerDetection]:
    """The seed paper's pipeline: nRGB -> HSV -> per-colour box -> median filter -> Hough circles."""
    img = _as_rgb8(image)
    th = thresholds if thresholds is not None else ColorThresholds.load()
    pp = params if params is not None else PaperParams()
    hsv = cv2.cvtColor(normalized_rgb(img), cv2.COLOR_RGB2HSV)  # float: H 0-360 deg, S, V 0-1
    hp = pp.hough
    out = []
    for color in COLORS:
        c = th.paper[color]
        if c.hue_lo_deg <= c.hue_hi_deg:
            m = cv2.inRange(hsv, (c.hue_lo_deg, c.sat_lo, c.val_lo), (c.hue_hi_deg, c.sat_hi, c.val_hi))
        else:
            m = cv2.bitwise_or(cv2.inRange(hsv, (c.hue_lo_deg, c.sat_lo, c.val_lo), (360.0, c.sat_hi, c.val_hi)),
                               cv2.inRange(hsv, (0.0, c.sat_lo, c.val_lo), (c.hue_hi_deg, c.sat_hi, c.val_hi)))
        m = cv2.medianBlur(m, pp.median_ksize)
        circles = cv2.HoughCircles(m, cv2.HOUGH_GRADIENT, dp=hp.dp, minDist=hp.min_dist_px, param1=hp.canny_high,
                                   param2=hp.accumulator, minRadius=hp.min_radius_px, maxRadius=hp.max_radius_px)
        if circles is None:
            continue
        for x, y, r in circles.reshape(-1, 3):
            out.append(MarkerDetection(color=color, u_px=float(x) + 0.5, v_px=float(y) + 0.5, radius_px=float(r),
                                       score=1.0, t_s=t_s))
    return out


# ----------------------------------------------------------------------------- public entry point

def detect_markers(image: np.ndarray, *, hint: DetectionHint | None = None, pipeline: str = "blob",
                   detector: MarkerDetector | None = None, t_s: float = float("nan")) -> list[MarkerDetection]:
    """Find the circular colour markers in an RGB uint8 image (any size).

    ``pipeline="blob"`` (default) is the improved detector, ``"paper"`` the seed
    paper's.  ``detector`` reuses a constructed :class:`MarkerDetector` (its
    thresholds are loaded once); by default a cached one with the committed
    calibration is used.
    """
    if pipeline == "paper":
        return detect_markers_paper(image, thresholds=_default_detector().thresholds, t_s=t_s)
    if pipeline != "blob":
        raise ValueError(f"pipeline {pipeline!r} unknown; use 'blob' or 'paper'")
    det = detector if detector is not None else _default_detector()
    return det.detect(image, hint=hint, t_s=t_s)


def _default_detector() -> MarkerDetector:
    # functools.cache on a factory: one immutable detector per process, built on first use
    return _cached_detector()


from functools import cache  # noqa: E402  (kept next to its only use)


@cache
def _cached_detector() -> MarkerDetector:
    return MarkerDetector()
