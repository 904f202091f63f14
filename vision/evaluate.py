"""Scoring detections against ground truth, and the paper-style accuracy experiment.

Ground truth objects need: ``color``, ``bbox`` (x0, y0, x1, y1), ``mask``
(bool crop of the unoccluded marker), ``scored``, ``visible_fraction`` and
``u_px``, ``v_px`` (the projected centre; see ``tests/photo_synth.py``).  A
detection matches a marker when it has the marker's colour and its centre
pixel lies in the marker mask dilated by ``match_margin_px``; matching is
one-to-one, best score first.  Every unmatched detection is a false positive,
except one on a marker that is not scored (cut by the image border or smaller
than 4 px).  Found or not says nothing of where the centre landed (anywhere in
the mask passes), so each match also records its centre error: a change that
finds as many markers can still move their centres by many pixels.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.special import gammaincinv, ndtri

MATCH_MARGIN_PX = 2


@dataclass(frozen=True)
class ImageScore:
    found: tuple[bool, ...]          # per ground-truth marker
    n_false_positives: int
    centre_error_px: tuple[float, ...] = ()   # per ground-truth marker: |matched centre - true centre|, px (nan: none)


def _inside(det, truth, margin_px: int) -> bool:
    x0, y0, x1, y1 = truth.bbox
    u, v = int(math.floor(det.u_px)), int(math.floor(det.v_px))
    if not (x0 - margin_px <= u < x1 + margin_px and y0 - margin_px <= v < y1 + margin_px):
        return False
    m = np.pad(truth.mask.astype(np.uint8), margin_px)
    if margin_px:
        m = cv2.dilate(m, np.ones((2 * margin_px + 1, 2 * margin_px + 1), np.uint8))
    return bool(m[v - y0 + margin_px, u - x0 + margin_px])


def score_image(detections, truths, *, match_margin_px: int = MATCH_MARGIN_PX) -> ImageScore:
    found = [False] * len(truths)
    error = [math.nan] * len(truths)
    fp = 0
    for d in sorted(detections, key=lambda d: -d.score):
        hit = None
        any_marker = False
        for k, t in enumerate(truths):
            if _inside(d, t, match_margin_px):
                any_marker = any_marker or not t.scored
                if d.color == t.color and not found[k]:
                    hit = k
                    break
        if hit is not None:
            found[hit] = True
            error[hit] = math.hypot(d.u_px - truths[hit].u_px, d.v_px - truths[hit].v_px)
        elif not any_marker:
            fp += 1
    return ImageScore(found=tuple(found), n_false_positives=fp, centre_error_px=tuple(error))


def wilson_interval(successes: int, trials: int, *, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (k successes in n trials), the fractions (lo, hi):

        centre = (k + z^2 / 2) / (n + z^2),   half width = z sqrt(k (n - k) / n + z^2 / 4) / (n + z^2)

    z the standard normal quantile at (1 + confidence) / 2.  Unlike the normal approximation k / n +- z sqrt(...)
    it stays inside [0, 1] and keeps close to its nominal coverage near 0 and 1, where detection rates of 95-100 %
    out of a few hundred markers lie (Brown, Cai and DasGupta, Statistical Science 16, 2001).  (nan, nan) for
    n = 0."""
    if trials <= 0:
        return math.nan, math.nan
    if not 0 <= successes <= trials:
        raise ValueError(f"wilson_interval: successes {successes} must lie in 0..trials ({trials})")
    z = float(ndtri(0.5 * (1.0 + confidence)))
    n, k, z2 = float(trials), float(successes), z * z
    centre = (k + z2 / 2.0) / (n + z2)
    half = z * math.sqrt(k * (n - k) / n + z2 / 4.0) / (n + z2)
    return max(centre - half, 0.0), min(centre + half, 1.0)


def poisson_rate_interval(events: int, exposure: float, *, confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Garwood) interval of a Poisson rate, ``events`` counted over ``exposure`` units (false positives
    over images), (lo, hi) per unit:

        lo = G^-1(k, a / 2) / exposure (0 for k = 0),   hi = G^-1(k + 1, 1 - a / 2) / exposure,   a = 1 - confidence

    G^-1(s, q) the inverse of the regularised lower incomplete gamma function, so that chi^2_{2s}(q) / 2 = G^-1(s, q):
    the usual chi-square form of the interval."""
    if exposure <= 0:
        raise ValueError(f"poisson_rate_interval: exposure {exposure} must be positive (the number of images)")
    if events < 0:
        raise ValueError(f"poisson_rate_interval: events {events} must be >= 0")
    alpha = 1.0 - confidence
    lo = 0.0 if events == 0 else float(gammaincinv(events, alpha / 2.0))
    return lo / exposure, float(gammaincinv(events + 1, 1.0 - alpha / 2.0)) / exposure


UNOCCLUDED_VISIBLE_FRACTION = 0.99   # a marker counts as unoccluded for the centre errors from this visible share


OCCLUSION_BINS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)


@dataclass
class SetResult:
    """Accumulated scores over a set of images."""

    per_color_found: dict
    per_color_total: dict
    per_condition: dict              # (condition, occluded) -> [found, total]
    n_images: int = 0
    n_false_positives: int = 0
    occ_found: list = None           # per occlusion bin
    occ_total: list = None
    per_color_found_le60: dict = None
    per_color_total_le60: dict = None
    times_ms: list = None
    centre_errors_px: list = None    # of the scored markers found, px
    centre_errors_unoccluded_px: list = None   # ... of those at least UNOCCLUDED_VISIBLE_FRACTION visible

    @classmethod
    def empty(cls, colors) -> "SetResult":
        z = {c: 0 for c in colors}
        return cls(per_color_found=dict(z), per_color_total=dict(z), per_condition={}, occ_found=[0] * 10,
                   occ_total=[0] * 10, per_color_found_le60=dict(z), per_color_total_le60=dict(z), times_ms=[],
                   centre_errors_px=[], centre_errors_unoccluded_px=[])

    def add(self, photo, detections, elapsed_ms: float) -> ImageScore:
        s = score_image(detections, photo.markers)
        self.n_images += 1
        self.n_false_positives += s.n_false_positives
        self.times_ms.append(elapsed_ms)
        key = (photo.condition, photo.occluded)
        cell = self.per_condition.setdefault(key, [0, 0])
        for t, f, err in zip(photo.markers, s.found, s.centre_error_px):
            if not t.scored:
                continue
            self.per_color_total[t.color] += 1
            self.per_color_found[t.color] += f
            if f:
                self.centre_errors_px.append(err)
                if t.visible_fraction >= UNOCCLUDED_VISIBLE_FRACTION:
                    self.centre_errors_unoccluded_px.append(err)
            cell[0] += f
            cell[1] += 1
            occ = 1.0 - t.visible_fraction
            b = min(int(occ * 10), 9)
            self.occ_total[b] += 1
            self.occ_found[b] += f
            if occ <= 0.6:
                self.per_color_total_le60[t.color] += 1
                self.per_color_found_le60[t.color] += f
        return s

    def extend(self, other: "SetResult") -> None:
        """Add ``other``'s counts, bins, times and centre errors to this result (several sets pooled)."""
        for c in self.per_color_total:
            self.per_color_found[c] += other.per_color_found[c]
            self.per_color_total[c] += other.per_color_total[c]
            self.per_color_found_le60[c] += other.per_color_found_le60[c]
            self.per_color_total_le60[c] += other.per_color_total_le60[c]
        for key, (f, t) in other.per_condition.items():
            cell = self.per_condition.setdefault(key, [0, 0])
            cell[0] += f
            cell[1] += t
        self.occ_found = [a + b for a, b in zip(self.occ_found, other.occ_found)]
        self.occ_total = [a + b for a, b in zip(self.occ_total, other.occ_total)]
        self.n_images += other.n_images
        self.n_false_positives += other.n_false_positives
        self.times_ms.extend(other.times_ms)
        self.centre_errors_px.extend(other.centre_errors_px)
        self.centre_errors_unoccluded_px.extend(other.centre_errors_unoccluded_px)

    def accuracy_pct(self, color: str, *, max_occlusion_60: bool = False) -> float:
        f = (self.per_color_found_le60 if max_occlusion_60 else self.per_color_found)[color]
        n = (self.per_color_total_le60 if max_occlusion_60 else self.per_color_total)[color]
        return 100.0 * f / n if n else float("nan")

    def accuracy_interval_pct(self, color: str, *, max_occlusion_60: bool = False,
                              confidence: float = 0.95) -> tuple[float, float]:
        """:func:`wilson_interval` of :meth:`accuracy_pct`, percent."""
        f = (self.per_color_found_le60 if max_occlusion_60 else self.per_color_found)[color]
        n = (self.per_color_total_le60 if max_occlusion_60 else self.per_color_total)[color]
        lo, hi = wilson_interval(f, n, confidence=confidence)
        return 100.0 * lo, 100.0 * hi

    def false_positive_rate_interval(self, *, confidence: float = 0.95) -> tuple[float, float]:
        """:func:`poisson_rate_interval` of the false positives per image."""
        return poisson_rate_interval(self.n_false_positives, self.n_images, confidence=confidence)

    def found_up_to_occlusion(self, *, min_recall: float = 0.9) -> float:
        """Largest occlusion fraction such that every 10 percent bin up to it has recall >= min_recall."""
        edge = 0.0
        for b in range(10):
            if self.occ_total[b] == 0:
                continue
            if self.occ_found[b] / self.occ_total[b] < min_recall:
                break
            edge = OCCLUSION_BINS[b + 1]
        return edge


def run_set(photos, detect, colors) -> SetResult:
    """Run ``detect(image)`` over photos and score it."""
    import time
    res = SetResult.empty(colors)
    for p in photos:
        t0 = time.perf_counter()
        dets = detect(p.image_rgb)
        res.add(p, dets, (time.perf_counter() - t0) * 1e3)
    return res
