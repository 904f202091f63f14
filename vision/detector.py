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
      windows around them are searched.  A predicted marker no colour mask
      gave a blob for is looked for once more by its colour relative to its
      surround (linear radiance minus the local median), where an additive
      cast such as a lens-flare ghost cancels (:class:`SurroundParams`).
    * Without predictions, a colour no blob was found for is looked for the
      same way around the markers that were found (:class:`FrameSurroundParams`).
"""
from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import cv2
import numpy as np
from scipy.special import ndtri

from sim.messages import MarkerDetection
from vision.camera_model import srgb_decode_lut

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
    # per colour, the hue range (0-255, as ``blob``'s; chroma and value floors 0) of its paint's difference from
    # its ring, d = L(marker) - L(ring) in linear radiance (:func:`ring_difference`; ``python -m vision.calibrate``
    # step 3b): what :class:`TintedPaintParams` classifies by.  Empty: that stage cannot run.
    difference: dict[str, ColorRange] = field(default_factory=dict)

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
            difference = {c: ColorRange(hue_lo=int(data["blob"][c]["difference_hue"][0]),
                                        hue_hi=int(data["blob"][c]["difference_hue"][1]), sat_min=0, val_min=0)
                          for c in COLORS}
        except KeyError as exc:
            raise ValueError(f"{path}: missing key {exc}; regenerate it with `python -m vision.calibrate`") from None
        return cls(blob=blob, paper=paper, source=str(data.get("source", "")), difference=difference)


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
class LowContrastParams:
    """A grown blob under BlobParams.min_sat_contrast (but above the feature's noise terms) that still passes.

    A marker washed out by a glare veil, a light gradient, a flare halo or motion blur keeps its shape while its
    ring contrast falls under the fixed floor of 20 (bench_detector paper set, seed 0: for 26 of its 57 misses the
    marker's blob failed the contrast test, most of them of the marker's size and shape at 12-20).  In that
    band it passes where its paint still absorbs light: the median of min(R, G, B) over the blob lies
    ``min_darkening_dn`` below the ring's, where an additive ghost only lifts it (medians, as a ring that takes in
    white paint or a shadow's edge moves its mean: a green ghost between two threshold bars read +33 by the means,
    -3 by the medians).  Measured on seeds 0-2 (all three used; nothing held out), the band's grown blobs that
    reached this test: markers -3 to +72 (all but two at +5 or more), the others (ghosts, a green marker read as
    yellow, shadow edges) at most +3.  The other limits keep out what the band let in on the way to this choice:
    a blob of the calibrated mask (a dark green occluder box; a green ghost on a shadow's edge), an occluder box
    of the marker's hue merged with it (two Otsu classes of its chroma 52-66 levels apart, washed-out markers
    2-33), a blurred occluder box (0.86-0.89 of its rotated bounding box, the band's markers 0.54-0.85), boxes of
    66-100 px semi-major (the markers 6-59 px), and red and yellow, whose band held red lens ghosts (5 of the 8
    false positives the first version added) and dry-grass patches on the approach images
    (tests/test_vision_detector.py::test_noise_specks_on_coloured_terrain_are_not_markers: 10 -> 15).
    A blob whose outline lies on its moment ellipse (item 17's test, EllipticalOutlineParams.outline) passes from
    ``elliptical_min_sat_contrast`` (twenty-ninth session): dark paint on a brightly lit floor is divided by the
    floor's brightness, and plainly visible discs under a light gradient read 9-12 (generator paper set 7's image
    200: a green disc of 25 px, 93 / 128 / 96 DN on 150 / 159 / 173, at 11.3 against a noise floor of 8.2).
    ``min_sat_contrast`` and ``elliptical_min_sat_contrast`` both at inf turn the band off.
    """

    min_sat_contrast: float = 12.0  # ring contrast (0-255 chroma feature) at least this (range 0-20),
    elliptical_min_sat_contrast: float = 9.0  # or this where the blob's outline is an ellipse (item 17's
                                    # EllipticalOutlineParams.outline; range 0-20; min_sat_contrast: off; twenty-ninth
                                    # session, vision/README.md Detector item 13: 7 gave more markers but moved two
                                    # found centres farther off)
    min_area_px: int = 60           # px, range 0-10000: the blob at least this large
    fill_lo: float = 0.80           # area / (pi a b) of the moment ellipse within [fill_lo, fill_hi] (range 0-2;
    fill_hi: float = 1.15           # BlobParams' band is 0.72-1.25)
    min_darkening_dn: float = 4.0   # the median of min(R, G, B) over the blob at least this far below the ring's
                                    # (8-bit levels; range 0-50)
    max_semi_major_frac: float = 0.1  # semi-major at most this fraction of the image width (range 0-1)
    max_rect_like: float = 0.84     # share of its rotated bounding box (+1 px) at most this (range 0-1; the ellipse's
                                    # pi/4 = 0.785; BlobParams.max_rect_like 0.90 for every blob)
    max_class_separation_dn: float = 40.0  # the means of its chroma's two Otsu classes at most this far apart
                                    # (0-255; inf: no test)
    colors: tuple[str, ...] = ("blue", "green")   # the colours it applies to (any of COLORS)
    grown_only: bool = True         # only grown blobs (HysteresisParams); False: calibrated-mask blobs too


@dataclass(frozen=True)
class OutlineShapeParams:
    """Which blobs have an elliptical outline (:func:`elliptical_outline`): the contrast test's fewer noise sigmas
    (:class:`EllipticalOutlineParams`) and lower floor (:class:`LowContrastParams`), and the frame-surround
    search's lower ratios (:class:`FrameSurroundParams`, :class:`VeiledPaintParams`) each hold one."""

    min_area_px: int = 300          # px, range 0-100000: only blobs at least this large ...
    max_radius_spread: float = 0.09  # ... whose outline's radius spread (:func:`outline_radius_spread`; a
                                    # pixelised disc 0.01-0.05, a square 0.10, a half disc 0.15; range 0-1) is at
                                    # most this (0.13 for both uses, tried in the twenty-eighth session, gave two
                                    # false rescues on the paper sets 0-29) ...
    smooth_fraction: float = 0.04   # ... taken of the outline radius's moving mean over this fraction of the
                                    # outline's points (range 0-0.2; 0: off, as until the twenty-ninth session;
                                    # vision/README.md Detector item 17)


@dataclass(frozen=True)
class EllipticalOutlineParams:
    """A blob whose outline is an ellipse needs fewer noise sigmas.

    The noise terms of BlobParams' contrast test are per pixel: a blob that the chroma threshold cuts out of
    pure noise has a ring contrast of 2-3 of them, and a ragged outline.  A blob of hundreds of pixels whose
    outline lies on its own moment ellipse (:func:`outline_radius_spread`) is not cut out of noise: its mean
    over the blob is many times quieter than one pixel.  In low exposure and under noise the per-pixel terms
    (the quantisation and JPEG chroma errors that the normalisation amplifies in dark pixels) reach 40-60 levels
    of the chroma feature, and markers of 500-1700 px with a ring contrast of 0.8-1.0 of them failed
    (bench_detector paper sets, seeds 0-4: 13 of the blue and green markers missed under low exposure and
    noise).  What else reaches that band is ellipse-shaped less often than a disc: the coloured occluder
    boxes (a square's outline reaches 1.22 and 0.87 of its moment ellipse's radius: spread 0.10 and up; a box
    that fills its rotated rectangle is the box test's, ``BlobParams.max_rect_like``) and small noise blobs
    (under 150 px).  The fixed floor ``BlobParams.min_sat_contrast`` still applies.  Two sigmas since the
    twenty-eighth session (three before; vision/README.md Detector item 17).

    Item 25: under noise and low exposure the threshold cuts a marker's outline ragged over several pixels
    (smoothed spreads 0.09-0.23 for the markers of 400-2000 px missed there on the generator paper sets 0-29, most
    at 1.5-3.8 of the per-pixel sigmas), past ``outline``'s 0.09, where a view of a square also lies (0.10).  What a
    square has and a ragged disc has not is corners: its radius round the moment ellipse peaks four times
    (:func:`outline_corner_amplitude`).  So a blob of ``large.min_area_px`` or more whose spread is at most
    ``large.max_radius_spread``, which fills ``large_min_fill`` of its moment ellipse and whose corner amplitude is
    at most ``large_max_corner_amplitude`` needs the same fewer sigmas.

    Item 28: the fewer sigmas were granted only where the contrast fell short of the frame's noise term; a blob
    that passed it at full sigmas then met the local noise test (``BlobParams.local_noise_margin_px``) at full
    sigmas too.  A marker in a shadow under heavy noise stands 4 sigmas above the frame's noise and under 4 of its
    darker surround's (generator paper set 25 image 298: a green disc of 557 px, outline spread 0.05, contrast
    29.3 against 28.3 and 34.9).  With ``local_noise_relief`` the outline grants them in either test.
    """

    outline: OutlineShapeParams = field(default_factory=OutlineShapeParams)  # blobs with an elliptical outline ...
    contrast_noise_k: float = 2.0   # ... need this many noise sigmas in both noise tests instead of
                                    # BlobParams.contrast_noise_k, and min_raw_contrast_dn scaled alike (range 0-10;
                                    # BlobParams.contrast_noise_k: off)
    large: OutlineShapeParams = OutlineShapeParams(min_area_px=400, max_radius_spread=0.16)   # and blobs this
                                    # large whose outline is this close to an ellipse ...
    large_min_fill: float = 0.88    # ... that fill this much of their moment ellipse (range 0-1.12; larger: off)
    large_max_corner_amplitude: float = 0.10   # ... and have no corners: outline_corner_amplitude at most this
                                    # (range 0-1; views of a square 0.138-0.142, pixelised ellipses 0.002-0.022;
                                    # 0.11 let a box 91 % over a marker, cut by a line, through at 0.102)
    local_noise_relief: bool = True   # the fewer sigmas in the local noise test too where the blob passed the
                                    # frame's noise at BlobParams.contrast_noise_k and fails its surround's (False:
                                    # only where it failed the frame's, until the thirty-fifth session; Detector
                                    # item 28: generator sets 0-47, 9 markers found, nothing lost or added)


@dataclass(frozen=True)
class BlobParams:
    """Shape and contrast tests of the blob pipeline."""

    min_area_px: int = 5            # smallest blob (a 5 m marker at ~250 m on a 6 deg path is ~8 x 1 px)
    max_area_frac: float = 0.15     # largest blob as a fraction of the image area
    fill_lo: float = 0.72           # area / (pi a b) of the moment ellipse: 1 for an ellipse,
    fill_hi: float = 1.25           # 0.95 for a half disc; tiny pixelised ellipses reach ~1.2
    min_axis_ratio: float = 0.04    # minor / major (a ground circle at 2.3 deg elevation)
    max_rect_like: float = 0.90     # reject if the blob fills its rotated bounding box more than this: ellipse
                                    # and half disc pi/4, rectangle 1 (contour rect grown by one pixel)
    min_rect_minor_px: float = 4.0  # ... tested only where the semi-minor axis has this many pixels (small
                                    # pixelised ellipses are boxy; at 100 m a 5 m marker is 25 x 4 px)
    min_semi_major_px: float = 2.5  # px, range 0-10: without a hint (a plain photograph) a blob needs this
                                    # semi-major axis; below it a marker's shape cannot be told from a noise speck's
                                    # (bench_detector paper sets, seeds 0 and 1: 4 of the 20 false positives were
                                    # specks of 1.7-2.2 px in dark frames, and no marker found was under 2.9 px).
                                    # With the camera and attitude the expected ground-disc shape tests such blobs
                                    # instead (a far marker is flat, a speck round), so acquisition keeps its range
    ring_px: int = 3                # width of the ring around a blob for the contrast test
    min_sat_contrast: float = 20.0  # mean chroma (0-255) inside minus mean chroma of the ring, at least ...
    contrast_noise_k: float = 4.0   # ... and at least this many times the chroma feature's own noise (robust, see
                                    # chroma_noise_dn): a blob cut out of pure noise by the chroma threshold has a
                                    # ring contrast of 2-3 noise sigmas (measured on the generator's noise images);
                                    # the noise is measured over the frame, where the feature's divisor (the local
                                    # brightness) is typical (its median), and scaled by median / the ring's mean
                                    # divisor where the ring is darker: the feature divides the same sensor noise
                                    # by less there (blue specks in dark shadows were 93 of the paper set's 147
                                    # false positives, bench_detector --seed 0 at d354148)
    min_raw_contrast_dn: float = 10.0  # ... and in the chroma's own 8-bit levels (the contrast times the ring's
                                    # divisor / ref_level) at least this: in dark pixels the normalisation
                                    # amplifies the quantisation and JPEG chroma errors of a few levels (the
                                    # low-exposure false positives: 3-11 levels; markers' raw chroma 22 and up
                                    # at the 1st percentile, bar slivers of occluded markers)
    small_semi_major_px: float = 4.0  # px, range 0-10: without a hint, a blob whose semi-major axis is under this ...
    small_contrast_noise_k: float = 5.0  # ... needs this many noise sigmas instead of contrast_noise_k (range 4-10),
                                    # in both noise tests, and min_raw_contrast_dn scaled alike: the fewer its
                                    # pixels, the more often the chroma threshold cuts a blob of this contrast out of
                                    # pure noise.  bench_detector paper sets, seeds 0-4: 12 of the 43 false positives
                                    # had semi-majors under 4 px, 11 of them at 1.0-1.4 x the noise floor, against
                                    # the 2 markers found there at 1.3 and 2.5 x (the markers found at the paper
                                    # geometry are larger); of the approach sets' 29 markers found under 4 px, 3 lay
                                    # under 1.25 x.  The closed loop always has the hint
    local_noise_margin_px: int = 16  # ... and at least contrast_noise_k times the chroma noise measured around the
                                    # blob (px; within this many pixels of its box, outside the blob and its ring;
                                    # 0: off; range 0-64): the feature's noise depends on the surface's
                                    # own colour (max - min of three noisy channels is compressed near gray), so over
                                    # coloured terrain it exceeds the frame's (dim olive grass: 9.4-10.5 against 6.3,
                                    # 19 yellow specks in one approach image of bench_detector --seed 1)
    local_noise_quantile: float = 0.25  # ... read off this quantile of the surround's |differences| (0-1): a lower
                                    # one reads its quieter part (renderer noise condition, 188 m: a green marker
                                    # 10 px from the yellow one, noise 10.5 from the median, 8.9 from the lower
                                    # quartile, its contrast between 4x each)
    coverage_weighted_centre: bool = True  # the reported centre weights each blob pixel by the share of it the
                                    # marker covers, from its chroma between the ring's and the blob interior's
                                    # (_coverage_weighted_centre; False: the binary centroid).  Rendered glide-path
                                    # frames, nominal scenario, 8 jittered frames per distance, attitude-aided fix,
                                    # along-track rms error binary -> weighted: 30 m 0.16 -> 0.10, 60 m 0.11 -> 0.08,
                                    # 100 m 0.43 -> 0.19, 200 m 4.0 -> 2.4, 300 m 3.5 -> 1.4, 400 m 7.1 -> 4.2,
                                    # 500 m 9.8 -> 5.3 m
    border_margin_px: int = 1       # blobs within this of the image border are cut: their centre is biased,
                                    # so they are rejected (counted in MarkerDetector.last_rejected_border)
    lift_test_colors: tuple[str, ...] = ("red",)  # blobs of these colours ...
    max_min_lift_dn: float = 4.0    # ... whose mean min(R, G, B) stands more than this (0-255; range 0-50; inf:
                                    # off) above their ring's are light, not paint: red paint absorbs green and blue
                                    # below any road surface's level, where a red or pink lens-flare ghost adds
                                    # some of both to the surface under it.  bench_detector paper sets, seeds
                                    # 0/1/2: the red ghosts taken for markers lifted it 4.1-16.2 (11 of 42 false
                                    # positives), no red marker found lifted it more than 3.6; on the approach sets
                                    # one red marker of 678 found did (6.2 over dark asphalt in dim light).  Not
                                    # for every colour: yellow paint is brighter than dark asphalt in every
                                    # channel (lifts of 5-23 there); grown blobs pass HysteresisParams'
                                    # darkening test instead
    max_min_lift_over_ring_q75_dn: float = 0.25  # min(R, G, B) levels (0-50; inf: off): ... or whose median min
                                    # channel stands more than this above the 75th percentile of their ring's (not
                                    # for grown blobs: a grown ghost merged with a marker is the merged split's).  A
                                    # mean lets a ghost whose lift is small on average through; paint is darker than
                                    # most of its surround in its darkest channel, light added over the floor is not.
                                    # Generator sets 0-14 (4500 paper, 1500 approach images; 10-14 held out): 11
                                    # red ghosts fewer, no marker lost (red markers found lie 0 and up; at 0.5 a dim
                                    # approach marker went)
    max_min_lift_over_ring_median_dn: float = 3.0  # min(R, G, B) levels (0-50; inf: off): ... or, where the
                                    # blob has an interior (semi-minor at least lift_median_min_semi_minor_px),
                                    # whose median min channel stands more than this above the ring's median (not for
                                    # grown blobs either).  A soft ghost's ring lies in its own halo, whose upper
                                    # quartile reaches the ghost's level: the red ghosts the q75 test let through
                                    # stood 4-8 above the ring's median, the red calibrated-mask blobs of markers
                                    # found with such an interior 3 and more below it (paper sets 0-4)
    lift_median_min_semi_minor_px: float = 6.0  # px (range 0-50): a thinner blob is mostly its blurred edge, whose
                                    # median takes in the ring's level (an approach marker merged with a ghost, 4 px
                                    # thick after the blur, stood 5.5 above)
    grown_lift_median_dn: float = 3.0  # min(R, G, B) levels (0-50; inf: off): a grown blob of lift_test_colors
                                    # with an interior (semi-minor at least grown_lift_min_semi_minor_px) whose
                                    # median min channel stands more than this above its ring's median is light
                                    # added over the surface (a lens ghost's halo, which the loose mask takes in
                                    # whole), with or without paint under it: it stands only as the best part of
                                    # its darker min-channel class (grown_lift_core_separation_dn), the paint, and
                                    # without one it is dropped with the calibrated-mask blobs inside it.  Paper
                                    # sets 0-14: 7 false detections fewer, 2 markers more, 2 markers' centres
                                    # 13-23 px -> 0.8-4.9 px off (merged with a ghost), none lost
    grown_lift_min_semi_minor_px: float = 8.0  # px (range 0-50): lift_median_min_semi_minor_px's interior, and 2
                                    # px more for the loose mask's outline, further out in the blurred edge (a
                                    # red marker's 14 %-visible sliver beside a dark occluder, 6.9 px thick and 10
                                    # above its ring's median there, stays)
    grown_lift_core_separation_dn: float = 20.0  # min-channel levels (0-255): the darker Otsu class at least this
                                    # far below the lighter for it to be tested as the paint under the light (a
                                    # red marker under a pink ghost: 39-45 apart; a plain ghost's part fails the
                                    # contrast test against the ghost around it)
    faint_margin: float = 3.0       # chroma feature levels (0-255; 0: off): a blob of lift_test_colors with an
                                    # interior (semi-minor at least lift_median_min_semi_minor_px), grown or not,
                                    # whose ring contrast lies less than this above the contrast floor it passed ...
    faint_min_absorbed_dn: float = 4.0  # min(R, G, B) levels (0-255): ... and whose median min channel lies less
                                    # than this below its ring's median is light, as grown_lift_median_dn's blobs
                                    # are: it stands only as its darker min-channel class's best part.  Where its
                                    # chroma barely passes, paint must show that it absorbs (LowContrastParams'
                                    # 4 levels).  Generator sets 0-14: the red false detections of 6 px semi-minor
                                    # and up within 3 of the floor absorbed -1 to 0.5 (lens ghosts), the red
                                    # markers found there 7 and more
    pale_margin: float = 15.0       # chroma feature levels (0-255; 0: off): ... and one within this of the floor,
                                    # with a semi-minor of at least pale_min_semi_minor_px, ...
    pale_min_absorbed_dn: float = 1.0  # min(R, G, B) levels: ... that does not absorb even this much is light too.
                                    # Paper sets 0-14: 8 of the 16 red false detections of 6 px semi-minor and up
                                    # left by the faint test absorbed nothing (-3 to 0) within 15 of the floor
    pale_min_semi_minor_px: float = 9.0  # px (range 0-50): motion-blurred approach markers 7-9 px thick barely
                                    # absorb in their median (one at 7.4 px, 0 levels, on the sets 0-14); the paper
                                    # sets' ghosts there were 9 px and up
    low_contrast: LowContrastParams = LowContrastParams()   # the band under min_sat_contrast that large,
                                    # absorbing blobs may still pass
    elliptical: EllipticalOutlineParams = EllipticalOutlineParams()   # fewer noise sigmas for large blobs
                                    # with an elliptical outline
    channel_order_pair: tuple[str, ...] = ("green", "blue")  # two colours whose paints keep one channel order
                                    # (green paint's G at least its B, blue paint's B at least its G: generator
                                    # hues 108-150 and 205-232 deg; a gain, a clip or a white veil keeps the
                                    # order): a detection of one whose blob has the other's channel ahead in ...
    channel_order_ratio: float = 1.25  # ... at least this many times as many pixels as its own (range 1-10) ...
    channel_order_min_frac: float = 0.2  # ... and in at least this share of its pixels (range 0-1) is relabelled
                                    # the other (count "relabelled"; () off).  Under high exposure both paints
                                    # clip toward cyan (180 deg), between the calibrated hue ranges, where the
                                    # loose ranges of hysteresis growth meet: bench_detector paper set seed 0
                                    # image 40, a blue marker read as green (B ahead in 54 % of its pixels, G in
                                    # 7 %).  Ratios 1.5-2 relabel the same 3 blobs in the ten sets of seeds 0-4, 3
                                    # one fewer; on the sets 0-29, 1.5 one more and 1.25 two more, each a blue
                                    # marker whose blob's rim (G ahead over an olive floor) outvoted its core at 2
                                    # (vision/README.md item 15)
    clip_dn: int = 250              # 8-bit level (range 1-255) from which a channel counts as clipped, for ...
    clipped_pair_min_frac: float = 0.5  # ... a detection of one colour of channel_order_pair whose pixels have
                                    # both paints' channels clipped in at least this share (range 0-1; > 1 off):
                                    # it is relabelled the other where another detection of its colour in the
                                    # frame has the other paint's channel clipped in at most ...
    clipped_pair_witness_max_frac: float = 0.1  # ... this share of its pixels (range 0-1; count
                                    # "relabelled_clipped").  Under that exposure the paint of its colour does not
                                    # clip the other's channel, so a blob that clips it is the other paint:
                                    # generator paper sets 0-29, the 6 green detections of blue markers read cyan
                                    # [126-184, 253-255, 253-255] beside a green marker with no blue pixel clipped;
                                    # the 3 cyan-clipped green markers had no other green detection (item 19)


@dataclass(frozen=True)
class EllipseCheckParams:
    """Accept a blob only if its moment ellipse agrees with the ground disc expected from the hint's geometry.

    The expected shape (minor/major ratio, major-axis direction) follows from
    the camera model and attitude alone (a ground disc's image at a given pixel
    has a shape independent of the height; only its size scales with 1/height);
    the expected size comes from ``PredictedMarker.radius_px``.
    """

    minor_lo: float = 0.40          # measured semi-minor / expected (a 60 % occluded far half shortens it)
    minor_hi: float = 1.6
    minor_abs_px: float = 1.0       # ... plus this absolute slack (pixelisation, blur of 1-2 px tall blobs)
    angle_tol_deg: float = 12.0     # major-axis direction, plus atan(1 px / semi-major) for small blobs
    round_ratio: float = 0.7        # above this expected ratio the direction is not tested (near circles)
    major_lo: float = 0.55          # measured semi-major / predicted radius_px (navigation error, occlusion)
    major_hi: float = 1.8


@dataclass(frozen=True)
class HysteresisParams:
    """Blob growth from the calibrated mask (hysteresis): each connected component of a looser mask (lower
    chroma, wider hue) that holds a pixel of the calibrated mask is tested as one blob; where it fails a test,
    the calibrated mask's own blobs inside it are tested as before."""

    enabled: bool = True
    chroma_frac: float = 0.7        # looser chroma threshold: this fraction of the colour's sat_min
    hue_pad: int = 10               # hue range widened by this many levels (0-255) on each side, never past the
                                    # middle of the gap to the neighbouring colour's range
    seed_core_px: int = 3           # growth starts only from pixels of the calibrated hue range at the looser chroma
                                    # with this square all such (a solid core: noise specks and 1-2 px tall far
                                    # markers do not grow). The looser chroma in the seeds (the calibrated one
                                    # before): veiled and pastel markers (glare, light gradient, lens flare) whose
                                    # chroma feature fell under the calibrated threshold in most pixels; paper set
                                    # 1112 -> 1122 (seed 0) and 1077 -> 1087 (seed 1) of ~1196 markers, false
                                    # positives 11 -> 10 and 15 -> 15; approach 193 -> 202 and 186 -> 191 of ~367,
                                    # 7 -> 9 and 32 -> 30
    clipped_val_dn: int = 250       # pixels this bright (V = the max channel, after the pre-blur) seed growth with
                                    # the loose hue range and the calibrated chroma (256: off)
    min_darkening_dn: float = 1.0   # a grown blob's mean min(R, G, B) must lie this far below its ring's: paint
                                    # absorbs the other channels, an additive flare ghost (which the looser mask
                                    # grows to its whole soft disc) only lifts them (measured on the paper set:
                                    # ghosts -12..-5, markers +1.7 and up; on the dark approach asphalt paint can
                                    # be brighter in every channel, so this is not a test for every blob)


@dataclass(frozen=True)
class BoxMergeParams:
    """A marker merged with a box of its hue: a passing blob whose outline is no ellipse, split at closer classes
    where its part is one (vision/README.md, Detector item 22).

    An occluder tinted toward a marker's hue (the generator's boxes: any hue at saturation up to 0.3) passes the
    colour's floor beside the marker's visible paint, and the two form one blob 1.5-3 times the marker's size,
    centred between them: a false detection and a miss.  Their chroma classes lie 12-40 levels apart, where the
    lit and shaded sides of one marker lie too (item 12's 40 levels spare those).  The outlines tell them apart:
    a marker's own blob has the outline of an ellipse, or of a part of one cut by an occluder's edge, whose
    saturated part is a piece of it; a box beside a disc has a box's corners, and its saturated part is the disc.
    So a blob that passed and whose outline is no ellipse (radius spread at least ``min_blob_radius_spread``)
    is split by its chroma (or its min channel) at these lower separations, and the part is taken only where its
    own outline is an ellipse (``part_outline``); where item 12's own limits split it, its part needs no more."""

    enabled: bool = True
    min_blob_radius_spread: float = OutlineShapeParams.max_radius_spread  # :func:`outline_radius_spread` of the
                                    # blob, at least this (0-1; the largest an elliptical outline has, 0.09) ...
    min_separation_dn: float = 12.0   # chroma levels (0-255): ... its chroma classes' means this far apart ...
    min_offset_major_frac: float = 0.2  # ... the upper class's centroid this many semi-majors off its centre ...
    min_darkness_separation_dn: float = 15.0  # min-channel levels (0-255): ... or, failing that, its min
                                    # channel's classes this far apart (item 12's offset and clip limits) ...
    part_outline: OutlineShapeParams = field(default_factory=lambda: OutlineShapeParams(max_radius_spread=0.12))
                                    # ... and the part kept has an elliptical outline by these limits (a marker
                                    # 60-95 % visible: spread 0.01-0.12).  Paper sets 0-29 against 20 levels,
                                    # 0.3 and 25: 2 markers more, 2 false detections fewer; a part's spread up
                                    # to 0.15: the same markers, 6 centres more moved away (item 22)


@dataclass(frozen=True)
class SplitParams:
    """A blob of the calibrated mask that fails a shape or contrast test, split at a higher chroma: a marker
    merged with a softer patch of its own hue (a flare ghost it lies on, a tinted stain or occluder touching
    it) is the blob's high-chroma core.  The blob's own chroma values are split in two by Otsu's threshold
    (the level that best separates them into two classes) and the outer contours of the pixels above it are
    tested as blobs, once (no further split).  A part must also be larger and score higher than a blob must
    (a split finds round cores in textured grass and in soft lens-flare rings too, mostly small and of low
    contrast); of several passing parts of one blob the best-scoring is kept.  Measured on the bench's paper
    and approach sets, seeds 0 and 1 (which these limits were read from) and 2 (held out): see vision/README.md.

    A blob that passes is split too where it is a marker merged with a patch of its hue (``merged_*``): by its
    chroma where the two classes lie far apart (the marker the more saturated part), else by its min channel (the
    marker the darker, absorbing part) where the rest does not clip."""

    enabled: bool = True
    min_area_px: int = 40           # px^2, 0-: only blobs of at least this many pixels are split (a part must
                                    # still be a marker: BlobParams.min_area_px and up)
    min_level_gap: int = 8          # chroma levels (0-255), 0-: the threshold must lie this far above the
                                    # colour's sat_min, or the split is the calibrated mask again
    reasons: tuple[str, ...] = ("fill", "contrast", "axis_ratio", "rect_like", "local_noise")
                                    # the rejections that split (the rest: the blob is too small, too large or cut;
                                    # too large: grass and sky, whose splits were all false on seeds 0-1)
    min_semi_major_px: float = 4.0  # px, 0-: a passing part's semi-major axis at least this (on seeds 0-1 the
                                    # false parts had 2.7-3.5 px, the markers 4.9 px and up)
    min_score: float = 0.5          # 0-1: a passing part's MarkerDetection.score at least this (its shape and
                                    # contrast; false parts 0.21-0.49 but for two, markers 0.55-0.87 but for two)
    merged_min_separation_dn: float = 40.0  # chroma levels (0-255; inf: off): a blob that passed is split too
                                    # where the means of its two Otsu classes lie this far apart ... (vision/README.md,
                                    # Detector item 12; the calibration scores the masks without it)
    merged_min_offset_major_frac: float = 0.5  # ... and the upper class's centroid lies this many of the blob's
                                    # semi-majors from its centre: a marker merged with a weaker patch of its
                                    # hue (seed 0 paper set: merged blobs 41-79 levels and 0.59-0.80; markers:
                                    # 1 of 1140 both; 30 levels, tried in the twenty-seventh session, moved 19 found
                                    # markers 4-20 px farther off their centres on the paper sets 0-29: item 12)
    merged_min_darkness_separation_dn: float = 40.0  # min-channel levels (0-255; inf: off): a blob that passed
                                    # and was not split by chroma is split by its min channel (paint absorbs: the
                                    # darker class is the marker) where the two classes' means lie this far apart ...
    merged_min_darkness_offset_major_frac: float = 0.5  # ... and the darker class's centroid lies this many of the
                                    # blob's semi-majors from its centre ...
    merged_max_bright_clipped_frac: float = 0.5  # 0-1: ... and at most this share of the rest's pixels clip
                                    # (HysteresisParams.clipped_val_dn: at high exposure a marker's lit side clips
                                    # and its shadowed side is then the darker class).  Paper sets 0-9: 4 merged
                                    # blobs -> their markers, 2 centres closer, none worse (without the clip limit
                                    # one shadowed blue marker's centre 1.5 -> 18.6 px); 50-60 levels and 0.5-0.6
                                    # gave the same.  Twenty-seventh session, 40 levels (was 50): occluder boxes at
                                    # 44-49 levels on the paper sets 5-29; at 35 an unoccluded blue marker (36.7
                                    # levels, 0.505) lost its centre, 0.8 -> 16 px, and a limit of 0.6 semi-majors
                                    # instead unsplit a red one at 0.5-0.6 (vision/README.md, Detector item 12)
    box: BoxMergeParams = field(default_factory=BoxMergeParams)  # a marker merged with a box of its hue


@dataclass(frozen=True)
class FringeParams:
    """A small blob touching a much larger detected blob of another colour is a colour fringe of that blob, not
    a marker: JPEG's subsampled chroma and a lens's lateral chromatic aberration overshoot at a saturated edge
    into the complementary hue (blue specks on the rim of a yellow marker in dark frames), and the runway's
    markers never touch one another.  Tested after all colours of a region, on the blobs' own pixels.  A fringe of
    the complementary colour (blue beside yellow, green beside red) is looked for farther out (``complement_gap_px``:
    chroma subsampled at half resolution and a lens's blur carry it beyond the rim; vision/README.md, Detector item
    23)."""

    enabled: bool = True
    max_semi_major_px: float = 6.0  # px, 0-: only detections this small can be fringes
    min_area_ratio: float = 4.0     # 1-: ... of a detection of another colour with at least this many times their
                                    # blob's pixels ...
    gap_px: int = 4                 # px, 0-8: ... whose blob lies within this many pixels of theirs (8-connected),
    complement_gap_px: int = 12     # px, 0-16: ... or this many where the fringe's colour is the complement of the
                                    # detection's (complement_pairs): the overshoot goes into the complementary hue,
                                    # and a chroma-subsampled or blurred fringe lies farther out (vision/README.md,
                                    # Detector item 23: 8-16 px all the same markers, 20 lost five approach markers)
    complement_pairs: tuple[tuple[str, str], ...] = (("yellow", "blue"), ("blue", "yellow"), ("red", "green"),
                                                     ("green", "red"))
                                    # (the larger detection's colour, the fringe's): yellow's complement is blue,
                                    # red's cyan (read green; blue beside red, tried, lost two approach markers)


@dataclass(frozen=True)
class OverlapParams:
    """Two detections of which either centre lies inside the other's moment ellipse scaled by ``scale`` cannot both
    be markers; the lower-scored one is dropped (greedy, by score; counted as ``overlap``).  Tested after the
    fringes, on the blobs' moment ellipses; then, of two detections of one colour, the smaller is dropped where its
    centre lies in the larger's moment ellipse scaled by ``same_color_scale`` (below).

    Why true markers stay: the runway's markers are disjoint discs on the ground, and the plane's image
    under a pinhole camera is one to one, so their images are disjoint too.  For two ellipses of one shape (nearby
    markers under one perspective), A = a E and B = c + b E, E the unit ellipse, B is disjoint from A exactly when
    c lies outside (a + b) E; B's centre inside ``scale`` a E then needs b < (scale - 1) a.  With ``scale`` 1.5,
    a pair of true markers could only be dropped where one is under half the other's size and nearly touching it.
    What it drops: a ghost or occluder blob grown over a marker of another colour, and a second blob on one marker.
    Blobs under ``min_semi_minor_px`` take no part in the overlap test (and in the pieces below only as the
    smaller one, within ``thin_piece_scale``): a rasterised blob 1-3 px thick has a moment ellipse that does not
    resolve its shape, and on grazing views (0.7 m high on the rollout, or 40 m high with the markers 300 m
    ahead) two neighbouring markers are thin collinear lines whose ellipses hold each other's centres.  Checked on
    the default camera (``test_overlap_rule_never_joins_two_true_markers_seen_from_the_approach``): no pair of
    neighbours of the default and the shipped layouts, from 0.7-40 m high and 5-300 m ahead at any pitch, yaw and
    roll of the grid, is joined (3756 pairs); with a 0 px floor 180 markers would be dropped, and in the closed
    loop vision/occluded_motion_blur flew differently (a detection dropped).

    Pieces of one marker: the layout repeats its colours every two pairs (yellow, blue, green, red), so two markers
    of one colour lie at least twice the pair spacing apart on the ground.  Over a grid of views of the default and
    shipped layouts (0.7-40 m high, from 20 m past to 300 m short of the first pair, pitch -6..12 deg, yaw 0-30 deg,
    roll -20..20 deg) the closest two of one colour, both resolved and wholly in the image, lie 7.1 of the larger's
    moment-ellipse radii apart; the test above checks a part of that grid.  So a smaller detection of one
    colour whose centre lies within ``same_color_scale`` = 3 of them is a piece of the larger's marker, cut off by
    an occluder's edge or a ghost, and is dropped (counted as ``piece``).

    Measured on the generator's sets of seeds 0-4 (twenty-first session): paper sets 36 -> 29 false detections in
    1500 images with the overlap test alone, -> 24 with the pieces too, every marker still found; approach sets
    55 -> 55 -> 54, no marker lost; the 160 marker-free images and the 72 renderer frames unchanged.  ``scale``
    1.25: 36 -> 31, also no marker lost; 2.0 (the bound for equal sizes): 36 -> 26 but 2 green markers lost, and
    approach 55 -> 52.  ``same_color_scale`` 5: 24 -> 22, but a marker lost on a paper set and one on an approach
    set.

    Item 29 (thirty-fifth session): the larger of the two is not always the marker.  A red lens ghost of 50-70 px
    or an occluder box of a marker's hue passes as a detection of its colour and holds a marker within 3 of its
    radii; the marker, the smaller, went as its piece (generator paper sets 0-29: 8 of the 22 pieces dropped on a
    marker of their colour went for a larger detection lying on none, and all 8 scored 0.04-0.44 above it).  So a
    smaller detection that scores ``piece_score_margin`` more than the larger (MarkerDetection.score: the blob's
    fill and ring contrast) stays and the larger goes as the piece."""

    enabled: bool = True
    scale: float = 1.5              # 1-2 (dimensionless): the moment ellipse's axes are scaled by this
    min_semi_minor_px: float = 2.0  # px, 0-: blobs thinner than this (moment semi-minor) take no part
    same_color_scale: float = 3.0   # 1- (dimensionless): a smaller detection of one colour inside a larger one's
                                    # moment ellipse scaled by this is a piece of that marker (inf: every one)
    thin_piece_scale: float = 2.0   # 0- (dimensionless): ... and one thinner than min_semi_minor_px (its shape
                                    # unresolved: its centre alone) within this scale of a larger resolved one of its
                                    # colour (0: none).  Generator sets 0-17: the thin pieces dropped within 2 lay
                                    # 0.8-1.6 radii from a marker of their colour (paper sets 9 false detections,
                                    # approach sets 6); at 2.3-2.8 radii of a round false detection (a ghost, a
                                    # low-exposure blob) lay 3 true far markers, which 3 would have dropped
    piece_score_margin: float = 0.1  # score units, range 0-1 (inf: the larger always stays, as until the thirty-
                                    # fifth session): a smaller detection scoring this much more than the larger stays
                                    # instead (item 29; generator sets 0-47: 12 markers found, 12 false detections
                                    # gone; at 0 one marker more, but 4 smaller pieces 0.01-0.05 above the larger
                                    # stayed: 3 found centres 1.5-10 px farther off, a marker lost and a false
                                    # detection added)


@dataclass(frozen=True)
class SurroundParams:
    """A predicted marker the colour masks missed, looked for by its colour relative to its surround.

    Only in tracking windows (a hint with predicted positions, the camera and the attitude), for each predicted
    marker no blob of its colour was found for.  An additive cast (a lens-flare ghost, the sun's halo, a glare
    veil) adds the same radiance to a marker and to the ground around it, so the difference of their linear
    radiances,

        d = L - L_s,    L_s = the per-channel median of L over a square of side k,

    keeps the paint's hue where the pixel's own hue has left its range (blue paint under a red ghost reads
    purple) or where the colour mask merges the marker with the tinted ground around it (a red marker inside a
    red ghost).  A flat marker (2 b_exp tall) covers less than half of any k x k square once k exceeds
    ``median_minor_k`` expected semi-minor axes, so L_s is its surround's.  Paint against gray ground both adds
    and absorbs (one channel of d above 0, another below); the edge of a cast, white paint, a shadow or a stain
    moves every channel the same way, and ``sign_frac`` rejects them.  A blob of d that passes must have the
    expected ground-disc shape and size (:class:`EllipseCheckParams`) and lie within the prediction's window.
    """

    enabled: bool = True
    min_radius_px: float = 6.0      # px, range 0-50: only predictions at least this large (a 5 m marker within
                                    # about 220 m at 640x480 and 60 deg): on the far 2-3 px markers of vision/nominal
                                    # (450-550 m) the surround's blobs were grass and noise 2-9 px off the prediction
                                    # (88 rescues; the estimate's error at 50 m height 0.5 -> 2.0 m)
    median_min_px: int = 7          # px, odd, range 3-63: the surround's square side k at least this ...
    median_minor_k: float = 4.0     # ... and above this many expected semi-minor axes (range 4-8) ...
    median_max_px: int = 31         # ... and at most this (px, odd; range 7-63)
    chroma_noise_k: float = 5.0     # chroma of d (max - min over the channels) at least this many times its robust
                                    # noise in the window (1.4826 MAD of horizontal differences / sqrt 2) ...
    min_chroma_lin: float = 0.03    # ... and at least this much linear radiance (white: 1; range 0-1)
    sign_frac: float = 0.15         # one channel of d above +sign_frac x its chroma and another below -sign_frac x
                                    # it (range 0-0.5)
    min_major_frac: float = 0.8     # the blob's semi-major at least this fraction of the predicted one (range 0-1):
                                    # a fragment's centre is biased (renderer lens flare, 80-160 m: rescued blobs of
                                    # 0.99-1.14 x the prediction lay 0.03-0.8 px off the truth, two of 0.64-0.66 x
                                    # lay 2.6 and 7.3 px off along the major axis)
    min_minor_frac: float = 0.8     # ... and its semi-minor at least this fraction of the expected one (range 0-1):
                                    # a marker cut across its minor axis by an occluder has a biased centre too
                                    # (measured b / b_expected: lens-flare rescues 0.93-2.0; vision/occluded_normal's
                                    # rescues 0.98 and up, but for 4 of 19 at 0.45-0.62, half-hidden markers)
    score: float = 0.3              # the detection's score (normal detections score 0.5-1)


@dataclass(frozen=True)
class VeiledPaintParams:
    """A colour the frame-surround search (:class:`FrameSurroundParams`) still found no blob for, looked for once
    more without the pixels' sign test, as paint under added light.

    Under a glare lobe, a flare halo or a light gradient the frame's 120 px median surround is brighter or dimmer
    than a marker's own ground, so d = L - L_s moves all three channels one way and the sign test fails, while d
    keeps the paint's hue (generator paper sets, seeds 0-4: of the 80 blue and green markers at least 60 %
    visible that were missed, 64 lay under glare or lens flare, 12 of them clipped white).  The pixels are d's
    chroma over the same threshold and hue in the colour's range; each connected component that passes the
    frame-surround search's shape tests is then tested against a ring of ``ring_px`` around it, on the image
    itself (medians over the blob and the ring):

    - the local difference d_loc = L(blob) - L(ring) has a chroma of ``min_local_chroma_k`` times the pixel
      threshold and the colour's hue (the sign of its channels is not asked: paint on a near-white veiled
      ground is darker in every channel);
    - the blob is more colourful than its ring in its own sRGB chroma (max - min): ``min_own_excess_dn`` above
      the ring's median and ``min_own_ratio`` times it (``elliptical_min_own_ratio`` where its outline is an
      ellipse: :func:`elliptical_outline` by FrameSurroundParams.elliptical_outline), and ``min_own_over_ring_q75_dn``
      above the ring's 75th percentile (a shadow's or a tinted region's edge leaves part of the ring as colourful
      as the blob);
    - it absorbs: the median of min(R, G, B) ``min_absorbed_dn`` below the ring's (an additive ghost only lifts);
    - but little: that median at least ``min_brightness_ratio`` of the ring's (light added over paint and ground
      alike brings their min channels together; dark painted boxes of the marker's hue, unveiled, read
      0.58-0.66 and are the colour masks' to judge);
    - its semi-major at most ``max_size_ratio`` times the largest found (an occluder of the marker's hue merged
      with it or standing beside it is larger: sets 5-25, 4 of 6 paper false detections at 2.1-4.2 times, the
      markers gained at most 1.5, one occluder box scored as its marker 1.74).

    Of a colour's passing blobs the one of most local chroma times area is kept, as a "frame_surround" detection.
    Limits read off the generator's paper and approach sets 0-4 (the bench's), the size bound off the sets 5-25;
    sets 26-29 held out (vision/README.md, Detector item 18).

    Item 26 (thirty-third session): red and yellow are searched too (yellow's blobs with an elliptical outline
    only, ``elliptical_outline_colors``, and not over a whole frame, ``not_over_whole_frame``); a blob of
    ``corner_min_semi_minor_px`` or more must have no corners (:func:`outline_corner_amplitude`: an occluder box of
    the hue); and where the first search rescued markers and colours are still missing, this search runs once
    more in the box around all of them (``widen_to_rescued``; the layout puts the missing markers around the
    rescued ones too).
    """

    enabled: bool = True
    colors: tuple[str, ...] = COLORS    # the colours it applies to (any of COLORS): blue and green (item 18), red and
                                    # yellow since item 26
    elliptical_outline_colors: tuple[str, ...] = ("yellow",)   # of these, a blob's outline must be an ellipse
                                    # (FrameSurroundParams.elliptical_outline): yellow's blobs take in the khaki
                                    # grass at an approach frame's horizon (sets 0-41 without the test: 22 false
                                    # detections added; with it none, 49 markers found) ...
    not_over_whole_frame: tuple[str, ...] = ("yellow",)    # ... and these are not looked for where nothing was
                                    # found and the whole frame is searched (FrameSurroundParams.
                                    # whole_frame_if_none_found): there a patch of that grass passed as an ellipse
                                    # (160 marker-free images: one false detection; 16 yellow markers not found)
    ring_px: int = 5                # px, range 1-16: the ring the blob is compared with
    min_local_chroma_k: float = 1.0     # chroma of d_loc at least this many times the pixel threshold (range 0-10)
    min_own_excess_dn: float = 8.0      # 8-bit levels (range 0-255): the blob's median sRGB chroma above the ring's ...
    min_own_ratio: float = 2.0          # ... and at least this many times it (range 1-10) ...
    elliptical_min_own_ratio: float = 1.3   # ... or this many, where the blob's outline is an ellipse (range 1-10;
                                    # min_own_ratio: off; vision/README.md, Detector item 14)
    min_own_over_ring_q75_dn: float = 3.0   # ... and this far above the ring's 75th percentile (range -255-255)
    min_absorbed_dn: float = 4.0        # 8-bit levels (range 0-255): the min channel's median this far below the ring's
    min_brightness_ratio: float = 0.7   # ... but at least this fraction of it (range 0-1)
    max_size_ratio: float = 2.0         # semi-major at most this many times the largest found (range 1-inf)
    max_corner_amplitude: float = 0.10  # a blob of semi-minor corner_min_semi_minor_px or more: its
                                    # outline_corner_amplitude at most this (range 0-1, inf: off), no corners, as
                                    # EllipticalOutlineParams.large_max_corner_amplitude (an occluder box of the
                                    # colour's hue) ...
    corner_min_semi_minor_px: float = 20.0  # ... px, range 0-1000: a pixel of a ragged edge moves the radius in the
                                    # frame where the ellipse is a circle by 1 / b (thinner blobs' amplitudes are
                                    # their raggedness)
    widen_to_rescued: bool = True       # where the first search rescued markers and colours of ``colors`` are
                                    # still missing, this search once more in the box around all of them where
                                    # that box differs (item 26)


@dataclass(frozen=True)
class FrameSurroundParams:
    """A colour the whole-frame search found no blob for (plain photographs and acquisition, where no marker is
    predicted), looked for once more by its colour relative to its surround (the d of :class:`SurroundParams`)
    around the markers that were found.  A glare veil or a lens-flare ghost over a marker lifts and tints it and its ground
    alike: the pixel's own hue leaves the colour's range or its chroma falls under the floor, while d keeps the
    paint's (generator paper sets, seeds 0-2: 108 of 159 missed markers lay under glare or flare, and d had the
    paint's hue for about half of them).

    The surround L_s is the per-channel median over a square of ``downsample`` x ``median_px`` pixels (120 px),
    taken on the frame shrunk ``downsample`` times and scaled back up (a marker of the paper's geometry, 30-50 px
    across, covers less than half of it).  A pixel belongs to a colour where d has the colour's calibrated hue,
    a chroma of ``chroma_noise_k`` times its robust noise over the frame and at least ``min_chroma_lin``, and
    one channel above and one below zero by ``sign_frac`` of the chroma (as :class:`SurroundParams`).  Its
    connected components are tested as the blob pipeline's blobs (size, fill, axis ratio, not box-like, not cut
    by the border; the expected ground-disc shape where the camera and attitude are known) and must stand out of
    a ring of ``ring_px`` around them: their mean chroma of d at least ``min_chroma_k`` times the threshold,
    ``min_ring_contrast_k`` times it above the ring's mean and ``min_ring_ratio`` times the ring's mean (the
    surround's median follows a large tinted region such as grass only in part, so its edges leave weaker,
    ragged blobs with a tinted ring); ``elliptical_min_ring_ratio`` times it where the blob's outline is an ellipse
    (:func:`elliptical_outline` by ``elliptical_outline``'s limits): a region's edge is
    not, while paint under a lens-flare ghost or halo lies on a floor that the ghost tints too, against the 120 px
    surround.  Of a colour's passing blobs the one of most chroma is kept, one per colour.
    Only around markers already found (``reach_radii``): the layout puts the others there, and a frame in which
    nothing was found (no marker in view, or the far approach) is not searched: over whole frames, 160
    marker-free generator images gained 3 false detections (horizons, terrain edges), and the search took 5-7 ms
    a frame.  Limits read off the generator's paper
    and approach sets, seeds 0-2, with seeds 3-4 and marker-free images held out (vision/README.md, item 14).
    Where nothing was found in a frame without a camera model (a photograph: ``whole_frame_if_none_found``), the
    whole frame is searched for blobs with an elliptical outline (``elliptical_outline``'s limits, 300 px or
    more) only: under a glare veil often no colour blob passes in the whole frame (thirtieth session, generator
    sets 0-29: 40 paper markers found, 38 of them under glare, 2 approach markers, no false detection added; the
    160 marker-free images unchanged; vision/README.md item 21).
    """

    enabled: bool = True
    reach_radii: float = 8.0        # the search box: the markers found (at least one) and this many of their
                                    # largest semi-major axis around them, where the layout puts the others (inf: the
                                    # whole frame, markers found or not)
    whole_frame_if_none_found: bool = True  # with no marker found and no camera model, the whole frame, for blobs
                                    # with an elliptical outline only (False: nothing searched, as before)
    whole_frame_ragged: bool = True  # ... and for the colours both searches and item 26's box still left missing
                                    # there, once more with item 25's ragged outlines without corners as well
                                    # (Detector item 30; False: elliptical only, until the thirty-fifth session)
    downsample: int = 8             # the surround's median is taken on the frame shrunk this many times (range 2-16)
    median_px: int = 15             # ... over this many of its pixels square (odd, range 3-31)
    chroma_noise_k: float = 5.0     # chroma of d at least this many times its robust noise over the frame (on
                                    # every noise_row_step-th row) ...
    min_chroma_lin: float = 0.03    # ... and at least this much linear radiance (white: 1; range 0-1)
    sign_frac: float = 0.15         # one channel of d above +sign_frac x its chroma and another below (range 0-0.5)
    min_area_px: int = 20           # px, a blob at least this many pixels ...
    min_semi_major_px: float = 6.0  # ... and this semi-major axis (range 0-50): the surround's square must be
                                    # much larger than the marker
    fill_lo: float = 0.80           # area / (pi a b) at least this (range 0.5-1; the blob pipeline's fill_hi above):
                                    # the edges of tinted regions leave ragged blobs (approach sets: 0.72-0.87,
                                    # markers 0.8-0.97)
    ring_px: int = 7                # px, range 1-16: the ring the blob must stand out of ...
    min_chroma_k: float = 3.0       # ... its mean chroma of d at least this many times the pixel threshold ...
    min_ring_contrast_k: float = 1.5  # ... this many times the threshold above the ring's mean ...
    min_ring_ratio: float = 2.0     # ... and this many times the ring's mean (range 1-10) ...
    elliptical_min_ring_ratio: float = 1.3  # ... or this many, where the blob's outline is an ellipse (range 1-10;
                                    # min_ring_ratio: off; vision/README.md, Detector item 14) ...
    elliptical_outline: OutlineShapeParams = field(default_factory=OutlineShapeParams)  # ... by these limits (and
                                    # VeiledPaintParams.elliptical_min_own_ratio's)
    score: float = 0.3              # the detection's score (normal detections score 0.5-1)
    noise_row_step: int = 16        # rows, range 1-32: the noise of d's chroma is measured on every this-many-th row
    veiled: VeiledPaintParams = field(default_factory=VeiledPaintParams)   # the second search, without the sign test


@dataclass(frozen=True)
class CentreBiasParams:
    """How far a tracked blob's centre may lie off its marker's because part of the marker is hidden.

    A marker partly hidden (an occluder standing on it) loses part of its disc and its blob's centroid moves
    toward the rest: cut by a chord to half its area, a disc's centroid moves 4 / (3 pi) = 0.42 of the radius
    across the chord; a fifth hidden, about 0.2.  Which side is hidden is not known, so the shortfall of the
    blob's area against the expected ground disc sets a 1-sigma of the centre along each of the disc's axes:

        f = max(0, 1 - area / (pi a_pred b_exp)),    sigma_major = k f a_pred,    sigma_minor = k f b_exp,
        b_exp = max(ratio a_pred, 0.5 px)

    with a_pred the predicted semi-major (tracking windows only: without a prediction there is no expected
    area, and the sigmas are nan) and ratio the expected minor / major ratio at the blob's pixel
    (:func:`expected_ellipse_shape`).  An unhidden marker's blob is no smaller than its disc (the feature blur
    widens it), so f is 0 there.  In a noisy frame the wider pre-blur (up to 9 px, :func:`feature_blur_px`)
    fills a hidden part back in, so there the area is the blob's before the blur (scaled by the ratio of its
    deblurred moment axes' product to its own); in quiet frames that scaling gave unoccluded markers sigmas
    in the closed loop, so it is not used there.  The shortfall persists from frame to frame while the same
    part stays hidden: a bias the fix's covariance must carry, not noise that averages out.  Measured on rendered
    glide-path frames (20-200 m, predicted-position hints 0.5 m off; `vision/README.md`): 40 %-occluded
    markers' centre errors along the major / minor axis, rms 0.79 / 0.85 px, had mean (error / sigma)^2
    1.46 / 1.21 with the pose's 0.5 px floor alone and 0.51 / 0.98 with these sigmas added; unoccluded
    markers got f = 0 in all 160 detections.  vision/occluded_noise (noisy frames): 3.66 / 0.99 -> 2.69 / 0.78
    with the blurred area, 2.26 / 0.66 with the area before the blur; unoccluded markers of
    scenarios/conditions/noise.toml 1.03 / 0.03 -> 0.99 / 0.03.
    """

    enabled: bool = True
    sigma_per_shortfall: float = 1.0   # k: centre 1-sigma per unit area shortfall, in semi-axes (range 0-2;
                                       # a half-disc's centroid moves 0.42 r for f = 0.5, i.e. 0.85 f r)
    min_minor_px: float = 0.5          # b_exp at least this (px): 1-2 px tall far markers are pixelised


@dataclass(frozen=True)
class TintedPaintParams:
    """Paint under coloured light, classified by its difference from its ring (Detector item 20).

    A lens-flare ghost or a tinted light gradient adds light of its own hue over a marker and its ground alike, and
    moves the marker's apparent hue toward the light's: blue paint under a pink ghost reads purple (hue 187-238,
    between blue's range and red's), green paint under a red one yellow or orange, yellow paint in a warm gradient
    orange (generator paper sets 0-9: of the 34 lens-flare misses at least 40 % visible, 12 lay between two
    colours' ranges, 2 green markers read yellow).  The light cancels in the difference from the ring,

        d = L(blob) - L(ring) = (rho_paint - rho_ground) E      (L linear radiance, :func:`ring_difference`)

    whose hue (:func:`_difference_hues`) is the paint's against a neutral ground; its range per colour is
    calibrated from ground-truth markers (``ColorThresholds.difference``).  Three uses, all on the full frame only:

    - **between the ranges**, for the colours not found in the frame yet: the pixels whose hue lies in no
      colour's range and whose chroma reaches the lowest of the colours' calibrated floors form blobs; a blob
      whose d lies in exactly one colour's difference range, one of those colours, whose range borders the gap
      most of the blob's pixels lie in (or, ``read_as_past``, the paint of a ``relabel_pairs`` pair whose first
      colour's range does), passes as that colour (a "tinted" detection) where it has the shape of a marker
      (BlobParams' fill and axis-ratio limits, a semi-major of ``min_semi_major_px`` up to ``max_size_ratio``
      times the largest detection in the frame, uncut by the frame), an elliptical outline
      (``outline``: a tinted region's edge is ragged), a d of chroma ``min_relative_chroma`` of the ring's
      brightest channel, and absorbs (median min(R, G, B) ``min_absorbed_dn`` below the ring's: light over the
      ground only lifts it);
    - **relabelled**: a detection of the first colour of a pair in ``relabel_pairs`` whose d lies in the second's
      difference range and not in its own is given the second colour (count ``relabelled_difference``).  Yellow
      paint reflects red as well as green, so its d stays in yellow's range on any ground; green paint under red
      light reads yellow.  Over the paper sets 0-9 the other pairs' relabels were more often wrong than right
      (green and red markers on tinted grounds, where d leaves the ground's hue out of neutral).
    - **read as**, for the second colour of a pair in ``relabel_pairs`` not found in the frame yet
      (``read_as_search``, Detector item 24): the pixels of the first colour's hue range at that chroma floor form
      blobs, tested as between the ranges for the second colour alone.  Under a stronger ghost the ring is lit as
      much as the paint, so green paint that reads yellow has no ring contrast, no yellow blob passes and there
      is nothing to relabel (generator paper sets 0-29: 7 lens-flare green markers found, 0.2-2.3 px off).
    """

    enabled: bool = True
    min_area_px: int = 60           # px, range 1-100000: smaller blobs between the ranges are not looked at
    min_semi_major_px: float = 6.0  # px, range 0-100: as FrameSurroundParams.min_semi_major_px
    max_size_ratio: float = 2.0     # range 1-10: the semi-major at most this many times the frame's largest
                                    # detection (as VeiledPaintParams.max_size_ratio); none found: nothing passes
    outline: OutlineShapeParams = field(default_factory=OutlineShapeParams)   # the elliptical-outline test
    min_relative_chroma: float = 0.1    # range 0-1: max(d) - min(d) over the ring's brightest channel (linear)
    min_absorbed_dn: float = 4.0    # 8-bit levels, range 0-255: as VeiledPaintParams.min_absorbed_dn
    score: float = 0.3              # MarkerDetection.score of a tinted detection (range 0-1; as frame_surround's)
    relabel_pairs: tuple[tuple[str, str], ...] = (("yellow", "green"),)   # (read as, paint), colours of COLORS
    read_as_search: bool = True     # and, for a pair whose paint is not found yet, the blobs of the first colour's
                                    # hue range, as between the ranges, for the second colour alone
    read_as_past: bool = True       # a blob between the ranges may pass as the paint of a pair too where the
                                    # pair's first colour borders its gap: green paint under red light reads
                                    # yellow, under more of it orange, between red's range and yellow's (Detector
                                    # item 27; generator sets 0-47: 2 green markers found, 0.3-0.4 px off, nothing
                                    # else changed)


@dataclass(frozen=True)
class DetectorParams:
    blob: BlobParams = field(default_factory=BlobParams)
    hysteresis: HysteresisParams = field(default_factory=HysteresisParams)
    surround: SurroundParams = field(default_factory=SurroundParams)
    frame_surround: FrameSurroundParams = field(default_factory=FrameSurroundParams)
    centre_bias: CentreBiasParams = field(default_factory=CentreBiasParams)
    split: SplitParams = field(default_factory=SplitParams)
    fringe: FringeParams = field(default_factory=FringeParams)
    overlap: OverlapParams = field(default_factory=OverlapParams)
    tinted: TintedPaintParams = field(default_factory=TintedPaintParams)
    features: "FeatureParams" = field(default_factory=lambda: FeatureParams())
    ellipse: EllipseCheckParams = field(default_factory=EllipseCheckParams)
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

    ``camera`` and ``R_body_to_runway`` (the attitude): every blob must have the
    shape of a ground disc seen at its pixel (:func:`expected_ellipse_shape`);
    this rejects round flare ghosts and blobs of the wrong orientation.
    ``predicted``: where the markers should appear (e.g. from the navigation
    filter's predicted pose projected with the camera model); only windows of
    ``search_radius_factor * radius + search_margin_px`` around them are
    searched, only the predicted colour in each window, and (with camera and
    attitude) the blob's size must match ``radius_px``.
    """

    predicted: tuple[PredictedMarker, ...] = ()
    search_radius_factor: float = 2.0
    search_margin_px: float = 12.0
    camera: object | None = None            # vision.camera_model.PinholeCamera
    R_body_to_runway: np.ndarray | None = None

    @property
    def R_cam_to_runway(self) -> np.ndarray | None:
        if self.camera is None or self.R_body_to_runway is None:
            return None
        return np.asarray(self.R_body_to_runway, dtype=np.float64) @ self.camera.R_cam_to_body


# ----------------------------------------------------------------------------- helpers

def _as_rgb8(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ValueError(f"image: expected an RGB uint8 array of shape (H, W, 3), got {img.dtype} {img.shape}; "
                         "convert with np.asarray(img, dtype=np.uint8) and drop any alpha channel")
    return img


def _deblurred_ellipse(*, a: float, b: float, angle_rad: float, blur_px: tuple[int, int]
                       ) -> tuple[float, float, float]:
    """The moment ellipse of a blob before the features' box blur: second moments add under convolution, so

        C_disc = C_blob - diag(w^2, h^2) / 12      (C = the ellipse's covariance, semi-axis^2 / 4)

    A box of width w has variance w^2 / 12.  Without this a 2-px-tall far marker in a noisy frame,
    widened by the 5 x 5 box to a near circle, failed the expected flat shape.  Eigenvalues are kept
    at least (0.5 px)^2 / 4 (half a pixel of semi-axis)."""
    w, h = blur_px
    if w <= 1 and h <= 1:
        return a, b, angle_rad
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    l1, l2 = a * a / 4.0, b * b / 4.0
    c_xx = l1 * c * c + l2 * s * s - (w * w - 1.0) / 12.0    # the blob's own pixels already count 1/12
    c_yy = l1 * s * s + l2 * c * c - (h * h - 1.0) / 12.0
    c_xy = (l1 - l2) * c * s
    tr, det = c_xx + c_yy, c_xx * c_yy - c_xy * c_xy
    disc = math.sqrt(max(tr * tr / 4.0 - det, 0.0))
    floor = 0.25 ** 2
    e1, e2 = max(tr / 2.0 + disc, floor), max(tr / 2.0 - disc, floor)
    return 2.0 * math.sqrt(e1), 2.0 * math.sqrt(e2), 0.5 * math.atan2(2.0 * c_xy, c_xx - c_yy)


def _moment_ellipse(m: dict) -> tuple[float, float, float, float, float] | None:
    """(cx, cy, semi_major, semi_minor, angle_rad) of the second-moment ellipse of a 0/1 blob, from its raw
    moments ``m`` (``cv2.moments(blob)``).

    The central moments are formed here from the raw ones as cv::Moments' constructor forms them.  Why: on a 0/1
    image the raw moments are the same integer sums with or without ``binaryImage``, but without it OpenCV takes
    its IPP path (measured: a 100 x 100 blob 6 against 27 us, a 640 x 347 grass-sized one 82 against 717 us),
    whose own central moments differ in their last bits; formed from the raw ones they equal the binary path's
    bit for bit (checked on 20000 random blobs), so detections do not move."""
    area = m["m00"]
    if area <= 0:
        return None
    inv_area = 1.0 / area
    mx, my = m["m10"] * inv_area, m["m01"] * inv_area             # cv::Moments' centroid (by the reciprocal)
    mu20, mu11, mu02 = m["m20"] - m["m10"] * mx, m["m11"] - m["m10"] * my, m["m02"] - m["m01"] * my
    cx, cy = m["m10"] / area, m["m01"] / area
    # + 1/12: variance of a uniformly filled unit pixel
    a_xx = mu20 / area + 1.0 / 12.0
    a_yy = mu02 / area + 1.0 / 12.0
    a_xy = mu11 / area
    tr, det = a_xx + a_yy, a_xx * a_yy - a_xy * a_xy
    disc = math.sqrt(max(tr * tr / 4.0 - det, 0.0))
    l1, l2 = tr / 2.0 + disc, max(tr / 2.0 - disc, 1e-9)
    angle = 0.5 * math.atan2(2.0 * a_xy, a_xx - a_yy)
    return cx, cy, 2.0 * math.sqrt(l1), 2.0 * math.sqrt(l2), angle


def outline_radius_spread(cnt: np.ndarray, *, ellipse: tuple[float, float, float, float, float],
                          origin: tuple[int, int], smooth_fraction: float) -> float:
    """How far a blob's outline departs from its moment ellipse: std(rho~) / mean(rho~) over the contour's points.

        rho_i = sqrt((d_i . e_1 / a)^2 + (d_i . e_2 / b)^2),   d_i = p_i - c
        rho~_i = mean of rho_j over |j - i| <= k  (circularly),   2 k + 1 = w = the odd number at n x smooth_fraction

    with ``ellipse`` = (c - origin, a, b, angle) the blob's moment ellipse (:func:`_moment_ellipse`, centre relative
    to ``origin`` in the contour's coordinates), e_1, e_2 its axes and n the contour's points.  Why: the moment
    ellipse is affine-covariant, so every view of a disc (an ellipse) has its edge at rho = 1 all round and a
    spread from pixelisation alone, while every view of a square (locally affine: any perspective foreshortening)
    keeps its corners at 1.22 and its edge midpoints at 0.87 of it (spread 0.10).  Why the moving mean: a ragged
    edge (noise, a chroma threshold through a soft or blurred edge) moves rho from one point to the next, a corner
    over a quarter of the outline; the mean over a small fraction of the outline takes out the first and keeps the
    second (a square's four-cornered rho keeps sin(4 pi f) / (4 pi f) of its amplitude, 0.96 at f = 0.04).  No
    smoothing where w < 3 or the outline has fewer than 3 w points (small blobs: their rho is pixelisation)."""
    cx, cy, a, b, ang = ellipse
    d = cnt.reshape(-1, 2).astype(np.float64) - (origin[0] + cx, origin[1] + cy)
    c, s = math.cos(ang), math.sin(ang)
    rho = np.hypot((d[:, 0] * c + d[:, 1] * s) / a, (d[:, 1] * c - d[:, 0] * s) / b)
    n = len(rho)
    w = int(n * smooth_fraction) | 1
    if w >= 3 and n >= 3 * w:
        k = w // 2
        rho = np.convolve(np.concatenate((rho[-k:], rho, rho[:k])), np.full(w, 1.0 / w), mode="valid")
    mean = float(rho.mean())
    return float(rho.std()) / mean if mean > 0.0 else math.inf


def outline_corner_amplitude(cnt: np.ndarray, *, ellipse: tuple[float, float, float, float, float],
                             origin: tuple[int, int], harmonic: int = 4, samples: int = 64) -> float:
    """The amplitude of a blob's outline radius at ``harmonic`` cycles round its moment ellipse, over the mean:

        A_k = 2 |sum_j rho(theta_j) exp(-i k theta_j)| / sum_j rho(theta_j),   theta_j = 2 pi j / samples

    with rho as in :func:`outline_radius_spread` and theta the angle in the frame where the ellipse is a unit
    circle (rho interpolated there from the contour's points).  Why: that frame maps every view of a square (any
    parallelogram) back onto a square, whose radius peaks at its 4 corners: A_4 of 0.14 whatever the view,
    while an outline made ragged by noise spreads its departure over many harmonics (and a disc has none)."""
    cx, cy, a, b, ang = ellipse
    d = cnt.reshape(-1, 2).astype(np.float64) - (origin[0] + cx, origin[1] + cy)
    c, s = math.cos(ang), math.sin(ang)
    x, y = (d[:, 0] * c + d[:, 1] * s) / a, (d[:, 1] * c - d[:, 0] * s) / b
    theta, rho = np.arctan2(y, x), np.hypot(x, y)
    order = np.argsort(theta)
    grid = np.arange(samples) * (2.0 * math.pi / samples) - math.pi
    r = np.interp(grid, theta[order], rho[order], period=2.0 * math.pi)
    total = float(r.sum())
    return 2.0 * abs(complex(np.dot(r, np.exp(-1j * harmonic * grid)))) / total if total > 0.0 else math.inf


def elliptical_outline(outline: np.ndarray, *, ellipse: tuple[float, float, float, float, float],
                       origin: tuple[int, int], area_px: float, limits: OutlineShapeParams) -> bool:
    """Whether a blob of ``area_px`` pixels, its outer contour ``outline`` and its moment ellipse ``ellipse``
    (centre relative to ``origin``, as :func:`outline_radius_spread` takes them), has ``limits.min_area_px``
    pixels or more and an outline on its moment ellipse: :func:`outline_radius_spread` (smoothed over
    ``limits.smooth_fraction`` of the outline) at most ``limits.max_radius_spread``."""
    return area_px >= limits.min_area_px and outline_radius_spread(
        outline, ellipse=ellipse, origin=origin, smooth_fraction=limits.smooth_fraction) <= limits.max_radius_spread


def ragged_outline_without_corners(outline: np.ndarray, *, ellipse: tuple[float, float, float, float, float],
                                   origin: tuple[int, int], area_px: float, params: "EllipticalOutlineParams"
                                   ) -> bool:
    """Item 25's outline: a blob of ``area_px`` pixels that fills ``params.large_min_fill`` of its moment ellipse
    (``ellipse``, as :func:`elliptical_outline` takes it), whose outline is within ``params.large``'s spread of it
    and has no corners (:func:`outline_corner_amplitude` at most ``params.large_max_corner_amplitude``)."""
    _, _, a, b, _ = ellipse
    return (area_px / (math.pi * a * b) >= params.large_min_fill
            and elliptical_outline(outline, ellipse=ellipse, origin=origin, area_px=area_px, limits=params.large)
            and outline_corner_amplitude(outline, ellipse=ellipse, origin=origin) <= params.large_max_corner_amplitude)


def _outer_contour(blob: np.ndarray) -> np.ndarray:
    """The longest outer contour of a 0/1 blob (its own outline, in the blob's coordinates)."""
    return max(cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)[0], key=len)


def expected_ellipse_shape(*, camera, R_cam_to_runway: np.ndarray, u_px: float, v_px: float
                           ) -> tuple[float, float, float] | None:
    """Shape of the image of a small horizontal ground disc seen at pixel (u, v).

    Returns ``(minor_over_major, major_angle_rad, major_px_per_m_at_unit_height)``
    or None when the pixel's ray does not hit the ground.  The Jacobian of the
    ground plane -> image map at the ray's ground point scales with 1 / height,
    so ratio and direction need only the camera and attitude; the last value
    times ``disc radius / height`` gives the semi-major axis.
    """
    # Scalar arithmetic throughout: called for every candidate blob (thousands a run), where numpy's per-call
    # overhead on 3-vectors and a 2x2 SVD cost ten times the arithmetic.
    (fx, _, cx), (_, fy, cy), _ = camera.K.tolist()
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R_cam_to_runway.tolist()
    x, y = (u_px - cx) / fx, (v_px - cy) / fy                   # the ray in camera axes, (x, y, 1)
    dz = r20 * x + r21 * y + r22                                # its runway z (down)
    if dz <= 1e-6:
        return None
    # camera coordinates of the ground point seen from height 1 m: q = (x, y, 1) / dz; a ground step along
    # runway axis k moves it by row k of R_cam_to_runway (the columns of its transpose)
    q0, q1, q2 = x / dz, y / dz, 1.0 / dz
    inv = 1.0 / (q2 * q2)
    # J = d(u, v) / d(ground x, ground y)
    j00 = fx * (r00 * q2 - q0 * r02) * inv
    j01 = fx * (r10 * q2 - q0 * r12) * inv
    j10 = fy * (r01 * q2 - q1 * r02) * inv
    j11 = fy * (r11 * q2 - q1 * r12) * inv
    # singular values and the major axis of J from J J^T = [[a, c], [c, b]]: its eigenvalues s^2 and the
    # direction of the larger one's eigenvector (the image axis the disc's diameter stretches along most)
    a = j00 * j00 + j01 * j01
    b = j10 * j10 + j11 * j11
    c = j00 * j10 + j01 * j11
    mean, half = 0.5 * (a + b), math.hypot(0.5 * (a - b), c)
    s_major = math.sqrt(mean + half)
    s_minor = math.sqrt(max(mean - half, 0.0))
    return s_minor / s_major, 0.5 * math.atan2(2.0 * c, a - b), s_major


@dataclass(frozen=True)
class FeatureParams:
    """The colour features of the blob pipeline (see :func:`color_features`)."""

    bg_downsample: int = 8          # local brightness is estimated on an image this many times smaller
    bg_blur_px: float = 2.0         # ... then blurred by this sigma (in downsampled pixels)
    ref_level: float = 128.0        # chroma is rescaled as if the local brightness were this
    bg_floor: int = 16              # local brightness below this is clamped (dark frames: no chroma blow-up)
    # Glare veil (an additive white lobe, sim/camera/conditions.py `glare_overlay`): it lifts the black level, so the
    # chroma feature is divided by the local headroom to white instead of the brightness -- only where the local
    # black level stands above the frame's own typical one (a lobe on the frame's ground), so frames and regions
    # without such a lift keep exactly the brightness-normalised feature.
    veil_blocks: int = 3            # local headroom: 255 - the darkest bg_downsample block mean of the min channel
                                    # in this many blocks square (a veil lifts even the darkest surroundings)
    veil_gate_blocks: int = 7       # the gate's black level: the same over this many blocks square (56 px): wider
                                    # than white runway paint and bright patches, which 3 or 5 blocks let open the
                                    # gate (occluded_high_exposure changed with 5), narrower than the glare lobe
    veil_lift_lo_dn: float = 25.0   # gate black level this many 8-bit levels above the frame's median one: the
                                    # gate opens (measured at the markers on the renderer, 10-250 m and flare, two
                                    # seeds: unveiled conditions at most +11 (high exposure), lens flare's halo +25;
                                    # under the glare lobe +44..+50 at 120-250 m, +37..+44 at 60 m, +30 at 40 m) ...
    veil_lift_hi_dn: float = 45.0   # ... and is fully open (headroom normalisation alone) this far above; the
                                    # linear ramp between avoids a step in the feature (hard gates made blob FPs)
    veil_floor: int = 48            # local headroom to white (255 - black level) is clamped here (glare cores)
    veil_max_gain: float = 2.0      # dividing by the headroom raises the chroma feature at most this many times
    pre_blur_w_px: int = 3          # box filter before the features (sensor/uniform noise), width ...
    pre_blur_h_px: int = 1          # ... and height: 1 keeps the 1-2 px tall far markers' chroma
    noisy_sigma_dn: float = 5.5     # estimated pixel noise (8-bit levels) above which the image counts as noisy
    noisy_residual_dn: float = 4.5  # ... and gets a larger box, of area (sigma / this)^2: a gray pixel's chroma (the
                                    # range of 3 channels) exceeds 5.06 x the residual at a rate of 1e-3 (the
                                    # background rate the calibration allows), 5.06 x 4.5 = 23 < the lowest chroma
                                    # threshold (24)
    noisy_blur_max_w_px: int = 9    # ... widened first, up to the width of a 5 m marker at 300 m (640 px, 60 deg),
                                    # and made taller (odd heights) only beyond that: a far marker is a ground disc
                                    # flattened to 1-2 px (40 % occluded: 1 px), a taller box averages it away
    noise_row_step: int = 4         # noise estimated on every 4th row (robust MAD of horizontal differences)


U8_LEVELS = 256   # values of an 8-bit channel (and of the absolute difference of two)


def median_dn(values: np.ndarray, *, mask: np.ndarray | None = None) -> float:
    """``np.median`` of a uint8 array (of its pixels where ``mask`` is non-zero), exactly, read off its cumulative
    histogram (the mean of the two middle values for an even count, as np.median takes it); nan if none."""
    counts = np.cumsum(cv2.calcHist([np.ascontiguousarray(values)], [0], mask, [U8_LEVELS],
                                    [0, U8_LEVELS]).ravel().astype(np.int64))
    n = int(counts[-1])
    if n == 0:
        return float("nan")
    upper = int(np.searchsorted(counts, n // 2, side="right"))   # the (n // 2)-th smallest, from 0
    if n % 2:
        return float(upper)
    return (int(np.searchsorted(counts, n // 2 - 1, side="right")) + upper) / 2.0


def median_abs_difference_dn(values: np.ndarray, *, lag_px: int) -> float:
    """``np.median(|values[:, lag:] - values[:, :-lag]|)`` of a 2-D uint8 array, exactly, without sorting.

    The differences of 8-bit levels take 256 values: their median is read off the cumulative histogram
    (the mean of the two middle values for an even count, as np.median takes it), in a tenth of the time of
    np.median's partition of the whole array.
    """
    if values.dtype != np.uint8:
        raise ValueError(f"median_abs_difference_dn: expected a uint8 array, got {values.dtype}")
    v = np.ascontiguousarray(values)
    return median_dn(cv2.absdiff(v[:, lag_px:], v[:, :-lag_px]))


def quantile_dn(values: np.ndarray, q: float, *, mask: np.ndarray | None = None) -> float:
    """The ``q`` quantile of a uint8 array (of its pixels where ``mask`` is non-zero), each level spread evenly
    over [level - 0.5, level + 0.5) so that the quantile is continuous in the data; nan if no pixel."""
    hist = cv2.calcHist([np.ascontiguousarray(values)], [0], mask, [U8_LEVELS], [0, U8_LEVELS]).ravel()
    counts = np.cumsum(hist.astype(np.float64))
    n = counts[-1]
    if n == 0:
        return float("nan")
    target = q * n
    level = int(np.searchsorted(counts, target, side="right"))
    level = min(level, U8_LEVELS - 1)
    below = counts[level - 1] if level > 0 else 0.0
    return level - 0.5 + (target - below) / max(float(hist[level]), 1.0)


def local_chroma_noise_dn(chroma: np.ndarray, *, exclude: np.ndarray, lag_px: int, quantile: float) -> float:
    """The chroma feature's noise in a crop, from the ``quantile`` of the absolute horizontal differences
    ``lag_px`` apart over the pixel pairs that both lie outside ``exclude`` (non-zero where a blob and its
    edge are; same shape as ``chroma``); nan if none.

        sigma = Q_q(|c(x + lag) - c(x)|) / (sqrt 2 * z_q),   z_q = Phi^-1((1 + q) / 2)

    (the difference of two samples has standard deviation sqrt 2 sigma, and the q quantile of a zero-mean
    normal's absolute value is z_q of it).  A low quantile reads the quieter part of the surround: a marker at
    the runway edge has grass on one side, whose texture is not the noise that could have made the blob."""
    if chroma.shape[1] <= lag_px:
        return float("nan")
    c = np.ascontiguousarray(chroma)
    keep = cv2.compare(cv2.bitwise_or(exclude[:, lag_px:], exclude[:, :-lag_px]), 0, cv2.CMP_EQ)
    z = float(ndtri(0.5 * (1.0 + quantile)))
    return float(quantile_dn(cv2.absdiff(c[:, lag_px:], c[:, :-lag_px]), quantile, mask=keep) / (math.sqrt(2.0) * z))


def noise_sigma_dn(img: np.ndarray, params: "FeatureParams") -> float:
    """Robust pixel-noise estimate of the green channel: 1.4826 MAD of horizontal differences / sqrt 2."""
    g = img[::params.noise_row_step, :, 1]
    if g.shape[1] < 2:
        return 0.0
    return float(1.4826 * median_abs_difference_dn(g, lag_px=1) / math.sqrt(2.0))


def chroma_noise_dn(chroma: np.ndarray, *, lag_px: int, row_step: int) -> float:
    """Robust noise of the chroma feature: 1.4826 MAD of horizontal differences ``lag_px`` apart / sqrt 2.

    The lag reaches past the feature's box blur (whose outputs ``w`` apart share no input pixel), so noise
    that the blur or the camera (JPEG, lens blur) made spatially correlated is not underestimated."""
    c = chroma[::row_step]
    if c.shape[1] <= lag_px:
        return 0.0
    return float(1.4826 * median_abs_difference_dn(c, lag_px=lag_px) / math.sqrt(2.0))


def feature_blur_px(img: np.ndarray, params: FeatureParams) -> tuple[int, int]:
    """(width, height) of the box filter :func:`color_features` applies to ``img`` before the features.

    Quiet images: ``pre_blur_w_px x pre_blur_h_px``.  Noisy ones: a box of ``(sigma / noisy_residual_dn)^2``
    pixels (the residual noise of a box mean is sigma / sqrt(area)), one pixel tall while its width fits in
    ``noisy_blur_max_w_px``, then 3, 5, ... tall; odd sizes only (an even box shifts the image by half a pixel).
    """
    sigma = noise_sigma_dn(img, params)
    if sigma <= params.noisy_sigma_dn:
        return params.pre_blur_w_px, params.pre_blur_h_px
    area = (sigma / params.noisy_residual_dn) ** 2
    w_max = params.noisy_blur_max_w_px
    h = 1
    while w_max * h < area:
        h += 2
    w = int(math.ceil(area / h))
    w += 1 - w % 2
    return max(params.pre_blur_w_px, min(w, w_max)), h


def min_channel(img: np.ndarray) -> np.ndarray:
    """(H, W) uint8: min(R, G, B) per pixel of an (H, W, 3) uint8 image.

    The image's rows read as H x 3W single-channel rows: a 1 x 3 erosion centred on the
    middle byte of each pixel's triplet is that pixel's minimum.  One pass over the
    interleaved bytes, 1.5-2x faster than cv2.min of the three strided channel views
    (which OpenCV copies out first).
    """
    h, w = img.shape[:2]
    rows = np.ascontiguousarray(img).reshape(h, 3 * w)
    triple = np.ones((1, 3), np.uint8)          # one pixel's three interleaved channels
    return np.ascontiguousarray(cv2.erode(rows, triple, anchor=(1, 0))[:, 1::3])


def _min_channel_block_means(img: np.ndarray, params: FeatureParams) -> np.ndarray:
    """Per ``bg_downsample`` block: the mean of min(R, G, B)."""
    H, W = img.shape[:2]
    k = params.bg_downsample
    return cv2.resize(min_channel(img), (max(W // k, 1), max(H // k, 1)), interpolation=cv2.INTER_AREA)


def _gate_black(block_means: np.ndarray, params: FeatureParams) -> np.ndarray:
    """The gate's black level per block: the darkest block mean within ``veil_gate_blocks`` square."""
    return cv2.erode(block_means, np.ones((params.veil_gate_blocks, params.veil_gate_blocks), np.uint8))


def _typical_black_dn(gate_black: np.ndarray) -> float:
    """A frame's typical black level: the median over its blocks of the gate's black level."""
    return median_dn(gate_black)


def black_level_blocks(img: np.ndarray, params: FeatureParams) -> tuple[np.ndarray, np.ndarray]:
    """Per ``bg_downsample`` block: the darkest block mean of the min channel within ``veil_blocks`` square
    (for the headroom) and within ``veil_gate_blocks`` square (for the gate)."""
    small = _min_channel_block_means(img, params)
    return cv2.erode(small, np.ones((params.veil_blocks, params.veil_blocks), np.uint8)), _gate_black(small, params)


def frame_black_level_dn(img: np.ndarray, params: FeatureParams) -> float:
    """The frame's typical black level (:func:`_typical_black_dn`), as the veil gate compares windows with it."""
    return _typical_black_dn(_gate_black(_min_channel_block_means(img, params), params))


def ground_blocks(*, camera, R_cam_to_runway: np.ndarray, x0: int, y0: int, w: int, h: int,
                  params: FeatureParams) -> np.ndarray:
    """Per ``bg_downsample`` block of the ``w`` x ``h`` image at (x0, y0) of the frame: 1.0 where the ray through
    the block's centre hits the ground (the glare lobe is the sun's reflection on it), else 0.0."""
    k = params.bg_downsample
    nx, ny = max(w // k, 1), max(h // k, 1)
    u = x0 + (np.arange(nx) + 0.5) * (w / nx)
    v = y0 + (np.arange(ny) + 0.5) * (h / ny)
    down = R_cam_to_runway[2] @ camera.K_inv                  # the ray's runway z (down) is linear in (u, v, 1)
    return ((down[0] * u[None, :] + down[1] * v[:, None] + down[2]) > 0.0).astype(np.float32)


def color_features(img: np.ndarray, params: FeatureParams = FeatureParams(), *,
                   blur_px: tuple[int, int] | None = None, frame_black_dn: float | None = None,
                   ground: np.ndarray | None = None) -> np.ndarray:
    """(H, C, V) uint8 image: hue (0-255), brightness-normalised chroma, value (:func:`feature_planes`)."""
    hue, chroma, value, _ = feature_planes(img, params, blur_px=blur_px, frame_black_dn=frame_black_dn,
                                           ground=ground)
    return cv2.merge([hue, chroma, value])


def feature_planes(img: np.ndarray, params: FeatureParams = FeatureParams(), *,
                   blur_px: tuple[int, int] | None = None, frame_black_dn: float | None = None,
                   ground: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Four (H, W) uint8 planes: hue (0-255), brightness-normalised chroma, value, and the divisor of the
    chroma (the local brightness, or where a veil lifts the black level, the headroom blend).

    Chroma ``max - min`` (= S V / 255) is unchanged by an additive white veil
    (glare, haze) where saturation ``(max - min) / max`` drops; dividing it by
    the local brightness (a blurred, downsampled V) makes it invariant to
    exposure and to brightness gradients.  In sRGB a veil still compresses the
    chroma toward white; where the local black level (:func:`black_level_blocks`)
    stands ``veil_lift_lo_dn``-``veil_lift_hi_dn`` above ``frame_black_dn`` (the
    whole frame's median black level, :func:`frame_black_level_dn`; default: this
    image's, which is the frame unless a window is passed) the divisor blends
    toward the headroom to white; elsewhere it is the brightness alone (bit-identical
    to the feature without the gate).  All 8-bit OpenCV arithmetic: ~1 ms for
    640x480 on one core.
    """
    bw, bh = feature_blur_px(img, params) if blur_px is None else blur_px
    black, gate_black = black_level_blocks(img, params)
    if frame_black_dn is None:
        frame_black_dn = _typical_black_dn(gate_black)
    if bw > 1 or bh > 1:
        img = cv2.blur(img, (bw, bh))
    hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV_FULL)
    # the three planes in one pass over the interleaved image (three cv2.extractChannel calls: 1.6x the time;
    # cv2.split: 2.5-4x)
    h, s, v = (np.empty(hsv.shape[:2], np.uint8) for _ in range(3))
    cv2.mixChannels([hsv], [h, s, v], [0, 0, 1, 1, 2, 2])
    chroma = cv2.multiply(s, v, scale=1.0 / 255.0)
    H, W = v.shape
    k = params.bg_downsample
    small = cv2.resize(v, (max(W // k, 1), max(H // k, 1)), interpolation=cv2.INTER_AREA)
    small = cv2.GaussianBlur(small, (0, 0), params.bg_blur_px)
    bg = cv2.max(cv2.resize(small, (W, H), interpolation=cv2.INTER_LINEAR), params.bg_floor)
    lift = gate_black.astype(np.float32) - frame_black_dn
    w_small = np.clip((lift - params.veil_lift_lo_dn) / (params.veil_lift_hi_dn - params.veil_lift_lo_dn), 0.0, 1.0)
    if ground is not None:      # a bright sky also stands above the frame's black level, but carries no lobe
        w_small *= ground
    if w_small.any():
        # the blend only where the upsampled weight can be non-zero: within a block of an open block (bilinear)
        rows, cols, _ = _crop_around((w_small > 0.0).view(np.uint8), pad_px=VEIL_CROP_PAD_BLOCKS)
        sy, sx = H / w_small.shape[0], W / w_small.shape[1]          # k, or about k for a window
        ys = slice(int(math.floor(rows.start * sy)), min(int(math.ceil(rows.stop * sy)), H))
        xs = slice(int(math.floor(cols.start * sx)), min(int(math.ceil(cols.stop * sx)), W))
        headroom = cv2.GaussianBlur(cv2.subtract(255, black), (0, 0), params.bg_blur_px)
        veil = cv2.max(_upsampled_crop(headroom, size=(W, H), rows=rows, cols=cols, ys=ys, xs=xs), params.veil_floor)
        bg_in = bg[ys, xs]
        norm_in = cv2.max(cv2.min(bg_in, veil), cv2.convertScaleAbs(bg_in, alpha=1.0 / params.veil_max_gain))
        # not blurred further: a blur would carry the open gate of a bright sky down over the far markers at
        # the horizon, which the erosion in the black level has kept out
        w_in = _upsampled_crop(w_small, size=(W, H), rows=rows, cols=cols, ys=ys, xs=xs)
        # bg (1 - w) + norm w in float32, rounded half to even (convertScaleAbs, as np.rint): where w is 0 that is
        # bg exactly, so the whole crop is blended in five OpenCV passes (boolean indexing took 3x as long)
        blend = cv2.add(cv2.multiply(bg_in, cv2.subtract(1.0, w_in), dtype=cv2.CV_32F),
                        cv2.multiply(norm_in, w_in, dtype=cv2.CV_32F))
        cv2.convertScaleAbs(blend, dst=bg_in)
    cn8 = cv2.divide(chroma, bg, scale=params.ref_level)
    return h, cn8, v, bg


def _upsampled_crop(small: np.ndarray, *, size: tuple[int, int], rows: slice, cols: slice, ys: slice,
                    xs: slice) -> np.ndarray:
    """``cv2.resize(small, size, INTER_LINEAR)[ys, xs]``, the crop ``ys, xs`` of the upsampled image, where
    ``rows, cols`` are the blocks of ``small`` that cover it.

    Where the size is a whole multiple k of ``small``'s, only the blocks are upsampled: output pixel x samples
    the source at (x + 1/2) / k - 1/2, which a crop shifts by whole source pixels (the same interpolation
    weights), so the values are the same except within half a block of a crop edge inside the image, where the
    crop's own border is clamped; the veil blend reads only pixels with a non-zero weight, which
    :data:`VEIL_CROP_PAD_BLOCKS` keeps a block further in. Otherwise (a window of another size) the whole
    image is upsampled and cropped."""
    W, H = size
    ny, nx = small.shape[:2]
    if W % nx or H % ny or (W // nx) != (H // ny):
        return cv2.resize(small, size, interpolation=cv2.INTER_LINEAR)[ys, xs]
    k = W // nx
    part = cv2.resize(small[rows, cols], ((cols.stop - cols.start) * k, (rows.stop - rows.start) * k),
                      interpolation=cv2.INTER_LINEAR)
    y0, x0 = rows.start * k, cols.start * k
    return part[ys.start - y0:ys.stop - y0, xs.start - x0:xs.stop - x0]


def _hue_mask(hsv: np.ndarray, rng_: ColorRange) -> np.ndarray:
    if rng_.hue_lo <= rng_.hue_hi:
        return cv2.inRange(hsv, (rng_.hue_lo, rng_.sat_min, rng_.val_min), (rng_.hue_hi, 255, 255))
    a = cv2.inRange(hsv, (rng_.hue_lo, rng_.sat_min, rng_.val_min), (255, 255, 255))
    b = cv2.inRange(hsv, (0, rng_.sat_min, rng_.val_min), (rng_.hue_hi, 255, 255))
    return cv2.bitwise_or(a, b)


def _at_least(plane: np.ndarray, level: int) -> np.ndarray:
    """255 where ``plane >= level`` (uint8), else 0."""
    return cv2.threshold(plane, level - 1, 255, cv2.THRESH_BINARY)[1]


@cache
def _decode_lut() -> np.ndarray:
    """The camera's sRGB decode table (:func:`vision.camera_model.srgb_decode_lut`), read-only, shared."""
    lut = srgb_decode_lut()
    lut.flags.writeable = False
    return lut


def _surround_difference(lin: np.ndarray, surround_lin: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """d = L - L_s (int16 linear radiance in SURROUND_LEVELS, per channel; :class:`SurroundParams`), its largest
    and smallest channel and its chroma (largest - smallest)."""
    d = cv2.subtract(lin, surround_lin)
    r, g, b = (cv2.extractChannel(d, i) for i in range(3))
    d_max, d_min = cv2.max(cv2.max(r, g), b), cv2.min(cv2.min(r, g), b)
    return d, d_max, d_min, cv2.subtract(d_max, d_min)


def _difference_noise(chroma: np.ndarray, *, row_step: int = 1) -> float:
    """Robust noise of a chroma plane: 1.4826 MAD of its horizontal differences (every ``row_step``-th row)
    / sqrt 2, in the plane's levels."""
    rows = chroma[::row_step]
    return 1.4826 * float(np.median(cv2.absdiff(rows[:, 1:], rows[:, :-1]))) / math.sqrt(2.0)


def _difference_hues(d: np.ndarray) -> np.ndarray:
    """(N,) int hues, the 0-255 scale of the calibrated ranges, of N differences d ((N, 3), per channel): the hue
    of d - min(d) >= 0 (a common offset of the channels leaves the hue), in degrees, taken to the 0-255 scale as
    OpenCV's 8-bit HSV_FULL rounds it (360 degrees wrap to 0)."""
    px = d.astype(np.float32) - d.min(axis=1, keepdims=True).astype(np.float32)
    hue_deg = cv2.cvtColor(px.reshape(-1, 1, 3), cv2.COLOR_RGB2HSV)[:, 0, 0]
    return np.rint(hue_deg * (U8_LEVELS / 360.0)).astype(np.int32) % U8_LEVELS


def ring_difference(img: np.ndarray, *, blob: np.ndarray, x: int, y: int, ring_px: int,
                    exclude: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """(d, L_ring): the difference d = L(blob) - L(ring) of the medians, per channel, of ``img``'s linear radiance
    (SURROUND_LEVELS, float) over ``blob`` (0/1, its bounding-box crop at (x, y)) and over its ring of ``ring_px``
    (:func:`_blob_ring`), and the ring's median L_ring; None where the ring is empty.  Pixels set in ``exclude``
    (uint8, the shape of ``img``'s plane), where given, are left out of the ring.

    Light added over the blob and its ring alike (a flare ghost, a tinted veil) cancels in d, which keeps the
    paint's difference from its ground (:class:`TintedPaintParams`)."""
    h, w = img.shape[:2]
    (x0, y0, x1, y1), inner, _, ring = _blob_ring(blob, x=x, y=y, ring_px=ring_px, w=w, h=h)
    if exclude is not None:
        ring = cv2.bitwise_and(ring, cv2.compare(exclude[y0:y1, x0:x1], 0, cv2.CMP_EQ))
    if not cv2.countNonZero(ring):
        return None
    return _ring_medians(cv2.LUT(img[y0:y1, x0:x1], _decode_lut16()), inner=inner, ring=ring)


def _ring_medians(lin: np.ndarray, *, inner: np.ndarray, ring: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(d, L_ring) of :func:`ring_difference` for a crop ``lin`` of the image's linear radiance
    (:func:`_decode_lut16`) and its blob and ring masks."""
    ring_lin = np.median(lin[ring > 0], axis=0)
    return np.median(lin[inner > 0], axis=0) - ring_lin, ring_lin


def difference_has_hue(d: np.ndarray, ring_lin: np.ndarray, *, min_relative_chroma: float) -> bool:
    """Whether a difference d (:func:`ring_difference`) has a hue to read: a chroma max(d) - min(d) of at least
    ``min_relative_chroma`` of the ring's brightest channel (TintedPaintParams.min_relative_chroma; a clipped or
    washed-out marker's d is near zero)."""
    return float(d.max() - d.min()) >= min_relative_chroma * max(float(ring_lin.max()), 1.0)


def difference_hue(d: np.ndarray) -> int:
    """The hue (0-255, as the calibrated ranges) of one difference d (3,): :func:`_difference_hues`."""
    return int(_difference_hues(np.asarray(d, np.float64).reshape(1, 3))[0])


def _paint_pixels(*, d: np.ndarray, d_max: np.ndarray, d_min: np.ndarray, chroma: np.ndarray, threshold: float,
                  sign_frac: float | None, exclude: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pixels (rows, columns) where d could be paint -- a chroma of at least ``threshold`` (levels), one
    channel above +sign_frac x its chroma and another below -sign_frac x it (paint adds and absorbs; None: no
    sign test), and not set in ``exclude`` (uint8, where given) -- and the hue of d there
    (:func:`_difference_hues`), computed for those pixels only."""
    ok = cv2.compare(chroma, threshold, cv2.CMP_GE)
    if sign_frac is not None:
        above = cv2.addWeighted(d_max, 1.0, chroma, -sign_frac, 0.0, dtype=cv2.CV_32F)      # d_max - f chroma
        below = cv2.addWeighted(d_min, 1.0, chroma, sign_frac, 0.0, dtype=cv2.CV_32F)       # d_min + f chroma
        ok = cv2.bitwise_and(ok, cv2.bitwise_and(cv2.compare(above, 0.0, cv2.CMP_GE),
                                                 cv2.compare(below, 0.0, cv2.CMP_LE)))
    if exclude is not None:
        ok = cv2.bitwise_and(ok, cv2.bitwise_not(exclude))
    points = cv2.findNonZero(ok)        # x, y in row-major order, as np.nonzero (2.5x its speed)
    if points is None:
        return np.zeros(0, np.intp), np.zeros(0, np.intp), np.zeros(0, np.int32)
    points = points.reshape(-1, 2)
    xs, ys = points[:, 0], points[:, 1]
    return ys, xs, _difference_hues(d[ys, xs])


def _paint_mask(shape: tuple[int, int], pixels: tuple[np.ndarray, np.ndarray, np.ndarray], rng_: "ColorRange"
                ) -> np.ndarray:
    """(H, W) uint8 0/1 of shape ``shape``: the :func:`_paint_pixels` whose hue lies in ``rng_``."""
    ys, xs, hue = pixels
    inside = _hue_lut(rng_)[hue] > 0
    mask = np.zeros(shape, np.uint8)
    mask[ys[inside], xs[inside]] = 1
    return mask


SURROUND_LEVELS = 4096   # the surround difference's linear radiance in int16 levels (white: 4096)


@cache
def _decode_lut16() -> np.ndarray:
    """(256,) int16 linear radiance of each 8-bit code in SURROUND_LEVELS (:func:`_decode_lut` rounded), read-only."""
    lut = np.rint(_decode_lut().astype(np.float64) * SURROUND_LEVELS).astype(np.int16)
    lut.flags.writeable = False
    return lut


@cache
def _hue_lut(rng_: ColorRange) -> np.ndarray:
    """(256,) uint8, read-only (one table per range, shared): 255 for the hues inside ``rng_``, else 0."""
    hue = np.arange(U8_LEVELS)
    inside = ((hue >= rng_.hue_lo) & (hue <= rng_.hue_hi) if rng_.hue_lo <= rng_.hue_hi
              else (hue >= rng_.hue_lo) | (hue <= rng_.hue_hi))
    lut = np.where(inside, 255, 0).astype(np.uint8)
    lut.flags.writeable = False
    return lut


@cache
def _hue_gaps(ranges: tuple[tuple[str, ColorRange], ...]) -> tuple[np.ndarray, np.ndarray, tuple[tuple[str, str], ...]]:
    """The hues between the colours' ranges (``ranges``: (colour, range) pairs): a (256,) uint8 table, 255 for a
    hue in no range; a (256,) int16 table of each such hue's gap (-1 inside a range); and each gap's two
    neighbouring colours (the one below, the one above), gaps numbered upward from the lowest range's upper end.
    Read-only, one set per set of ranges."""
    inside = np.zeros(U8_LEVELS, bool)
    for _, r in ranges:
        inside |= _hue_lut(r) > 0
    order = sorted(ranges, key=lambda cr: cr[1].hue_lo)
    index = np.full(U8_LEVELS, -1, np.int16)
    neighbours = []
    for k, (below, r) in enumerate(order):
        above = order[(k + 1) % len(order)][0]
        hue = (r.hue_hi + 1) % U8_LEVELS
        while not inside[hue] and index[hue] < 0:
            index[hue] = len(neighbours)
            hue = (hue + 1) % U8_LEVELS
        if index[(r.hue_hi + 1) % U8_LEVELS] == len(neighbours):
            neighbours.append((below, above))
    gap = np.where(inside, 0, 255).astype(np.uint8)
    for t in (gap, index):
        t.flags.writeable = False
    return gap, index, tuple(neighbours)


def _channel_mask(*, h: np.ndarray, c: np.ndarray, v: np.ndarray, rng_: ColorRange,
                  hue_in: np.ndarray | None = None, chroma_ok: np.ndarray | None = None) -> np.ndarray:
    """:func:`_hue_mask` (bit-identical) from the split channels: one table look-up and one or two thresholds
    on single channels, about 4x faster than ``cv2.inRange`` on the 3-channel image.  ``hue_in`` and
    ``chroma_ok``, where the caller has them already, are ``rng_``'s hue-range and chroma planes."""
    mask = cv2.LUT(h, _hue_lut(rng_)) if hue_in is None else hue_in
    if chroma_ok is not None:
        mask = cv2.bitwise_and(mask, chroma_ok)
    elif rng_.sat_min > 0:
        mask = cv2.bitwise_and(mask, _at_least(c, rng_.sat_min))
    if rng_.val_min > 0:
        mask = cv2.bitwise_and(mask, _at_least(v, rng_.val_min))
    return mask


MAX_SHARED_MASKS = 8   # ranges that :func:`_channel_masks` codes as the bits of one uint8 plane


@cache
def _bit_tables(ranges: tuple[ColorRange, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[np.ndarray, ...]]:
    """For :func:`_channel_masks`: (256,) uint8 tables, read-only, of the hue, chroma and value levels with bit k set
    where range k admits them, and per range the table of codes to its mask (255 where bit k is set)."""
    level = np.arange(U8_LEVELS)
    hue = np.zeros(U8_LEVELS, np.uint8)
    chroma = np.zeros(U8_LEVELS, np.uint8)
    value = np.zeros(U8_LEVELS, np.uint8)
    for k, r in enumerate(ranges):
        hue |= np.where(_hue_lut(r) > 0, 1 << k, 0).astype(np.uint8)
        chroma |= np.where(level >= r.sat_min, 1 << k, 0).astype(np.uint8)
        value |= np.where(level >= r.val_min, 1 << k, 0).astype(np.uint8)
    masks = tuple(np.where(level & (1 << k), 255, 0).astype(np.uint8) for k in range(len(ranges)))
    for t in (hue, chroma, value, *masks):
        t.flags.writeable = False
    return hue, chroma, value, masks


def _channel_masks(*, h: np.ndarray, c: np.ndarray, v: np.ndarray, ranges: dict[str, ColorRange]) -> dict[str, np.ndarray]:
    """:func:`_channel_mask` of each range (bit-identical), the planes read once for all of them: one table look-up
    per plane sets bit k where range k admits the level, their AND holds every range's mask as a bit, and one
    look-up per range takes its mask out (for four ranges 7 passes over the planes instead of 12)."""
    if len(ranges) == 1 or len(ranges) > MAX_SHARED_MASKS:
        return {name: _channel_mask(h=h, c=c, v=v, rng_=r) for name, r in ranges.items()}
    hue, chroma, value, masks = _bit_tables(tuple(ranges.values()))
    code = cv2.LUT(h, hue)
    if any(r.sat_min > 0 for r in ranges.values()):
        code = cv2.bitwise_and(code, cv2.LUT(c, chroma))
    if any(r.val_min > 0 for r in ranges.values()):
        code = cv2.bitwise_and(code, cv2.LUT(v, value))
    return {name: cv2.LUT(code, table) for name, table in zip(ranges, masks)}


def _growth_range(*, ranges: dict[str, ColorRange], color: str, hp: HysteresisParams) -> ColorRange:
    """``color``'s range loosened for blob growth (:class:`HysteresisParams`)."""
    r = ranges[color]
    lo, hi = r.hue_lo, r.hue_hi if r.hue_lo <= r.hue_hi else r.hue_hi + U8_LEVELS      # unwrapped, hi >= lo
    pad_lo = pad_hi = hp.hue_pad
    for other, o in ranges.items():
        if other == color:
            continue
        olo, ohi = o.hue_lo, o.hue_hi if o.hue_lo <= o.hue_hi else o.hue_hi + U8_LEVELS
        gap_up = (olo - hi) % U8_LEVELS           # from this range's top up to the other's bottom
        gap_down = (lo - ohi) % U8_LEVELS         # from the other's top up to this range's bottom
        if (olo - lo) % U8_LEVELS <= hi - lo or (lo - olo) % U8_LEVELS <= ohi - olo:
            pad_lo = pad_hi = 0                   # the ranges overlap: no room to grow into
        pad_hi = min(pad_hi, gap_up // 2)
        pad_lo = min(pad_lo, gap_down // 2)
    return ColorRange(hue_lo=(lo - pad_lo) % U8_LEVELS, hue_hi=(hi + pad_hi) % U8_LEVELS,
                      sat_min=int(math.ceil(hp.chroma_frac * r.sat_min)), val_min=r.val_min)


def _filled_blob(cnt, *, box: tuple[int, int, int, int], mask: np.ndarray, origin: tuple[int, int]) -> np.ndarray:
    """(bh, bw) uint8, 1 inside the contour ``cnt`` (region coordinates, bounding box ``box`` = (bx, by, bw, bh))
    where ``mask`` (a crop of the region whose pixel (0, 0) is the region's ``origin``) is set, else 0: the
    contour filled, without the holes that belong to other blobs."""
    bx, by, bw, bh = box
    blob = np.zeros((bh, bw), np.uint8)
    cv2.drawContours(blob, [cnt], -1, 1, thickness=cv2.FILLED, offset=(-bx, -by))
    mx, my = bx - origin[0], by - origin[1]
    # min(1, m) is 1 wherever the mask is set (any nonzero level), 0 elsewhere: one call, no boolean temporary
    return cv2.min(blob, mask[my:my + bh, mx:mx + bw], dst=blob)


def _otsu_classes(values: np.ndarray) -> tuple[int, float] | None:
    """Otsu's split of ``values`` (uint8, 1-D): its level (the upper class is above it) and the distance between
    the two classes' means (levels); None where one class is empty.

    The means come from the values' histogram: integer sums over integer counts, exactly the quotients that
    averaging the two classes' values would give (a sum of fewer than 2**53 small integers is exact in float64)."""
    level, _ = cv2.threshold(values.reshape(-1, 1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    lvl = int(level)
    hist = np.bincount(values, minlength=U8_LEVELS)
    n_high = int(hist[lvl + 1:].sum())
    n_low = values.size - n_high
    if n_high == 0 or n_low == 0:
        return None
    levels = np.arange(U8_LEVELS)
    return lvl, int(hist[lvl + 1:] @ levels[lvl + 1:]) / n_high - int(hist[:lvl + 1] @ levels[:lvl + 1]) / n_low


def _class_split(plane: np.ndarray, *, blob: np.ndarray, upper: bool) -> tuple[np.ndarray, float] | None:
    """The pixels of ``blob`` (0/1) in the upper class (``upper``) or the lower one of Otsu's split of ``plane``
    (uint8, the blob's box) over the blob, 0/1, and the distance between the two classes' means (levels); None
    where one class is empty."""
    classes = _otsu_classes(plane[blob > 0])
    if classes is None:
        return None
    return cv2.bitwise_and(cv2.compare(plane, classes[0], cv2.CMP_GT if upper else cv2.CMP_LE), blob), classes[1]


def _class_core(plane: np.ndarray, *, blob: np.ndarray, upper: bool, min_separation_dn: float) -> np.ndarray | None:
    """:func:`_class_split`'s class of ``blob``; None where one class is empty or the two classes' means lie less
    than ``min_separation_dn`` apart (inf: always None)."""
    if min_separation_dn == math.inf:
        return None
    split = _class_split(plane, blob=blob, upper=upper)
    return None if split is None or split[1] < min_separation_dn else split[0]


def _grown_mask(*, loose_mask: np.ndarray, seeds: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The connected components (8-connected) of ``loose_mask`` (or ``mask``) that hold a ``seeds`` pixel
    (a flood fill from one pixel of each seed blob: the cost scales with the grown area, not the frame)."""
    lo = cv2.bitwise_or(loose_mask, mask)
    for cnt in cv2.findContours(seeds, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)[0]:
        x, y = cnt[0, 0].tolist()
        if lo[y, x] == 255:
            cv2.floodFill(lo, None, (x, y), 128, flags=8)
    return cv2.compare(lo, 128, cv2.CMP_EQ)


VEIL_CROP_PAD_BLOCKS = 2   # the veil blend's crop: open blocks and two more around (bilinear upsampling reaches one)
CROP_PAD_PX = 2   # a colour's crop reaches this far past its mask's bounding box: a mask pixel on the crop's
                  # edge would keep its 3x3 seed core (erosion reads outside as set), one pixel off it does not


def _span_within(lo: int, hi: int, *, size: int, limit: int) -> tuple[int, int]:
    """[lo, hi) widened about its middle to at least ``size`` and moved (then clipped) to lie inside [0, limit)."""
    if hi - lo < size:
        lo -= (size - (hi - lo)) // 2
        hi = lo + size
    if lo < 0:
        lo, hi = 0, hi - lo
    if hi > limit:
        lo, hi = lo - (hi - limit), limit
    return max(lo, 0), min(hi, limit)


def _blob_ring(blob: np.ndarray, *, x: int, y: int, ring_px: int, w: int, h: int
               ) -> tuple[tuple[int, int, int, int], np.ndarray, np.ndarray, np.ndarray]:
    """The box (x0, y0, x1, y1) around ``blob`` (its bounding-box crop at (x, y) in a w x h plane) grown by
    ``ring_px`` and clipped to the plane, and in that box the blob, the blob with its ring (dilated by ring_px)
    and the ring alone, uint8 masks."""
    x0, y0, x1, y1 = max(x - ring_px, 0), max(y - ring_px, 0), min(x + blob.shape[1] + ring_px, w), \
        min(y + blob.shape[0] + ring_px, h)
    inner = cv2.copyMakeBorder(blob, y - y0, y1 - y - blob.shape[0], x - x0, x1 - x - blob.shape[1],
                               cv2.BORDER_CONSTANT, value=0)
    near = cv2.dilate(inner, _square_kernel(2 * ring_px + 1))
    return (x0, y0, x1, y1), inner, near, cv2.subtract(near, inner)


@cache
def _square_kernel(side_px: int) -> np.ndarray:
    """A side x side structuring element of ones (read-only, kept: the ring of every blob uses one)."""
    k = np.ones((side_px, side_px), np.uint8)
    k.flags.writeable = False
    return k


def _rect_fill(contour: np.ndarray, area_px: float) -> float:
    """A blob's share of its rotated bounding box (the contour's minimum-area rectangle grown by one pixel):
    ellipse and half disc pi/4, rectangle 1."""
    (_, _), (rw, rh), _ = cv2.minAreaRect(contour)
    return area_px / ((rw + 1.0) * (rh + 1.0))


def _crop_around(mask: np.ndarray, *, pad_px: int) -> tuple[slice, slice, tuple[int, int]] | None:
    """The rows and columns of ``mask``'s set pixels' bounding box grown by ``pad_px`` (clipped to the mask),
    and its top-left corner (x, y); None where no pixel is set."""
    x, y, w, h = cv2.boundingRect(mask)
    if w == 0 or h == 0:
        return None
    x0, y0 = max(x - pad_px, 0), max(y - pad_px, 0)
    x1, y1 = min(x + w + pad_px, mask.shape[1]), min(y + h + pad_px, mask.shape[0])
    return slice(y0, y1), slice(x0, x1), (x0, y0)


def _coverage_weighted_centre(chroma: np.ndarray, *, blob: np.ndarray, base: float, origin: tuple[int, int],
                              fallback: tuple[float, float]) -> tuple[float, float]:
    """The centre (u, v), pixels, of a blob whose pixels count by the share of them the marker covers:

        u = sum_i w_i (x_i + 1/2) / sum_i w_i,   w_i = clip(c_i - base, 0, full - base) over the blob's pixels i

    (v likewise), c_i the pixel's chroma, ``base`` the surround's (the ring's mean) and ``full`` the mean chroma
    of the blob's interior (the blob eroded by 3 x 3; no cap when nothing is left, a blob 1-2 px thick).
    A pixel on the rim that the disc covers in part has the chroma of the mix, so its weight is in proportion
    to that share, where the binary centroid counts it whole or not at all: at blob heights of 2-4 px on
    approach that all-or-nothing step, not the pixel noise, dominates the centre's error.  The cap makes the
    inside count evenly: weighting by the chroma itself pulls the centre of a large blob toward its more
    saturated side (a gradient, glare, the normalisation's divisor), and on rendered frames at 45-100 m did worse
    than the binary centroid.  ``chroma`` and ``blob`` are the blob's bounding-box crops, ``origin`` the crop's
    top-left pixel in the image; ``fallback`` when no pixel stands above ``base``.
    """
    # c - base on the blob's pixels, 0 elsewhere (the masked subtract leaves the zeros it is given)
    w = cv2.subtract(chroma, base, dst=np.zeros(chroma.shape, np.float32), mask=blob, dtype=cv2.CV_32F)
    w = cv2.max(w, 0.0)
    interior = cv2.erode(blob, _square_kernel(3))
    if cv2.countNonZero(interior):
        w = cv2.min(w, max(cv2.mean(chroma, mask=interior)[0] - base, 1e-6))
    m = cv2.moments(w)
    if m["m00"] <= 0.0:
        return fallback
    return m["m10"] / m["m00"] + origin[0] + 0.5, m["m01"] / m["m00"] + origin[1] + 0.5


def _angle_diff_rad(a: float, b: float) -> float:
    """Difference of two axis directions (mod pi), 0..pi/2."""
    d = (a - b) % math.pi
    return min(d, math.pi - d)


# ----------------------------------------------------------------------------- blob pipeline

@dataclass(frozen=True)
class _Region:
    """One searched rectangle of the image, with the colours wanted there and the expected marker size."""

    x0: int
    y0: int
    x1: int
    y1: int
    colors: tuple[str, ...]
    predicted: tuple[tuple["PredictedMarker", float], ...] = ()   # the predictions in it, each with its window's
                                                                 # half-width (px)

    def radius_px(self, color: str) -> float | None:
        """The predicted semi-major axis of ``color`` here; None if it is not predicted here, or predicted twice
        (6 or 8 markers in one merged window: no size test for it, the shape is still tested)."""
        radii = [p.radius_px for p, _ in self.predicted if p.color == color]
        return radii[0] if len(radii) == 1 else None


def _check_color_pairs(pairs: tuple[tuple[str, str], ...], *, name: str, meaning: str) -> None:
    """Raise a ValueError naming ``name`` unless each of ``pairs`` is two different colours of COLORS, in the order
    ``meaning`` says."""
    for pair in pairs:
        if len(pair) != 2 or any(c not in COLORS for c in pair) or pair[0] == pair[1]:
            raise ValueError(f"{name} {pair!r}: give {meaning}, two different colours of {', '.join(COLORS)}")


def _check_colors(colors: tuple[str, ...], *, name: str) -> None:
    """Raise a ValueError naming ``name`` unless each of ``colors`` is a colour of COLORS (an unknown name would
    otherwise be ignored silently: the rule it belongs to would apply to no colour)."""
    unknown = [c for c in colors if c not in COLORS]
    if unknown:
        raise ValueError(f"{name} {tuple(colors)!r}: no marker colour: {', '.join(map(repr, unknown))}; give "
                         f"colours of {', '.join(COLORS)}")


class MarkerDetector:
    """The blob pipeline with its loaded thresholds (immutable after construction)."""

    def __init__(self, *, thresholds: ColorThresholds | None = None, params: DetectorParams | None = None):
        self.thresholds = thresholds if thresholds is not None else ColorThresholds.load()
        self.params = params if params is not None else DetectorParams()
        pair = self.params.blob.channel_order_pair
        if pair and (len(pair) != 2 or any(c not in PAINT_CHANNEL for c in pair)):
            raise ValueError(f"BlobParams.channel_order_pair {pair!r}: give two of {', '.join(PAINT_CHANNEL)}, or ()")
        _check_color_pairs(self.params.fringe.complement_pairs, name="FringeParams.complement_pairs",
                           meaning="(detection, fringe)")
        bp, vp = self.params.blob, self.params.frame_surround.veiled
        for colors, name in ((bp.low_contrast.colors, "LowContrastParams.colors"),
                             (bp.lift_test_colors, "BlobParams.lift_test_colors"),
                             (vp.colors, "VeiledPaintParams.colors"),
                             (vp.elliptical_outline_colors, "VeiledPaintParams.elliptical_outline_colors"),
                             (vp.not_over_whole_frame, "VeiledPaintParams.not_over_whole_frame")):
            _check_colors(colors, name=name)
        tp = self.params.tinted
        if tp.enabled:
            if set(self.thresholds.difference) != set(COLORS):
                raise ValueError("TintedPaintParams is enabled but the colour thresholds have no difference hue "
                                 "ranges; rerun `python -m vision.calibrate`, or pass TintedPaintParams(enabled=False)")
            _check_color_pairs(tp.relabel_pairs, name="TintedPaintParams.relabel_pairs", meaning="(read as, paint)")

    def detect(self, image: np.ndarray, *, hint: DetectionHint | None = None, t_s: float = float("nan")
               ) -> list[MarkerDetection]:
        return self.detect_with_rejections(image, hint=hint, t_s=t_s)[0]

    def detect_with_rejections(self, image: np.ndarray, *, hint: DetectionHint | None = None,
                               t_s: float = float("nan")) -> tuple[list[MarkerDetection], dict[str, int]]:
        """Detections and the number of candidate blobs rejected by each test (for diagnosis)."""
        img = _as_rgb8(image)
        H, W = img.shape[:2]
        R_c2r = hint.R_cam_to_runway if hint is not None else None
        cam = hint.camera if hint is not None else None
        rejected: dict[str, int] = {}
        if hint is not None and hint.predicted:
            out: list[MarkerDetection] = []
            # a window inside a glare lobe sees only the lobe: the veil gate compares with the whole frame
            frame_black = frame_black_level_dn(img, self.params.features)
            for reg in _windows(hint, W, H):
                out.extend(self._detect_region(img, region=reg, full_w=W, full_h=H, t_s=t_s, camera=cam,
                                               R_cam_to_runway=R_c2r, rejected=rejected, frame_black_dn=frame_black))
            return _dedupe(out), rejected
        reg = _Region(0, 0, W, H, COLORS)
        return self._detect_region(img, region=reg, full_w=W, full_h=H, t_s=t_s, camera=cam,
                                   R_cam_to_runway=R_c2r, rejected=rejected), rejected

    def _detect_region(self, image: np.ndarray, *, region: _Region, full_w: int, full_h: int, t_s: float,
                       camera, R_cam_to_runway, rejected: dict[str, int], frame_black_dn: float | None = None
                       ) -> list[MarkerDetection]:
        bp = self.params.blob
        x0, y0 = region.x0, region.y0
        img = image[region.y0:region.y1, region.x0:region.x1]
        blur_px = feature_blur_px(img, self.params.features)
        quiet = blur_px == (self.params.features.pre_blur_w_px, self.params.features.pre_blur_h_px)
        ground = None if camera is None or R_cam_to_runway is None else ground_blocks(
            camera=camera, R_cam_to_runway=R_cam_to_runway, x0=x0, y0=y0, w=img.shape[1], h=img.shape[0],
            params=self.params.features)
        hue, sat, val, divisor = feature_planes(img, self.params.features, blur_px=blur_px,
                                                frame_black_dn=frame_black_dn, ground=ground)
        h, w = img.shape[:2]
        # the chroma feature's noise, measured where the divisor is typical; elsewhere it scales as 1 / divisor
        step = self.params.features.noise_row_step
        chroma_noise = chroma_noise_dn(sat, lag_px=blur_px[0] + 1, row_step=step)
        typical_divisor = max(median_dn(divisor[::step, ::step]), 1.0)
        max_area = bp.max_area_frac * full_w * full_h
        m = bp.border_margin_px
        found: list[MarkerDetection] = []
        blobs: dict[int, tuple[int, int, np.ndarray]] = {}   # id(detection): its blob (x, y, pixels), region coords
        last_blob: tuple[int, int, np.ndarray] | None = None  # the blob the latest ``test`` call filled
        light = False           # whether the latest ``test`` call passed a blob of light over the surface
                                # (BlobParams.grown_lift_median_dn, faint_margin, pale_margin): only its darker part
                                # may stand (as_paint)

        def count(why: str) -> None:
            rejected[why] = rejected.get(why, 0) + 1

        hp = self.params.hysteresis
        predicted_radius = {c: region.radius_px(c) for c in region.colors}   # per contour below: looked up once

        def test(cnt, *, mask, origin: tuple[int, int], color: str, reject, grown: bool = False,
                 source: str = "blob") -> bool:
            """Test one contour (region coordinates) of ``mask`` (a crop of the region whose pixel (0, 0) is the
            region's ``origin``); append a detection (of ``source``, MarkerDetection.source) and return True if it
            passes.  ``reject`` records a rejection (as "grown_<test>" for a grown blob: its calibrated-mask blobs
            are tested next)."""
            if len(cnt) < 3:                     # 1-2 pixel specks: below any marker size
                return False
            bx, by, bw, bh = cv2.boundingRect(cnt)
            if bw * bh < bp.min_area_px:
                return False
            blob = _filled_blob(cnt, box=(bx, by, bw, bh), mask=mask, origin=origin)
            nonlocal last_blob, light
            last_blob, light = (bx, by, blob), False
            if bw * bh > max_area and cv2.countNonZero(blob) > max_area:   # a sky or grass blob: no moments
                reject("area")
                return False
            mo = cv2.moments(blob)               # 0/1 pixels: the binary moments (_moment_ellipse)
            area = mo["m00"]
            if area < bp.min_area_px or area > max_area:
                reject("area")
                return False
            ell = _moment_ellipse(mo)
            cx, cy, a, b, ang = ell
            fill = area / (math.pi * a * b)
            if not (bp.fill_lo <= fill <= bp.fill_hi):
                reject("fill")
                return False
            if b / a < bp.min_axis_ratio:
                reject("axis_ratio")
                return False
            unaided = camera is None and predicted_radius[color] is None   # no hint to test the shape against
            if a < bp.min_semi_major_px and unaided:
                reject("speck")
                return False
            noise_k = bp.small_contrast_noise_k if unaided and a < bp.small_semi_major_px else bp.contrast_noise_k
            rect_fill = math.nan                # the blob's share of its rotated bounding box, where tested
            if b >= bp.min_rect_minor_px:
                rect_fill = _rect_fill(cnt, area)
                if rect_fill > bp.max_rect_like:
                    reject("rect_like")
                    return False
            X0, Y0 = bx + x0, by + y0                           # full-image coordinates
            cut_image = X0 < m or Y0 < m or X0 + bw > full_w - m or Y0 + bh > full_h - m
            cut_window = bx == 0 or by == 0 or bx + bw == w or by + bh == h
            if cut_image or cut_window:
                reject("border" if cut_image else "window_edge")
                return False
            u, v = cx + bx + 0.5 + x0, cy + by + 0.5 + y0
            shape_sigmas = (math.nan, math.nan, math.nan)
            if camera is not None and R_cam_to_runway is not None:
                # The marker's own ellipse lies between the thresholded blob's (cut where the blurred chroma
                # crosses the threshold: as narrow as the blur's plateau) and the blob with the whole box blur
                # taken out (its full support); either one matching the expected disc passes.
                da, db, dang = _deblurred_ellipse(a=a, b=b, angle_rad=ang, blur_px=blur_px)
                shape = expected_ellipse_shape(camera=camera, R_cam_to_runway=R_cam_to_runway, u_px=u, v_px=v)
                why = self._ellipse_mismatch(shape=shape, a=da, b=db, ang=dang, radius_px=predicted_radius[color],
                                             a_size=a)
                if why and (da, db, dang) != (a, b, ang):
                    why = self._ellipse_mismatch(shape=shape, a=a, b=b, ang=ang, radius_px=predicted_radius[color],
                                                 a_size=a) and why
                if why:
                    reject(why)
                    return False
                # in a noisy frame the wider pre-blur fills a hidden part back in: there the area is the blob's
                # before the blur (scaled by its deblurred moment axes); a quiet frame's own blob is the measure
                shape_sigmas = self._shape_sigmas(shape=shape, area_px2=area if quiet else area * (da * db) / (a * b),
                                                  angle_rad=ang, radius_px=predicted_radius[color])
            # chroma contrast against a ring around the blob
            (RX0, RY0, RX1, RY1), inner, near, ring = _blob_ring(blob, x=bx, y=by, ring_px=bp.ring_px, w=w, h=h)
            s_roi = sat[RY0:RY1, RX0:RX1]
            s_in = cv2.mean(s_roi, mask=inner)[0]
            has_ring = cv2.countNonZero(ring) > 0
            s_ring = cv2.mean(s_roi, mask=ring)[0] if has_ring else 0.0
            contrast = s_in - s_ring
            # a darker surround divides the same sensor noise by less: the feature's noise there is larger
            ring_divisor = (max(cv2.mean(divisor[RY0:RY1, RX0:RX1], mask=ring)[0], 1.0) if has_ring
                            else typical_divisor)
            # both noise terms scale with the number of sigmas asked for: the raw floor is contrast_noise_k's
            noise_per_sigma = max(chroma_noise * max(typical_divisor / ring_divisor, 1.0),
                                  bp.min_raw_contrast_dn / bp.contrast_noise_k * self.params.features.ref_level
                                  / ring_divisor)
            ep = bp.elliptical
            elliptical: bool | None = None      # whether the blob's outline is an ellipse (item 17), once computed

            def outline_is_elliptical() -> bool:
                nonlocal elliptical
                if elliptical is None:
                    elliptical = elliptical_outline(cnt, ellipse=ell, origin=(bx, by), area_px=area,
                                                    limits=ep.outline)
                return elliptical

            def outline_is_ragged_without_corners() -> bool:
                """Item 25: a large blob that fills its moment ellipse, its outline ragged but with no corners."""
                return ragged_outline_without_corners(cnt, ellipse=ell, origin=(bx, by), area_px=area, params=ep)

            if (bp.min_sat_contrast <= contrast < noise_k * noise_per_sigma and ep.contrast_noise_k < noise_k
                    and (outline_is_elliptical() or outline_is_ragged_without_corners())):
                noise_k = ep.contrast_noise_k          # in the local noise test below as well
            noise_contrast = noise_k * noise_per_sigma
            mc = None                           # the min channel around the blob, once computed
            contrast_floor = max(bp.min_sat_contrast, noise_contrast)
            if contrast < contrast_floor:
                # under the fixed floor but above the noise: a large elliptical blob that absorbs light still passes
                lc = bp.low_contrast
                if not (color in lc.colors and (grown or not lc.grown_only)
                        and contrast >= max(min(lc.min_sat_contrast, lc.elliptical_min_sat_contrast), noise_contrast)
                        and area >= lc.min_area_px and lc.fill_lo <= fill <= lc.fill_hi
                        and a <= lc.max_semi_major_frac * full_w and not rect_fill > lc.max_rect_like
                        and (contrast >= lc.min_sat_contrast or outline_is_elliptical())):
                    reject("contrast")
                    return False
                mc = min_channel(img[RY0:RY1, RX0:RX1])
                # medians: a ring that takes in white paint or a shadow's edge moves its mean, not its median
                absorbed = float(np.median(mc[ring > 0])) - float(np.median(mc[inner > 0]))
                classes = _otsu_classes(sat[by:by + bh, bx:bx + bw][blob > 0])
                if absorbed < lc.min_darkening_dn or (classes is not None
                                                      and classes[1] > lc.max_class_separation_dn):
                    reject("contrast")
                    return False
            M = bp.local_noise_margin_px
            if M > 0:
                LX0, LY0, LX1, LY1 = max(bx - M, 0), max(by - M, 0), min(bx + bw + M, w), min(by + bh + M, h)
                excl = np.zeros((LY1 - LY0, LX1 - LX0), np.uint8)
                excl[RY0 - LY0:RY1 - LY0, RX0 - LX0:RX1 - LX0] = near
                local_noise = local_chroma_noise_dn(sat[LY0:LY1, LX0:LX1], exclude=excl, lag_px=blur_px[0] + 1,
                                                    quantile=bp.local_noise_quantile)
                if (ep.local_noise_relief and ep.contrast_noise_k < noise_k
                        and bp.min_sat_contrast <= contrast < noise_k * local_noise
                        and (outline_is_elliptical() or outline_is_ragged_without_corners())):
                    # the frame's noise passed at full sigmas, its surround's does not: the outline grants the
                    # fewer sigmas here as it would have there (the floor below as if granted above)
                    noise_k = ep.contrast_noise_k
                    contrast_floor = max(bp.min_sat_contrast, noise_k * noise_per_sigma)
                if contrast < noise_k * local_noise:      # nan (no surround) passes
                    reject("local_noise")
                    return False
            if grown or color in bp.lift_test_colors:
                if mc is None:
                    mc = min_channel(img[RY0:RY1, RX0:RX1])
                darkening = cv2.mean(mc, mask=ring)[0] - cv2.mean(mc, mask=inner)[0]
                if grown and darkening < hp.min_darkening_dn:
                    reject("darkening")
                    return False
                if -darkening > bp.max_min_lift_dn:
                    reject("lift")
                    return False
            if color in bp.lift_test_colors and has_ring:
                # medians of the min channel: the interior against its ring (light lifts it, paint absorbs)
                inner_median, ring_mc = float(np.median(mc[inner > 0])), mc[ring > 0]
                lift_dn = inner_median - float(np.median(ring_mc))
                if grown:
                    light = b >= bp.grown_lift_min_semi_minor_px and lift_dn > bp.grown_lift_median_dn
                elif (inner_median - float(np.percentile(ring_mc, 75)) > bp.max_min_lift_over_ring_q75_dn
                        or (b >= bp.lift_median_min_semi_minor_px and lift_dn > bp.max_min_lift_over_ring_median_dn)):
                    reject("lift")
                    return False
                if not light and b >= bp.lift_median_min_semi_minor_px:
                    absorbed_dn = -lift_dn       # ring - inner, exactly (IEEE subtraction is antisymmetric)
                    light = ((contrast < contrast_floor + bp.faint_margin and absorbed_dn < bp.faint_min_absorbed_dn)
                             or (contrast < contrast_floor + bp.pale_margin and b >= bp.pale_min_semi_minor_px
                                 and absorbed_dn < bp.pale_min_absorbed_dn))
            shape_score = 1.0 - min(abs(fill - 1.0) / 0.3, 1.0)
            score = min(max(0.5 * shape_score + 0.5 * min(contrast / 120.0, 1.0), 0.0), 1.0)
            if bp.coverage_weighted_centre:
                u, v = _coverage_weighted_centre(sat[by:by + bh, bx:bx + bw], blob=blob, base=s_ring,
                                                 origin=(bx + x0, by + y0), fallback=(u, v))
            found.append(MarkerDetection(color=color, u_px=u, v_px=v, radius_px=float(a), score=score, t_s=t_s,
                                         shape_sigma_major_px=shape_sigmas[0], shape_sigma_minor_px=shape_sigmas[1],
                                         major_axis_angle_rad=shape_sigmas[2], source=source))
            blobs[id(found[-1])] = last_blob
            return True

        spp = self.params.split

        def test_or_split(cnt, *, mask, origin: tuple[int, int], color: str, reject) -> bool:
            """``test``; where a large enough blob fails one of SplitParams.reasons, its pixels above the Otsu
            level of its own chroma are tested instead (:class:`SplitParams`)."""
            why: list[str] = []
            if test(cnt, mask=mask, origin=origin, color=color, reject=lambda w: why.append(w)):
                return as_paint(color, reject=reject, dropped="light")
            if why:
                reject(why[0])
            if not (spp.enabled and why and why[0] in spp.reasons):
                return False
            bx, by, blob = last_blob                                # every reason to split comes after the fill
            bh, bw = blob.shape
            if cv2.countNonZero(blob) < spp.min_area_px:
                return False
            c_blob = sat[by:by + bh, bx:bx + bw]
            level, _ = cv2.threshold(c_blob[blob > 0].reshape(-1, 1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
            if level < self.thresholds.blob[color].sat_min + spp.min_level_gap:
                return False
            core = cv2.bitwise_and(_at_least(c_blob, int(level) + 1), blob)      # above the level: 0/1 pixels
            part = best_part(core, box=(bx, by), color=color, source="split", reject=reject)
            if part is not None:
                found.append(part)
            return part is not None

        def best_part(core: np.ndarray, *, box: tuple[int, int], color: str, source: str,
                      reject) -> MarkerDetection | None:
            """The best-scoring passing part of a blob (its box at ``box`` = (x, y), region coordinates) among the
            outer contours of ``core`` (0/1, the blob's pixels of one class: :func:`_class_core`) that is large and
            strong enough (SplitParams) and not light itself (``light``), a
            detection of ``source`` ("split" or "merged"), or None; ``found`` is left as it was.  Its rejections
            are counted as "<source>_<test>"."""
            prefix = source + "_"
            bx, by = box
            before = len(found)
            for part in cv2.findContours(core, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE, offset=(bx, by))[0]:
                if len(part) >= 3:
                    if (test(part, mask=core, origin=(bx, by), color=color, reject=lambda w: reject(prefix + w),
                             source=source) and light):
                        found.pop()                  # a part that is light itself is no paint either
                        reject(prefix + "light")
            parts = [d for d in found[before:] if d.radius_px >= spp.min_semi_major_px and d.score >= spp.min_score]
            for _ in range(len(found) - before - len(parts)):
                reject(prefix + "weak_part")
            del found[before:]
            for _ in parts[1:]:                  # one blob holds one marker: its best-scoring part
                reject(prefix + "extra_part")
            return max(parts, key=lambda d: d.score) if parts else None

        def unmerge(color: str, reject) -> None:
            """Where the detection just found is a marker merged with a weaker patch of its hue that still passed
            (an occluder or ghost of the marker's hue), replace it by its core (SplitParams.merged_*, and for a blob
            whose outline is no ellipse SplitParams.box): the blob's high-chroma class, or else its darker class."""
            if not spp.enabled:
                return
            d = found[-1]
            bx, by, blob = blobs[id(d)]
            if cv2.countNonZero(blob) < spp.min_area_px:
                return
            rows, cols = slice(by, by + blob.shape[0]), slice(bx, bx + blob.shape[1])

            def off_centre(core: np.ndarray) -> float:
                """The core's centroid (binary moments: exact integer sums) from the detection, in its semi-majors."""
                m = cv2.moments(core)
                return math.hypot(m["m10"] / m["m00"] + bx + 0.5 + x0 - d.u_px,
                                  m["m01"] / m["m00"] + by + 0.5 + y0 - d.v_px) / d.radius_px

            # Item 22 (BoxMergeParams): a blob whose outline is no ellipse is split at closer classes too, where
            # its part's own outline is one
            box = spp.box
            # None: not yet computed; a blob smaller than a part may be holds no part to take
            boxy: bool | None = None if box.enabled and cv2.countNonZero(blob) >= box.part_outline.min_area_px else (
                False)

            def is_boxy() -> bool:
                """Whether the blob's outline is no ellipse (computed once, where a split needs it)."""
                nonlocal boxy
                if boxy is None:
                    boxy = outline_radius_spread(
                        _outer_contour(blob), ellipse=_moment_ellipse(cv2.moments(blob)), origin=(0, 0),
                        smooth_fraction=box.part_outline.smooth_fraction) >= box.min_blob_radius_spread
                return boxy

            def replaced(core: np.ndarray, *, by_item_12: bool) -> bool:
                """Whether the best passing part of ``core`` replaced the detection: any part where item 12's
                limits split the blob, else only one whose outline is an ellipse (item 22's)."""
                part = best_part(core, box=(bx, by), color=color, source="merged", reject=reject)
                if part is not None and not by_item_12:
                    _, _, pblob = blobs[id(part)]
                    pm = cv2.moments(pblob)
                    if not elliptical_outline(_outer_contour(pblob), ellipse=_moment_ellipse(pm), origin=(0, 0),
                                              area_px=pm["m00"], limits=box.part_outline):
                        part = None
                if part is not None:
                    found[-1] = part
                return part is not None

            chroma = _class_split(sat[rows, cols], blob=blob, upper=True)
            if chroma is not None:
                core, separation = chroma
                offset = off_centre(core)
                if separation >= spp.merged_min_separation_dn and offset >= spp.merged_min_offset_major_frac:
                    replaced(core, by_item_12=True)
                    return
                if (separation >= box.min_separation_dn and offset >= box.min_offset_major_frac and is_boxy()
                        and replaced(core, by_item_12=False)):
                    return
            # Paint absorbs, so a marker is the darker part of its blob in the min channel, the rest light added over
            # the floor (a ghost, a veil) or a paler surface of its hue (an occluder); not where the rest clips: at
            # high exposure that is the marker's own lit side, and the darker part its shadowed side.  The part
            # must pass every test as a blob of its own (a shadow's cap of a disc does not).
            darker = _class_split(min_channel(img[rows, cols]), blob=blob, upper=False)
            if darker is None:
                return
            core, separation = darker
            by_item_12 = separation >= spp.merged_min_darkness_separation_dn
            if not (by_item_12 or (separation >= box.min_darkness_separation_dn and is_boxy())):
                return
            if off_centre(core) < spp.merged_min_darkness_offset_major_frac:
                return
            rest = cv2.subtract(blob, core)
            clipped_px = cv2.countNonZero(cv2.bitwise_and(_at_least(val[rows, cols], hp.clipped_val_dn), rest))
            if clipped_px > spp.merged_max_bright_clipped_frac * cv2.countNonZero(rest):
                return
            replaced(core, by_item_12=by_item_12)

        def darker_part(color: str) -> bool:
            """Replace the detection just found, a blob of light added over the surface (``light``), by the best
            passing part of its darker min-channel class, the paint under the light; False (``found`` left as it
            was) where there is none."""
            bx, by, blob = blobs[id(found[-1])]
            plane = min_channel(img[by:by + blob.shape[0], bx:bx + blob.shape[1]])
            core = _class_core(plane, blob=blob, upper=False, min_separation_dn=bp.grown_lift_core_separation_dn)
            part = None if core is None else best_part(core, box=(bx, by), color=color, source="merged",
                                                       reject=count)
            if part is not None:
                found[-1] = part
            return part is not None

        def as_paint(color: str, *, reject, dropped: str) -> bool:
            """The detection ``test`` just passed, as paint: :func:`unmerge`-d, and where ``test`` judged its blob
            light (``light``) and unmerge kept it whole, replaced by its :func:`darker_part`, or else dropped (a
            rejection ``dropped``); False where it was dropped."""
            was_light = light                   # the tests of unmerge's parts overwrite it
            unmerge(color, reject)
            if was_light and found[-1].source != "merged" and not darker_part(color):
                found.pop()
                reject(dropped)
                return False
            return True

        clipped = _at_least(val, hp.clipped_val_dn) if hp.enabled and hp.clipped_val_dn <= 255 else None
        if clipped is not None and not cv2.countNonZero(clipped):
            clipped = None
        if hp.enabled:
            loose_ranges = {c: _growth_range(ranges=self.thresholds.blob, color=c, hp=hp) for c in region.colors}
            loose_masks = _channel_masks(h=hue, c=sat, v=val, ranges=loose_ranges)
        for color in region.colors:
            cal = self.thresholds.blob[color]
            if not hp.enabled:
                mask = _channel_mask(h=hue, c=sat, v=val, rng_=cal)
                box = _crop_around(mask, pad_px=CROP_PAD_PX)
                if box is None:
                    continue
                ys, xs, origin = box
                self._test_contours(mask[ys, xs], origin=origin, test=test, color=color, reject=count)
                continue
            # Every mask below lies inside the loose one (a wider hue range, a lower chroma, the same V floor):
            # its bounding box, padded past the seed erosion's reach, holds all of this colour's work.
            loose_range, loose = loose_ranges[color], loose_masks[color]
            box = _crop_around(loose, pad_px=CROP_PAD_PX)
            if box is None:
                continue
            ys, xs, origin = box
            h_c, c_c, v_c, loose = hue[ys, xs], sat[ys, xs], val[ys, xs], loose[ys, xs]
            # the masks from shared planes (bit-identical to _channel_mask of each range)
            chroma_ok = _at_least(c_c, cal.sat_min)
            cal_hue = cv2.LUT(h_c, _hue_lut(cal))
            mask = _channel_mask(h=h_c, c=c_c, v=v_c, rng_=cal, hue_in=cal_hue, chroma_ok=chroma_ok)
            # seeds: the calibrated hue range at the loose chroma (a superset of the calibrated mask)
            seed_mask = _channel_mask(h=h_c, c=c_c, v=v_c, rng_=dataclasses.replace(cal, sat_min=loose_range.sat_min),
                                      hue_in=cal_hue)
            if clipped is not None:
                # where the paint's own channel clips, the others still rise with exposure and the hue drifts
                # toward the neighbouring secondary: there the loose hue range, with the calibrated chroma, seeds
                loose_hue = cv2.LUT(h_c, _hue_lut(loose_range))
                extra = cv2.bitwise_and(cv2.bitwise_and(loose_hue, chroma_ok), clipped[ys, xs])
                if cal.val_min > hp.clipped_val_dn:
                    extra = cv2.bitwise_and(extra, _at_least(v_c, cal.val_min))
                seed_mask = cv2.bitwise_or(seed_mask, extra)
            seeds = cv2.erode(seed_mask, _square_kernel(hp.seed_core_px))
            if cv2.countNonZero(seeds):
                grown = _grown_mask(loose_mask=loose, seeds=seeds, mask=mask)
                accepted = np.zeros_like(mask)
                for cnt in cv2.findContours(grown, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE, offset=origin)[0]:
                    if test(cnt, mask=grown, origin=origin, color=color,
                            reject=lambda why: count("grown_" + why), grown=True):
                        as_paint(color, reject=count, dropped="grown_light")
                        # either way its calibrated blobs are not tested again: light without paint holds none
                        cv2.drawContours(accepted, [cnt], -1, 255, thickness=cv2.FILLED,
                                         offset=(-origin[0], -origin[1]))
                mask = cv2.subtract(mask, accepted)      # the calibrated blobs of rejected grown blobs remain
            self._test_contours(mask, origin=origin, test=test_or_split, color=color, reject=count)
        tp = self.params.tinted
        if tp.enabled and not region.predicted and found:
            wanted = tuple(c for c in region.colors if not any(d.color == c for d in found))
            if wanted:
                found.extend(self._tinted_paint(img, colors=wanted, hue=hue, sat=sat, found=found, blobs=blobs,
                                                origin=(x0, y0), full_size=(full_w, full_h), t_s=t_s, count=count))
        if bp.channel_order_pair:
            found = _relabelled_by_channel_order(found, img=img, blobs=blobs, params=bp, count=count)
            found = _relabelled_by_clipping(found, img=img, blobs=blobs, params=bp, count=count)
        if self.params.fringe.enabled and len(found) > 1:
            fringes = _fringes(found, blobs=blobs, params=self.params.fringe)
            for _ in fringes:
                count("fringe")
            found = [d for d in found if id(d) not in fringes]
        op = self.params.overlap
        if op.enabled and len(found) > 1:
            ellipses = _blob_ellipses(found, blobs=blobs)
            overlapping = _overlapping(found, ellipses=ellipses, scale=op.scale, min_semi_minor_px=op.min_semi_minor_px)
            for _ in overlapping:
                count("overlap")
            found = [d for d in found if id(d) not in overlapping]
            pieces = _pieces_of_one_marker(found, ellipses=ellipses, scale=op.same_color_scale,
                                           min_semi_minor_px=op.min_semi_minor_px, thin_scale=op.thin_piece_scale,
                                           score_margin=op.piece_score_margin)
            for _ in pieces:
                count("piece")
            found = [d for d in found if id(d) not in pieces]
        if tp.enabled and not region.predicted:
            # after the pieces: a piece of a yellow marker whose ground tints its difference toward green goes with it
            found = _relabelled_by_difference(found, img=img, blobs=blobs, difference=self.thresholds.difference,
                                              pairs=tp.relabel_pairs, ring_px=bp.ring_px, count=count)
        missing = tuple(c for c in region.colors if not any(d.color == c for d in found))
        if self.params.frame_surround.enabled and not region.predicted and missing:
            rescued = self._frame_surround_rescue(img, colors=missing, found=found, camera=camera,
                                                  R_cam_to_runway=R_cam_to_runway, t_s=t_s)
            for _ in range(len(missing) - len(rescued)):
                count("frame_surround")        # a colour not found relative to the surround either
            found.extend(rescued)
        if self.params.surround.enabled and camera is not None and R_cam_to_runway is not None:
            for pred, half_px in region.predicted:
                if pred.radius_px < self.params.surround.min_radius_px or any(
                        d.color == pred.color and max(abs(d.u_px - pred.u_px), abs(d.v_px - pred.v_px)) <= half_px
                        for d in found):
                    continue
                det = self._surround_rescue(img, pred=pred, half_px=half_px, origin=(x0, y0), camera=camera,
                                            R_cam_to_runway=R_cam_to_runway, t_s=t_s)
                if det is None:
                    count("surround")          # no blob relative to the surround either
                else:
                    found.append(det)
        return found

    def _tinted_paint(self, img: np.ndarray, *, colors: tuple[str, ...], hue: np.ndarray, sat: np.ndarray,
                      found: list[MarkerDetection], blobs: dict[int, tuple[int, int, np.ndarray]],
                      origin: tuple[int, int], full_size: tuple[int, int], t_s: float, count) -> list[MarkerDetection]:
        """The blobs between the colours' hue ranges that pass as paint of one of ``colors`` under coloured light,
        as "tinted" detections (:class:`TintedPaintParams`; ``img``, ``hue`` and ``sat`` the region at ``origin``
        of a frame of ``full_size``, ``found`` its detections so far, non-empty); each one's blob is entered in
        ``blobs``."""
        tp, bp = self.params.tinted, self.params.blob
        ranges = self.thresholds.blob
        gap_lut, gap_index, neighbours = _hue_gaps(tuple(sorted(ranges.items())))
        chroma_ok = _at_least(sat, min(r.sat_min for r in ranges.values()))
        # per gap, the colours a blob of it may pass as: the two whose ranges border it, and (read_as_past) the
        # paints that read as one of those
        gap_allowed = tuple(pair + tuple(paint for read_as, paint in tp.relabel_pairs
                                         if tp.read_as_past and read_as in pair and paint not in pair)
                            for pair in neighbours)

        def gap_colors(hues: np.ndarray) -> tuple[str, ...]:
            """The colours a blob between the ranges may pass as, by the gap most of its pixels (``hues``) lie in."""
            return gap_allowed[int(np.argmax(np.bincount(gap_index[hues] + 1)[1:]))]

        # (mask, the colours a blob of it may pass as, given its pixels' hues): the gaps between the ranges, and
        # (read_as_search) the ranges of the colours that a wanted colour's paint under coloured light reads as
        searches = [(cv2.bitwise_and(cv2.LUT(hue, gap_lut), chroma_ok), gap_colors)]
        if tp.read_as_search:
            for read_as, paint in tp.relabel_pairs:
                if paint in colors:
                    searches.append((cv2.bitwise_and(cv2.LUT(hue, _hue_lut(ranges[read_as])), chroma_ok),
                                     lambda hues, paint=paint: (paint,)))
        h, w = img.shape[:2]
        (x0, y0), (FW, FH) = origin, full_size
        m = bp.border_margin_px
        max_area = bp.max_area_frac * FW * FH
        max_a = tp.max_size_ratio * max(d.radius_px for d in found)
        out: list[MarkerDetection] = []
        for mask, allowed in searches:
            box = _crop_around(mask, pad_px=CROP_PAD_PX)
            if box is None:
                continue
            ys, xs, crop_origin = box
            mask = mask[ys, xs]
            for cnt in cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE, offset=crop_origin)[0]:
                if len(cnt) < 3:
                    continue
                bx, by, bw, bh = cv2.boundingRect(cnt)
                if bw * bh < tp.min_area_px or bw * bh > max_area:
                    continue
                if bx + x0 < m or by + y0 < m or bx + x0 + bw > FW - m or by + y0 + bh > FH - m:
                    continue                                    # cut by the frame
                blob = _filled_blob(cnt, box=(bx, by, bw, bh), mask=mask, origin=crop_origin)
                area = cv2.countNonZero(blob)
                if area < tp.min_area_px:
                    continue
                ell = _moment_ellipse(cv2.moments(blob))
                cx, cy, a, b, _ = ell
                if (not (bp.fill_lo <= area / (math.pi * a * b) <= bp.fill_hi) or b / a < bp.min_axis_ratio
                        or not tp.min_semi_major_px <= a <= max_a):
                    count("tinted_shape")
                    continue
                (RX0, RY0, RX1, RY1), inner, _, ring = _blob_ring(blob, x=bx, y=by, ring_px=bp.ring_px, w=w, h=h)
                if not cv2.countNonZero(ring):
                    continue
                box_img = img[RY0:RY1, RX0:RX1]
                d, ring_lin = _ring_medians(cv2.LUT(box_img, _decode_lut16()), inner=inner, ring=ring)
                hd = difference_hue(d)
                owners = [c for c in COLORS if _hue_lut(self.thresholds.difference[c])[hd]]
                if (len(owners) != 1 or owners[0] not in allowed(hue[by:by + bh, bx:bx + bw][blob > 0])
                        or owners[0] not in colors):
                    count("tinted_difference")
                    continue
                color = owners[0]
                if not elliptical_outline(cnt, ellipse=ell, origin=(bx, by), area_px=area, limits=tp.outline):
                    count("tinted_outline")
                    continue
                mc = min_channel(box_img)
                if (not difference_has_hue(d, ring_lin, min_relative_chroma=tp.min_relative_chroma)
                        or median_dn(mc, mask=ring) - median_dn(mc, mask=inner) < tp.min_absorbed_dn):
                    count("tinted_contrast")
                    continue
                out.append(MarkerDetection(color=color, u_px=cx + bx + 0.5 + x0, v_px=cy + by + 0.5 + y0,
                                           radius_px=float(a), score=tp.score, t_s=t_s, source="tinted"))
                blobs[id(out[-1])] = (bx, by, blob)
        return out

    def _surround_rescue(self, img: np.ndarray, *, pred: "PredictedMarker", half_px: float, origin: tuple[int, int],
                         camera, R_cam_to_runway: np.ndarray, t_s: float) -> MarkerDetection | None:
        """The blob of ``pred``'s colour relative to its surround (:class:`SurroundParams`) in the window of
        ``half_px`` around the prediction, inside ``img`` (a crop of the frame at ``origin``); None if none passes."""
        sp, bp = self.params.surround, self.params.blob
        shape = expected_ellipse_shape(camera=camera, R_cam_to_runway=R_cam_to_runway, u_px=pred.u_px, v_px=pred.v_px)
        if shape is None:
            return None
        k = int(min(max(sp.median_min_px, 2 * math.floor(sp.median_minor_k * shape[0] * pred.radius_px / 2.0) + 1),
                    sp.median_max_px))
        k += 1 - k % 2
        h, w = img.shape[:2]
        cx, cy = pred.u_px - origin[0], pred.v_px - origin[1]          # the prediction in img's pixels
        X0, Y0 = max(int(cx - half_px), 0), max(int(cy - half_px), 0)
        X1, Y1 = min(int(cx + half_px) + 1, w), min(int(cy + half_px) + 1, h)
        if X1 - X0 < 3 or Y1 - Y0 < 3:
            return None
        crop = np.ascontiguousarray(img[Y0:Y1, X0:X1])
        decode = _decode_lut16()
        d, d_max, d_min, chroma = _surround_difference(cv2.LUT(crop, decode), cv2.LUT(cv2.medianBlur(crop, k), decode))
        if chroma.shape[1] < 2:
            return None
        thr = max(sp.chroma_noise_k * _difference_noise(chroma), sp.min_chroma_lin * SURROUND_LEVELS)
        pixels = _paint_pixels(d=d, d_max=d_max, d_min=d_min, chroma=chroma, threshold=thr, sign_frac=sp.sign_frac)
        mask = _paint_mask(chroma.shape, pixels, self.thresholds.blob[pred.color])
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        best, best_mass = None, 0.0
        for i in range(1, n):
            bx, by, bw, bh, area = (int(v) for v in stats[i])
            if area < bp.min_area_px or bx == 0 or by == 0 or bx + bw == mask.shape[1] or by + bh == mask.shape[0]:
                continue
            blob = (labels[by:by + bh, bx:bx + bw] == i).astype(np.uint8)
            ell = _moment_ellipse(cv2.moments(blob))
            if ell is None:
                continue
            ex, ey, a, bb, ang = ell
            if not (bp.fill_lo <= area / (math.pi * a * bb) <= bp.fill_hi) or bb / a < bp.min_axis_ratio:
                continue
            if a < sp.min_major_frac * pred.radius_px or bb < sp.min_minor_frac * shape[0] * pred.radius_px:
                continue
            u, v = ex + bx + 0.5 + X0 + origin[0], ey + by + 0.5 + Y0 + origin[1]
            at = expected_ellipse_shape(camera=camera, R_cam_to_runway=R_cam_to_runway, u_px=u, v_px=v)
            if self._ellipse_mismatch(shape=at, a=a, b=bb, ang=ang, radius_px=pred.radius_px, a_size=a):
                continue
            mass = float(cv2.sumElems(chroma[by:by + bh, bx:bx + bw] * blob)[0])
            if mass > best_mass:
                u, v = _coverage_weighted_centre(chroma[by:by + bh, bx:bx + bw], blob=blob, base=0.0,
                                                 origin=(bx + X0 + origin[0], by + Y0 + origin[1]), fallback=(u, v))
                best, best_mass = (u, v, a, ang, float(area)), mass
        if best is None:
            return None
        u, v, a, ang, area = best
        at = expected_ellipse_shape(camera=camera, R_cam_to_runway=R_cam_to_runway, u_px=u, v_px=v)
        sm, sn, angle = self._shape_sigmas(shape=at, area_px2=area, angle_rad=ang, radius_px=pred.radius_px)
        return MarkerDetection(color=pred.color, u_px=u, v_px=v, radius_px=float(a), score=sp.score, t_s=t_s,
                               shape_sigma_major_px=sm, shape_sigma_minor_px=sn, major_axis_angle_rad=angle,
                               source="surround")

    def _frame_surround_rescue(self, img: np.ndarray, *, colors: tuple[str, ...], found: list[MarkerDetection],
                               camera, R_cam_to_runway: np.ndarray | None, t_s: float,
                               veiled_only: bool = False) -> list[MarkerDetection]:
        """At most one blob of each of ``colors`` relative to its surround in the frame ``img`` around the
        detections ``found`` (:class:`FrameSurroundParams`; for a colour still missing, as veiled paint,
        :class:`VeiledPaintParams`, and that alone where ``veiled_only``); blobs centred on one of them are
        skipped."""
        fp, bp = self.params.frame_surround, self.params.blob
        frame = img
        FH, FW = img.shape[:2]
        k = fp.downsample
        side = k * fp.median_px                 # the surround's square, the frame's pixels
        if FW < side or FH < side:
            return []                           # the frame is smaller than the surround's square
        # nothing found in a photograph: the whole frame, for elliptical outlines only (reach_radii inf: the whole
        # frame for every blob, as before)
        none_found = not found and fp.whole_frame_if_none_found and camera is None and math.isfinite(fp.reach_radii)
        if not found and not none_found and math.isfinite(fp.reach_radii):
            return []
        bx0, by0, bx1, by1 = _surround_box(found, reach_radii=fp.reach_radii, side=side, size=(FW, FH))
        img = img[by0:by1, bx0:bx1]
        h, w = img.shape[:2]
        decode = _decode_lut16()
        lin = cv2.LUT(img, decode)
        small = cv2.resize(img, (w // k, h // k), interpolation=cv2.INTER_AREA)
        surround = cv2.resize(cv2.LUT(cv2.medianBlur(small, fp.median_px), decode), (w, h),
                              interpolation=cv2.INTER_LINEAR)
        d, d_max, d_min, chroma = _surround_difference(lin, surround)
        thr = max(fp.chroma_noise_k * _difference_noise(chroma, row_step=fp.noise_row_step),
                  fp.min_chroma_lin * SURROUND_LEVELS)
        m = bp.border_margin_px                           # a blob cut by the box is skipped too
        min_area, max_area = fp.min_area_px, bp.max_area_frac * FW * FH
        out: list[MarkerDetection] = []

        def best_blob(mask: np.ndarray, *, mass, others: list[MarkerDetection], ragged: bool) -> tuple | None:
            """The blob (x, y, 0/1 pixels, centre (u, v), semi-major) of ``mask`` (the box's pixels) that passes the
            shape tests, is not centred on one of ``others`` and has the largest ``mass(blob, x, y, area, ellipse,
            outline, is_elliptical)`` (its outer contour, found once for every test, and whether that outline is an
            ellipse by FrameSurroundParams.elliptical_outline, computed once where a test asks; None: it does not
            stand out).  Over a whole frame (none found) only blobs with an elliptical outline, or (``ragged``) a
            ragged one without corners (:func:`ragged_outline_without_corners`)."""
            box = _crop_around(mask, pad_px=1)
            if box is None:
                return None
            rows, cols, (ox, oy) = box
            n, labels, stats, _ = cv2.connectedComponentsWithStats(mask[rows, cols], connectivity=8)
            stats[:, 0] += ox
            stats[:, 1] += oy
            x, y, bw_all, bh_all, area_all = stats.T
            keep = (area_all >= min_area) & (area_all <= max_area)
            keep &= (x >= m) & (y >= m) & (x + bw_all <= w - m) & (y + bh_all <= h - m)
            keep[0] = False                     # the background
            best, best_mass = None, 0.0
            for i in np.flatnonzero(keep):
                bx, by, bw, bh, area = (int(v) for v in stats[i])
                blob = (labels[by - oy:by - oy + bh, bx - ox:bx - ox + bw] == i).astype(np.uint8)
                ell = _moment_ellipse(cv2.moments(blob))
                if ell is None:
                    continue
                ex, ey, a, b, ang = ell
                if (a < fp.min_semi_major_px or not (fp.fill_lo <= area / (math.pi * a * b) <= bp.fill_hi)
                        or b / a < bp.min_axis_ratio):
                    continue
                outline = _outer_contour(blob)
                if b >= bp.min_rect_minor_px and _rect_fill(outline, area) > bp.max_rect_like:
                    continue
                u, v = ex + bx + 0.5, ey + by + 0.5                   # the box's pixels
                if any(math.hypot(u + bx0 - o.u_px, v + by0 - o.v_px) <= o.radius_px for o in others):
                    continue                    # on a marker of another colour
                if camera is not None and R_cam_to_runway is not None and self._ellipse_mismatch(
                        shape=expected_ellipse_shape(camera=camera, R_cam_to_runway=R_cam_to_runway, u_px=u + bx0,
                                                     v_px=v + by0),
                        a=a, b=b, ang=ang, radius_px=None, a_size=a):
                    continue
                is_elliptical = cache(lambda outline=outline, ell=ell, area=area: elliptical_outline(
                    outline, ellipse=ell, origin=(0, 0), area_px=area, limits=fp.elliptical_outline))
                if none_found and not is_elliptical() and not (ragged and ragged_outline_without_corners(
                        outline, ellipse=ell, origin=(0, 0), area_px=area, params=bp.elliptical)):
                    continue
                blob_mass = mass(blob, bx, by, area, ell, outline, is_elliptical)
                if blob_mass is not None and blob_mass > best_mass:
                    best, best_mass = (bx, by, blob, (u, v), a), blob_mass
            return best

        def ratio_passes(value: float, ring_value: float, *, ratio: float, elliptical_ratio: float,
                         is_elliptical) -> bool:
            """``value`` at least ``ratio`` times ``ring_value``, or ``elliptical_ratio`` times it where the blob's
            outline is an ellipse (``is_elliptical()``, FrameSurroundParams.elliptical_*: not a tinted region's ragged
            edge)."""
            return value >= ratio * ring_value or (value >= elliptical_ratio * ring_value and is_elliptical())

        def stands_out(blob: np.ndarray, bx: int, by: int, area: int, ell: tuple, outline: np.ndarray,
                       is_elliptical) -> float | None:
            """The blob's chroma of d times its area where it stands out of its ring (FrameSurroundParams)."""
            (X0, Y0, X1, Y1), inner, _, ring = _blob_ring(blob, x=bx, y=by, ring_px=fp.ring_px, w=w, h=h)
            c_in = cv2.mean(chroma[Y0:Y1, X0:X1], mask=inner)[0]
            c_ring = cv2.mean(chroma[Y0:Y1, X0:X1], mask=ring)[0] if ring.any() else 0.0
            if c_in < fp.min_chroma_k * thr or c_in - c_ring < fp.min_ring_contrast_k * thr:
                return None
            if not ratio_passes(c_in, c_ring, ratio=fp.min_ring_ratio, elliptical_ratio=fp.elliptical_min_ring_ratio,
                                is_elliptical=is_elliptical):
                return None
            return c_in * area

        vp = fp.veiled
        largest_a = max((o.radius_px for o in found), default=math.inf)

        def veiled_paint(color: str):
            """The mass of :func:`best_blob` for a blob of ``color``'s paint under added light
            (:class:`VeiledPaintParams`): its local chroma of d times its area, or None."""
            rng_ = self.thresholds.blob[color]

            def mass(blob: np.ndarray, bx: int, by: int, area: int, ell: tuple, outline: np.ndarray,
                     is_elliptical) -> float | None:
                _, _, a, b, _ = ell
                if a > vp.max_size_ratio * largest_a:
                    return None
                if color in vp.elliptical_outline_colors and not is_elliptical():
                    return None
                if b >= vp.corner_min_semi_minor_px and outline_corner_amplitude(
                        outline, ellipse=ell, origin=(0, 0)) > vp.max_corner_amplitude:
                    return None
                (X0, Y0, X1, Y1), inner, _, ring = _blob_ring(blob, x=bx, y=by, ring_px=vp.ring_px, w=w, h=h)
                if not cv2.countNonZero(ring):
                    return None
                img_box = img[Y0:Y1, X0:X1]
                # the 8-bit tests first (histogram medians), the linear difference's medians last
                mc = min_channel(img_box)
                mc_in, mc_ring = median_dn(mc, mask=inner), median_dn(mc, mask=ring)
                if mc_ring - mc_in < vp.min_absorbed_dn or mc_in < vp.min_brightness_ratio * mc_ring:
                    return None
                own = cv2.subtract(cv2.max(cv2.max(img_box[..., 0], img_box[..., 1]), img_box[..., 2]),
                                   mc)                                # the pixels' own chroma, max - min
                own_in, own_ring = median_dn(own, mask=inner), median_dn(own, mask=ring)
                if (own_in - own_ring < vp.min_own_excess_dn
                        or own_in - quantile_dn(own, 0.75, mask=ring) < vp.min_own_over_ring_q75_dn):
                    return None
                if not ratio_passes(own_in, own_ring, ratio=vp.min_own_ratio,
                                    elliptical_ratio=vp.elliptical_min_own_ratio, is_elliptical=is_elliptical):
                    return None
                d_loc, _ = _ring_medians(lin[Y0:Y1, X0:X1], inner=inner, ring=ring)
                chroma_loc = float(d_loc.max() - d_loc.min())
                if chroma_loc < vp.min_local_chroma_k * thr or not _hue_lut(rng_)[difference_hue(d_loc)]:
                    return None
                return chroma_loc * area
            return mass

        signed_pixels = _paint_pixels(d=d, d_max=d_max, d_min=d_min, chroma=chroma, threshold=thr,
                                      sign_frac=fp.sign_frac)
        all_pixels = None

        def veiled_pixels() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            """The pixels that failed the sign test joined to those that passed it (their hues computed once)."""
            nonlocal all_pixels
            if all_pixels is None:
                signed = np.zeros((h, w), np.uint8)
                signed[signed_pixels[0], signed_pixels[1]] = 255
                rest = _paint_pixels(d=d, d_max=d_max, d_min=d_min, chroma=chroma, threshold=thr, sign_frac=None,
                                     exclude=signed)
                all_pixels = tuple(np.concatenate(pair) for pair in zip(signed_pixels, rest))
            return all_pixels

        searches = [] if veiled_only else [(colors, lambda color: stands_out, False)]
        if vp.enabled:
            searches.append((vp.colors, veiled_paint, True))

        def search(*, ragged: bool) -> None:
            """Each search in turn for the colours of ``colors`` still missing from ``out``; its best blob of each
            (``ragged``: best_blob's) becomes a frame_surround detection."""
            for wanted, mass_of, veiled in searches:
                todo = [c for c in colors if c in wanted and not any(o.color == c for o in out)
                        and not (veiled and none_found and c in vp.not_over_whole_frame)]
                if not todo:
                    continue
                pixels = veiled_pixels() if veiled else signed_pixels
                for color in todo:
                    best = best_blob(_paint_mask((h, w), pixels, self.thresholds.blob[color]), mass=mass_of(color),
                                     others=found + out if veiled else found, ragged=ragged)
                    if best is None:
                        continue
                    bx, by, blob, centre, a = best
                    u, v = _coverage_weighted_centre(chroma[by:by + blob.shape[0], bx:bx + blob.shape[1]],
                                                     blob=blob, base=0.0, origin=(bx, by), fallback=centre)
                    out.append(MarkerDetection(color=color, u_px=u + bx0, v_px=v + by0, radius_px=float(a),
                                               score=fp.score, t_s=t_s, source="frame_surround"))

        search(ragged=False)
        # Item 26: the layout puts the markers still missing around those this search found too; where that box
        # differs, the veiled search looks there once more (the box's d is its own: its median surround is taken
        # over the box, so the first search's results stay as they were).  Around markers found the box is the
        # larger; where nothing was found and the whole frame was searched it is the box around those rescued,
        # searched as any box around markers found (not for elliptical outlines only)
        rest = tuple(c for c in colors if c in vp.colors and not any(o.color == c for o in out))
        if (vp.enabled and vp.widen_to_rescued and not veiled_only and out and rest
                and _surround_box(found + out, reach_radii=fp.reach_radii, side=side, size=(FW, FH))
                != (bx0, by0, bx1, by1)):
            out.extend(self._frame_surround_rescue(frame, colors=rest, found=found + out, camera=camera,
                                                   R_cam_to_runway=R_cam_to_runway, t_s=t_s, veiled_only=True))
        if none_found and fp.whole_frame_ragged and not veiled_only:
            search(ragged=True)     # item 30: last, so that no blob found above gives way to a ragged one
        return out

    @staticmethod
    def _test_contours(mask: np.ndarray, *, origin: tuple[int, int], test, color: str, reject) -> None:
        """``test`` each outer contour of ``mask`` (a crop of the region at ``origin``) as a ``color`` blob."""
        for cnt in cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE, offset=origin)[0]:
            if len(cnt) >= 3:                    # 1-2 pixel specks: below any marker size (most contours)
                test(cnt, mask=mask, origin=origin, color=color, reject=reject)

    def _shape_sigmas(self, *, shape, area_px2: float, angle_rad: float,
                      radius_px: float | None) -> tuple[float, float, float]:
        """(sigma along the major axis, sigma along the minor axis, major-axis angle) of a tracked blob's centre
        from its area's shortfall against the expected ground disc (``shape``: :func:`expected_ellipse_shape` at
        the blob's centre; :class:`CentreBiasParams`); nans when off, without a predicted size or where the pixel
        sees no ground."""
        cp = self.params.centre_bias
        if not cp.enabled or radius_px is None:
            return math.nan, math.nan, math.nan
        if shape is None:
            return math.nan, math.nan, math.nan
        b_exp = max(shape[0] * radius_px, cp.min_minor_px)
        f = max(0.0, 1.0 - area_px2 / (math.pi * radius_px * b_exp))
        k = cp.sigma_per_shortfall
        return k * f * radius_px, k * f * b_exp, float(angle_rad)

    def _ellipse_mismatch(self, *, shape, a: float, b: float, ang: float, radius_px: float | None,
                          a_size: float) -> str:
        """'' if the blob has the shape (``a``, ``b``, ``ang``: before the feature blur) and size (``a_size``: the
        blob's own semi-major, as the size tolerances were set) of a ground disc whose expected image ``shape``
        (:func:`expected_ellipse_shape` at the blob's centre; None above the horizon) is given, else the failed
        test's name."""
        ep = self.params.ellipse
        if shape is None:
            return "above_horizon"
        ratio, ang_exp, _ = shape
        b_exp = ratio * a
        if not (ep.minor_lo * b_exp - ep.minor_abs_px <= b <= ep.minor_hi * b_exp + ep.minor_abs_px):
            return "ellipse_ratio"
        if ratio < ep.round_ratio:
            tol = math.radians(ep.angle_tol_deg) + math.atan2(1.0, a)
            if _angle_diff_rad(ang, ang_exp) > tol:
                return "ellipse_angle"
        if radius_px is not None and not (ep.major_lo * radius_px <= a_size <= ep.major_hi * radius_px + 1.0):
            return "ellipse_size"
        return ""


def _fringes(found: list[MarkerDetection], *, blobs: dict[int, tuple[int, int, np.ndarray]],
             params: FringeParams) -> set[int]:
    """ids of the detections in ``found`` that are colour fringes of another (:class:`FringeParams`); ``blobs``
    maps each detection's id to its blob (x, y, (h, w) pixels) in one coordinate frame."""
    out: set[int] = set()
    for d in found:
        if d.radius_px > params.max_semi_major_px:
            continue
        x, y, blob = blobs[id(d)]
        n = int(np.count_nonzero(blob))
        near_by_gap: dict[int, np.ndarray] = {}     # its pixels and those within g, at (x - g, y - g), per gap g
        for o in found:
            if o.color == d.color:
                continue
            ox, oy, oblob = blobs[id(o)]
            if np.count_nonzero(oblob) < params.min_area_ratio * n:
                continue
            g = params.complement_gap_px if (o.color, d.color) in params.complement_pairs else params.gap_px
            if g not in near_by_gap:
                near_by_gap[g] = cv2.dilate(np.pad(blob, g), _square_kernel(2 * g + 1)) if g else blob
            near = near_by_gap[g]
            X0, Y0 = max(x - g, ox), max(y - g, oy)
            X1, Y1 = min(x - g + near.shape[1], ox + oblob.shape[1]), min(y - g + near.shape[0], oy + oblob.shape[0])
            if X1 > X0 and Y1 > Y0 and np.any(near[Y0 - y + g:Y1 - y + g, X0 - x + g:X1 - x + g]
                                               & oblob[Y0 - oy:Y1 - oy, X0 - ox:X1 - ox]):
                out.add(id(d))
                break
    return out


def _inside_ellipse(point: tuple[float, float], ellipse: tuple[float, ...], *, scale: float = 1.0) -> bool:
    """Whether ``point`` (x, y) lies inside ``ellipse`` ((cx, cy, semi-major, semi-minor, major-axis angle rad,
    ...), as :func:`_blob_ellipses` gives it) with both axes scaled by ``scale``."""
    cx, cy, a, b, ang = ellipse[:5]
    dx, dy = point[0] - cx, point[1] - cy
    c, s = math.cos(ang), math.sin(ang)
    return ((dx * c + dy * s) / (scale * a)) ** 2 + ((dy * c - dx * s) / (scale * b)) ** 2 <= 1.0


def _blob_ellipses(found: list[MarkerDetection], *, blobs: dict[int, tuple[int, int, np.ndarray]]
                   ) -> dict[int, tuple[float, float, float, float, float, int]]:
    """Per detection id: its blob's moment ellipse (cx, cy, semi-major, semi-minor, angle rad; in the blobs'
    coordinate frame) and its pixel count; ``blobs`` maps each detection's id to its blob (x, y, (h, w) pixels)."""
    out = {}
    for d in found:
        x, y, blob = blobs[id(d)]
        mo = cv2.moments(blob)                      # 0/1 pixels: the binary moments (_moment_ellipse)
        cx, cy, a, b, ang = _moment_ellipse(mo)
        out[id(d)] = (cx + x, cy + y, a, b, ang, int(mo["m00"]))
    return out


def _overlapping(found: list[MarkerDetection], *, ellipses: dict[int, tuple], scale: float,
                 min_semi_minor_px: float) -> set[int]:
    """ids of the detections in ``found`` dropped by :class:`OverlapParams`: going down by score, one whose
    moment ellipse (scaled by ``scale``) holds the centre of one kept, or whose centre lies in a kept one's;
    detections with a moment semi-minor axis under ``min_semi_minor_px`` take no part (a thin line: its ellipse
    does not resolve its shape).  ``ellipses``: :func:`_blob_ellipses` of ``found``."""
    kept: list[tuple] = []
    out: set[int] = set()
    for d in sorted(found, key=lambda d: -d.score):
        e = ellipses[id(d)]
        if e[3] < min_semi_minor_px:
            continue
        if any(_inside_ellipse(e, k, scale=scale) or _inside_ellipse(k, e, scale=scale) for k in kept):
            out.add(id(d))
        else:
            kept.append(e)
    return out


def _pieces_of_one_marker(found: list[MarkerDetection], *, ellipses: dict[int, tuple], scale: float,
                          min_semi_minor_px: float, thin_scale: float, score_margin: float) -> set[int]:
    """ids of the detections in ``found`` that are pieces of a larger detection of their colour
    (:attr:`OverlapParams.same_color_scale`): going down by blob size, one whose centre lies inside the moment
    ellipse, scaled by ``scale``, of a larger one of its colour not itself a piece -- unless it scores
    ``score_margin`` more (:attr:`OverlapParams.piece_score_margin`): then the larger is the piece (those it took
    before, met first by blob size, stay pieces: a ghost's lesser pieces are dropped with it; taking none of them
    left one of a red ghost's as a false detection on the sets 0-47, nothing else changed) and the smaller is
    judged in its turn; detections with a moment semi-minor axis under ``min_semi_minor_px`` are pieces only as
    far as ``thin_scale`` of it (:attr:`OverlapParams.thin_piece_scale`), and never the larger one.  ``ellipses``:
    :func:`_blob_ellipses` of ``found``."""
    resolved = sorted((d for d in found if ellipses[id(d)][3] >= min_semi_minor_px),
                      key=lambda d: -ellipses[id(d)][5])
    thin = [d for d in found if ellipses[id(d)][3] < min_semi_minor_px]
    out: set[int] = set()
    for i, d in enumerate(resolved):
        if id(d) in out:
            continue
        for o in resolved[i + 1:]:
            if o.color == d.color and id(o) not in out and _inside_ellipse(ellipses[id(o)], ellipses[id(d)],
                                                                             scale=scale):
                if o.score > d.score + score_margin:
                    out.add(id(d))
                    break
                out.add(id(o))
        if id(d) in out:
            continue
        for o in thin:
            if (o.color == d.color and id(o) not in out and ellipses[id(o)][5] < ellipses[id(d)][5]
                    and _inside_ellipse(ellipses[id(o)], ellipses[id(d)], scale=thin_scale)):
                out.add(id(o))
    return out


PAINT_CHANNEL = {"red": 0, "green": 1, "blue": 2}   # RGB index of the channel a paint of that colour reflects most


def _pair_other(pair: tuple[str, ...], color: str) -> str:
    """The colour of ``pair`` that is not ``color``."""
    return pair[1] if color == pair[0] else pair[0]


def _blob_pixels(d: MarkerDetection, *, img: np.ndarray, blobs: dict[int, tuple[int, int, np.ndarray]]) -> np.ndarray:
    """(n, 3) the pixels of ``img`` under detection ``d``'s blob (``blobs``: id -> (x, y, 0/1 pixels))."""
    x, y, blob = blobs[id(d)]
    return img[y:y + blob.shape[0], x:x + blob.shape[1]][blob > 0]


def _relabelled(d: MarkerDetection, *, color: str, blobs: dict[int, tuple[int, int, np.ndarray]], count,
                why: str) -> MarkerDetection:
    """``d`` as a detection of ``color``, its blob moved to the new detection's id in ``blobs``; counted as ``why``."""
    relabelled = dataclasses.replace(d, color=color)
    blobs[id(relabelled)] = blobs.pop(id(d))
    count(why)
    return relabelled


def _relabelled_by_difference(found: list[MarkerDetection], *, img: np.ndarray,
                              blobs: dict[int, tuple[int, int, np.ndarray]], difference: dict[str, ColorRange],
                              pairs: tuple[tuple[str, str], ...], ring_px: int, count) -> list[MarkerDetection]:
    """``found`` with each detection of a colour a of a pair (a, b) in ``pairs`` given colour b where the hue of
    its blob's difference from its ring of ``ring_px`` (:func:`ring_difference`) lies in b's ``difference`` range
    and not in a's (:class:`TintedPaintParams`); ``blobs`` as in :func:`_relabelled_by_channel_order`, each
    relabel counted as "relabelled_difference"."""
    out = []
    for d in found:
        paints = [b for a, b in pairs if a == d.color]
        if paints:
            x, y, blob = blobs[id(d)]
            rd = ring_difference(img, blob=blob, x=x, y=y, ring_px=ring_px)
            hd = None if rd is None else difference_hue(rd[0])
            if hd is not None and not _hue_lut(difference[d.color])[hd]:
                for b in paints:
                    if _hue_lut(difference[b])[hd]:
                        d = _relabelled(d, color=b, blobs=blobs, count=count, why="relabelled_difference")
                        break
        out.append(d)
    return out


def _relabelled_by_channel_order(found: list[MarkerDetection], *, img: np.ndarray,
                                 blobs: dict[int, tuple[int, int, np.ndarray]], params: BlobParams,
                                 count) -> list[MarkerDetection]:
    """``found`` with each detection of one colour of ``pair`` (:attr:`BlobParams.channel_order_pair`) given the
    other colour where its blob's pixels say so:

        n_own = #{pixels: I_own > I_other},   n_other = #{pixels: I_other > I_own},   relabel if
        n_other >= channel_order_ratio n_own  and  n_other >= channel_order_min_frac n

    with I_own, I_other the two colours' own channels (PAINT_CHANNEL) and n the blob's pixels.  Pixels where
    the two are equal (both clipped) vote for neither.  ``blobs`` maps each detection's id to its blob (x, y,
    pixels) in ``img``'s coordinates and holds the relabelled ones instead; ``count`` counts each as "relabelled"."""
    pair = params.channel_order_pair
    out = []
    for d in found:
        if d.color in pair:
            other = _pair_other(pair, d.color)
            px = _blob_pixels(d, img=img, blobs=blobs)
            lead = px[:, PAINT_CHANNEL[d.color]].astype(np.int16) - px[:, PAINT_CHANNEL[other]]
            n_own, n_other = int(np.count_nonzero(lead > 0)), int(np.count_nonzero(lead < 0))
            if n_other >= params.channel_order_ratio * n_own and n_other >= params.channel_order_min_frac * lead.size:
                d = _relabelled(d, color=other, blobs=blobs, count=count, why="relabelled")
        out.append(d)
    return out


def _relabelled_by_clipping(found: list[MarkerDetection], *, img: np.ndarray,
                            blobs: dict[int, tuple[int, int, np.ndarray]], params: BlobParams,
                            count) -> list[MarkerDetection]:
    """``found`` with a detection of one colour c of ``pair`` (:attr:`BlobParams.channel_order_pair`) given the
    other colour o where the exposure says so (:attr:`BlobParams.clipped_pair_min_frac`):

        f_both(d) = #{pixels: I_c >= clip and I_o >= clip} / n,    f_o(w) = #{pixels: I_o >= clip} / n
        relabel d if  f_both(d) >= clipped_pair_min_frac  and  f_o(w) <= clipped_pair_witness_max_frac
        for another detection w of colour c in the frame (as found, before any relabelling here) on another
        marker: its centre farther from d's than the larger of their semi-majors

    A paint clips its own channel first; where a marker of colour c leaves the other paint's channel unclipped,
    c paint elsewhere in the frame does not clip it either, so a blob of c that clips both channels is o paint
    (over-exposed blue reads cyan, both G and B at 255, and falls in green's hue range).  Where no other
    detection of c witnesses the exposure nothing changes: a lone cyan-clipped blob is either paint.  A second
    blob on the same marker (its unclipped rim, dropped later as an overlap) witnesses nothing: it is that paint
    too (generator paper set 47 image 38, a blue marker read cyan and relabelled blue by its channel order, was
    turned green again by a blob of its own rim 7 px from its centre)."""
    pair = params.channel_order_pair
    paired = [c for c in pair if sum(d.color == c for d in found) >= 2]   # a witness needs a second of its colour
    if params.clipped_pair_min_frac > 1.0 or not paired:
        return found

    def fractions(d) -> tuple[float, float]:
        px = _blob_pixels(d, img=img, blobs=blobs)
        own_clip = px[:, PAINT_CHANNEL[d.color]] >= params.clip_dn
        other_clip = px[:, PAINT_CHANNEL[_pair_other(pair, d.color)]] >= params.clip_dn
        n = max(len(px), 1)
        return float(np.count_nonzero(own_clip & other_clip)) / n, float(np.count_nonzero(other_clip)) / n

    frac = {id(d): fractions(d) for d in found if d.color in paired}
    out = []
    for d in found:
        if d.color in paired and frac[id(d)][0] >= params.clipped_pair_min_frac and any(
                w is not d and w.color == d.color and frac[id(w)][1] <= params.clipped_pair_witness_max_frac
                and math.hypot(w.u_px - d.u_px, w.v_px - d.v_px) > max(w.radius_px, d.radius_px)
                for w in found):
            d = _relabelled(d, color=_pair_other(pair, d.color), blobs=blobs, count=count, why="relabelled_clipped")
        out.append(d)
    return out


def _surround_box(found: list[MarkerDetection], *, reach_radii: float, side: int, size: tuple[int, int]
                  ) -> tuple[int, int, int, int]:
    """The frame-surround search's box (x0, y0, x1, y1) in a frame of ``size`` (W, H): the detections ``found``
    and ``reach_radii`` of their largest semi-major axis around them, where the layout puts the others, at
    least ``side`` square (the surround's median square) and inside the frame; the whole frame where ``found``
    is empty or the reach infinite (:class:`FrameSurroundParams`)."""
    W, H = size
    if not found or not math.isfinite(reach_radii):
        return 0, 0, W, H
    reach = reach_radii * max(o.radius_px for o in found)
    x0, x1 = int(min(o.u_px for o in found) - reach), int(math.ceil(max(o.u_px for o in found) + reach))
    y0, y1 = int(min(o.v_px for o in found) - reach), int(math.ceil(max(o.v_px for o in found) + reach))
    x0, x1 = _span_within(x0, x1, size=side, limit=W)
    y0, y1 = _span_within(y0, y1, size=side, limit=H)
    return x0, y0, x1, y1


def _windows(hint: DetectionHint, W: int, H: int) -> list[_Region]:
    boxes = []
    for p in hint.predicted:
        r = hint.search_radius_factor * max(p.radius_px, 1.0) + hint.search_margin_px
        x0, y0 = int(max(p.u_px - r, 0)), int(max(p.v_px - r, 0))
        x1, y1 = int(min(p.u_px + r + 1, W)), int(min(p.v_px + r + 1, H))
        if x1 > x0 and y1 > y0:
            boxes.append([x0, y0, x1, y1, {p.color}, [(p, r)]])
    # merge overlapping windows so a blob is never cut by a window seam inside another window
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                    boxes[i] = [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]), a[4] | b[4],
                                a[5] + b[5]]
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    out = []
    for x0, y0, x1, y1, colors, predicted in boxes:
        out.append(_Region(x0, y0, x1, y1, tuple(c for c in COLORS if c in colors), tuple(predicted)))
    return out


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
                                       score=1.0, t_s=t_s, source="paper"))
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




@cache
def _cached_detector() -> MarkerDetector:
    return MarkerDetector()
