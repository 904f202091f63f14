"""The colour-marker detector on the project's renderer: approach and flare, every imaging condition, the hint,
border-cut markers.  All at the default 640x480 (marker size in pixels is what the checks are about)."""
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from sim.regression import scenario_files
from sim.scenario import load_scenario
from vision.camera_model import PinholeCamera
from vision.detector import DetectionHint, MarkerDetector
from vision.evaluate import score_image
from vision.render_eval import flare_state, frame_truths, glide_path_state, predicted_hint

pytest.importorskip("pyrender")
from sim.camera.renderer import CameraRenderer  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONDITION_FILES = scenario_files(ROOT / "scenarios" / "conditions")  # not the envelopes
# Glare (sun 16 deg up, straight ahead, strength 1.5) washes the markers to near white while its lobe lies on
# them: measured on this renderer, found reliably only from ~30 m on (see vision/README.md).
# Measured misses on these frames (of 14): lens flare (red ghosts over the markers) 6 (2 before the scene textures
# got their own seed; the ghosts are drawn differently since), the 40 % occlusion file 2,
# noise 0 (4 while noisy frames got a 5x5 pre-blur, which smeared the 1-2 px tall markers at 150 m).  Lens flare: 2 false
# positives in the 4 frames even with the shape hint (ghost fragments of marker-like shape).
ALLOWED_MISSES = {"lens_flare": 6, "occlusion": 2}  # measured: lens flare 8 of 14 with the scene of texture_seed 0
ALLOWED_FP = {"lens_flare": 2}
GLARE_FAR = {"glare", "glare_below_15m"}   # the latter: glare once the camera is below 15 m (within ~110 m)


@pytest.fixture(scope="module")
def detector():
    return MarkerDetector()


def _recall_fp(sc, states, detector, *, seed=0, shape_hint=False):
    """Found and required markers, false positives; ``shape_hint``: pass camera and true attitude (closed loop)."""
    found = total = fp = 0
    cam = PinholeCamera.from_params(sc.camera)
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(seed)) as r:
        for st in states:
            fr = r.render(st)
            truths = frame_truths(sc, fr)
            hint = DetectionHint(camera=cam, R_body_to_runway=st.R_body_to_runway) if shape_hint else None
            s = score_image(detector.detect(fr.image_rgb, hint=hint), truths)
            found += sum(f for t, f in zip(truths, s.found) if t.scored)
            total += sum(t.scored for t in truths)
            fp += s.n_false_positives
    return found, total, fp


@pytest.mark.parametrize("path", CONDITION_FILES, ids=lambda p: p.stem)
def test_every_condition_along_the_approach_and_flare(path, detector):
    sc = load_scenario(path)
    rng = np.random.default_rng(7)
    dists = (20.0,) if path.stem in GLARE_FAR else (150.0, 60.0, 20.0)
    states = [glide_path_state(sc, distance_m=d, rng=rng) for d in dists]
    states.append(flare_state(sc, x_runway_m=20.0, height_m=3.0, pitch_deg=6.0, rng=rng))
    found, total, fp = _recall_fp(sc, states, detector, shape_hint=True)
    assert total >= 2 * len(states)
    # measured: every scored marker in these frames for the other condition files, no false positive
    assert found >= total - ALLOWED_MISSES.get(path.stem, 0), (path.stem, found, total)
    assert fp <= ALLOWED_FP.get(path.stem, 0), (path.stem, fp)


def test_recall_per_distance_band_nominal(detector):
    sc = load_scenario(None)
    rng = np.random.default_rng(11)
    bands = {"200-300 m": (300.0, 250.0, 200.0), "60-150 m": (150.0, 100.0, 60.0), "0-45 m": (45.0, 20.0, 0.0)}
    for name, dists in bands.items():
        found, total, fp = _recall_fp(sc, [glide_path_state(sc, distance_m=d, rng=rng) for d in dists], detector)
        # measured: all markers found in every band (the old detector found 1 of 4 at 60 and 100 m)
        assert found == total and total >= 8, (name, found, total)
        assert fp == 0, (name, fp)


def test_forty_percent_occlusion(detector):
    sc = load_scenario(None, overrides=("imaging.occlusion=0.4",))
    rng = np.random.default_rng(13)
    states = [glide_path_state(sc, distance_m=d, rng=rng) for d in (100.0, 60.0, 20.0)]
    found, total, fp = _recall_fp(sc, states, detector)
    assert found >= total - 1 and total >= 10, (found, total)
    assert fp == 0


def test_hint_windows_and_expected_ellipse(detector):
    sc = load_scenario(None)
    st = glide_path_state(sc, distance_m=60.0)
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(0)) as r:
        fr = r.render(st)
    truths = frame_truths(sc, fr)
    img = fr.image_rgb.copy()
    # a round red "flare ghost" on the grass, far from every marker
    cv2.circle(img, (560, 420), 12, (230, 40, 30), -1)
    full = detector.detect(img)
    assert any(d.color == "red" and abs(d.u_px - 560) < 3 and abs(d.v_px - 420) < 3 for d in full)
    # with camera and attitude only: the disc is not the shape of a ground marker there, so it is rejected
    shape_hint = DetectionHint(camera=PinholeCamera.from_params(sc.camera), R_body_to_runway=st.R_body_to_runway)
    shaped, rejected = detector.detect_with_rejections(img, hint=shape_hint)
    assert not any(abs(d.u_px - 560) < 20 and abs(d.v_px - 420) < 20 for d in shaped)
    assert rejected.get("ellipse_ratio", 0) >= 1
    assert all(score_image(shaped, truths).found)
    # with predicted positions from a pose estimate 1.5 m off: only the windows, every marker still found
    hint = predicted_hint(sc, st, position_error_m=np.array([1.5, -1.0, 0.5]), attitude_error_deg=0.5,
                          rng=np.random.default_rng(1))
    dets = detector.detect(img, hint=hint)
    assert all(score_image(dets, truths).found)
    assert len(dets) == 4


def test_wrong_size_prediction_rejected(detector):
    sc = load_scenario(None)
    st = glide_path_state(sc, distance_m=60.0)
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(0)) as r:
        fr = r.render(st)
    hint = predicted_hint(sc, st)
    from dataclasses import replace
    tiny = replace(hint, predicted=tuple(replace(p, radius_px=p.radius_px / 3.0) for p in hint.predicted))
    dets, rej = detector.detect_with_rejections(fr.image_rgb, hint=tiny)
    assert dets == [] and rej.get("ellipse_size", 0) >= 1


def test_border_cut_marker_gives_no_biased_centre(detector):
    sc = load_scenario(None)
    st = glide_path_state(sc, distance_m=30.0)
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(0)) as r:
        fr = r.render(st)
    truths = {t.color: t for t in frame_truths(sc, fr)}
    yellow = truths["yellow"]
    assert yellow.scored
    x0 = int(round(yellow.u_px))                          # crop through the yellow marker's centre
    crop = np.ascontiguousarray(fr.image_rgb[:, x0:])
    dets, rejected = detector.detect_with_rejections(crop)
    assert not any(d.color == "yellow" for d in dets)
    assert rejected.get("border", 0) >= 1
    assert any(d.color == "blue" for d in dets)           # the whole marker on the other side is still found


def _lens_flare_tracking_frames(seed: int):
    """Lens-flare frames at 80-160 m with the hint a tracking filter gives (1 m, 0.5 deg off): (frame, truths, hint)."""
    sc = load_scenario(ROOT / "scenarios" / "conditions" / "lens_flare.toml")
    rng = np.random.default_rng(seed)
    out = []
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(seed)) as r:
        for d in (80.0, 100.0, 130.0, 160.0):
            st = glide_path_state(sc, distance_m=d, rng=rng)
            fr = r.render(st)
            hint = predicted_hint(sc, st, position_error_m=rng.normal(0, 1.0, 3), attitude_error_deg=0.5, rng=rng)
            out.append((fr, frame_truths(sc, fr), hint))
    return out


def test_surround_rescue_finds_markers_under_coloured_ghosts(detector):
    """Red ghosts move the blue markers' hue out of range and merge with the red markers' blobs; with predicted
    positions, their colour relative to the surround (vision.detector.SurroundParams) finds them, centred on the
    truth, where the colour masks alone do not."""
    from dataclasses import replace
    sp = detector.params.surround
    off = MarkerDetector(params=replace(detector.params, surround=replace(sp, enabled=False)))
    found_on = found_off = total = fp = 0
    errs = []
    for fr, truths, hint in _lens_flare_tracking_frames(4):
        dets = detector.detect(fr.image_rgb, hint=hint)
        s_on, s_off = score_image(dets, truths), score_image(off.detect(fr.image_rgb, hint=hint), truths)
        total += sum(t.scored for t in truths)
        found_on += sum(f for t, f in zip(truths, s_on.found) if t.scored)
        found_off += sum(f for t, f in zip(truths, s_off.found) if t.scored)
        fp += s_on.n_false_positives
        for d in dets:
            if d.source == "surround":                 # a rescued marker
                t = next(t for t in truths if t.color == d.color)
                errs.append(math.hypot(d.u_px - t.u_px, d.v_px - t.v_px))
    # measured: 16 of 16 with it, 8 of 16 without; the 8 rescued centres 0.03-0.62 px off the truth
    assert total == 16 and found_on == total and found_off <= total - 6, (found_on, found_off, total)
    assert fp == 0
    assert len(errs) >= 6 and max(errs) < 1.0, errs


def test_surround_rescue_finds_nothing_where_no_marker_is(detector):
    """The predictions moved three windows to the right, onto bare ground under the same ghosts: no blob relative
    to the surround passes there (every detection returned is a marker some merged window still holds)."""
    from dataclasses import replace
    rescued = 0
    for seed in (0, 4):
        for fr, truths, hint in _lens_flare_tracking_frames(seed):
            moved = replace(hint, predicted=tuple(
                replace(p, u_px=p.u_px + 3 * (hint.search_radius_factor * p.radius_px + hint.search_margin_px))
                for p in hint.predicted))
            dets, rejected = detector.detect_with_rejections(fr.image_rgb, hint=moved)
            rescued += sum(d.source == "surround" for d in dets)
            assert score_image(dets, truths).n_false_positives == 0
            assert rejected.get("surround", 0) >= 1           # the rescue ran and found nothing
    assert rescued == 0


def _tracked_centre_errors(name, detector, *, frames=12):
    """Per tracked detection on glide-path frames 40-160 m of scenarios/vision/NAME.toml (predicted-position hint
    0.5 m and 0.2 deg off): (visible fraction, centre error along the blob's major and minor axes px, the
    detector's hidden-part sigmas along them px)."""
    from vision.evaluate import _inside
    sc = load_scenario(ROOT / "scenarios" / "vision" / f"{name}.toml")
    rng = np.random.default_rng(5)
    rows = []
    with CameraRenderer.from_scenario(sc, rng=np.random.default_rng(1)) as r:
        for _ in range(frames):
            st = glide_path_state(sc, distance_m=float(rng.uniform(40, 160)), rng=rng)
            fr = r.render(st)
            truths = frame_truths(sc, fr)
            hint = predicted_hint(sc, st, position_error_m=rng.normal(0, 0.5, 3), attitude_error_deg=0.2, rng=rng)
            for d in detector.detect(fr.image_rgb, hint=hint):
                t = next((t for t in truths if t.color == d.color and _inside(d, t, 2)), None)
                if t is None:
                    continue
                c, s = math.cos(d.major_axis_angle_rad), math.sin(d.major_axis_angle_rad)
                eu, ev = d.u_px - t.u_px, d.v_px - t.v_px
                rows.append((t.visible_fraction, eu * c + ev * s, -eu * s + ev * c, d.shape_sigma_major_px,
                             d.shape_sigma_minor_px))
    return np.array(rows)


def _centre_z2(rows, *, floor_px: float = 0.5):
    """Per detection row of :func:`_tracked_centre_errors`: the 2-D (error / sigma)^2 with the pose's noise floor
    alone, and with the detector's hidden-part sigmas added along the blob's axes."""
    f2 = floor_px ** 2
    return ((rows[:, 1] ** 2 + rows[:, 2] ** 2) / f2,
            rows[:, 1] ** 2 / (f2 + rows[:, 3] ** 2) + rows[:, 2] ** 2 / (f2 + rows[:, 4] ** 2))


def test_hidden_part_sigmas_cover_the_centre_errors_of_occluded_markers(detector):
    """40 %-occluded markers' centres lie up to a pixel off; the detector's hidden-part sigmas (from the blob's
    area against the expected disc) bring their normalised errors near 1 with the pose's 0.5 px floor, and stay
    0 for unoccluded markers."""
    clear = _tracked_centre_errors("nominal", detector)
    assert len(clear) >= 30 and np.all(clear[:, 3] == 0.0) and np.all(clear[:, 4] == 0.0)
    occ = _tracked_centre_errors("occluded_normal", detector)
    occ = occ[occ[:, 0] < 0.99]
    assert len(occ) >= 30
    z2_floor, z2 = _centre_z2(occ)
    # measured (46 occluded, 48 clear detections): mean of the 2-D z^2 2.51 with the floor alone, 1.58 with the
    # sigmas (2 for a consistent centre); median major-axis sigma 0.78 px
    assert z2_floor.mean() > 2.2 and z2.mean() < 0.75 * z2_floor.mean() and z2.mean() < 2.2, (z2_floor.mean(),
                                                                                              z2.mean())
    assert np.median(occ[:, 3]) > 0.3


def test_hidden_part_sigmas_in_noisy_frames_use_the_area_before_the_pre_blur(detector):
    """Under the noise condition the pre-blur grows to 9 px and fills the hidden part of an occluded blob back in;
    the area before the blur still shows it.  Measured (41 occluded detections): median major-axis sigma 1.73 px
    (0.20 with the blurred area), mean 2-D z^2 4.79 with the 0.5 px floor alone, 3.32 with the sigmas."""
    occ = _tracked_centre_errors("occluded_noise", detector)
    occ = occ[occ[:, 0] < 0.99]
    assert len(occ) >= 30
    z2_floor, z2 = _centre_z2(occ)
    assert np.median(occ[:, 3]) > 1.0 and z2.mean() < 0.8 * z2_floor.mean(), (np.median(occ[:, 3]), z2.mean(),
                                                                              z2_floor.mean())
