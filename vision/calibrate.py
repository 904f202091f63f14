"""Calibrate the colour thresholds of both detector pipelines from sampled pixels and scored detections.

Run from the repository root::

    python -m vision.calibrate            # writes vision/color_thresholds.json (about 5 min)
    python -m vision.calibrate --check    # writes nothing; exit 1 if the committed file is not reproduced

Procedure (reproducible: fixed seeds, printed summary):

1. Two pixel sources, so that the thresholds are not tuned to one image model:

   * ``synth``: calibration photographs from the independent test generator
     (``tests/photo_synth.py``), seeds disjoint from those of the tests and
     the bench: every imaging condition of the paper, the paper's 6 m scene
     and the approach scene (20-300 m), with and without occlusion.
   * ``render``: frames of the project's renderer (``sim/camera``) for every
     scenario in ``scenarios/conditions/*.toml``, with the scenario's
     occlusion and with 40 % occlusion, on the glide path (20-250 m) and in
     the flare (2-5 m high, pitch 0-8 deg), with pose jitter from a seeded
     Generator (``vision/render_eval.py``); ground truth from the camera model.
     Needs OpenGL (``PYOPENGL_PLATFORM=egl``).

   The generator stays the held-out test: tests and benches use other seeds.
2. Sample pixels: marker pixels (inside the ground-truth marker masks of
   unoccluded images, eroded by one pixel where the marker is large enough)
   per colour, and background pixels (outside all dilated marker masks:
   floor, stains, white lines, shadows, glare, flare ghosts, occluders, sky,
   grass).
3. Blob pipeline, hue, per colour, in its (H, C, V) features (hue 0-255,
   chroma normalised by the local brightness, value; see
   ``vision.detector.color_features``): hue range = circular 2-98
   percentiles of the colour's marker pixels with S >= 60 (both sources with
   equal weight), overlaps between neighbouring colours split at their
   midpoint.
   The pixel criterion for the floors is computed and recorded
   (``pixel_criterion``: the (chroma, V) pair with the highest worst-source
   marker-pixel recall whose background acceptance rate is <= ``max_bg_rate``,
   an exhaustive search on cumulative 2-D histograms) but not used: a pixel
   rate cannot see what the detector's shape, border and contrast tests do
   to a blob, and its floors lost markers (blue 94 found 27 fewer of the
   bench's 300 paper-geometry images than 40; see vision/README.md).
3b. Blob pipeline, difference hue, per colour: for each fully visible marker of every calibration image (both
   sources) with 20 px or more inside its mask eroded by one pixel, the difference of its linear radiance from a
   3 px ring around it (the ring leaving out every marker's mask), medians per channel,
   d = L(marker) - L(ring) (``vision.detector.ring_difference``), where its chroma max(d) - min(d) is at least
   0.1 of the ring's brightest channel (a clipped marker's d has no hue); its hue
   (``vision.detector.difference_hue``) over both sources with equal weight, circular 0.5-99.5 percentiles,
   overlaps split at their midpoint (``difference_hue``; the markers counted in ``difference_markers``).  Light
   added over a marker and its ring alike cancels in d: ``TintedPaintParams`` classifies by it the blobs
   between the hue ranges (blue paint under a pink flare ghost reads purple) and relabels yellow detections on
   green paint.  The ground truth alone sets it, no detector run.
4. Blob pipeline, chroma floor, per colour, from detections: the detector
   (``vision.detector.MarkerDetector`` with its default parameters but
   the stages that repair large blobs off, :func:`mask_detector`; V floor 0)
   runs on every calibration image with each colour's chroma floor at
   each value of ``chroma_grid``; each source's recall curve (markers found /
   markers required, ``vision.evaluate``) is smoothed by a moving mean over
   ``recall_smoothing`` grid steps, and its plateau is the run of grid
   values around its maximum within ``recall_tolerance`` of it.  The floor
   is the middle of the range that lies on every source's plateau:

       plateau_s = [a_s, b_s], the run around argmax R_s with R_s(g) >= max R_s - tol
       sat_min = (max_s a_s + min_s b_s) // 2

   Below a plateau blobs merge with their surroundings, above it markers
   fragment and fade; both edges move with what the calibration images
   under-sample (far markers under glare have less chroma, moving the upper
   edge down), so the floor keeps the largest margin to both.  Taking the
   highest floor on the plateaus instead (fewest chance blobs) put green at
   36, at the edge of the renderer's plateau, and lost the detection range
   under glare (5 m markers 80 -> 20 m) and 40 % occlusion (vision/README.md).
   False detections are not scored: 412 images give 0-15 per colour and
   floor, too few to rank floors by.  One detector pass scores all four
   colours at one floor: each colour's masks, growth and tests read only its
   own range.
5. Blob pipeline, hue edges widened, from detections: a pixel percentile
   cuts off whole markers whose hue a condition moved (blue paint under a
   pink flare ghost reads purple, hue 167-179 against a range ending at
   165), and they are rare among the sampled pixels.  With the floors of
   step 4, each colour's upper edge (then, in a second series, each lower
   edge) is moved outward by each step of ``hue_widen_levels``, never past
   the middle of the gap to the neighbouring colour's pixel range, and the
   detector runs on every calibration image; per colour and side the edge
   kept is the one with the most

       found - false_weight * false      (summed over both sources)

   the narrowest of equals (``false_weight`` 1: the issue's "false
   detections matter as much as misses").  One pass moves one side of every
   colour at once: a colour's masks and tests read only its own range, but
   its hysteresis growth range stops at the middle of the gap to its
   neighbour's, which the neighbour's moved edge shifts (a small coupling,
   accepted for a quarter of the passes).  The curves are recorded in the
   file (``hue_widening``).
6. Paper pipeline, per colour, in the HSV of the normalised-RGB image: the
   2.5-97.5 percentile box of the colour's marker pixels in H, S and V (the paper
   "picked up the hue, saturation and value of each color in many lighting
   conditions"), ignoring marker pixels with S < 0.15 (gray or clipped white,
   whose hue is undefined); background pixels are not used, as in the paper.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from vision.detector import (COLORS, DEFAULT_THRESHOLDS_PATH, BlobParams, ColorRange, ColorThresholds,
                             DetectorParams, MarkerDetector, PaperColorRange, TintedPaintParams, color_features,
                             difference_has_hue, difference_hue, normalized_rgb, ring_difference)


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
    render_seed: int = 20240602     # pose jitter of the rendered frames (tests and benches use 0...999)
    render_distances_m: tuple[float, ...] = (20.0, 40.0, 80.0, 120.0, 180.0, 250.0)
    render_flare_frames: int = 2    # per scenario and occlusion state
    render_occlusions: tuple[float | None, ...] = (None, 0.4)   # None: the scenario file's own occlusion
    conditions_dir: str = "scenarios/conditions"
    chroma_grid: tuple[int, ...] = tuple(range(8, 113, 4))   # chroma floors tried (0-255 scale of the features)
    recall_tolerance: float = 0.02  # fraction of required markers, range 0-0.1: the recall curve's plateau
    recall_smoothing: int = 3       # grid steps of the moving mean of the recall curve, odd, range 1-7
    hue_widen_levels: tuple[int, ...] = (4, 8, 12, 16, 20, 24, 28)   # hue edge moves tried (0-255 scale; 28 is
                                    # 40 deg), each capped at the middle of the gap to the neighbouring colour
    false_weight: float = 1.0       # a false detection's cost in missed markers when an edge is widened (range 0-10)
    difference_pct: tuple[float, float] = (0.5, 99.5)   # percentiles of the difference hue range (step 3b)
    difference_min_px: int = 20     # px, range 1-10000: a marker's pixels (eroded as in step 2) for a difference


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


def sample_pixels(params: CalibrationParams, *, keep: list | None = None) -> tuple[dict, dict]:
    """Samples of marker pixels per colour and of background pixels.

    Each is a dict with ``rgb`` (N, 3) uint8 and ``feat`` (N, 3) uint8, the
    blob pipeline's (H, C, V) features computed on the whole image.  ``keep``,
    if given, receives each image and its ground truth as ``(image, truths)``.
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
        if keep is not None:
            keep.append((img, photo.markers))
        both = np.concatenate([img, color_features(img)], axis=2)
        _sample_truths(both, photo.markers, marker=marker, bg=bg, rng=rng, params=params, occluded=photo.occluded)
    return {c: _split(np.concatenate(v)) for c, v in marker.items()}, _split(np.concatenate(bg))


def _sample_truths(both: np.ndarray, truths, *, marker: dict, bg: list, rng: np.random.Generator,
                   params: CalibrationParams, occluded: bool) -> None:
    """Append marker pixels (unoccluded images only) and background pixels of one image."""
    H, W = both.shape[:2]
    near = np.zeros((H, W), np.uint8)
    for m in truths:
        x0, y0, x1, y1 = m.bbox
        near[y0:y1, x0:x1] |= m.mask.astype(np.uint8)
        if not occluded:
            mk = _sampled_mask(m.mask)
            marker[m.color].append(both[y0:y1, x0:x1][mk > 0])
    near = cv2.dilate(near, np.ones((9, 9), np.uint8))
    pix = both[near == 0]
    if len(pix) > params.bg_samples_per_image:
        pix = pix[rng.choice(len(pix), params.bg_samples_per_image, replace=False)]
    bg.append(pix)


def _sampled_mask(mask: np.ndarray) -> np.ndarray:
    """A ground-truth marker mask (bool, its bbox crop) as uint8 0/1, eroded by one pixel where it is 7 px or more
    across: the pixels a marker's colour is sampled from (its antialiased rim left out)."""
    mk = mask.astype(np.uint8)
    return cv2.erode(mk, np.ones((3, 3), np.uint8)) if min(mk.shape) >= 7 else mk


def _split(a: np.ndarray) -> dict:
    return {"rgb": a[:, :3], "feat": a[:, 3:]}


def sample_render_pixels(params: CalibrationParams, *, keep: list | None = None) -> tuple[dict, dict]:
    """Marker and background pixels of the project's renderer, every scenario in ``conditions_dir``
    (``keep`` as in :func:`sample_pixels`)."""
    from sim.camera.renderer import CameraRenderer        # lazy: needs OpenGL
    from sim.regression import scenario_files
    from sim.scenario import load_scenario
    from vision.render_eval import flare_state, frame_truths, glide_path_state
    root = Path(__file__).resolve().parents[1]
    files = scenario_files(root / params.conditions_dir)   # the scenarios, not the envelopes beside them
    if not files:
        raise FileNotFoundError(f"no scenario files in {root / params.conditions_dir}; run from a full checkout")
    rng = np.random.default_rng(params.render_seed)
    marker = {c: [] for c in COLORS}
    bg: list[np.ndarray] = []
    for f in files:
        for occ in params.render_occlusions:
            sc = load_scenario(f, overrides=() if occ is None else (f"imaging.occlusion={occ}",))
            with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(int(rng.integers(2**31)))) as r:
                states = [glide_path_state(sc, distance_m=d, rng=rng) for d in params.render_distances_m]
                states += [flare_state(sc, x_runway_m=float(rng.uniform(-10.0, 40.0)),
                                       height_m=float(rng.uniform(2.0, 5.0)), pitch_deg=float(rng.uniform(0.0, 8.0)),
                                       rng=rng) for _ in range(params.render_flare_frames)]
                for st in states:
                    fr = r.render(st)
                    img, truths = fr.image_rgb, frame_truths(sc, fr)
                    if keep is not None:
                        keep.append((img, truths))
                    both = np.concatenate([img, color_features(img)], axis=2)
                    _sample_truths(both, truths, marker=marker, bg=bg, rng=rng, params=params,
                                   occluded=sc.imaging.occlusion > 0.0)
    return {c: _split(np.concatenate(v)) for c, v in marker.items()}, _split(np.concatenate(bg))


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


def _equal_mix(arrays: list[np.ndarray], rng: np.random.Generator) -> np.ndarray:
    """Concatenate with the same number of rows from each array (subsampled to the smallest)."""
    n = min(len(x) for x in arrays)
    return np.concatenate([x[rng.choice(len(x), n, replace=False)] if len(x) > n else x for x in arrays])


def blob_hue_ranges(sources: dict[str, tuple[dict, dict]], params: CalibrationParams) -> dict[str, tuple[int, int]]:
    """Per colour: the integer hue range (lo, hi; lo > hi wraps through 0) from both sources, equal weight."""
    per_color = {}
    for color in COLORS:
        per_color[color] = []
        for marker, _ in sources.values():
            mh = marker[color]["feat"].astype(np.int32)
            per_color[color].append(mh[mh[:, 1] >= params.hue_sat_floor, 0].astype(float))
    return _hue_ranges(per_color, pct=params.hue_pct, rng=np.random.default_rng(params.seed))


def _hue_ranges(per_color: dict[str, list[np.ndarray]], *, pct: tuple[float, float],
                rng: np.random.Generator) -> dict[str, tuple[int, int]]:
    """Per colour: the integer circular percentile range ``pct`` (0-255 hues; lo > hi wraps through 0) of its hues
    from each source (``per_color``: colour -> one array per source), equal weight, overlaps split."""
    hues = {c: list(_circular_range(_equal_mix(arrays, rng), 256.0, pct)) for c, arrays in per_color.items()}
    _split_overlaps(hues, 256.0)
    return {c: (int(np.ceil(lo)) % 256, int(np.floor(hi)) % 256) for c, (lo, hi) in hues.items()}


def difference_hues(pairs: list, *, ring_px: int, min_px: int, min_relative_chroma: float) -> dict[str, np.ndarray]:
    """Per colour: the hue of each fully visible, scored marker's difference from its ring
    (``vision.detector.ring_difference`` and ``difference_hue``: the marker's mask, eroded by one pixel as the
    sampled pixels are where it is 7 px or more across, against a ring of ``ring_px`` around it that leaves out
    every marker's mask) over the ``(image, truths)`` pairs, where the eroded mask keeps ``min_px`` pixels and the
    difference has a hue: a chroma max(d) - min(d) of ``min_relative_chroma`` of the ring's brightest channel (as
    ``TintedPaintParams`` asks of a blob; a clipped or washed-out marker's d is near zero)."""
    out: dict[str, list[int]] = {c: [] for c in COLORS}
    for img, truths in pairs:
        H, W = img.shape[:2]
        # the markers whose bounding box lies in the frame
        framed = [t for t in truths if t.bbox[0] >= 0 and t.bbox[1] >= 0 and t.bbox[2] <= W and t.bbox[3] <= H]
        markers = np.zeros((H, W), np.uint8)
        for t in framed:
            x0, y0, x1, y1 = t.bbox
            markers[y0:y1, x0:x1] |= t.mask.astype(np.uint8)
        for t in framed:
            x0, y0, x1, y1 = t.bbox
            if not t.scored or t.visible_fraction < 1.0:
                continue
            mk = _sampled_mask(t.mask)
            if cv2.countNonZero(mk) < min_px:
                continue
            rd = ring_difference(img, blob=mk, x=x0, y=y0, ring_px=ring_px, exclude=markers)
            if rd is not None and difference_has_hue(*rd, min_relative_chroma=min_relative_chroma):
                out[t.color].append(difference_hue(rd[0]))
    return {c: np.asarray(v, float) for c, v in out.items()}


def difference_hue_ranges(images: dict[str, list], params: CalibrationParams
                          ) -> tuple[dict[str, tuple[int, int]], dict[str, dict[str, int]]]:
    """Per colour: the difference hue range (step 3b; lo > hi wraps through 0) from both sources, equal weight,
    and the number of markers each source gave it."""
    ring_px, min_chroma = BlobParams().ring_px, TintedPaintParams().min_relative_chroma
    per_src = {src: difference_hues(pairs, ring_px=ring_px, min_px=params.difference_min_px,
                                    min_relative_chroma=min_chroma) for src, pairs in images.items()}
    per_color = {c: [per_src[src][c] for src in images] for c in COLORS}
    counts = {c: {src: int(len(per_src[src][c])) for src in images} for c in COLORS}
    return _hue_ranges(per_color, pct=params.difference_pct, rng=np.random.default_rng(params.seed)), counts


def pixel_criterion(sources: dict[str, tuple[dict, dict]], hues: dict[str, tuple[int, int]],
                    params: CalibrationParams) -> dict:
    """Per colour: the cumulative marker-pixel recall and background rate of every (chroma, V) floor inside the
    colour's hue range, per source, and the pair with the best worst-source recall whose background rate is
    <= max_bg_rate in every source (recorded as ``pixel_criterion``; the floors come from detections)."""
    out = {}
    for color in COLORS:
        lo_i, hi_i = hues[color]

        def cum(hsv):
            # cumulative counts N(C >= c, V >= v) of the pixels inside the hue range
            m = _in_hue(hsv[:, 0], lo_i, hi_i)
            hist, _, _ = np.histogram2d(hsv[m, 1], hsv[m, 2], bins=256, range=[[0, 256], [0, 256]])
            return hist[::-1, ::-1].cumsum(0).cumsum(1)[::-1, ::-1]
        recs, fprs = {}, {}
        for name, (marker, bg) in sources.items():
            mh = marker[color]["feat"].astype(np.int32)
            bh = bg["feat"].astype(np.int32)
            recs[name] = cum(mh) / len(mh)
            fprs[name] = cum(bh) / len(bh)
        worst_rec = np.minimum.reduce(list(recs.values()))
        ok = np.logical_and.reduce([f <= params.max_bg_rate for f in fprs.values()])
        score = np.where(ok, worst_rec, -1.0)
        s_min, v_min = np.unravel_index(int(np.argmax(score)), score.shape)
        out[color] = dict(sat_min=int(s_min), val_min=int(v_min), recall=recs, background=fprs)
    return out


def detection_curves(images: dict[str, list], hues: dict[str, tuple[int, int]], params: CalibrationParams,
                     *, paper: dict[str, PaperColorRange]) -> dict:
    """Per colour and source: markers found and false detections at each chroma floor of ``chroma_grid``.

    ``images`` maps a source name to its ``(image, truths)`` pairs; returns
    ``{color: {source: {"found": [...], "false": [...], "required": n}}}``.
    """
    out = {c: {s: {"found": [], "false": [], "required": 0} for s in images} for c in COLORS}
    for g in params.chroma_grid:
        th = ColorThresholds(blob={c: ColorRange(hue_lo=lo, hue_hi=hi, sat_min=int(g), val_min=0)
                                   for c, (lo, hi) in hues.items()}, paper=paper, source="calibration")
        for c, per_src in _score_set(images, th).items():
            for src, (found, false, required) in per_src.items():
                out[c][src]["found"].append(found)
                out[c][src]["false"].append(false)
                out[c][src]["required"] = required
    return out


def recall_plateau(recall: np.ndarray, grid: tuple[int, ...], *, tolerance: float, smoothing: int) -> dict:
    """The plateau of a recall curve.

    R = moving mean of ``recall`` (fraction per grid value) over ``smoothing`` steps, the ends replicated;
    plateau = the run of grid values around argmax R with R >= max R - tolerance; returns
    ``{"plateau": [lowest, highest], "best_recall": max R}``.
    """
    r = np.asarray(recall, dtype=float)
    if r.shape != (len(grid),) or smoothing < 1 or smoothing % 2 == 0:
        raise ValueError(f"recall needs one value per grid point ({len(grid)}) and an odd smoothing >= 1, "
                         f"got {r.shape} and {smoothing}")
    k = smoothing // 2
    sm = np.convolve(np.pad(r, k, mode="edge"), np.ones(smoothing) / smoothing, mode="valid")
    i = int(np.argmax(sm))
    lo = hi = i
    while lo > 0 and sm[lo - 1] >= sm[i] - tolerance:
        lo -= 1
    while hi < len(grid) - 1 and sm[hi + 1] >= sm[i] - tolerance:
        hi += 1
    return {"plateau": [int(grid[lo]), int(grid[hi])], "best_recall": round(float(sm[i]), 4)}


def plateau_midpoint(plateaus: list[list[int]]) -> tuple[int, bool]:
    """floor = (max of the lowest values + min of the highest values) // 2: the middle of the range on every
    plateau; and whether that range is non-empty (if the plateaus do not overlap, the middle of the gap)."""
    lo, hi = max(p[0] for p in plateaus), min(p[1] for p in plateaus)
    return (lo + hi) // 2, lo <= hi


def calibrate_blob(sources: dict[str, tuple[dict, dict]], images: dict[str, list], params: CalibrationParams,
                   *, paper: dict[str, PaperColorRange]) -> tuple[dict, dict]:
    """Per colour: hue range from pixels, chroma floor from detections (the middle of the range on every source's
    recall plateau, V floor 0); returns the ``blob`` section and the detection curves."""
    hues = blob_hue_ranges(sources, params)
    pix = pixel_criterion(sources, hues, params)
    curves = detection_curves(images, hues, params, paper=paper)
    out = {}
    for color in COLORS:
        plateaus = {src: recall_plateau(np.asarray(v["found"]) / max(v["required"], 1), params.chroma_grid,
                                        tolerance=params.recall_tolerance, smoothing=params.recall_smoothing)
                    for src, v in curves[color].items()}
        g, overlap = plateau_midpoint([pk["plateau"] for pk in plateaus.values()])
        if not overlap:
            warnings.warn(f"{color}: the sources' recall plateaus {[pk['plateau'] for pk in plateaus.values()]} do "
                          f"not overlap; the chroma floor {g} lies between them (more chance blobs above the lower "
                          f"one): add calibration images of the source with the higher plateau", stacklevel=2)
        p = pix[color]
        out[color] = dict(hue_lo=hues[color][0], hue_hi=hues[color][1], sat_min=g, val_min=0, detection=plateaus,
                          pixel_recall={k: round(float(r[g, 0]), 4) for k, r in p["recall"].items()},
                          background_rate={k: float(f"{f[g, 0]:.3g}") for k, f in p["background"].items()},
                          pixel_criterion=dict(sat_min=p["sat_min"], val_min=p["val_min"]))
    return out, curves


def mask_detector(thresholds: ColorThresholds) -> MarkerDetector:
    """The detector the detection curves and the hue widening score: the default one with ``thresholds``, less the
    two stages that repair large blobs after the masks -- the splits of a passing blob merged with a patch of its
    hue (``SplitParams.merged_min_separation_dn`` and ``merged_min_darkness_separation_dn``, and for a blob whose
    outline is no ellipse ``SplitParams.box``) and the search
    relative to the surround around the markers found (``FrameSurroundParams``) -- and the relabelling of green and
    blue blobs by their channel order and by their clipping (``BlobParams.channel_order_pair``, which turns both
    off), which hands one colour's detections to
    the other, the overlap test (``OverlapParams``), which drops one colour's detection for another's, and the
    tinted-paint stage (``TintedPaintParams``: blobs between the ranges classified by their ring difference, and
    yellow read on green paint relabelled), whose gaps are the other colours' ranges and whose difference ranges
    step 3b sets from the ground truth alone.

    The thresholds set the colour masks, which must work at every range; those stages only take blobs of 40 px
    (the split) or 6 px semi-major (the search) and more.  Scored with them, the calibration credits them with the
    large markers at the edges of a range and widens or narrows the ranges that the far markers need: with the
    search, green 73-121 -> 73-113, red 244-10 -> 248-10 and floors +2, after which the closed loop acquired
    occluded_low_exposure and occluded_dark_gradient at 476-478 m instead of 575 m; with the split, blue hue_hi
    185 -> 169, red hue_lo 244 -> 240 and red's floor 26 -> 24 (fourteenth session, vision/README.md item 12).  The
    search also couples the colours (its box follows every colour's detections), where one pass must score each
    colour by its own range alone.

    Small blobs are tested against the noise as the closed loop tests them: with ``contrast_noise_k`` whatever
    their size (``BlobParams.small_contrast_noise_k`` applies only without a hint, and the loop always passes
    one).  The calibration scores its far markers without a hint; with the stricter multiple (on the noise term
    alone, as first written) it moved blue's floor 36 -> 34 and green's hue_hi 121 -> 117 and floor 24 -> 22,
    trading far markers against false detections as only the hint-free detector has to."""
    params = DetectorParams()
    return MarkerDetector(thresholds=thresholds, params=dataclasses.replace(
        params, split=dataclasses.replace(params.split, merged_min_separation_dn=math.inf,
                                          merged_min_darkness_separation_dn=math.inf,
                                          box=dataclasses.replace(params.split.box, enabled=False)),
        frame_surround=dataclasses.replace(params.frame_surround, enabled=False),
        overlap=dataclasses.replace(params.overlap, enabled=False),
        tinted=dataclasses.replace(params.tinted, enabled=False),
        blob=dataclasses.replace(params.blob, small_contrast_noise_k=params.blob.contrast_noise_k,
                                 channel_order_pair=())))


def _score_set(images: dict[str, list], thresholds: ColorThresholds) -> dict[str, dict[str, tuple[int, int, int]]]:
    """Per colour and source: (markers found, false detections, markers required) of the blob detector with
    ``thresholds`` over the ``(image, truths)`` pairs of each source."""
    from vision.evaluate import score_image
    det = mask_detector(thresholds)
    out: dict = {c: {} for c in COLORS}
    for src, pairs in images.items():
        found, false, required = dict.fromkeys(COLORS, 0), dict.fromkeys(COLORS, 0), dict.fromkeys(COLORS, 0)
        for img, truths in pairs:
            dets = det.detect(img)
            for c in COLORS:
                s = score_image([d for d in dets if d.color == c], truths)
                false[c] += s.n_false_positives
                for t, f in zip(truths, s.found):
                    if t.scored and t.color == c:
                        required[c] += 1
                        found[c] += int(f)
        for c in COLORS:
            out[c][src] = (found[c], false[c], required[c])
    return out


def widening_room(ranges: dict[str, tuple[int, int]]) -> dict[str, dict[str, int]]:
    """Per colour: how many hue levels its lower and its upper edge may move outward before they pass the middle
    of the gap to the nearest other colour's range on that side (ranges: (lo, hi), lo > hi wraps through 0)."""
    room = {c: {} for c in ranges}
    for c, (lo, hi) in ranges.items():
        up = min((o_lo - hi) % 256 for o, (o_lo, _) in ranges.items() if o != c)
        down = min((lo - o_hi) % 256 for o, (_, o_hi) in ranges.items() if o != c)
        room[c] = {"hue_lo": (down - 1) // 2, "hue_hi": (up - 1) // 2}
    return room


def best_edge(moves: list[int], found: list[int], false: list[int], *, false_weight: float) -> int:
    """The move with the most ``found - false_weight * false``; the smallest of equals."""
    if not (len(moves) == len(found) == len(false)) or not moves:
        raise ValueError(f"best_edge needs one found and one false count per move, got {len(moves)} moves, "
                         f"{len(found)} and {len(false)} counts")
    gain = [f - false_weight * x for f, x in zip(found, false)]
    best = max(gain)
    return min(m for m, g in zip(moves, gain) if g == best)


def widen_hue_edges(images: dict[str, list], ranges: dict[str, ColorRange], params: CalibrationParams,
                    *, paper: dict[str, PaperColorRange]) -> tuple[dict[str, ColorRange], dict]:
    """Step 5 of the module docstring: each colour's hue edges moved outward where detections say so; returns
    the new ranges and, per colour and side, the edges tried with their found and false counts (both sources)."""
    room = widening_room({c: (r.hue_lo, r.hue_hi) for c, r in ranges.items()})
    out = dict(ranges)
    record: dict = {c: {} for c in COLORS}
    for side, sign in (("hue_hi", 1), ("hue_lo", -1)):
        moves = (0,) + tuple(params.hue_widen_levels)
        tried = {c: {"move": [], "edge": [], "found": [], "false": []} for c in COLORS}
        for m in moves:
            capped = {c: min(m, room[c][side]) for c in ranges}
            moved = {c: dataclasses.replace(r, **{side: (getattr(r, side) + sign * capped[c]) % 256})
                     for c, r in ranges.items()}
            th = ColorThresholds(blob=moved, paper=paper, source="calibration")
            scores = _score_set(images, th)
            for c in COLORS:
                mc = capped[c]
                if tried[c]["move"] and tried[c]["move"][-1] == mc:
                    continue                     # capped: the same edge as the previous move
                tried[c]["move"].append(mc)
                tried[c]["edge"].append(getattr(th.blob[c], side))
                tried[c]["found"].append(sum(f for f, _, _ in scores[c].values()))
                tried[c]["false"].append(sum(x for _, x, _ in scores[c].values()))
        for c in COLORS:
            t = tried[c]
            keep = best_edge(t["move"], t["found"], t["false"], false_weight=params.false_weight)
            out[c] = dataclasses.replace(out[c], **{side: t["edge"][t["move"].index(keep)]})
            record[c][side] = {"edge": t["edge"], "found": t["found"], "false": t["false"]}
    return out, record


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


THRESHOLD_KEYS = ("hue_lo", "hue_hi", "sat_min", "val_min")


def run(params: CalibrationParams) -> dict:
    """The calibration file's contents (pixels sampled, detections scored; minutes: it renders and detects)."""
    images: dict[str, list] = {"synth": [], "render": []}
    sources = {"synth": sample_pixels(params, keep=images["synth"]),
               "render": sample_render_pixels(params, keep=images["render"])}
    # the paper pipeline stays calibrated as in the paper (its own photographs: the generator's paper scene)
    paper = calibrate_paper(sources["synth"][0], params)
    paper_ranges = {c: PaperColorRange(**v) for c, v in paper.items()}
    blob, curves = calibrate_blob(sources, images, params, paper=paper_ranges)
    difference, n_difference = difference_hue_ranges(images, params)
    widened, widening = widen_hue_edges(images, {c: ColorRange(**{k: b[k] for k in THRESHOLD_KEYS})
                                                 for c, b in blob.items()}, params, paper=paper_ranges)
    for c in COLORS:
        blob[c]["pixel_hue"] = [blob[c]["hue_lo"], blob[c]["hue_hi"]]
        blob[c]["hue_lo"], blob[c]["hue_hi"] = widened[c].hue_lo, widened[c].hue_hi
        blob[c]["difference_hue"] = list(difference[c])
        blob[c]["difference_markers"] = n_difference[c]
    return {
        "source": "python -m vision.calibrate (tests/photo_synth.py and the project's renderer, "
                  "scenarios/conditions/*.toml, approach and flare)",
        "params": {k: (list(v) if isinstance(v, tuple) else v) for k, v in params.__dict__.items()},
        "n_images": {name: len(v) for name, v in images.items()},
        "n_marker_pixels": {name: {c: int(len(v["rgb"])) for c, v in m.items()} for name, (m, _) in sources.items()},
        "n_background_pixels": {name: int(len(bg["rgb"])) for name, (_, bg) in sources.items()},
        "blob": blob,
        "paper": paper,
        "detection_curves": curves,
        "hue_widening": widening,
    }


def differences(new: dict, committed: dict) -> list[str]:
    """The thresholds (blob hue range and floors, paper box) in which two calibration files differ."""
    out = []
    for c in COLORS:
        for k in THRESHOLD_KEYS:
            a, b = new["blob"][c][k], committed.get("blob", {}).get(c, {}).get(k)
            if a != b:
                out.append(f"blob {c} {k}: {b} -> {a}")
        a, b = new["blob"][c]["difference_hue"], committed.get("blob", {}).get(c, {}).get("difference_hue")
        if a != b:
            out.append(f"blob {c} difference_hue: {b} -> {a}")
        if new["paper"][c] != committed.get("paper", {}).get(c):
            out.append(f"paper {c}: {committed.get('paper', {}).get(c)} -> {new['paper'][c]}")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_THRESHOLDS_PATH, help="JSON file to write (or to check)")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if the thresholds differ from those in --out")
    ap.add_argument("--images-per-condition", type=int, default=CalibrationParams.images_per_condition)
    ap.add_argument("--seed", type=int, default=CalibrationParams.seed)
    a = ap.parse_args(argv)
    data = run(CalibrationParams(seed=a.seed, images_per_condition=a.images_per_condition))
    for c in COLORS:
        b = data["blob"][c]
        plateaus = ", ".join(f"{src} {d['plateau']} best recall {d['best_recall']}" for src, d in b["detection"].items())
        print(f"  {c:7s} blob hue {b['hue_lo']}-{b['hue_hi']} (pixels {b['pixel_hue'][0]}-{b['pixel_hue'][1]}) "
              f"chroma >= {b['sat_min']} (plateaus {plateaus}; "
              f"pixel criterion {b['pixel_criterion']['sat_min']})")
    if a.check:
        if not a.out.is_file():
            print(f"{a.out}: no calibration file to check against; run without --check to write it", file=sys.stderr)
            return 2
        committed = json.loads(a.out.read_text(encoding="utf-8"))
        diff = differences(data, committed)
        for line in diff:
            print("  differs: " + line)
        if not diff and (data["detection_curves"] != committed.get("detection_curves")
                         or data["hue_widening"] != committed.get("hue_widening")):
            # the floors stand, but the record beside them is not this detector's (tests/test_vision_calibrate.py
            # checks the floors against the recorded curves)
            print(f"{a.out}: the recorded detection or hue-widening curves differ from this detector's; rerun without "
                  "--check to rewrite them")
        print(f"{a.out}: " + ("reproduced" if not diff else f"{len(diff)} thresholds differ; rerun without --check "
                              "to rewrite it, then rerun the detector bench and `autoland check`"))
        return 1 if diff else 0
    a.out.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
