"""Detector accuracy bench (the seed paper's Table I experiment) and position-fix error against range.

    python bench/bench_detector.py [--seed 0] [--quick]
    python bench/bench_detector.py --accuracy-seeds 0 1 2 3 4     # accuracy only, per seed and pooled

Prints first, on the project's renderer (needs OpenGL: PYOPENGL_PLATFORM=egl), per
scenarios/conditions/*.toml file the blob detector's recall and false positives
per frame without hint, with the camera+attitude hint and with predicted
positions, and the median ms per 640x480 frame on the full frame and with
the hint.  Then, for the paper pipeline and the blob pipeline: per-colour accuracy
next to the paper's, per-condition detection rates, false positives per
image, the occlusion fraction up to which markers are still found (every
10 % occlusion bin with recall >= 90 %); the same on approach-geometry images
(20-300 m); the median ms per 640x480 photograph of both pipelines, timed
alternately per image, and their median per-image ratio (a figure the host's
load moves far less than the milliseconds); then position-fix errors.  Each accuracy comes with its 95 % Wilson
interval and the false positives per image with their exact Poisson one: with about 300 markers of a colour, one
seed's figure carries +-1-2 points of chance, so a 98 % target is read against the interval, and
``--accuracy-seeds`` pools several seeds' sets.  A marker counts as found wherever in its mask the detection's
centre lands, so each set also prints the centre errors of the markers found (all, and the unoccluded ones): a
change can keep every count and still move centres by many pixels.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim.heap import policy_line, retain_freed_memory  # noqa: E402
from sim.messages import MarkerDetection  # noqa: E402
from sim.regression import scenario_files  # noqa: E402
from sim.scenario import load_scenario  # noqa: E402
from tests.photo_synth import (CONDITIONS, PAPER_ACCURACY_PCT, PAPER_DETECTED_BY_CONDITION,  # noqa: E402
                               PAPER_IMAGE_COUNTS, synth_photo)
from vision import estimate_pose  # noqa: E402
from vision.camera_model import PinholeCamera  # noqa: E402
from vision.detector import COLORS, MarkerDetector, detect_markers, detect_markers_paper  # noqa: E402
from vision.evaluate import SetResult, run_set  # noqa: E402
from vision.layout import MarkerLayout  # noqa: E402

APPROACH_RANGES_M = (20, 40, 60, 80, 100, 130, 160, 200, 250, 300)


def paper_set(rng, scale: float = 1.0):
    photos = []
    for cond in CONDITIONS:
        for occ, n in zip((False, True), PAPER_IMAGE_COUNTS[cond]):
            for _ in range(max(1, round(n * scale))):
                photos.append(synth_photo(rng, condition=cond, occluded=occ, scene="paper"))
    return photos


def approach_set(rng, per_cell: int = 1):
    return [synth_photo(rng, condition=c, scene="approach", range_m=float(r))
            for c in CONDITIONS for r in APPROACH_RANGES_M for _ in range(per_cell)]


def print_result(name, res, *, with_paper: bool):
    print(f"\n== {name}: {res.n_images} images")
    print("  colour   accuracy %          95 % interval   (occlusion <= 60 %)" + ("   paper Table I" if with_paper else ""))
    for c in COLORS:
        lo, hi = res.accuracy_interval_pct(c)
        line = (f"  {c:7s}  {res.accuracy_pct(c):6.1f} ({res.per_color_found[c]}/{res.per_color_total[c]})"
                f"   {lo:5.1f}-{hi:5.1f}     {res.accuracy_pct(c, max_occlusion_60=True):6.1f}")
        if with_paper:
            line += f"                {PAPER_ACCURACY_PCT[c]:.1f}"
        print(line)
    fp_lo, fp_hi = res.false_positive_rate_interval()
    print(f"  false positives per image: {res.n_false_positives / res.n_images:.3f} "
          f"({res.n_false_positives} in {res.n_images}; 95 % interval {fp_lo:.3f}-{fp_hi:.3f})")
    for label, errs in (("all", res.centre_errors_px), ("unoccluded", res.centre_errors_unoccluded_px)):
        if errs:
            print(f"  centre error of the markers found, {label} {_centre_errors(errs)}")
    print(f"  markers found (recall >= 90 % in every 10 % bin) up to occlusion: {res.found_up_to_occlusion():.1f}")
    print("  recall by occlusion bin: " + " ".join(
        f"{10 * b}-{10 * b + 10}%:{f}/{t}" for b, (f, t) in enumerate(zip(res.occ_found, res.occ_total)) if t))
    print("  per condition (found/total markers):")
    for (cond, occ), (f, t) in sorted(res.per_condition.items(), key=lambda kv: (CONDITIONS.index(kv[0][0]), kv[0][1])):
        ref = ""
        if with_paper:
            n_img = PAPER_IMAGE_COUNTS[cond][int(occ)]
            ref = f"   paper {sum(PAPER_DETECTED_BY_CONDITION[(cond, occ)])}/{4 * n_img}"
        print(f"    {cond:15s} {'occ' if occ else 'no occ':6s} {f:4d}/{t:<4d} {100 * f / max(t, 1):5.1f} %{ref}")
    print(f"  median detector time: {np.median(res.times_ms):.2f} ms per frame")


def paired_timing_640(photos, detectors: dict) -> dict[str, float]:
    """Median ms per photograph of each detector, the detectors alternating per image (the order rotating) so that
    the host's load falls on all of them alike, and the median per-image ratio of each to the first."""
    names = list(detectors)
    ts = {k: [] for k in names}
    for i, p in enumerate(photos):
        for k in names[i % len(names):] + names[:i % len(names)]:
            t0 = time.perf_counter()
            detectors[k](p.image_rgb)
            ts[k].append((time.perf_counter() - t0) * 1e3)
    first = np.asarray(ts[names[0]])
    out = {f"{k} ms": float(np.median(v)) for k, v in ts.items()}
    out.update({f"{k} / {names[0]}": float(np.median(np.asarray(v) / first)) for k, v in ts.items() if k != names[0]})
    return out


def pose_reference_table(rng, trials=300):
    """Monte Carlo: planar PnP, 4 markers on a 20 x 60 m rectangle, 3 deg glide path, 640x480, 0.5 px noise."""
    from dataclasses import replace
    sc = load_scenario(None, overrides=("runway.marker_spacing_m=60", "runway.marker_diameter_m=2",
                                        "runway.marker_edge_inset_m=0", "runway.width_m=22"))
    layout = MarkerLayout.from_runway(sc.runway)
    # the rectangle: y = +-10 m, x = 10 and 70 m
    cam = replace(PinholeCamera.from_params(sc.camera), p_cam_body_m=(0.0, 0.0, 0.0))
    mid = layout.positions_runway_m.mean(axis=0)
    print("\n== position fix (PnP), 4 markers on a %.0f x %.0f m rectangle, 3 deg glide, 640x480, 0.5 px noise"
          % (np.ptp(layout.positions_runway_m[:, 1]), np.ptp(layout.positions_runway_m[:, 0])))
    print("  range m   median |err| along   cross   height (m)   median sqrt(trace cov)")
    for rng_m in (50, 100, 200, 300, 400):
        g = math.radians(3.0)
        p = np.array([mid[0] - rng_m * math.cos(g), 0.0, -rng_m * math.sin(g)])
        # camera looking at the marker centroid
        z = (mid - p) / np.linalg.norm(mid - p)
        x = np.cross(z, [0, 0, -1.0]); x /= np.linalg.norm(x)
        R_c2r = np.column_stack([x, np.cross(z, x), z])
        R_b2r = R_c2r @ cam.R_cam_to_body.T
        uv, _ = cam.project(layout.positions_runway_m, R_cam_to_runway=R_c2r, p_cam_runway_m=p)
        errs, sds = [], []
        for _ in range(trials):
            noisy = uv + rng.normal(0, 0.5, uv.shape)
            dets = [MarkerDetection(color=m.color, u_px=u, v_px=v, radius_px=1.0, score=1.0)
                    for m, (u, v) in zip(layout.markers, noisy)]
            from vision.pose import PoseParams
            fix = estimate_pose(dets, cam, layout, params=PoseParams(sigma_min_px=0.5, sigma_per_radius=0.0))
            if fix is None:
                continue
            errs.append(np.abs(fix.p_cam_runway_m - p))
            sds.append(math.sqrt(np.trace(fix.cov_runway_m2)))
        e = np.median(errs, axis=0)
        print(f"  {rng_m:7d}   {e[0]:8.2f}          {e[1]:6.2f}   {e[2]:6.2f}       {np.median(sds):8.2f}"
              f"   ({len(errs)}/{trials} fixes)")
    del R_b2r


def pose_from_detector(photos, detector):
    """End to end: blob detector on synthetic approach images -> estimate_pose, errors of the camera position."""
    sc = load_scenario(None)
    layout = MarkerLayout.from_runway(sc.runway)
    from dataclasses import replace
    cam = replace(PinholeCamera.from_params(sc.camera), p_cam_body_m=(0.0, 0.0, 0.0))
    print("\n== position fix from detections on approach images (blob detector, all conditions)")
    print("  range m   fixes   median |err| along   cross   height (m)   with attitude (>=2 markers): fixes  along cross height")
    by_range = {}
    for p in photos:
        dets = detector.detect(p.image_rgb)
        R_b2r = p.R_cam_to_world @ cam.R_cam_to_body.T
        fix = estimate_pose(dets, cam, layout)
        fix_att = estimate_pose(dets, cam, layout, attitude=R_b2r)
        r = by_range.setdefault(round(p.range_m / 10) * 10 if False else _range_bin(p.range_m), [[], [], 0])
        r[2] += 1
        if fix is not None:
            r[0].append(np.abs(fix.p_cam_runway_m - p.p_cam_world_m))
        if fix_att is not None:
            r[1].append(np.abs(fix_att.p_cam_runway_m - p.p_cam_world_m))
    for k in sorted(by_range):
        a, b, n = by_range[k]
        ea = np.median(a, axis=0) if a else [float("nan")] * 3
        eb = np.median(b, axis=0) if b else [float("nan")] * 3
        print(f"  {k:7.0f}   {len(a):2d}/{n:<3d} {ea[0]:8.2f}          {ea[1]:6.2f}   {ea[2]:6.2f}"
              f"        {len(b):2d}/{n:<3d} {eb[0]:7.2f} {eb[1]:6.2f} {eb[2]:6.2f}")


def render_bench(seed: int, frames_per_file: int = 6, overrides: tuple[str, ...] = ()):
    """On the project's renderer: recall and FP per frame per condition file (no hint / shape hint / full hint),
    median detector ms per 640x480 frame on the full frame and with the hint.  ``overrides`` (``--set`` style,
    e.g. ``camera.antialiasing_samples=1``) apply to every condition file."""
    from sim.camera.renderer import CameraRenderer
    from vision.detector import DetectionHint
    from vision.evaluate import score_image
    from vision.render_eval import flare_state, frame_truths, glide_path_state, predicted_hint
    det = MarkerDetector()
    rng = np.random.default_rng(seed)
    t_full, t_hint = [], []
    print(f"\n== project renderer, 640x480, glide path 20-250 m + flare, pose jitter, {frames_per_file} frames per file"
          + (f", {' '.join(overrides)}" if overrides else "") + "; found/required, FP per frame")
    print("  condition          no hint          camera+attitude   + predicted (1 m, 0.5 deg off)")
    root = Path(__file__).resolve().parents[1]
    for f in scenario_files(root / "scenarios" / "conditions"):   # not the envelopes beside them
        sc = load_scenario(f, overrides=overrides)
        cam = PinholeCamera.from_params(sc.camera)
        acc = [[0, 0, 0] for _ in range(3)]
        with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(int(rng.integers(2**31)))) as r:
            for k in range(frames_per_file):
                if k == frames_per_file - 1:
                    st = flare_state(sc, x_runway_m=float(rng.uniform(-10, 40)), height_m=float(rng.uniform(2, 5)),
                                     pitch_deg=float(rng.uniform(0, 8)), rng=rng)
                else:
                    st = glide_path_state(sc, distance_m=float(rng.uniform(20, 250)), rng=rng)
                fr = r.render(st)
                truths = frame_truths(sc, fr)
                hints = (None, DetectionHint(camera=cam, R_body_to_runway=st.R_body_to_runway),
                         predicted_hint(sc, st, position_error_m=rng.normal(0, 1.0, 3), attitude_error_deg=0.5, rng=rng))
                for a, h in zip(acc, hints):
                    t0 = time.perf_counter()
                    dets = det.detect(fr.image_rgb, hint=h)
                    dt = (time.perf_counter() - t0) * 1e3
                    if h is None:
                        t_full.append(dt)
                    elif h.predicted:
                        t_hint.append(dt)
                    s = score_image(dets, truths)
                    a[0] += sum(x for t, x in zip(truths, s.found) if t.scored)
                    a[1] += sum(t.scored for t in truths)
                    a[2] += s.n_false_positives
        print(f"  {Path(f).stem:16s} " + "   ".join(f"{a[0]:3d}/{a[1]:<3d} FP {a[2] / frames_per_file:4.2f}" for a in acc))
    print(f"  median detector time per 640x480 frame: full frame {np.median(t_full):.2f} ms, "
          f"with predicted-position hint {np.median(t_hint):.2f} ms")


def accuracy_over_seeds(seeds: list[int], *, scale: float = 1.0) -> None:
    """The blob pipeline's per-colour accuracy and false positives per image on the paper-geometry and approach
    sets of each seed, then pooled over the seeds with 95 % intervals (:func:`vision.evaluate.wilson_interval`,
    :func:`vision.evaluate.poisson_rate_interval`): how far one seed's 300 images can move the figures."""
    det = MarkerDetector()
    pooled = {"paper geometry": SetResult.empty(COLORS), "approach geometry": SetResult.empty(COLORS)}
    print(f"\n== blob pipeline over seeds {', '.join(map(str, seeds))}: accuracy % per colour "
          f"({' / '.join(COLORS)}), false positives per image")
    for seed in seeds:
        rng = np.random.default_rng(seed)
        sets = {"paper geometry": paper_set(rng, scale), "approach geometry": approach_set(rng, 1)}
        for name, photos in sets.items():
            res = run_set(photos, det.detect, COLORS)
            pooled[name].extend(res)
            print(f"  seed {seed:3d}  {name:18s} " + " / ".join(f"{res.accuracy_pct(c):5.1f}" for c in COLORS)
                  + f"   FP {res.n_false_positives / res.n_images:.3f} ({res.n_false_positives} in {res.n_images})")
    for name, res in pooled.items():
        intervals = {c: res.accuracy_interval_pct(c) for c in COLORS}
        print(f"  pooled    {name:18s} " + " / ".join(
            f"{res.accuracy_pct(c):5.1f} [{intervals[c][0]:.1f}-{intervals[c][1]:.1f}]" for c in COLORS)
            + "   FP {:.3f} [{:.3f}-{:.3f}] ({} in {})".format(res.n_false_positives / res.n_images,
                                                              *res.false_positive_rate_interval(),
                                                              res.n_false_positives, res.n_images))
        if res.centre_errors_unoccluded_px:
            print(f"            centre error of the unoccluded markers found "
                  f"{_centre_errors(res.centre_errors_unoccluded_px)}")


def _centre_errors(errors_px) -> str:
    """'(n): median, 90th percentile and largest' of centre errors, px."""
    e = np.asarray(errors_px)
    return f"({e.size}): median {np.median(e):.2f} px, 90 % {np.percentile(e, 90):.2f}, max {e.max():.2f}"


def _range_bin(r):
    return min(APPROACH_RANGES_M, key=lambda x: abs(x - r))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true", help="a third of the images")
    ap.add_argument("--render-only", action="store_true", help="only the project-renderer part (needs OpenGL)")
    ap.add_argument("--frames", type=int, default=6, help="frames per condition file in the project-renderer part")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override for the project-renderer part, e.g. camera.antialiasing_samples=1 "
                         "(repeatable)")
    ap.add_argument("--accuracy-seeds", type=int, nargs="+", metavar="SEED",
                    help="only the blob pipeline's accuracy and false positives on the paper and approach sets of "
                         "each seed, and pooled over them with 95 %% intervals (about 2 minutes a seed)")
    a = ap.parse_args(argv)
    print(policy_line(retain_freed_memory()))
    if a.accuracy_seeds:
        accuracy_over_seeds(a.accuracy_seeds, scale=1 / 3 if a.quick else 1.0)
        return
    render_bench(a.seed, frames_per_file=a.frames, overrides=tuple(a.overrides))
    if a.render_only:
        return
    rng = np.random.default_rng(a.seed)
    scale = 1 / 3 if a.quick else 1.0
    t0 = time.time()
    photos = paper_set(rng, scale)
    approach = approach_set(rng, 1)
    print(f"synthesised {len(photos)} paper-geometry and {len(approach)} approach images in {time.time() - t0:.0f} s "
          f"(tests/photo_synth.py, seed {a.seed})")
    det = MarkerDetector()
    pipelines = {"paper pipeline": lambda im: detect_markers_paper(im, thresholds=det.thresholds),
                 "blob pipeline": det.detect}
    for name, fn in pipelines.items():
        print_result(f"{name}, paper geometry (~6 m)", run_set(photos, fn, COLORS), with_paper=True)
        print_result(f"{name}, approach geometry (20-300 m)", run_set(approach, fn, COLORS), with_paper=False)
    times = paired_timing_640(photos, pipelines)
    print(f"\n== detector time per 640x480 photograph ({len(photos)} paper-geometry images, the two pipelines "
          f"alternating per image)")
    print(f"  median ms: paper pipeline {times['paper pipeline ms']:.2f}, blob pipeline {times['blob pipeline ms']:.2f}; "
          f"median per-image ratio blob / paper {times['blob pipeline / paper pipeline']:.3f}")
    print(f"  the issue's target, 4 ms where the paper pipeline took 18-21 ms: a ratio of {4 / 21:.2f}-{4 / 18:.2f}")
    pose_reference_table(np.random.default_rng(a.seed + 1))
    pose_from_detector(approach, det)


if __name__ == "__main__":
    main()
