"""Calibrate the colour thresholds of both detector pipelines from sampled pixels.

Run from the repository root::

    python -m vision.calibrate            # writes vision/color_thresholds.json

Procedure (reproducible: fixed seed, printed summary):

1. Synthesise calibration photographs with the independent test generator
   (``tests/photo_synth.py``), seeds disjoint from those of the tests and the
   bench: every imaging condition of the paper, the paper's 6 m scene and the
   approach scene (20-300 m), with and without occlusion.
2. Sample pixels: marker pixels (inside the ground-truth marker masks of
   unoccluded images, eroded by one pixel where the marker is large enough)
   per colour, and background pixels (outside all dilated marker masks:
   floor, stains, white lines, shadows, glare, flare ghosts, occluders, sky,
   grass).
3. Blob pipeline, per colour, in its (H, C, V) features (hue 0-255, chroma
   normalised by the local brightness, value; see
   ``vision.detector.color_features``):
   hue range = circular 2-98 percentiles of the colour's marker pixels
   with S >= 60, overlaps between neighbouring colours split at their
   midpoint; then the (sat_min, val_min) pair (sat_min applies to the normalised chroma) with the highest marker
   pixel recall subject to a background acceptance rate <= ``MAX_BG_RATE``
   (cumulative 2-D histograms make this an exhaustive search).
4. Paper pipeline, per colour, in the HSV of the normalised-RGB image: the
   2.5-97.5 percentile box of the colour's marker pixels in H, S and V (the paper
   "picked up the hue, saturation and value of each color in many lighting
   conditions"), ignoring marker pixels with S < 0.15 (gray or clipped white,
   whose hue is undefined); background pixels are not used, as in the paper.
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from vision.detector import COLORS, DEFAULT_THRESHOLDS_PATH, color_features, normalized_rgb


@dataclass(frozen=True)
class CalibrationParams:
    seed: int = 20240601            # disjoint from the bench (0...) and tests (1...999)
    images_per_condition: int = 6   # per condition, per scene, per occlusion state
    approach_ranges_m: tuple[float, ...] = (25.0, 60.0, 120.0, 200.0, 280.0)
    bg_samples_per_image: int = 30000
    max_bg_rate: float = 1e-3       # tolerated fraction of background pixels accepted by a colour's box
    hue_sat_floor: int = 60         # marker pixels below this S do not shape the hue range
    hue_pct: tuple[float, float] = (2.0, 98.0)
    paper_pct: tuple[float, float] = (2.5, 97.5)
    paper_sat_floor: float = 0.15   # marker pixels below this S (gray, clipped white) are not "the colour"


def _load_synth():
    root = Path(__file__).resolve().parents[1]
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    try:
        from tests import photo_synth
    except ImportError as exc:  # pragma: no cover - only when run outside the repository
        raise RuntimeError("vision.calibrate needs tests/photo_synth.py; run it from a checkout of the repository "
                           f"root ({exc})") from None
    return photo_synth


def sample_pixels(params: CalibrationParams) -> tuple[dict, dict]:
    """Samples of marker pixels per colour and of background pixels.

    Each is a dict with ``rgb`` (N, 3) uint8 and ``feat`` (N, 3) uint8, the
    blob pipeline's (H, C, V) features computed on the whole image.
    """
    ps = _load_synth()
    rng = np.random.default_rng(params.seed)
    marker = {c: [] for c in COLORS}
    bg = []
    jobs = []
    for cond in ps.CONDITIONS:
        for occ in (False, True):
            jobs += [dict(condition=cond, occluded=occ, scene="paper")] * params.images_per_condition
            jobs += [dict(condition=cond, occluded=occ, scene="approach", range_m=r) for r in params.approach_ranges_m]
    for job in jobs:
        photo = ps.synth_photo(rng, **job)
        img = photo.image_rgb
        both = np.concatenate([img, color_features(img)], axis=2)
        H, W = img.shape[:2]
        near = np.zeros((H, W), np.uint8)
        for m in photo.markers:
            x0, y0, x1, y1 = m.bbox
            near[y0:y1, x0:x1] |= m.mask.astype(np.uint8)
            if not photo.occluded:
                mk = m.mask.astype(np.uint8)
                if min(mk.shape) >= 7:
                    mk = cv2.erode(mk, np.ones((3, 3), np.uint8))
                marker[m.color].append(both[y0:y1, x0:x1][mk > 0])
        near = cv2.dilate(near, np.ones((9, 9), np.uint8))
        pix = both[near == 0]
        if len(pix) > params.bg_samples_per_image:
            pix = pix[rng.choice(len(pix), params.bg_samples_per_image, replace=False)]
        bg.append(pix)
    def split(a):
        return {"rgb": a[:, :3], "feat": a[:, 3:]}
    return {c: split(np.concatenate(v)) for c, v in marker.items()}, split(np.concatenate(bg))


def _hsv_full(rgb: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(rgb.reshape(-1, 1, 3), cv2.COLOR_RGB2HSV_FULL).reshape(-1, 3).astype(np.int32)


def _circular_range(h: np.ndarray, period: float, pct: tuple[float, float]) -> tuple[float, float]:
    ang = h / period * 2 * np.pi
    mean = np.arctan2(np.sin(ang).mean(), np.cos(ang).mean()) / (2 * np.pi) * period
    shifted = np.mod(h - mean + period / 2, period)  # the colour's mean at period / 2
    lo, hi = np.percentile(shifted, pct)
    return float(np.mod(lo + mean - period / 2, period)), float(np.mod(hi + mean - period / 2, period))


def _in_hue(h: np.ndarray, lo: int, hi: int) -> np.ndarray:
    return (h >= lo) & (h <= hi) if lo <= hi else (h >= lo) | (h <= hi)


def _split_overlaps(hues: dict[str, list[float]], period: float) -> None:
    """Make neighbouring hue ranges disjoint: an overlap is split at its midpoint (in place)."""
    names = list(hues)
    for a in names:
        for b in names:
            if a == b:
                continue
            a_lo, a_hi = hues[a]
            b_lo, b_hi = hues[b]
            # does a's upper end run into b's lower end? (distances along the circle)
            width_a = (a_hi - a_lo) % period
            into = (a_hi - b_lo) % period
            if into < width_a and into < (b_hi - b_lo) % period:
                mid = (b_lo + into / 2.0) % period
                hues[a][1] = (mid - 0.5) % period
                hues[b][0] = (mid + 0.5) % period


def calibrate_blob(marker: dict[str, np.ndarray], bg: np.ndarray, params: CalibrationParams) -> dict:
    bg_hsv = bg["feat"].astype(np.int32)
    hues = {}
    for color in COLORS:
        mh = marker[color]["feat"].astype(np.int32)
        sel = mh[:, 1] >= params.hue_sat_floor
        hues[color] = list(_circular_range(mh[sel, 0].astype(float), 256.0, params.hue_pct))
    _split_overlaps(hues, 256.0)
    out = {}
    for color in COLORS:
        mh = marker[color]["feat"].astype(np.int32)
        lo, hi = hues[color]
        lo_i, hi_i = int(np.ceil(lo)) % 256, int(np.floor(hi)) % 256
        # cumulative counts N(S >= s, V >= v) for marker and background pixels inside the hue range
        def cum(hsv):
            m = _in_hue(hsv[:, 0], lo_i, hi_i)
            hist, _, _ = np.histogram2d(hsv[m, 1], hsv[m, 2], bins=256, range=[[0, 256], [0, 256]])
            return hist[::-1, ::-1].cumsum(0).cumsum(1)[::-1, ::-1]
        rec = cum(mh) / len(mh)
        fpr = cum(bg_hsv) / len(bg_hsv)
        ok = fpr <= params.max_bg_rate
        score = np.where(ok, rec, -1.0)
        s_min, v_min = np.unravel_index(int(np.argmax(score)), score.shape)
        out[color] = dict(hue_lo=lo_i, hue_hi=hi_i, sat_min=int(s_min), val_min=int(v_min),
                          pixel_recall=round(float(rec[s_min, v_min]), 4),
                          background_rate=float(f"{fpr[s_min, v_min]:.3g}"))
    return out


def calibrate_paper(marker: dict[str, np.ndarray], params: CalibrationParams) -> dict:
    out = {}
    for color in COLORS:
        nrgb = normalized_rgb(marker[color]["rgb"].reshape(-1, 1, 3))
        hsv = cv2.cvtColor(nrgb, cv2.COLOR_RGB2HSV).reshape(-1, 3)
        hsv = hsv[hsv[:, 1] >= params.paper_sat_floor]  # hue is undefined on gray / clipped-white pixels
        lo, hi = _circular_range(hsv[:, 0].astype(float), 360.0, params.paper_pct)
        s_lo, s_hi = np.percentile(hsv[:, 1], params.paper_pct)
        v_lo, v_hi = np.percentile(hsv[:, 2], params.paper_pct)
        out[color] = dict(hue_lo_deg=round(lo, 2), hue_hi_deg=round(hi, 2), sat_lo=round(float(s_lo), 4),
                          sat_hi=round(float(s_hi), 4), val_lo=round(float(v_lo), 4), val_hi=round(float(v_hi), 4))
    return out


def run(params: CalibrationParams, out_path: Path) -> dict:
    marker, bg = sample_pixels(params)
    data = {
        "source": "python -m vision.calibrate (tests/photo_synth.py, all conditions, paper and approach scenes)",
        "params": {k: (list(v) if isinstance(v, tuple) else v) for k, v in params.__dict__.items()},
        "n_marker_pixels": {c: int(len(v["rgb"])) for c, v in marker.items()},
        "n_background_pixels": int(len(bg["rgb"])),
        "blob": calibrate_blob(marker, bg, params),
        "paper": calibrate_paper(marker, params),
    }
    out_path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return data


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_THRESHOLDS_PATH, help="JSON file to write")
    ap.add_argument("--images-per-condition", type=int, default=CalibrationParams.images_per_condition)
    ap.add_argument("--seed", type=int, default=CalibrationParams.seed)
    a = ap.parse_args(argv)
    data = run(CalibrationParams(seed=a.seed, images_per_condition=a.images_per_condition), a.out)
    print(f"wrote {a.out}")
    for c in COLORS:
        print(f"  {c:7s} blob {data['blob'][c]}\n          paper {data['paper'][c]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
