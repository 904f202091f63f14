"""The colour-marker detector scored against the independent generator (tests/photo_synth.py)."""
import math
import numpy as np
import pytest

from tests.photo_synth import CONDITIONS, synth_photo
from vision import DetectionHint, PredictedMarker, detect_markers
from vision.detector import COLORS
from vision.evaluate import run_set, score_image


@pytest.fixture(scope="module")
def paper_photos():
    rng = np.random.default_rng(101)
    return [synth_photo(rng, condition=c, occluded=o) for c in CONDITIONS for o in (False, True) for _ in range(2)]


@pytest.fixture(scope="module")
def scores(paper_photos):
    return {pipe: run_set(paper_photos, lambda im, p=pipe: detect_markers(im, pipeline=p), COLORS)
            for pipe in ("blob", "paper")}


def test_blob_recall_per_colour_at_paper_geometry(scores):
    # measured on this set after the renderer recalibration: green 69 %, the others higher (occlusion <= 60 %);
    # the paper pipeline: 45-56 % (bench/bench_detector.py, 300 images)
    res = scores["blob"]
    for c in COLORS:
        assert res.accuracy_pct(c, max_occlusion_60=True) >= 65.0, (c, res.accuracy_pct(c, max_occlusion_60=True))


def test_blob_false_positives_bounded(scores):
    # measured on these 40 images: 2 (6 before the ring contrast scaled with the surround's darkness)
    res = scores["blob"]
    assert res.n_false_positives / res.n_images <= 0.1, res.n_false_positives


def test_detections_say_which_search_found_them(paper_photos):
    """MarkerDetection.source names the search that found each detection: on the paper-geometry photographs the
    colour blobs find most, the paper pipeline's are all "paper", and a source outside DETECTION_SOURCES is
    refused with a message naming them (the split, merged and rescue sources: the tests of those searches)."""
    from sim.messages import DETECTION_SOURCES, RESCUE_SOURCES, MarkerDetection
    blob = [d for p in paper_photos for d in detect_markers(p.image_rgb)]
    paper = [d for p in paper_photos[:8] for d in detect_markers(p.image_rgb, pipeline="paper")]
    assert {d.source for d in blob} <= set(DETECTION_SOURCES) - {"paper"}
    assert sum(d.source == "blob" for d in blob) >= 0.9 * len(blob)
    rescued = [d for d in blob if d.source in RESCUE_SOURCES]
    assert all(d.score == 0.3 for d in rescued)
    assert paper and all(d.source == "paper" for d in paper)
    with pytest.raises(ValueError, match="frame_surround"):
        MarkerDetection(color="red", u_px=1.0, v_px=1.0, radius_px=1.0, score=1.0, source="rescue")


def test_noise_specks_in_dark_shadows_are_not_markers():
    """Uniform noise over a floor with dark shadows, no marker: the brightness-normalised chroma of the shadows'
    noise specks is amplified by the dark divisor, and the ring-contrast test scales its noise floor with it."""
    rng = np.random.default_rng(606)
    n = [len(detect_markers(synth_photo(rng, condition="noise", scene="paper", with_markers=False).image_rgb))
         for _ in range(8)]
    # measured: [0] * 8 (before the scaling: 14, 12 of them in one frame)
    assert sum(n) <= 1, n



def test_noise_specks_on_coloured_terrain_are_not_markers():
    """Dim approach frames without markers (the generator's terrain is often olive or dry grass): the chroma
    feature's noise there exceeds the frame's, and the ring-contrast test also needs 4 x the noise measured around
    each blob (``BlobParams.local_noise_margin_px``)."""
    import dataclasses

    from vision.detector import ColorThresholds, DetectorParams, MarkerDetector
    # the yellow floor at 68 (the committed file's until the ninth session's calibration chose 56): there the
    # olive grass's noise leaves specks in the yellow range that the lower floor merges into blobs the shape
    # tests reject (12 false detections without the surround's noise at 56, 47 at 68, 7 with it at either)
    th = ColorThresholds.load()
    th = dataclasses.replace(th, blob={**th.blob, "yellow": dataclasses.replace(th.blob["yellow"], sat_min=68)})

    def detector(**blob):            # the size floor and the small-blob multiple off in both: they remove specks
        bp = DetectorParams().blob   # of their own
        return MarkerDetector(thresholds=th, params=dataclasses.replace(DetectorParams(), blob=dataclasses.replace(
            bp, min_semi_major_px=0.0, small_contrast_noise_k=bp.contrast_noise_k, **blob)))
    with_local, without = detector(), detector(local_noise_margin_px=0)
    n, n_without = 0, 0
    for seed in range(700, 720):
        img = synth_photo(np.random.default_rng(seed), condition="dim", scene="approach", range_m=200.0,
                          with_markers=False).image_rgb
        n += len(with_local.detect(img))
        n_without += len(without.detect(img))
    # measured: 10 (76 without the surround's noise); 7 and 48 with the yellow hue range 29-44, before the
    # calibration widened it to 52 (toward the olive grass) from detections
    assert n <= 12 and n_without >= 30, (n, n_without)


def test_local_chroma_noise_recovers_gaussian_noise_outside_the_blob():
    """sigma from a quantile of |differences| outside the excluded blob: Gaussian noise of 6 levels is recovered
    within 5 % from the lower quartile and from the median, with the blob's own pixels left out."""
    from vision.detector import local_chroma_noise_dn, quantile_dn
    rng = np.random.default_rng(9)
    x = np.clip(np.round(rng.normal(100.0, 6.0, (60, 80))), 0, 255).astype(np.uint8)
    excl = np.zeros_like(x)
    blob = x.copy()
    blob[20:40, 30:50] = rng.choice([0, 255], size=(20, 20))      # a blob of wild values, excluded with its edge
    for q in (0.25, 0.5):
        assert local_chroma_noise_dn(x, exclude=excl, lag_px=1, quantile=q) == pytest.approx(6.0, rel=0.05)
    excl[18:42, 28:52] = 255
    for q in (0.25, 0.5):
        assert local_chroma_noise_dn(blob, exclude=excl, lag_px=1, quantile=q) == pytest.approx(6.0, rel=0.05)
    assert np.isnan(local_chroma_noise_dn(x, exclude=np.full_like(x, 255), lag_px=1, quantile=0.25))
    assert quantile_dn(np.array([[3, 3, 3, 3]], np.uint8), 0.5) == pytest.approx(3.0)
    assert quantile_dn(np.array([[0, 1, 2, 3]], np.uint8), 0.25) == pytest.approx(0.5)   # uniform on [-0.5, 3.5)

def test_blob_beats_paper_pipeline(scores):
    blob = np.mean([scores["blob"].accuracy_pct(c) for c in COLORS])
    paper = np.mean([scores["paper"].accuracy_pct(c) for c in COLORS])
    assert blob >= paper + 15.0, (blob, paper)
    assert scores["blob"].n_false_positives < scores["paper"].n_false_positives


def test_half_occluded_markers_found():
    rng = np.random.default_rng(202)
    found = total = 0
    for _ in range(6):
        p = synth_photo(rng, condition="normal", occluded=True, occlusion_fraction=0.5)
        s = score_image(detect_markers(p.image_rgb), p.markers)
        for t, f in zip(p.markers, s.found):
            if t.scored and 1 - t.visible_fraction >= 0.4:
                found += f
                total += 1
    assert total >= 6 and found / total >= 0.8, (found, total)


def test_approach_ellipses_found_where_hough_fails():
    rng = np.random.default_rng(303)
    blob = paper = total = 0
    for r in (40.0, 70.0, 100.0, 130.0):
        p = synth_photo(rng, condition="normal", scene="approach", range_m=r)
        sb = score_image(detect_markers(p.image_rgb), p.markers)
        sp = score_image(detect_markers(p.image_rgb, pipeline="paper"), p.markers)
        for t, fb, fp in zip(p.markers, sb.found, sp.found):
            if t.scored:
                total += 1
                blob += fb
                paper += fp
                assert t.semi_minor_px < 0.5 * t.semi_major_px  # really flattened ellipses
    # measured: 9 of 16 (blob) against 0 (paper pipeline)
    assert blob >= 0.5 * total and blob > paper + 3, (blob, paper, total)


@pytest.mark.parametrize("condition", ["normal", "glare", "lens_flare", "high_exposure", "light_gradient"])
def test_distractors_are_not_markers(condition):
    """Gray stains, white lines, shadows, glare and red flare ghosts without any marker: nothing detected."""
    rng = np.random.default_rng(404)
    n = 0
    for scene in ("paper", "approach", "paper"):
        p = synth_photo(rng, condition=condition, scene=scene, with_markers=False)
        n += len(detect_markers(p.image_rgb))
    assert n <= 1, n


def test_hint_restricts_search_to_predicted_windows():
    rng = np.random.default_rng(505)
    p = synth_photo(rng, condition="normal")
    keep = [t for t in p.markers if t.color in ("blue", "red")]
    hint = DetectionHint(predicted=tuple(PredictedMarker(color=t.color, u_px=t.u_px, v_px=t.v_px,
                                                         radius_px=t.semi_major_px) for t in keep))
    dets = detect_markers(p.image_rgb, hint=hint)
    s = score_image(dets, keep)
    assert all(s.found)
    for d in dets:  # nothing outside the searched windows
        assert any(abs(d.u_px - q.u_px) <= hint.search_radius_factor * q.radius_px + hint.search_margin_px + 1
                   and abs(d.v_px - q.v_px) <= hint.search_radius_factor * q.radius_px + hint.search_margin_px + 1
                   for q in hint.predicted)
    full = detect_markers(p.image_rgb)
    assert len(dets) <= len(full)


def test_any_size_and_bad_input():
    assert detect_markers(np.full((37, 53, 3), 128, np.uint8)) == []
    with pytest.raises(ValueError, match="RGB uint8"):
        detect_markers(np.zeros((10, 10), np.float32))


def test_deblurred_ellipse_removes_the_feature_blur_from_the_blob_moments():
    # Second moments add under convolution: a flat far-marker blob widened by the 5 x 5 box of a noisy
    # frame must come back to its own shape before the expected-shape test (angle and ratio).
    from vision.detector import _deblurred_ellipse

    a0, b0, ang0, (w, h) = 10.0, 1.2, 0.3, (5, 5)
    c, s = math.cos(ang0), math.sin(ang0)
    C = np.array([[c, -s], [s, c]]) @ np.diag([a0 ** 2 / 4, b0 ** 2 / 4]) @ np.array([[c, s], [-s, c]])
    C += np.diag([(w * w - 1) / 12.0, (h * h - 1) / 12.0])
    ev, V = np.linalg.eigh(C)
    a, b, ang = 2 * math.sqrt(ev[1]), 2 * math.sqrt(ev[0]), math.atan2(V[1, 1], V[0, 1])
    assert b / a > 2.0 * b0 / a0                      # the blur made it much rounder
    da, db, dang = _deblurred_ellipse(a=a, b=b, angle_rad=ang, blur_px=(w, h))
    assert (da, db) == pytest.approx((a0, b0), abs=1e-9)
    assert math.remainder(dang - ang0, math.pi) == pytest.approx(0.0, abs=1e-9)
    assert _deblurred_ellipse(a=3.0, b=1.0, angle_rad=0.2, blur_px=(1, 1)) == (3.0, 1.0, 0.2)
    # more blur than blob: the semi-axes stop at half a pixel, never imaginary
    assert min(_deblurred_ellipse(a=1.0, b=1.0, angle_rad=0.0, blur_px=(9, 9))[:2]) == pytest.approx(0.5)


def test_noisy_pre_blur_widens_before_it_grows_taller():
    # A far marker is 1-2 px tall: the box of a noisy frame stays one pixel tall while its width (up to 9 px)
    # brings the residual noise down to 4.5 levels, and only then grows taller (odd sizes: no half-pixel shift).
    from vision.detector import FeatureParams, feature_blur_px

    rng = np.random.default_rng(3)
    base = np.full((120, 160, 3), 120.0)
    fp = FeatureParams()

    def noisy(amp):
        return np.clip(base + rng.uniform(-amp, amp, base.shape), 0, 255).astype(np.uint8)

    assert feature_blur_px(noisy(0.0), fp) == (fp.pre_blur_w_px, fp.pre_blur_h_px)
    assert feature_blur_px(noisy(20.0), fp) == (9, 1)        # the renderer's noise condition (sigma 11.5)
    w, h = feature_blur_px(noisy(45.0), fp)                  # the generator's strongest (sigma 26)
    assert h > 1 and h % 2 == 1 and w % 2 == 1 and w <= fp.noisy_blur_max_w_px


@pytest.mark.parametrize("shape", [(1, 4), (3, 7), (40, 61), (120, 160)])
@pytest.mark.parametrize("lag_px", [1, 2, 3])
def test_vision_median_abs_difference_is_numpys_median(shape, lag_px):
    from vision.detector import median_abs_difference_dn
    rng = np.random.default_rng(shape[0] * 10 + lag_px)
    for values in (rng.integers(0, 256, size=shape, dtype=np.uint8),
                   np.clip(rng.normal(128, 6, size=shape), 0, 255).astype(np.uint8)):   # few distinct levels
        diff = np.abs(values[:, lag_px:].astype(int) - values[:, :-lag_px].astype(int))
        assert median_abs_difference_dn(values, lag_px=lag_px) == float(np.median(diff))


def _veil_test_frames():
    """A textured gray ground (linear albedo 0.04-0.25) with a red and a blue marker, sRGB-encoded, once clear and
    once under an additive white glare lobe (0.6 in linear light, sigma 60 px, centred between the markers) plus
    the renderer's 0.06 veil everywhere (sim/camera/conditions.py `glare_overlay`)."""
    import cv2
    from tests.photo_synth import linear_to_srgb

    rng = np.random.default_rng(7)
    H, W = 240, 320
    tex = cv2.resize(rng.uniform(0.04, 0.25, (H // 8, W // 8)).astype(np.float32), (W, H))
    lin = np.repeat(tex[..., None], 3, axis=2)
    yy, xx = np.mgrid[0:H, 0:W]
    markers = {"red": ((110, 120), (0.6, 0.05, 0.04)), "blue": ((210, 120), (0.03, 0.08, 0.5))}
    cores = {}
    for color, ((x, y), rgb) in markers.items():
        lin[(xx - x) ** 2 + (2 * (yy - y)) ** 2 < 14 ** 2] = rgb          # a ground disc seen at a low angle
        cores[color] = (xx - x) ** 2 + (2 * (yy - y)) ** 2 < 8 ** 2      # its inside, away from the edge blur
    lobe = 0.6 * np.exp(-((xx - 160) ** 2 + (yy - 120) ** 2) / (2 * 60.0 ** 2)) + 0.06

    def encode(x):
        return (linear_to_srgb(np.clip(x, 0.0, 1.0)) * 255.0 + 0.5).astype(np.uint8)

    return encode(lin), encode(lin + lobe[..., None].astype(np.float32)), cores


def test_veil_gate_leaves_unveiled_features_bit_identical_and_restores_veiled_chroma():
    # Without a lifted black level the gated feature is exactly the brightness-normalised one; under the lobe the
    # brightness-normalised chroma of both markers falls below their thresholds (measured 39 / 38 against 44 / 56)
    # and the headroom normalisation brings it back above (63 / 61).
    from dataclasses import replace
    from vision.detector import ColorThresholds, FeatureParams, black_level_blocks, color_features

    fp = FeatureParams()
    never = replace(fp, veil_lift_lo_dn=1e3, veil_lift_hi_dn=2e3)     # the gate can never open
    clear, veiled, cores = _veil_test_frames()
    lift = black_level_blocks(clear, fp)[1].astype(float)
    assert lift.max() - np.median(lift) < fp.veil_lift_lo_dn           # the clear frame is below the gate
    assert np.array_equal(color_features(clear, fp), color_features(clear, never))
    # the frames' veil was set against the floors committed until the ninth session (red 44, blue 56); the
    # calibrated floors since (36 / 40) lie below both sides' medians, so they are not what the test is about
    sat_min = {"red": 44, "blue": 56}
    assert all(r.sat_min <= sat_min[c] for c, r in ColorThresholds.load().blob.items() if c in sat_min)
    before, after = color_features(veiled, never)[..., 1], color_features(veiled, fp)[..., 1]
    for color, core in cores.items():
        assert np.median(before[core]) < sat_min[color] <= np.median(after[core]), color


def test_veil_gate_stays_closed_above_the_horizon():
    # The glare lobe is the sun's reflection on the ground: with camera and attitude known, blocks whose ray
    # misses the ground (a bright sky, which also stands above the frame's black level) keep the plain feature.
    from dataclasses import replace
    from sim.scenario import load_scenario
    from vision.camera_model import PinholeCamera
    from vision.detector import FeatureParams, color_features, ground_blocks

    fp = FeatureParams()
    cam = PinholeCamera.from_params(load_scenario(None).camera)
    level = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])    # optical axis along runway x
    H, W = cam.height_px, cam.width_px
    g = ground_blocks(camera=cam, R_cam_to_runway=level, x0=0, y0=0, w=W, h=H, params=fp)
    rows_ground = (np.arange(g.shape[0]) + 0.5) * fp.bg_downsample > cam.K[1, 2]
    assert np.array_equal(g, np.repeat(rows_ground[:, None], g.shape[1], axis=1).astype(np.float32))
    _, veiled, _ = _veil_test_frames()
    sky = np.zeros((veiled.shape[0] // fp.bg_downsample, veiled.shape[1] // fp.bg_downsample), np.float32)
    never = replace(fp, veil_lift_lo_dn=1e3, veil_lift_hi_dn=2e3)
    assert np.array_equal(color_features(veiled, fp, ground=sky), color_features(veiled, never))


@pytest.mark.parametrize("shape", [(1, 1), (5, 7), (48, 64)])
def test_vision_min_channel_is_the_per_pixel_minimum(shape):
    from vision.detector import min_channel
    img = np.random.default_rng(shape[1]).integers(0, 256, size=(*shape, 3), dtype=np.uint8)
    assert np.array_equal(min_channel(img), img.min(axis=2))
    assert np.array_equal(min_channel(img[:, ::-1]), img[:, ::-1].min(axis=2))      # a non-contiguous view


def test_moment_ellipse_of_plain_moments_equals_that_of_binary_moments():
    """The detector takes the fast (non-binary) cv2.moments of its 0/1 blobs and forms the central moments from the
    raw ones: the ellipse must be the binaryImage=True one bit for bit, on blobs from 1 px to a sky-sized one."""
    import cv2
    from vision.detector import _moment_ellipse
    rng = np.random.default_rng(11)
    shapes = [(1, 1), (2, 3), (7, 5), (40, 33), (100, 100), (131, 640)]
    for k, shape in enumerate(shapes * 20):
        blob = (rng.random(shape) < rng.uniform(0.05, 0.95)).astype(np.uint8)
        if k % 3 == 0:                                  # a solid disc, as most markers' blobs are
            blob[:] = 0
            cv2.circle(blob, (shape[1] // 2, shape[0] // 2), max(min(shape) // 2 - 1, 0), 1, thickness=-1)
        fast, binary = _moment_ellipse(cv2.moments(blob)), _moment_ellipse(cv2.moments(blob, binaryImage=True))
        assert fast == binary, (shape, fast, binary)

def test_channel_masks_equal_the_inrange_mask_for_every_colour_range():
    """The detector's split-channel masks (a hue look-up, chroma and V thresholds) against cv2.inRange on the
    three-channel features, for the calibrated ranges (red wraps through hue 0) and random features."""
    from vision.detector import ColorThresholds, _channel_mask, _hue_mask
    rng = np.random.default_rng(3)
    hsv = rng.integers(0, 256, (97, 131, 3), dtype=np.uint8)
    h, c, v = (np.ascontiguousarray(hsv[:, :, k]) for k in range(3))
    for color, r in ColorThresholds.load().blob.items():
        assert np.array_equal(_channel_mask(h=h, c=c, v=v, rng_=r), _hue_mask(hsv, r)), color


@pytest.mark.parametrize("dtype", [np.uint8, np.float32])
def test_upsampled_crop_is_the_crop_of_the_whole_upsampling(dtype):
    """The veil blend's upsampling of a few blocks equals that of the whole image, a half block in from the
    blocks' edges inside the image (where the blend reads), and exactly so for a window of another size."""
    import cv2
    from vision.detector import _upsampled_crop
    rng = np.random.default_rng(7)
    for (W, H), k in (((640, 480), 8), ((200, 96), 8)):
        small = (rng.random((H // k, W // k)) * 255).astype(dtype)
        full = cv2.resize(small, (W, H), interpolation=cv2.INTER_LINEAR)
        for _ in range(20):
            r0, c0 = int(rng.integers(0, H // k - 2)), int(rng.integers(0, W // k - 2))
            rows = slice(r0, int(rng.integers(r0 + 2, H // k + 1)))
            cols = slice(c0, int(rng.integers(c0 + 2, W // k + 1)))
            ys, xs = slice(rows.start * k, rows.stop * k), slice(cols.start * k, cols.stop * k)
            got = _upsampled_crop(small, size=(W, H), rows=rows, cols=cols, ys=ys, xs=xs)
            inner = (slice(0 if rows.start == 0 else k // 2, None if rows.stop == H // k else -(k // 2)),
                     slice(0 if cols.start == 0 else k // 2, None if cols.stop == W // k else -(k // 2)))
            assert np.array_equal(got[inner], full[ys, xs][inner])
    odd = (rng.random((12, 12)) * 255).astype(dtype)           # a 100 x 97 window: the whole image is upsampled
    rows, cols, ys, xs = slice(2, 6), slice(3, 9), slice(16, 50), slice(25, 75)
    assert np.array_equal(_upsampled_crop(odd, size=(100, 97), rows=rows, cols=cols, ys=ys, xs=xs),
                          cv2.resize(odd, (100, 97), interpolation=cv2.INTER_LINEAR)[ys, xs])


def test_specks_under_the_size_floor_need_a_predicted_position():
    """A saturated blue disc 3 px across on gray (moment semi-major 2.3 px, found before the floor): below
    ``BlobParams.min_semi_major_px`` without a hint (a speck), found with a predicted position; a flat far-marker
    ellipse drawn 11 x 3 px is found without one."""
    import cv2

    def frame(axes):
        img = np.full((120, 160, 3), 110, np.uint8)
        cv2.ellipse(img, (80, 60), axes, 0, 0, 360, (20, 40, 200), thickness=-1, lineType=cv2.LINE_AA)
        return img

    speck, flat = frame((1, 1)), frame((5, 1))
    assert detect_markers(speck) == []
    hint = DetectionHint(predicted=(PredictedMarker(color="blue", u_px=80.5, v_px=60.5, radius_px=2.5),))
    found = detect_markers(speck, hint=hint)
    assert len(found) == 1 and found[0].color == "blue" and found[0].radius_px < 2.5
    far = detect_markers(flat)
    assert len(far) == 1 and far[0].color == "blue" and far[0].radius_px >= 2.5


def test_small_blobs_without_a_hint_need_more_noise_sigmas():
    """``BlobParams.small_contrast_noise_k`` holds blobs under ``small_semi_major_px`` to their own multiple of the
    noise, and only without a hint: a blue ellipse of 3.4 px moment semi-major in a noisy frame is found at the
    default multiple and lost at 1000 sigmas, where it is still found with a predicted position, and the same paint
    at 6.8 px without one."""
    import dataclasses

    import cv2

    from vision.detector import DetectorParams, MarkerDetector

    def frame(axes):
        rng = np.random.default_rng(5)
        img = np.full((120, 160, 3), 110.0)
        disc = np.zeros((120, 160), np.uint8)
        cv2.ellipse(disc, (80, 60), axes, 20, 0, 360, 255, thickness=-1)
        img[disc > 0] += (-40.0, -12.0, 40.0)
        return np.clip(np.round(img + rng.normal(0.0, 4.0, img.shape)), 0, 255).astype(np.uint8)

    def blue(found):
        return [d for d in found if d.color == "blue" and abs(d.u_px - 80.5) < 3.0 and abs(d.v_px - 60.5) < 3.0]

    P = DetectorParams()
    strict = MarkerDetector(params=dataclasses.replace(P, blob=dataclasses.replace(P.blob, small_contrast_noise_k=1e3)))
    small, large = frame((2, 1)), frame((5, 3))
    found = blue(MarkerDetector().detect(small))
    assert len(found) == 1 and found[0].radius_px < P.blob.small_semi_major_px, found
    assert blue(strict.detect(small)) == []
    hint = DetectionHint(predicted=(PredictedMarker(color="blue", u_px=80.5, v_px=60.5, radius_px=3.5),))
    assert len(blue(strict.detect(small, hint=hint))) == 1
    found = blue(strict.detect(large))
    assert len(found) == 1 and found[0].radius_px >= P.blob.small_semi_major_px, found


def _antialiased_ellipse_image(*, u_px: float, v_px: float, a_px: float, b_px: float, rgb, size=(48, 96),
                               supersample: int = 16) -> np.ndarray:
    """A flat coloured ellipse on mid-gray, each pixel the mean over supersample^2 points (exact coverage)."""
    import cv2
    h, w = size
    s = supersample
    yy, xx = np.mgrid[0:h * s, 0:w * s]
    inside = (((xx + 0.5) / s - u_px) / a_px) ** 2 + (((yy + 0.5) / s - v_px) / b_px) ** 2 <= 1.0
    cover = cv2.resize(inside.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)[..., None]
    img = (1.0 - cover) * np.array([120.0, 120.0, 120.0]) + cover * np.asarray(rgb, dtype=float)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def test_coverage_weighted_centre_against_the_exact_centre():
    """Far markers on approach are ellipses 2-6 px tall: the binary blob's centroid moves in steps as rim pixels
    cross the threshold, the coverage-weighted centre (``BlobParams.coverage_weighted_centre``) follows the disc.
    Flat antialiased ellipses at 40 sub-pixel positions each, exact centres known."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    binary = MarkerDetector(params=dataclasses.replace(
        DetectorParams(), blob=dataclasses.replace(DetectorParams().blob, coverage_weighted_centre=False)))
    weighted = MarkerDetector()
    for a_px, b_px in ((4.0, 1.2), (6.0, 1.5), (8.0, 2.0), (10.0, 3.0)):
        rng = np.random.default_rng(42)
        err = {"binary": [], "weighted": []}
        for _ in range(40):
            u, v = 48.0 + rng.uniform(-0.5, 0.5), 24.0 + rng.uniform(-0.5, 0.5)
            img = _antialiased_ellipse_image(u_px=u, v_px=v, a_px=a_px, b_px=b_px, rgb=(40, 70, 200))
            for name, det in (("binary", binary), ("weighted", weighted)):
                d = [x for x in det.detect(img) if x.color == "blue"]
                assert len(d) == 1, (name, u, v, d)
                err[name].append((d[0].u_px - u, d[0].v_px - v))
        rms = {k: np.sqrt(np.mean(np.square(e), axis=0)) for k, e in err.items()}
        # measured, rms (u, v) px binary -> weighted: 4 x 1.2 (0.13, 0.12) -> (0.036, 0.017), 6 x 1.5 (0.099,
        # 0.035) -> (0.026, 0.044), 8 x 2 (0.078, 0.037) -> (0.018, 0.031), 10 x 3 (0.076, 0.030) -> (0.015, 0.018)
        assert rms["weighted"].max() < 0.06, (a_px, b_px, rms)
        assert np.linalg.norm(rms["weighted"]) < 0.6 * np.linalg.norm(rms["binary"]), (a_px, b_px, rms)


def _coverage(inside) -> np.ndarray:
    """(480, 640) float32: the share of each pixel (centres at +0.5) where ``inside(x, y)`` holds, 4x4
    supersampled."""
    yy, xx = np.mgrid[0:480, 0:640].astype(np.float32) + 0.5
    sub = (np.arange(4) + 0.5) / 4 - 0.5
    return sum(inside(xx + dx, yy + dy).astype(np.float32) for dx in sub for dy in sub) / 16.0


def _disc_coverage(centre: tuple[float, float], radius_px: float) -> np.ndarray:
    """:func:`_coverage` of the disc of ``radius_px`` around ``centre`` (pixels)."""
    return _coverage(lambda x, y: np.hypot(x - centre[0], y - centre[1]) <= radius_px)


def _parallelogram_coverage(centre: tuple[float, float], radius_px: float) -> np.ndarray:
    """:func:`_coverage` of a parallelogram of the disc of ``radius_px``'s area around ``centre``: a square sheared
    by 0.7 along x (an occluder box seen obliquely; it does not fill its rotated rectangle, so the box test passes
    it)."""
    half = math.sqrt(math.pi) * radius_px / 2.0
    return _coverage(lambda x, y: (np.abs((x - centre[0]) - 0.7 * (y - centre[1])) < half)
                     & (np.abs(y - centre[1]) < half))


def _painted(img: np.ndarray, *, floor: np.ndarray, paint, cov: np.ndarray) -> np.ndarray:
    """``img`` (float, the ``floor`` colour plus its noise) with ``paint`` over the coverage ``cov`` (H x W x 1):
    the paint keeps the floor's noise."""
    return img * (1.0 - cov) + (np.array(paint, np.float32) + (img - floor)) * cov


def _marker_on_ghost(*, marker: bool, seed: int, ghost_rgb=(45.0, 8.0, 5.0), ghost_centre=(300.0, 240.0),
                     ghost_radius_px=70.0, marker_centre=(345.0, 262.0), marker_radius_px=14.0) -> np.ndarray:
    """A gray floor with a soft additive red lens ghost (the renderer's disc profile) and, if ``marker``, a red
    paint disc (4x4 supersampled coverage) lying on the ghost's flank."""
    rng = np.random.default_rng(seed)
    h, w = 480, 640
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32) + 0.5
    img = np.full((h, w, 3), 120.0, np.float32) + rng.normal(0.0, 2.0, (h, w, 1)).astype(np.float32)
    if marker:
        cov = _disc_coverage(marker_centre, marker_radius_px)
        img = img * (1.0 - cov[..., None]) + np.array([190.0, 45.0, 40.0], np.float32) * cov[..., None]
    r = np.hypot(xx - ghost_centre[0], yy - ghost_centre[1]) / ghost_radius_px
    profile = np.clip((1.0 - r) / 0.25, 0.0, 1.0) * (0.6 + 0.4 * np.clip(r, 0.0, 1.0))
    img += profile[..., None] * np.array(ghost_rgb, np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def _clipped_disc(*, rgb, seed: int) -> np.ndarray:
    """A bright gray floor (205 DN, noise 2 DN) with a disc of 20 px at (320, 240) (4x4 supersampled coverage)
    whose colour ``rgb`` has clipped toward cyan, as an over-exposed blue or green marker does."""
    rng = np.random.default_rng(seed)
    img = 205.0 + rng.normal(0.0, 2.0, (480, 640, 3)).astype(np.float32)
    cov = _disc_coverage((320.0, 240.0), 20.0)[..., None]
    paint = np.asarray(rgb, np.float32) + rng.normal(0.0, 2.0, (480, 640, 3)).astype(np.float32)
    return np.clip(np.rint(img * (1.0 - cov) + paint * cov), 0, 255).astype(np.uint8)


def test_overexposed_blue_clipped_toward_cyan_is_blue_not_green():
    """Over-exposed, blue and green paint both clip toward cyan (hue 180 deg, between the calibrated ranges,
    where the hysteresis growth ranges meet), but each keeps its channel order (blue: B at least G; green: G at
    least B); BlobParams.channel_order_pair relabels a blob whose median (G - B) says the other colour."""
    import dataclasses

    from vision.detector import BlobParams, DetectorParams, MarkerDetector
    with_order = MarkerDetector()
    without = MarkerDetector(params=dataclasses.replace(DetectorParams(), blob=dataclasses.replace(
        BlobParams(), channel_order_pair=())))
    for seed in range(3):
        for rgb, colour in (((160, 250, 253), "blue"), ((160, 248, 255), "blue"), ((160, 253, 250), "green"),
                            ((160, 255, 248), "green")):
            img = _clipped_disc(rgb=rgb, seed=seed)
            dets, rejected = with_order.detect_with_rejections(img)
            # measured: one detection at (320.0, 240.0), semi-major 20.3-20.8 px
            assert [d.color for d in dets] == [colour], (rgb, dets)
            assert math.hypot(dets[0].u_px - 320.0, dets[0].v_px - 240.0) < 0.3
            assert rejected.get("relabelled", 0) == (colour == "blue")
            assert [d.color for d in without.detect(img)] == ["green"]      # hue 128-131: the green growth range


def test_cyan_blob_whose_blue_leads_in_1_25_to_2_times_the_pixels_that_green_does_is_blue():
    """BlobParams.channel_order_ratio 1.25 (twice until the twenty-seventh session): a cyan-clipped disc whose B
    leads G by one level (noise 2 DN) has B ahead in 1.8-1.9 times as many of its pixels as G (measured: 728-740
    against 378-404 of 1298-1303): blue at 1.25, green at 2.  The same disc with G ahead, or with neither ahead
    (both 252), stays green."""
    import dataclasses

    from vision.detector import BlobParams, DetectorParams, MarkerDetector
    assert BlobParams().channel_order_ratio == 1.25
    ratio_2 = MarkerDetector(params=dataclasses.replace(DetectorParams(), blob=dataclasses.replace(
        BlobParams(), channel_order_ratio=2.0)))
    for seed in range(3):
        for rgb, colour, colour_at_2 in (((160, 251, 252), "blue", "green"), ((160, 252, 251), "green", "green"),
                                         ((160, 252, 252), "green", "green")):
            img = _clipped_disc(rgb=rgb, seed=seed)
            dets = MarkerDetector().detect(img)
            assert [d.color for d in dets] == [colour], (rgb, seed, dets)
            assert math.hypot(dets[0].u_px - 320.0, dets[0].v_px - 240.0) < 0.3
            assert [d.color for d in ratio_2.detect(img)] == [colour_at_2], (rgb, seed)


def test_marker_merged_with_a_soft_ghost_of_its_hue_is_split_out():
    """A red marker on a red ghost's flank: the calibrated mask holds both as one blob, which fails the shape
    and contrast tests; split at the Otsu level of its own chroma (SplitParams), the marker is found where it
    is, and the ghost alone is no marker with or without the split."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    with_split = MarkerDetector()
    p = DetectorParams()     # without the split, and without the whole-frame search that finds the marker too
    without = MarkerDetector(params=dataclasses.replace(p, split=dataclasses.replace(p.split, enabled=False),
                                                        frame_surround=dataclasses.replace(
                                                            p.frame_surround, whole_frame_if_none_found=False)))
    for seed in range(3):
        for centre in ((345.0, 262.0), (355.0, 280.0)):
            img = _marker_on_ghost(marker=True, seed=seed, marker_centre=centre)
            dets = with_split.detect(img)
            # measured: one red detection, centre within 0.1 px, semi-major 14.0 px
            assert [d.color for d in dets] == ["red"], dets
            assert math.hypot(dets[0].u_px - centre[0], dets[0].v_px - centre[1]) < 0.5
            assert dets[0].radius_px == pytest.approx(14.0, abs=1.0)
            assert dets[0].source == "split"                  # the blob's core, not the blob
            assert without.detect(img) == []                 # the merged blob fails: the marker is missed
            ghost = _marker_on_ghost(marker=False, seed=seed, marker_centre=centre)
            assert with_split.detect(ghost) == [] and without.detect(ghost) == []


def _paint_disc(*, seed: int, paint_rgb, centre=(352.0, 250.0), radius_px=14.0, patch_rgb=None,
                patch_box=(300, 205, 345, 275), gain=1.0, shadow_k=1.0) -> np.ndarray:
    """A gray floor (120 DN, noise 2 DN) with a paint disc (4x4 supersampled coverage) of ``paint_rgb``; with
    ``patch_rgb``, a box of that colour (x0, y0, x1, y1) touching the disc's left side; the whole scaled by
    ``gain`` (an exposure: channels clip at 255), and the disc's upper-left cap beyond 0.45 of its radius in a
    cast shadow that scales everything there by ``shadow_k``."""
    rng = np.random.default_rng(seed)
    img = np.full((480, 640, 3), 120.0, np.float32) + rng.normal(0.0, 2.0, (480, 640, 1)).astype(np.float32)
    if patch_rgb is not None:
        x0, y0, x1, y1 = patch_box
        cov = _coverage(lambda x, y: (x >= x0) & (x < x1) & (y >= y0) & (y < y1))
        img = img * (1.0 - cov[..., None]) + np.array(patch_rgb, np.float32) * cov[..., None]
    cov = _disc_coverage(centre, radius_px)
    img = (img * (1.0 - cov[..., None]) + np.array(paint_rgb, np.float32) * cov[..., None]) * gain
    shadow = _coverage(lambda x, y: (x - centre[0]) + (y - centre[1]) < -0.45 * radius_px * math.sqrt(2.0))
    img *= 1.0 - (1.0 - shadow_k) * shadow[..., None]
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_marker_merged_with_a_paler_patch_of_its_hue_is_its_darker_part():
    """A pale green marker touching a paler green box (an occluder of its hue): the mask holds both as one blob
    that passes every test, its chroma classes too close to split by chroma; the marker is the blob's darker
    part in the min channel (paint absorbs), SplitParams.merged_min_darkness_separation_dn."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    params = DetectorParams()
    without = MarkerDetector(params=dataclasses.replace(params, split=dataclasses.replace(
        params.split, merged_min_darkness_separation_dn=math.inf,
        box=dataclasses.replace(params.split.box, enabled=False))))     # item 22 splits the box's blob too
    for seed in range(3):
        img = _paint_disc(seed=seed, paint_rgb=(95.0, 160.0, 110.0), patch_rgb=(170.0, 205.0, 180.0))
        # measured: (352.3, 250.0), semi-major 14.2 px, against the merged blob's (328, 242) and 39 px
        dets = MarkerDetector().detect(img)
        assert [d.color for d in dets] == ["green"], dets
        assert math.hypot(dets[0].u_px - 352.0, dets[0].v_px - 250.0) < 0.6
        assert dets[0].radius_px == pytest.approx(14.0, abs=1.0) and dets[0].source == "merged"
        merged = without.detect(img)
        assert [d.color for d in merged] == ["green"] and merged[0].source == "blob"
        assert math.hypot(merged[0].u_px - 352.0, merged[0].v_px - 250.0) > 20.0


def test_darker_part_at_40_to_50_levels_of_min_channel_separation_is_the_marker():
    """SplitParams.merged_min_darkness_separation_dn 40 (50 until the twenty-seventh session): the pale green
    marker touching a greenish box whose min-channel classes lie 44 levels apart (measured; chroma classes 16
    apart; the darker class 0.67 semi-majors off the blob's centre) is its darker part at 40, the merged blob at
    50; with the box 34 levels off the disc, neither splits (item 22 off: it splits both, the blob's outline
    being a box's and the disc's an ellipse)."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    params = DetectorParams()
    assert (params.split.merged_min_darkness_separation_dn, params.split.merged_min_darkness_offset_major_frac) == (
        40.0, 0.5)
    no_box = dataclasses.replace(params.split.box, enabled=False)
    at_40 = MarkerDetector(params=dataclasses.replace(params, split=dataclasses.replace(params.split, box=no_box)))
    at_50 = MarkerDetector(params=dataclasses.replace(params, split=dataclasses.replace(
        params.split, merged_min_darkness_separation_dn=50.0, box=no_box)))
    for seed in range(3):
        img = _paint_disc(seed=seed, paint_rgb=(95.0, 160.0, 110.0), patch_rgb=(140.0, 190.0, 152.0))
        dets = at_40.detect(img)
        # measured: (352.2, 250.0), semi-major 14.2 px, against the merged blob's (327.2, 241.5) and 39.2 px
        assert [(d.color, d.source) for d in dets] == [("green", "merged")], dets
        assert math.hypot(dets[0].u_px - 352.0, dets[0].v_px - 250.0) < 0.6
        merged = at_50.detect(img)
        assert [(d.color, d.source) for d in merged] == [("green", "blob")] and merged[0].radius_px > 35.0, merged
        closer = _paint_disc(seed=seed, paint_rgb=(95.0, 160.0, 110.0), patch_rgb=(130.0, 185.0, 145.0))
        assert [d.source for d in at_40.detect(closer)] == ["blob"]
        for found in (MarkerDetector().detect(img), MarkerDetector().detect(closer)):
            assert [(d.color, d.source) for d in found] == [("green", "merged")], found
            assert math.hypot(found[0].u_px - 352.0, found[0].v_px - 250.0) < 0.6


def test_shadowed_marker_whose_lit_side_clips_is_not_split_by_its_min_channel():
    """A pale blue marker over-exposed (x1.6: its blue clips) with a cast shadow over a cap of it: the shadowed
    cap is the darker class of the min channel, but the lit rest clips (SplitParams.merged_max_bright_clipped_frac),
    so the marker is not replaced by its shadowed part."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    params = DetectorParams()
    no_limit = MarkerDetector(params=dataclasses.replace(params, split=dataclasses.replace(
        params.split, merged_max_bright_clipped_frac=1.0)))
    img = _paint_disc(seed=0, paint_rgb=(120.0, 140.0, 220.0), gain=1.6, shadow_k=0.5)
    # measured: (351.4, 249.6) with the limit; without it the part (345.4, 243.1), 9.5 px off
    dets = MarkerDetector().detect(img)
    assert [d.color for d in dets] == ["blue"] and dets[0].source == "blob"
    assert math.hypot(dets[0].u_px - 352.0, dets[0].v_px - 250.0) < 1.0
    split = no_limit.detect(img)
    assert [d.source for d in split] == ["merged"]
    assert math.hypot(split[0].u_px - 352.0, split[0].v_px - 250.0) > 5.0


def _logistic_ghost(centre: tuple[float, float], radius_px: float) -> np.ndarray:
    """(480, 640) float32: the generator's soft lens-ghost disc profile around ``centre`` (pixels), 1 inside, a
    logistic edge 0.12 of ``radius_px`` wide."""
    yy, xx = np.mgrid[0:480, 0:640].astype(np.float32) + 0.5
    d = np.hypot(xx - centre[0], yy - centre[1])
    return 1.0 / (1.0 + np.exp(np.minimum((d - radius_px) / (0.12 * radius_px), 50.0)))


def _red_ghost_or_paint(*, seed: int, paint: bool, centre=(320.0, 240.0), radius_px=26.0,
                        ghost_rgb=(80.0, 14.0, 9.0), paint_rgb=(190.0, 45.0, 40.0)) -> np.ndarray:
    """A gray floor (120 DN, noise 2 DN) with either a soft additive red lens ghost (:func:`_logistic_ghost`,
    adding ``ghost_rgb`` DN at its centre) or a paint disc of ``paint_rgb`` (4x4 supersampled coverage) of the same
    size at the same place."""
    rng = np.random.default_rng(seed)
    img = np.full((480, 640, 3), 120.0, np.float32) + rng.normal(0.0, 2.0, (480, 640, 1)).astype(np.float32)
    if paint:
        cov = _disc_coverage(centre, radius_px)
        img = img * (1.0 - cov[..., None]) + np.array(paint_rgb, np.float32) * cov[..., None]
    else:
        img += _logistic_ghost(centre, radius_px)[..., None] * np.array(ghost_rgb, np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_red_ghost_that_lifts_every_channel_is_light_not_paint():
    """A red lens ghost adds a little green and blue to the floor under it, red paint absorbs them: with
    BlobParams.max_min_lift_dn the ghost (which passes every shape and contrast test) is no marker, the paint
    disc in its place still is."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    with_lift = MarkerDetector()
    # off: the lift tests, and the faint and pale tests, which catch it as well
    without = MarkerDetector(params=dataclasses.replace(DetectorParams(), blob=dataclasses.replace(
        DetectorParams().blob, max_min_lift_dn=math.inf, max_min_lift_over_ring_q75_dn=math.inf,
        max_min_lift_over_ring_median_dn=math.inf, faint_margin=0.0, pale_margin=0.0)))
    for seed in range(3):
        ghost = _red_ghost_or_paint(seed=seed, paint=False)
        # measured: without the test one red detection of semi-major 27.1 px; with it, rejected as "lift"
        assert [d.color for d in without.detect(ghost)] == ["red"]
        dets, rejected = with_lift.detect_with_rejections(ghost)
        assert dets == [] and rejected.get("lift") == 1, (dets, rejected)
        paint = with_lift.detect(_red_ghost_or_paint(seed=seed, paint=True))
        assert [d.color for d in paint] == ["red"]
        assert math.hypot(paint[0].u_px - 320.0, paint[0].v_px - 240.0) < 0.2


def test_red_ghost_that_lifts_the_darkest_channel_a_little_is_light_not_paint():
    """A red ghost that adds only 5 and 4 DN of green and blue lifts the mean min channel under the 4 DN of
    BlobParams.max_min_lift_dn, but its median min channel stands above the 75th percentile of its ring's
    (max_min_lift_over_ring_q75_dn): no marker; the paint disc in its place is darker than all its ring."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    params = DetectorParams()
    # the faint and pale tests off too: they catch it as well
    mean_only = MarkerDetector(params=dataclasses.replace(params, blob=dataclasses.replace(
        params.blob, max_min_lift_over_ring_q75_dn=math.inf, faint_margin=0.0, pale_margin=0.0)))
    for seed in range(3):
        ghost = _red_ghost_or_paint(seed=seed, paint=False, ghost_rgb=(80.0, 5.0, 4.0))
        assert [d.color for d in mean_only.detect(ghost)] == ["red"]     # the mean lift alone lets it through
        dets, rejected = MarkerDetector().detect_with_rejections(ghost)
        assert dets == [] and rejected.get("lift") == 1, (dets, rejected)
        paint = MarkerDetector().detect(_red_ghost_or_paint(seed=seed, paint=True))
        assert [d.color for d in paint] == ["red"]
        assert math.hypot(paint[0].u_px - 320.0, paint[0].v_px - 240.0) < 0.2


def _yellow_marker_with_blue_speck(*, seed: int, speck_centre: tuple[float, float]) -> np.ndarray:
    """A dark floor (62 DN) with a yellow paint disc of 16 px at (320, 240) and a small bluish speck (an ellipse
    of 4 x 2.5 px, both 4x4 supersampled) centred at ``speck_centre``."""
    rng = np.random.default_rng(seed)
    img = np.full((480, 640, 3), 62.0, np.float32) + rng.normal(0.0, 1.5, (480, 640, 1)).astype(np.float32)
    for cov, rgb in ((_disc_coverage((320.0, 240.0), 16.0), (150.0, 140.0, 25.0)),
                     (_coverage(lambda x, y: ((x - speck_centre[0]) / 4.0) ** 2 + ((y - speck_centre[1]) / 2.5) ** 2
                                <= 1.0), (55.0, 62.0, 105.0))):
        img = img * (1.0 - cov[..., None]) + np.array(rgb, np.float32) * cov[..., None]
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_small_blob_on_the_rim_of_another_colour_is_a_fringe():
    """A blue speck 3.5 px outside a yellow marker's rim (a chroma fringe, FringeParams) is dropped; the same
    speck 30 px away is still reported, and without the fringe test and the overlap test the rim speck is too
    (without the fringe test alone, the overlap test drops it: its centre lies in the marker's ellipse x 1.5)."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    defaults = DetectorParams()
    with_fringe = MarkerDetector()
    no_fringe = dataclasses.replace(defaults, fringe=dataclasses.replace(defaults.fringe, enabled=False))
    overlap_only = MarkerDetector(params=no_fringe)
    without = MarkerDetector(params=dataclasses.replace(
        no_fringe, overlap=dataclasses.replace(defaults.overlap, enabled=False)))
    for seed in range(2):
        rim = _yellow_marker_with_blue_speck(seed=seed, speck_centre=(320.0, 262.0))
        dets, rejected = with_fringe.detect_with_rejections(rim)
        # measured: the yellow marker at (320.0, 240.0), semi-major 17.0 px; the speck's 4.4 px blob a fringe
        assert [d.color for d in dets] == ["yellow"] and rejected.get("fringe") == 1, (dets, rejected)
        assert math.hypot(dets[0].u_px - 320.0, dets[0].v_px - 240.0) < 0.2
        assert sorted(d.color for d in without.detect(rim)) == ["blue", "yellow"]
        dets, rejected = overlap_only.detect_with_rejections(rim)
        assert [d.color for d in dets] == ["yellow"] and rejected.get("overlap") == 1, (dets, rejected)
        apart = with_fringe.detect(_yellow_marker_with_blue_speck(seed=seed, speck_centre=(320.0, 290.0)))
        assert sorted(d.color for d in apart) == ["blue", "yellow"]


def _marker_with_small_disc_below(*, seed: int, paint, small_paint, gap_px: float) -> np.ndarray:
    """A gray floor (110 DN, noise 2 DN) with a paint disc of 24 px at (320, 240) and a small one of 4 px
    ``gap_px`` below its rim, both 4x4 supersampled."""
    rng = np.random.default_rng(seed)
    floor = np.array([110.0, 110.0, 110.0], np.float32)
    img = floor + rng.normal(0.0, 2.0, (480, 640, 1)).astype(np.float32)
    img = _painted(img, floor=floor, paint=paint, cov=_disc_coverage((320.0, 240.0), 24.0)[..., None])
    img = _painted(img, floor=floor, paint=small_paint,
                   cov=_disc_coverage((320.0, 240.0 + 24.0 + gap_px + 4.0), 4.0)[..., None])
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_small_blob_of_the_complementary_colour_is_a_fringe_up_to_12_px_out():
    """Item 23 (FringeParams.complement_gap_px): a small blue blob 9 px below a yellow marker's rim, farther out
    than the 4 px of any two colours, is a fringe, blue being yellow's complement; at the 4 px of any pair it is
    reported. The same blob beside a red marker (blue is not one of red's complement pairs) stays."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    p = DetectorParams()
    any_pair = MarkerDetector(params=dataclasses.replace(p, fringe=dataclasses.replace(p.fringe, complement_gap_px=4)))
    blue = (60.0, 80.0, 170.0)
    for seed in range(3):
        img = _marker_with_small_disc_below(seed=seed, paint=(210.0, 185.0, 40.0), small_paint=blue, gap_px=9.0)
        dets, rejected = MarkerDetector().detect_with_rejections(img)
        # measured: yellow at (320.0, 240.0), 24.8 px; the blue blob at (320.0, 277.0), 5.0 px without item 23
        assert [d.color for d in dets] == ["yellow"] and rejected.get("fringe") == 1, (dets, rejected)
        assert sorted((d.color, round(d.v_px)) for d in any_pair.detect(img)) == [("blue", 277), ("yellow", 240)]
        beside_red = _marker_with_small_disc_below(seed=seed, paint=(190.0, 45.0, 40.0), small_paint=blue, gap_px=9.0)
        assert sorted(d.color for d in MarkerDetector().detect(beside_red)) == ["blue", "red"]


def test_fringe_complement_pairs_must_name_two_colours():
    import dataclasses

    from vision.detector import DetectorParams, FringeParams, MarkerDetector
    for pairs in ((("yellow", "yellow"),), (("yellow", "cyan"),), (("yellow",),)):
        with pytest.raises(ValueError, match="complement_pairs"):
            MarkerDetector(params=dataclasses.replace(DetectorParams(), fringe=FringeParams(complement_pairs=pairs)))


@pytest.mark.parametrize("field", ["low_contrast.colors", "lift_test_colors", "veiled.colors",
                                   "veiled.elliptical_outline_colors", "veiled.not_over_whole_frame"])
def test_a_colour_rule_naming_no_marker_colour_is_refused_with_the_colours_to_give(field):
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    R, p = dataclasses.replace, DetectorParams()
    owner, name = field.split(".") if "." in field else ("blob", field)
    bad = ("blue", "purple")
    if owner == "low_contrast":
        params = R(p, blob=R(p.blob, low_contrast=R(p.blob.low_contrast, colors=bad)))
    elif owner == "veiled":
        fs = p.frame_surround
        params = R(p, frame_surround=R(fs, veiled=R(fs.veiled, **{name: bad})))
    else:
        params = R(p, blob=R(p.blob, **{name: bad}))
    with pytest.raises(ValueError, match=rf"{name} \('blue', 'purple'\): no marker colour: 'purple'; give colours "
                                         r"of yellow, blue, green, red"):
        MarkerDetector(params=params)
    MarkerDetector(params=p)        # the defaults name colours of COLORS only


def _red_marker_behind_a_reddish_box(*, seed: int) -> np.ndarray:
    """A gray floor with a red paint disc of 14 px at (320, 240) whose right part (x >= 322) a desaturated
    reddish box (150, 95, 100 DN, 38 x 38 px) hides; the box's chroma passes red's floor too."""
    rng = np.random.default_rng(seed)
    img = np.full((480, 640, 3), 120.0, np.float32) + rng.normal(0.0, 2.0, (480, 640, 1)).astype(np.float32)
    cov = _disc_coverage((320.0, 240.0), 14.0)
    img = img * (1.0 - cov[..., None]) + np.array([190.0, 45.0, 40.0], np.float32) * cov[..., None]
    img[225:263, 322:360] = np.array([150.0, 95.0, 100.0], np.float32) + rng.normal(0.0, 2.0, (38, 38, 1))
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_marker_merged_with_an_occluder_of_its_hue_is_replaced_by_its_core():
    """The red marker and the reddish box in front of it form one blob that passes every test, centred on the
    box; split at its own Otsu level of chroma (SplitParams.merged_*, on by default at the measured 40 levels),
    the detection is the marker's visible part; the split by the min channel alone finds the same part."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    split = DetectorParams().split

    def detector(**changes) -> MarkerDetector:
        return MarkerDetector(params=dataclasses.replace(DetectorParams(), split=dataclasses.replace(split, **changes)))
    no_box = dataclasses.replace(split.box, enabled=False)       # item 22 would split it as well
    without = detector(merged_min_separation_dn=math.inf, merged_min_darkness_separation_dn=math.inf, box=no_box)
    by_darkness = detector(merged_min_separation_dn=math.inf, box=no_box)
    for seed in range(2):
        img = _red_marker_behind_a_reddish_box(seed=seed)
        # measured: the merged blob at u 334.2, semi-major 29.8 px; its core at (315.3, 240.0), 14.4 px (by the
        # min channel (315.2, 240.0), 14.3 px)
        merged = without.detect(img)
        assert [d.color for d in merged] == ["red"] and merged[0].u_px > 330.0, merged
        assert merged[0].source == "blob"
        for det in (MarkerDetector(), by_darkness):
            dets = det.detect(img)
            assert [d.color for d in dets] == ["red"], dets
            assert dets[0].source == "merged"
            assert 308.0 < dets[0].u_px < 322.0 and abs(dets[0].v_px - 240.0) < 0.5, dets
            assert dets[0].radius_px == pytest.approx(14.4, abs=1.0)


def _green_marker_beside_a_greenish_box(*, seed: int) -> np.ndarray:
    """A gray floor (120 DN, noise 2 DN) with a pale green paint disc of 20 px at (300, 240) whose right edge a
    greenish box (95, 140, 100 DN: saturation 0.32, about the generator's occluders' limit) hides, a square of
    48 px turned 20 degrees whose near side lies 11.7 px from the disc's centre (86 % of the disc visible)."""
    rng = np.random.default_rng(seed)
    floor = np.array([120.0, 120.0, 120.0], np.float32)
    img = floor + rng.normal(0.0, 2.0, (480, 640, 1)).astype(np.float32)
    img = _painted(img, floor=floor, paint=(75.0, 150.0, 85.0), cov=_disc_coverage((300.0, 240.0), 20.0)[..., None])
    c, s = math.cos(math.radians(20.0)), math.sin(math.radians(20.0))
    half, (bx, by) = 24.0, (300.0 + 14.0 + 24.0, 240.0)          # the box's half side and centre
    box = _coverage(lambda x, y: (np.abs((x - bx) * c + (y - by) * s) < half)
                    & (np.abs((y - by) * c - (x - bx) * s) < half))[..., None]
    img = img * (1.0 - box) + (np.array([95.0, 140.0, 100.0], np.float32)
                               + rng.normal(0.0, 2.0, (480, 640, 1)).astype(np.float32)) * box
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_marker_merged_with_a_box_of_close_chroma_is_its_elliptical_part():
    """Item 22 (SplitParams.box): the disc and the box form one blob centred on the box, whose chroma classes lie
    29 levels apart and min-channel classes 20 (item 12's 40 levels split neither); its outline is a box's
    (radius spread 0.14), so it is split at the closer classes, and its saturated part, an ellipse (0.08), is the
    detection: the disc's visible part, its centroid 2 px from the disc's centre away from the hidden edge."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    p = DetectorParams()
    without = MarkerDetector(params=dataclasses.replace(p, split=dataclasses.replace(
        p.split, box=dataclasses.replace(p.split.box, enabled=False))))
    for seed in range(3):
        img = _green_marker_beside_a_greenish_box(seed=seed)
        merged = without.detect(img)
        # measured: (323.2, 239.8), semi-major 45.8 px
        assert [(d.color, d.source) for d in merged] == [("green", "blob")], merged
        assert merged[0].u_px > 318.0 and merged[0].radius_px > 40.0, merged
        dets = MarkerDetector().detect(img)
        # measured: (297.8, 239.4), 20.6 px
        assert [(d.color, d.source) for d in dets] == [("green", "merged")], dets
        assert 296.5 < dets[0].u_px < 299.5 and abs(dets[0].v_px - 240.0) < 1.0, dets
        assert dets[0].radius_px == pytest.approx(20.6, abs=1.0)


def _shaded_half_hidden_green_marker(*, seed: int) -> np.ndarray:
    """A gray floor with the pale green disc of :func:`_green_marker_beside_a_greenish_box`, 26 px, whose right
    half lies in a shadow (x 0.6 beyond x = 300, over 4 px) and whose upper half a neutral gray box hides."""
    rng = np.random.default_rng(seed)
    floor = np.array([120.0, 120.0, 120.0], np.float32)
    img = floor + rng.normal(0.0, 2.0, (480, 640, 1)).astype(np.float32)
    img = _painted(img, floor=floor, paint=(75.0, 150.0, 85.0), cov=_disc_coverage((300.0, 240.0), 26.0)[..., None])
    x = np.arange(640, dtype=np.float32) + 0.5
    img = img * (1.0 - 0.4 * np.clip((x - 300.0) / 4.0, 0.0, 1.0))[None, :, None]
    box = _coverage(lambda x, y: y < 240.0)[..., None]
    img = img * (1.0 - box) + (np.array([90.0, 90.0, 92.0], np.float32)
                               + rng.normal(0.0, 2.0, (480, 640, 1)).astype(np.float32)) * box
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_a_shaded_half_hidden_marker_is_not_replaced_by_its_lit_quarter():
    """The half disc's outline is no ellipse either (radius spread 0.12) and its lit and shaded quarters lie 27
    chroma levels apart, but the lit quarter's outline is no ellipse (0.13-0.14): the half disc stays whole.
    Without the part's outline test (spread limit 1) item 22 takes the lit quarter, 9 px left of the half disc's
    centroid."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector, OutlineShapeParams
    p = DetectorParams()
    any_part = MarkerDetector(params=dataclasses.replace(p, split=dataclasses.replace(
        p.split, box=dataclasses.replace(p.split.box, part_outline=OutlineShapeParams(max_radius_spread=1.0)))))
    for seed in range(3):
        img = _shaded_half_hidden_green_marker(seed=seed)
        dets = MarkerDetector().detect(img)
        # measured: (299.0, 251.0), semi-major 27.0 px: the half disc's centroid lies 4 r / 3 pi = 11 px below
        assert [(d.color, d.source) for d in dets] == [("green", "blob")], dets
        assert abs(dets[0].u_px - 300.0) < 1.5 and abs(dets[0].v_px - 251.0) < 1.0, dets
        quarter = any_part.detect(img)
        # measured: (290.6, 251.0), 16.0 px
        assert [(d.color, d.source) for d in quarter] == [("green", "merged")], quarter
        assert quarter[0].u_px < 293.0 and quarter[0].radius_px < 18.0, quarter


def _washed_out_disc(*, seed: int, paint: bool) -> np.ndarray:
    """A warm-tinted floor under a veil (180, 175, 163 DN, noise 1.5 DN) with a disc of 22 px at (320, 240): pale
    blue paint (150, 165, 195 DN, 4x4 supersampled coverage), or the same disc of additive bluish light (0, 25,
    65 DN: a lens ghost), whose chroma against the floor is about the paint's."""
    rng = np.random.default_rng(seed)
    floor = np.array([180.0, 175.0, 163.0], np.float32)
    img = floor + rng.normal(0.0, 1.5, (480, 640, 1)).astype(np.float32)
    cov = _disc_coverage((320.0, 240.0), 22.0)[..., None]
    if paint:
        img = _painted(img, floor=floor, paint=(150.0, 165.0, 195.0), cov=cov)
    else:
        img = img + np.array([0.0, 25.0, 65.0], np.float32) * cov
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_washed_out_paint_below_the_contrast_floor_passes_where_light_does_not():
    """A pale blue paint disc whose ring contrast (about 17) lies under BlobParams.min_sat_contrast (20) is found
    through the low-contrast band (LowContrastParams: large, elliptical, absorbing), and not without it; a disc
    of additive light of the same size and chroma is found by neither (it lifts the min channel)."""
    import dataclasses

    from vision.detector import DetectorParams, LowContrastParams, MarkerDetector
    with_band = MarkerDetector()
    # without the band, and without the whole-frame search of a photograph with nothing found, which finds the
    # disc too (FrameSurroundParams.whole_frame_if_none_found)
    p = DetectorParams()
    without = MarkerDetector(params=dataclasses.replace(p, blob=dataclasses.replace(
        p.blob, low_contrast=LowContrastParams(min_sat_contrast=math.inf, elliptical_min_sat_contrast=math.inf)),
        frame_surround=dataclasses.replace(p.frame_surround, whole_frame_if_none_found=False)))
    for seed in range(3):
        paint = _washed_out_disc(seed=seed, paint=True)
        dets = with_band.detect(paint)
        # measured: one blue detection at (320.00, 240.00), semi-major 21.6 px
        assert [d.color for d in dets] == ["blue"], dets
        assert math.hypot(dets[0].u_px - 320.0, dets[0].v_px - 240.0) < 0.2
        assert abs(dets[0].radius_px - 22.0) < 1.0
        dets, rejected = without.detect_with_rejections(paint)
        assert dets == [] and rejected.get("grown_contrast") == 1, (dets, rejected)
        light = _washed_out_disc(seed=seed, paint=False)
        assert with_band.detect(light) == [] and without.detect(light) == []


def _dark_green_on_a_lit_floor(*, seed: int, parallelogram: bool) -> np.ndarray:
    """A bright bluish-gray floor (150, 158, 172 DN, noise 2.5 DN per channel; a light gradient's lit side) with
    dark green paint (93, 127, 96 DN, as generator paper set 7's image 200 reads its marker) on a disc of 24 px at
    (320, 240), or on a parallelogram of the disc's area (an occluder box seen obliquely), 4x4 supersampled."""
    rng = np.random.default_rng(seed)
    floor = np.array([150.0, 158.0, 172.0], np.float32)
    img = floor + rng.normal(0.0, 2.5, (480, 640, 3)).astype(np.float32)
    cov = (_parallelogram_coverage if parallelogram else _disc_coverage)((320.0, 240.0), 24.0)
    img = _painted(img, floor=floor, paint=(93.0, 127.0, 96.0), cov=cov[..., None])
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_low_contrast_band_reaches_lower_for_an_elliptical_outline():
    """LowContrastParams.elliptical_min_sat_contrast (Detector item 13): dark paint on a brightly lit floor is
    divided by the floor's brightness, so a plainly visible green disc reads a ring contrast of about 11 (measured
    11.3), under the band's floor of 12; with its elliptical outline the band takes it from 9, and it is found at
    its centre; the parallelogram of the same paint and contrast (11.5) is not, nor is the disc with the
    elliptical floor at 12."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    P = DetectorParams()
    at_12 = MarkerDetector(params=dataclasses.replace(P, blob=dataclasses.replace(
        P.blob, low_contrast=dataclasses.replace(P.blob.low_contrast, elliptical_min_sat_contrast=12.0))))
    for seed in range(2):
        disc = _dark_green_on_a_lit_floor(seed=seed, parallelogram=False)
        (d,) = MarkerDetector().detect(disc)       # measured at (319.9-320.0, 240.0), semi-major 24.1 px
        assert d.color == "green" and math.hypot(d.u_px - 320.0, d.v_px - 240.0) < 0.3, d
        assert abs(d.radius_px - 24.0) < 1.0
        dets, rejected = at_12.detect_with_rejections(disc)
        assert dets == [] and rejected.get("grown_contrast") == 1, (dets, rejected)
        assert MarkerDetector().detect(_dark_green_on_a_lit_floor(seed=seed, parallelogram=True)) == []


def _glare_and_flare_gains(with_it, without, *, seeds: range) -> tuple[dict, dict, list[tuple]]:
    """Markers found and false detections of two detectors over paper-geometry glare and lens-flare photographs of
    ``seeds``, and each detection of ``with_it`` that ``without`` did not make, with its marker (None: no marker of
    its colour)."""
    found = {"with": 0, "without": 0}
    false = {"with": 0, "without": 0}
    added = []
    for condition in ("glare", "lens_flare"):
        for seed in seeds:
            p = synth_photo(np.random.default_rng(seed), condition=condition, scene="paper")
            dets = {}
            for name, det in (("with", with_it), ("without", without)):
                dets[name] = det.detect(p.image_rgb)
                s = score_image(dets[name], p.markers)
                found[name] += sum(s.found)
                false[name] += s.n_false_positives
            added += [(d, next((t for t in p.markers if t.color == d.color), None))
                      for d in dets["with"] if d not in dets["without"]]
    return found, false, added


def test_frame_surround_finds_veiled_markers_next_to_the_ones_found():
    """Under glare and lens flare the search relative to the surround (FrameSurroundParams) adds markers the colour
    masks missed next to those they found, centred on them, and no false detection."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    without = MarkerDetector(params=dataclasses.replace(DetectorParams(), frame_surround=dataclasses.replace(
        DetectorParams().frame_surround, enabled=False)))
    found, false, added = _glare_and_flare_gains(MarkerDetector(), without, seeds=range(1000, 1012))
    assert added and all(d.source == "frame_surround" for d, _ in added), added
    errors = [math.hypot(d.u_px - t.u_px, d.v_px - t.v_px) / t.semi_major_px for d, t in added]
    # measured: 72 against 66 of the 96 markers, no false detection either way, centres 0.05-0.37 semi-majors off
    assert found["with"] >= found["without"] + 4, found
    assert false["with"] <= false["without"], false
    assert max(errors) < 0.5, errors


def _without_veiled_paint():
    """The default detector with the frame-surround search's second pass (VeiledPaintParams) off."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    fp = DetectorParams().frame_surround
    return MarkerDetector(params=dataclasses.replace(DetectorParams(), frame_surround=dataclasses.replace(
        fp, veiled=dataclasses.replace(fp.veiled, enabled=False))))


def test_veiled_paint_search_adds_markers_under_glare_and_flare_on_them():
    """Under glare and lens flare the frame-surround search's second pass (VeiledPaintParams) adds blue, green and
    (item 26) red and yellow markers the first missed, on them, and no false detection (seeds 2000-2011, not among
    those the limits were read off).  Before item 26 (blue and green, one search box): 69 against 65 markers, centres
    0.03-0.07 semi-majors off."""
    from vision.detector import MarkerDetector
    found, false, added = _glare_and_flare_gains(MarkerDetector(), _without_veiled_paint(), seeds=range(2000, 2012))
    assert added and all(d.source == "frame_surround" for d, _ in added), added
    assert any(d.color == "red" for d, _ in added), added
    errors = [math.hypot(d.u_px - t.u_px, d.v_px - t.v_px) / t.semi_major_px for d, t in added]
    # measured: 79 against 67 of the 96 markers, 2 false detections either way, centres 0.01-0.14 semi-majors off
    # but one green marker's, 0.43 (found in item 26's second search box)
    assert found["with"] >= found["without"] + 8, found
    assert false["with"] <= false["without"], false
    assert sorted(errors)[-2] < 0.2 and max(errors) < 0.5, errors


def _floor_with_a_red_marker() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row and column coordinates of a 240 x 320 frame and its linear albedo: a gray floor (0.22) with a red
    marker (0.45 / 0.04 / 0.04), a ground disc of 18 px seen at 49 degrees, at (80, 170)."""
    yy, xx = np.mgrid[0:240, 0:320].astype(np.float64)
    albedo = np.full((240, 320, 3), 0.22)
    albedo[(xx - 80) ** 2 + ((yy - 170) / 0.75) ** 2 <= 18.0 ** 2] = (0.45, 0.04, 0.04)
    return yy, xx, albedo


def _srgb8_with_noise(linear: np.ndarray) -> np.ndarray:
    """The linear radiance ``linear`` (clipped to 0-1) encoded to 8-bit sRGB with 1 level of noise (seed 5)."""
    from tests.photo_synth import linear_to_srgb

    noise = np.random.default_rng(5).normal(0.0, 1.0, linear.shape)
    return np.clip(linear_to_srgb(np.clip(linear, 0.0, 1.0)) * 255.0 + noise, 0, 255).round().astype(np.uint8)


def _found_beside_the_marker(img: np.ndarray, detectors: dict, *, color: str, marker: str) -> dict[str, list]:
    """Each named detector's detections of ``color`` in ``img`` (a frame with one marker of colour ``marker``:
    :func:`_floor_with_a_red_marker`, :func:`_veiled_patch_frame`), after asserting that each finds that marker
    as a colour blob and nothing else of its colour."""
    out = {}
    for name, det in detectors.items():
        found = det.detect(img)
        assert [(d.color, d.source) for d in found if d.color == marker] == [(marker, "blob")], (name, found)
        out[name] = [d for d in found if d.color == color]
    return out


def _veiled_green_frame(*, green: str) -> np.ndarray:
    """A gray floor (linear albedo 0.22) with a red marker at (80, 170) and at (210, 110) green ``"paint"``
    (albedo 0.05 / 0.30 / 0.07) or a ``"ghost"`` of green light (+0.12 G, +0.02 B) or ``"nothing"``, all under a
    white veil of 0.3 plus a lobe of 0.6 (sigma 49 x 42 px) centred at (250, 100), in linear light: the whole frame
    lifted (the feature's veil gate stays shut) and the lobe's slope across the green disc; 1 level of noise."""
    yy, xx, albedo = _floor_with_a_red_marker()
    ghost = np.zeros_like(albedo)
    disc = (xx - 210) ** 2 + ((yy - 110) / 0.75) ** 2 <= 18.0 ** 2      # a ground disc seen at 49 degrees
    if green == "paint":
        albedo[disc] = (0.05, 0.30, 0.07)
    elif green == "ghost":
        ghost[disc] = (0.0, 0.12, 0.02)
    veil = 0.3 + 0.6 * np.exp(-(((xx - 250) / 70.0) ** 2 + ((yy - 100) / 60.0) ** 2))
    return _srgb8_with_noise(albedo + veil[..., None] + ghost)


def test_veiled_paint_is_found_where_it_absorbs_and_a_ghost_of_its_hue_is_not():
    """Green paint under a frame-wide veil on the slope of a glare lobe: the colour masks miss it (its chroma
    compressed toward white) and the first frame-surround pass too (the surround's median, taken toward the lobe,
    is brighter than its ground in every channel, so d fails the sign test); the second pass finds it, within 0.1
    of its radius.
    A ghost of green light in its place lifts the min channel instead of absorbing: not a marker, but it is one
    without the absorption test (VeiledPaintParams.min_absorbed_dn; the paint: min channel 226 against 243)."""
    import dataclasses

    from vision.detector import MarkerDetector
    with_it, without = MarkerDetector(), _without_veiled_paint()
    vp = with_it.params.frame_surround.veiled
    no_absorption = MarkerDetector(params=dataclasses.replace(with_it.params, frame_surround=dataclasses.replace(
        with_it.params.frame_surround, veiled=dataclasses.replace(vp, min_absorbed_dn=-255.0))))
    for green in ("paint", "ghost", "nothing"):
        img = _veiled_green_frame(green=green)
        greens = _found_beside_the_marker(img, {"with": with_it, "without": without,
                                                "no_absorption": no_absorption}, color="green", marker="red")
        assert greens["without"] == [], greens
        if green == "paint":
            (d,) = greens["with"]
            # the disc's centre is pixel (210, 110)'s, (210.5, 110.5); measured 1.35 px off, toward the lobe's far side
            # (nearer the lobe the compressed chroma of d leaves the rim under the threshold)
            assert d.source == "frame_surround" and math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 0.1 * 18.0, d
        else:
            assert greens["with"] == [], greens
        if green == "ghost":
            (d,) = greens["no_absorption"]    # measured 6.4 px off its centre; min channel 247 against its ring 243
            assert math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 18.0, d


def _without_item_26(**changes):
    """The default detector with item 26's changes to the veiled search (VeiledPaintParams) undone, or with only
    ``changes`` made to the default's: red and yellow not searched, no corner test, no second search box."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    fp = DetectorParams().frame_surround
    undo = changes or dict(colors=("blue", "green"), max_corner_amplitude=math.inf, widen_to_rescued=False,
                           elliptical_outline_colors=(), not_over_whole_frame=())
    return MarkerDetector(params=dataclasses.replace(DetectorParams(), frame_surround=dataclasses.replace(
        fp, veiled=dataclasses.replace(fp.veiled, **undo))))


def _veiled_patch_frame(*, paint: tuple[float, float, float], shape: str) -> np.ndarray:
    """A gray floor (linear albedo 0.22) with a blue marker (0.04 / 0.10 / 0.35; a ground disc of 26 px seen at 49
    degrees) at (70, 170) and at (210, 110) ``paint`` (linear albedo) as a ``"disc"`` (24 px at 49 degrees), a
    ``"parallelogram"`` (54 x 54 px sheared by 0.4 and turned by 0.4 rad: semi-axes 38.8 and 26.0 px, corner
    amplitude 0.14), a ``"star"`` (the disc's radius 1 + 0.2 sin 7 theta: no ellipse) or ``"nothing"``, under
    :func:`_veiled_green_frame`'s veil and lobe; 1 level of noise."""
    import cv2

    yy, xx = np.mgrid[0:240, 0:320].astype(np.float64)
    albedo = np.full((240, 320, 3), 0.22)
    albedo[(xx - 70) ** 2 + ((yy - 170) / 0.75) ** 2 <= 26.0 ** 2] = (0.04, 0.10, 0.35)
    radius = np.hypot(xx - 210, (yy - 110) / 0.75)
    if shape == "disc":
        albedo[radius <= 24.0] = paint
    elif shape == "star":
        albedo[radius <= 24.0 * (1.0 + 0.2 * np.sin(7.0 * np.arctan2((yy - 110) / 0.75, xx - 210)))] = paint
    elif shape == "parallelogram":
        corners = np.array([[-27.0, -27.0], [27.0, -27.0], [27.0, 27.0], [-27.0, 27.0]])
        corners[:, 0] += 0.4 * corners[:, 1]
        c, s = math.cos(0.4), math.sin(0.4)
        corners = np.rint(corners @ np.array([[c, s], [-s, c]]) + (210.0, 110.0)).astype(np.int32)
        albedo[cv2.fillPoly(np.zeros(xx.shape, np.uint8), [corners], 1) > 0] = paint
    veil = 0.3 + 0.6 * np.exp(-(((xx - 250) / 70.0) ** 2 + ((yy - 100) / 60.0) ** 2))
    return _srgb8_with_noise(albedo + veil[..., None])


RED_PAINT = (0.45, 0.04, 0.04)       # linear albedo, as _floor_with_a_red_marker's
YELLOW_PAINT = (0.55, 0.45, 0.04)    # linear albedo of a test paint: absorbs blue


@pytest.mark.parametrize("color, paint, kept_out, lifted", [
    ("red", RED_PAINT, "parallelogram", dict(max_corner_amplitude=math.inf)),   # by its corners; measured found
                                                                                # at (203.8, 111.9) without the test
    ("yellow", YELLOW_PAINT, "star", dict(elliptical_outline_colors=())),       # by its outline; (207.3, 111.0)
])
def test_veiled_red_and_yellow_paint_is_found_and_a_patch_of_it_that_is_no_disc_is_not(color, paint, kept_out,
                                                                                        lifted):
    """Item 26: the veiled search takes red and yellow too.  Their paint under a frame-wide veil on the slope of a
    glare lobe is found beside the blue marker as a disc, within 0.15 of its radius (measured 3.0 and 2.9 px off,
    toward the lobe's far side, as the green paint of
    test_veiled_paint_is_found_where_it_absorbs_and_a_ghost_of_its_hue_is_not); not without the colour in
    VeiledPaintParams.colors.  A patch of the same paint that is no disc is kept out: for red a parallelogram
    large enough for the corner test (semi-minor 20 px or more), for yellow, whose blobs must have an elliptical
    outline (khaki grass at an approach frame's horizon passes the other tests), a seven-lobed star; each found
    without its test."""
    from vision.detector import COLORS, MarkerDetector
    detectors = {"default": MarkerDetector(), "lifted": _without_item_26(**lifted),
                 "without": _without_item_26(colors=tuple(c for c in COLORS if c != color))}
    for shape in ("disc", kept_out, "nothing"):
        found = _found_beside_the_marker(_veiled_patch_frame(paint=paint, shape=shape), detectors, color=color,
                                         marker="blue")
        assert found["without"] == [], found
        if shape == "disc":
            (d,) = found["default"]
            assert d.source == "frame_surround" and math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 0.15 * 24.0, d
            assert found["lifted"] == found["default"]
        elif shape == kept_out:
            assert found["default"] == [], found
            (d,) = found["lifted"]
            assert d.source == "frame_surround" and math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 10.0, d
        else:
            assert found["default"] == found["lifted"] == [], found


def test_veiled_search_around_the_markers_the_first_search_rescued_adds_markers_under_glare():
    """Item 26: the veiled search looks once more around the markers the frame-surround search rescued (its box
    otherwise reaches 8 radii around those the colour masks found only).  Over glare photographs of seeds
    3000-3039 (not among the sets the limits were read off): more markers, no false detection, each added one
    centred on its marker; without the second box none of them is added."""
    from vision.detector import MarkerDetector
    default, one_box, before = MarkerDetector(), _without_item_26(widen_to_rescued=False), _without_item_26()
    found = {"default": 0, "one_box": 0, "before": 0}
    false = dict(found)
    added = []
    for seed in range(3000, 3040):
        p = synth_photo(np.random.default_rng(seed), condition="glare", scene="paper")
        dets = {}
        for name, det in (("default", default), ("one_box", one_box), ("before", before)):
            dets[name] = det.detect(p.image_rgb)
            s = score_image(dets[name], p.markers)
            found[name] += sum(s.found)
            false[name] += s.n_false_positives
        added += [(d, next(t for t in p.markers if t.color == d.color))
                  for d in dets["default"] if d not in dets["one_box"]]
    # measured: 134 against 130 with one box (2 red, 2 green) and 129 before item 26 (the one more a yellow marker),
    # no false detection; centres 0.04-0.29 semi-majors off
    assert found["default"] >= found["one_box"] + 3 and found["one_box"] >= found["before"], found
    assert false["default"] == false["one_box"] == 0, false
    assert added and all(d.source == "frame_surround" for d, _ in added), added
    errors = [math.hypot(d.u_px - t.u_px, d.v_px - t.v_px) / t.semi_major_px for d, t in added]
    assert max(errors) < 0.4, errors


def _ghost_tinted_frame(*, shape: str) -> np.ndarray:
    """A gray floor (linear albedo 0.22) with a red marker at (80, 170) and a patch of blue paint (albedo 0.04 / 0.10
    / 0.35) at (210, 110), a ``"disc"`` (a ground disc of radius 20 px seen at 49 degrees) or a ``"triangle"``
    (equilateral, 34 px to its corners), under a soft disc of red lens-flare light (+0.2 x (1, 0.15, 0.08), radius
    45 px, the generator's ghost colour) centred on the patch, in linear light; 1 level of noise.  The ghost turns
    the paint's pixel hue purple (194 on the 0-255 scale, past blue's calibrated range) and tints the patch's ring
    as much as the patch against the frame's 120 px surround."""
    import cv2

    yy, xx, albedo = _floor_with_a_red_marker()
    if shape == "disc":
        patch = (xx - 210) ** 2 + ((yy - 110) / 0.75) ** 2 <= 20.0 ** 2
    else:
        corners = [(210 + 34 * math.cos(t), 110 + 34 * math.sin(t))
                   for t in (-math.pi / 2, math.pi / 6, 5 * math.pi / 6)]
        patch = cv2.fillPoly(np.zeros(xx.shape, np.uint8), [np.array(corners, np.int32)], 1) > 0
    albedo[patch] = (0.04, 0.10, 0.35)
    ghost = 0.2 / (1.0 + np.exp(np.minimum((np.hypot(xx - 210, yy - 110) - 45.0) / 5.0, 50.0)))
    return _srgb8_with_noise(albedo + ghost[..., None] * np.array([1.0, 0.15, 0.08]))


def test_frame_surround_takes_an_elliptical_blob_whose_ring_a_ghost_tints_as_well():
    """A lens-flare ghost over a marker tints its ring too, against the frame's surround: the blob of d stands less
    than twice its ring's chroma (FrameSurroundParams.min_ring_ratio).  An elliptical outline needs 1.3 times only
    (elliptical_min_ring_ratio), a triangle of the same paint (a region's edge, not a disc) still twice.  The
    tinted-paint stage is off here: it finds the disc before this search runs
    (test_paint_between_two_colour_ranges_is_classified_by_its_difference_from_its_ring)."""
    import dataclasses

    from vision.detector import MarkerDetector
    default = _tinted(enabled=False)
    fp = default.params.frame_surround
    two = MarkerDetector(params=dataclasses.replace(default.params, frame_surround=dataclasses.replace(
        fp, elliptical_min_ring_ratio=fp.min_ring_ratio, veiled=dataclasses.replace(
            fp.veiled, elliptical_min_own_ratio=fp.veiled.min_own_ratio))))
    any_shape = MarkerDetector(params=dataclasses.replace(default.params, frame_surround=dataclasses.replace(
        fp, min_ring_ratio=fp.elliptical_min_ring_ratio)))
    for shape in ("disc", "triangle"):
        img = _ghost_tinted_frame(shape=shape)
        blues = {name: [d for d in det.detect(img) if d.color == "blue"]
                 for name, det in (("default", default), ("two", two), ("any_shape", any_shape))}
        assert blues["two"] == [], blues                   # the colour masks miss it (its hue) and the ratio of 2
        (d,) = blues["any_shape"]                          # the ring ratio of 1.3 alone takes either shape
        assert d.source == "frame_surround" and math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 1.0, d
        if shape == "disc":
            (d,) = blues["default"]                        # measured at (210.5, 110.5), the disc's centre
            assert d.source == "frame_surround" and math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 1.0, d
        else:
            assert blues["default"] == [], blues


def _ellipse_blob(*, centre: tuple[int, int], axes: tuple[int, int], angle_deg: float = 0.0,
                  canvas: tuple[int, int] = (200, 320)) -> tuple[int, int, np.ndarray]:
    """(x, y, 0/1 pixels) of a filled ellipse's bounding-box crop on a canvas, as the detector keeps a blob."""
    import cv2
    full = np.zeros(canvas, np.uint8)
    cv2.ellipse(full, centre, axes, angle_deg, 0, 360, 1, thickness=-1)
    x, y, w, h = cv2.boundingRect(full)
    return x, y, full[y:y + h, x:x + w].copy()


def test_overlapping_detections_keep_the_higher_scored_and_true_neighbours_both_stay():
    """OverlapParams: a blob whose centre lies in another's moment ellipse x 1.5 is not a second marker; two
    true markers nearly touching (round at the paper's geometry, flat and stacked on approach, half the size
    beside the other) both stay."""
    from vision.detector import MarkerDetection, _blob_ellipses, _overlapping

    def dropped(a, b, *, scores=(0.8, 0.6), colors=("green", "yellow"), scale=1.5):
        """Which of two detections (0, 1) with blobs from _ellipse_blob(**a), (**b) the rule drops."""
        found = [MarkerDetection(color=c, u_px=0.0, v_px=0.0, radius_px=5.0, score=s) for c, s in zip(colors, scores)]
        blobs = {id(found[0]): _ellipse_blob(**a), id(found[1]): _ellipse_blob(**b)}
        out = _overlapping(found, ellipses=_blob_ellipses(found, blobs=blobs), scale=scale, min_semi_minor_px=2.0)
        return {k for k, d in enumerate(found) if id(d) in out}

    marker, ghost = dict(centre=(150, 100), axes=(20, 16)), dict(centre=(168, 100), axes=(30, 24))
    # a yellow ghost grown over a green marker: the ghost's centre 18 px from the marker's, inside its ellipse
    assert dropped(marker, ghost) == {1}
    assert dropped(marker, ghost, scores=(0.3, 0.6)) == {0}                   # the lower-scored one goes
    # a second blob on one marker, of its own colour, 12 px off
    assert dropped(dict(centre=(150, 100), axes=(20, 20)), dict(centre=(162, 100), axes=(6, 6)),
                   colors=("red", "red")) == {1}
    # true neighbours, 1 px apart: equal discs; flat ellipses stacked (approach); a disc beside one twice its size
    big, half = dict(centre=(100, 100), axes=(20, 20)), dict(centre=(132, 100), axes=(10, 10))
    for a, b in [(big, dict(centre=(142, 100), axes=(20, 20))),
                 (dict(centre=(150, 100), axes=(30, 3)), dict(centre=(150, 108), axes=(30, 3))), (big, half)]:
        assert dropped(a, b) == set(), (a, b)
    # ... while the equal-size bound, scale 2, would drop the smaller of the last pair: hence 1.5
    assert dropped(big, half, scale=2.0) == {1}


def test_overlap_rule_never_joins_two_true_markers_seen_from_the_approach():
    """The geometric claim behind OverlapParams, on the default camera: the 8 markers of the default and the
    shipped runway layouts (5 m every 40 m, 3 m every 30 m, 8 m every 120 m) rasterised as the detector's blobs,
    from 0.7-40 m high and 5-300 m short of the first pair, pitch -6..12 deg, yaw 0 and 15 deg, roll 0 and 20 deg:
    of the markers wholly in the image the rule at its defaults never drops one.  (With its semi-minor floor at 0
    it would, on grazing views: far markers there are 1 px lines.)"""
    import dataclasses

    import cv2

    from sim.frames import R_body_to_level
    from sim.scenario import load_scenario
    from vision.camera_model import PinholeCamera
    from vision.detector import MarkerDetection, OverlapParams, _blob_ellipses, _overlapping, _pieces_of_one_marker
    from vision.layout import MarkerLayout
    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    default = load_scenario(None)
    cam = PinholeCamera.from_params(default.camera)
    ring = np.linspace(0.0, 2.0 * np.pi, 120, endpoint=False)

    def blob(centre_m, diameter_m, *, R, p):
        pts = np.column_stack([centre_m[0] + 0.5 * diameter_m * np.cos(ring),
                               centre_m[1] + 0.5 * diameter_m * np.sin(ring), np.zeros_like(ring)])
        uv, front = cam.project(pts, R_cam_to_runway=R, p_cam_runway_m=p)
        if not front.all() or not cam.in_image(uv, margin_px=2.0).all():
            return None
        full = np.zeros((cam.height_px, cam.width_px), np.uint8)
        cv2.fillPoly(full, [np.rint(uv).astype(np.int32)], 1)
        x, y, w, h = cv2.boundingRect(full)
        return (x, y, full[y:y + h, x:x + w].copy()) if w > 2 and h > 2 else None

    params, checked, thin, same = OverlapParams(), 0, 0, 0
    for runway in (default.runway, load_scenario(root / "scenarios/short_runway.toml").runway,
                   load_scenario(root / "scenarios/c172p.toml").runway):
        layout = MarkerLayout.from_runway(dataclasses.replace(runway, markers=8))
        first_x_m = min(m.p_runway_m[0] for m in layout.markers)
        for height_m in (0.7, 1.5, 3.0, 10.0, 40.0):
            for short_m in (5.0, 20.0, 60.0, 150.0, 300.0):
                for pitch_deg, yaw_deg, roll_deg in ((-6.0, 0.0, 0.0), (0.0, 15.0, 0.0), (6.0, 0.0, 20.0),
                                                     (12.0, 15.0, 20.0)):
                    R, p = cam.pose_in_runway(
                        R_body_to_runway=R_body_to_level(roll_rad=math.radians(roll_deg),
                                                         pitch_rad=math.radians(pitch_deg),
                                                         yaw_rad=math.radians(yaw_deg)),
                        p_body_runway_m=np.array([first_x_m - short_m, 0.0, -height_m]))
                    seen = [(m.color, b) for m in layout.markers
                            if (b := blob(m.p_runway_m, m.diameter_m, R=R, p=p)) is not None]
                    found = [MarkerDetection(color=c, u_px=0.0, v_px=0.0, radius_px=1.0, score=1.0 - 0.1 * k)
                             for k, (c, _) in enumerate(seen)]
                    by_id = {id(d): b for d, (_, b) in zip(found, seen)}
                    ellipses = _blob_ellipses(found, blobs=by_id)
                    assert not _overlapping(found, ellipses=ellipses, scale=params.scale,
                                            min_semi_minor_px=params.min_semi_minor_px), (runway, height_m, short_m)
                    assert not _pieces_of_one_marker(found, ellipses=ellipses, scale=params.same_color_scale,
                                                     min_semi_minor_px=params.min_semi_minor_px,
                                                     thin_scale=params.thin_piece_scale,
                                                     score_margin=params.piece_score_margin)
                    same += sum(a.color == b.color for k, a in enumerate(found) for b in found[k + 1:])
                    checked += len(found) * (len(found) - 1) // 2
                    thin += len(_overlapping(found, ellipses=ellipses, scale=params.scale, min_semi_minor_px=0.0))
    # measured: 3756 pairs seen (502 of one colour), 180 detections the rule would drop with no floor
    assert checked > 1000 and same > 100 and thin > 0


def test_pieces_of_one_marker_are_one_detection():
    """OverlapParams.same_color_scale: a marker cut in two by an occluder's band is one detection, its larger
    piece; two markers of one colour as far apart as the layout puts them both stay, and so do two colours.  A thin
    piece (semi-minor under min_semi_minor_px) is dropped only within thin_piece_scale (2) of the larger's ellipse:
    a 1 px sliver of its colour 1.5 radii from a disc goes, one 2.5 radii away stays (where a far flat marker beside
    a round ghost lies), though same_color_scale would take it.  Item 29 (piece_score_margin 0.1): where the
    smaller scores more than 0.1 above the larger, the larger goes instead; 0.05 above, the smaller still goes."""
    import cv2

    from vision.detector import MarkerDetection, _blob_ellipses, _pieces_of_one_marker

    def pieces(blobs, *, colors, thin_scale=2.0, scores=None):
        """Which of the detections (by index) with these blobs, colours and scores (0.5 each by default) the rule
        drops."""
        found = [MarkerDetection(color=c, u_px=0.0, v_px=0.0, radius_px=5.0, score=score)
                 for c, score in zip(colors, scores or (0.5,) * len(colors))]
        ellipses = _blob_ellipses(found, blobs={id(d): b for d, b in zip(found, blobs)})
        out = _pieces_of_one_marker(found, ellipses=ellipses, scale=3.0, min_semi_minor_px=2.0, thin_scale=thin_scale,
                                    score_margin=0.1)
        return {k for k, d in enumerate(found) if id(d) in out}

    disc = np.zeros((200, 320), np.uint8)
    cv2.circle(disc, (160, 100), 20, 1, thickness=-1)
    disc[:, 163:171] = 0                              # an occluder's band 8 px wide, right of the centre
    n, labels, stats, _ = cv2.connectedComponentsWithStats(disc)
    parts = [(int(stats[i, 0]), int(stats[i, 1]),
              (labels[stats[i, 1]:stats[i, 1] + stats[i, 3], stats[i, 0]:stats[i, 0] + stats[i, 2]] == i)
              .astype(np.uint8)) for i in range(1, n)]
    assert len(parts) == 2
    smaller = min(range(2), key=lambda k: int(parts[k][2].sum()))
    assert pieces(parts, colors=("blue", "blue")) == {smaller}
    assert pieces(parts, colors=("blue", "green")) == set()
    for lead, dropped in ((0.2, 1 - smaller), (0.05, smaller)):       # the smaller piece scoring ``lead`` more
        scores = tuple(0.5 + (lead if k == smaller else 0.0) for k in range(2))
        assert pieces(parts, colors=("blue", "blue"), scores=scores) == {dropped}
    # two blue markers of 20 px, 8 radii apart (the layout's closest on the grid of views is 7.1)
    far = [_ellipse_blob(centre=(60, 100), axes=(20, 20), canvas=(200, 400)),
           _ellipse_blob(centre=(220, 100), axes=(20, 20), canvas=(200, 400))]
    assert pieces(far, colors=("blue", "blue")) == set()
    for centre_x, dropped in ((130, True), (150, False)):   # the disc's centre at x = 100, radius 20 px
        canvas = np.zeros((200, 320), np.uint8)
        canvas[99, centre_x - 6:centre_x + 7] = 1     # a 13 x 1 px sliver: moment semi-minor 0.6 px
        sliver = (centre_x - 6, 99, canvas[99:100, centre_x - 6:centre_x + 7].copy())
        blobs = [_ellipse_blob(centre=(100, 100), axes=(20, 20), canvas=(200, 320)), sliver]
        assert pieces(blobs, colors=("blue", "blue")) == ({1} if dropped else set())
        assert pieces(blobs, colors=("blue", "blue"), thin_scale=3.0) == {1}
        assert pieces(blobs, colors=("blue", "green")) == set()


def test_a_marker_near_a_larger_poorer_detection_of_its_colour_is_not_its_piece():
    """OverlapParams.piece_score_margin (Detector item 29): a dull red disc of 45 px (140 / 95 / 90 DN on a 110 DN
    floor: it passes as a red detection of score 0.69, as a red lens ghost or a box of the hue does) and a red
    paint disc of 15 px 100 px from its centre, within 3 of its radii (score 1.0).  The small disc stays, at its
    centre, and the larger goes as the piece; with the margin at inf (the rule off) the marker goes as the
    larger's piece."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    P = DetectorParams()
    on = MarkerDetector()
    off = MarkerDetector(params=dataclasses.replace(P, overlap=dataclasses.replace(P.overlap,
                                                                                  piece_score_margin=math.inf)))
    floor = np.array([110.0, 110.0, 110.0], np.float32)
    for seed in range(3):
        rng = np.random.default_rng(seed)
        img = np.repeat(floor[0] + rng.normal(0.0, 2.0, (480, 640, 1)).astype(np.float32), 3, axis=2)
        for paint, centre, radius_px in (((140.0, 95.0, 90.0), (220.0, 240.0), 45.0),
                                         ((200.0, 40.0, 40.0), (320.0, 240.0), 15.0)):
            img = _painted(img, floor=floor, paint=paint, cov=_disc_coverage(centre, radius_px)[..., None])
        img = np.clip(np.rint(img), 0, 255).astype(np.uint8)
        dets, rejected = on.detect_with_rejections(img)
        # measured: one red detection at (320.0, 240.0), semi-major 16.2 px, score 1.0
        assert [d.color for d in dets] == ["red"] and rejected.get("piece") == 1, (dets, rejected)
        assert math.hypot(dets[0].u_px - 320.0, dets[0].v_px - 240.0) < 0.2 and dets[0].score > 0.9, dets
        dets, rejected = off.detect_with_rejections(img)
        assert [(d.color, round(d.u_px)) for d in dets] == [("red", 220)] and rejected.get("piece") == 1, dets


def _outline_spread(mask: np.ndarray, smooth_fraction: float | None = None) -> float:
    """outline_radius_spread of a 0/1 mask's blob, smoothed as OutlineShapeParams smooths it by default."""
    import cv2

    from vision.detector import EllipticalOutlineParams, _moment_ellipse, outline_radius_spread
    if smooth_fraction is None:
        smooth_fraction = EllipticalOutlineParams().outline.smooth_fraction
    cnt = max(cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)[0], key=len)
    x, y, w, h = cv2.boundingRect(cnt)
    return outline_radius_spread(cnt, ellipse=_moment_ellipse(cv2.moments(mask[y:y + h, x:x + w], True)),
                                 origin=(x, y), smooth_fraction=smooth_fraction)


def _parallelogram_mask(*, w: float, h: float, angle_deg: float, shear: float) -> np.ndarray:
    """A (100, 100) 0/1 mask: a w x h rectangle sheared by ``shear`` along x and turned by ``angle_deg``, centred."""
    import cv2
    m = np.zeros((100, 100), np.uint8)
    corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]], np.float64) / 2.0
    corners[:, 0] += shear * corners[:, 1]
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    cv2.fillPoly(m, [np.rint(corners @ np.array([[c, s], [-s, c]]) + 50.0).astype(np.int32)], 1)
    return m


def test_outline_radius_spread_tells_every_view_of_a_disc_from_a_square():
    """The moment ellipse is affine-covariant: a pixelised ellipse of any axes and angle keeps its outline on it
    (spread under 0.07 from 3 px semi-minor up), a rectangle or parallelogram of any aspect does not (0.10 and up,
    its corners at 1.22 of the radius), nor a half disc.  With the default smoothing (measured: ellipses
    0.006-0.065, boxes 0.104-0.109, the half disc 0.132; unsmoothed 0.012-0.065, 0.111-0.116, 0.136)."""
    import cv2
    for a, b, ang in [(10, 10, 0), (20, 8, 30), (30, 20, 70), (12, 4, 10), (8, 3, 0), (40, 6, 135)]:
        m = np.zeros((100, 100), np.uint8)
        cv2.ellipse(m, (50, 50), (a, b), ang, 0, 360, 1, thickness=-1)
        assert _outline_spread(m) < 0.07, (a, b, ang, _outline_spread(m))
    for w, h, ang, shear in [(20, 20, 0, 0.0), (30, 12, 30, 0.0), (24, 24, 45, 0.7), (12, 20, 20, -0.5)]:
        m = _parallelogram_mask(w=w, h=h, angle_deg=ang, shear=shear)
        assert _outline_spread(m) > 0.10, (w, h, ang, shear, _outline_spread(m))
    m = np.zeros((100, 100), np.uint8)
    cv2.ellipse(m, (50, 50), (20, 12), 0, 0, 180, 1, thickness=-1)
    assert _outline_spread(m) > 0.10


def test_outline_corner_amplitude_tells_every_view_of_a_square_from_a_disc_ragged_or_not():
    """outline_corner_amplitude (Detector item 25): in the frame where the moment ellipse is a unit circle every
    view of a square is a square again, so rectangles and parallelograms of any aspect, angle and shear keep their
    4-cycle amplitude (measured 0.138-0.142) over the 0.10 limit; pixelised ellipses stay at 0.002-0.022, and a disc
    whose radius bulges by 8 % at each of the harmonics 5-9 at 0.002-0.006, though its spread (0.11-0.12) is past a
    square's."""
    import cv2

    from vision.detector import EllipticalOutlineParams, _moment_ellipse, outline_corner_amplitude
    limit = EllipticalOutlineParams().large_max_corner_amplitude

    def amplitude(m: np.ndarray) -> float:
        cnt = max(cv2.findContours(m, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)[0], key=len)
        x, y, w, h = cv2.boundingRect(cnt)
        return outline_corner_amplitude(cnt, ellipse=_moment_ellipse(cv2.moments(m[y:y + h, x:x + w], True)),
                                        origin=(x, y))

    for a, b, ang in [(10, 10, 0), (20, 8, 30), (30, 20, 70), (12, 4, 10), (40, 6, 135)]:
        m = np.zeros((100, 100), np.uint8)
        cv2.ellipse(m, (50, 50), (a, b), ang, 0, 360, 1, thickness=-1)
        assert amplitude(m) < 0.03, (a, b, ang, amplitude(m))
    for w, h, ang, shear in [(20, 20, 0, 0.0), (30, 12, 30, 0.0), (24, 24, 45, 0.7), (12, 20, 20, -0.5), (40, 16, 80, 0.3)]:
        m = _parallelogram_mask(w=w, h=h, angle_deg=ang, shear=shear)
        assert 0.12 <= amplitude(m) <= 0.16 and amplitude(m) > limit, (w, h, ang, shear, amplitude(m))
    yy, xx = np.mgrid[0:100, 0:100] + 0.5
    theta = np.arctan2(yy - 50.0, xx - 50.0)
    for seed in range(4):
        phases = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, 5)
        radius = 30.0 * (1.0 + 0.08 * sum(np.cos(k * theta + ph) for k, ph in zip(range(5, 10), phases)))
        m = (np.hypot(xx - 50.0, yy - 50.0) <= radius).astype(np.uint8)
        assert amplitude(m) < 0.02 and _outline_spread(m) > 0.09, (seed, amplitude(m), _outline_spread(m))


def _dark_disc_and_box(*, seed: int, paint: tuple[float, float, float] = (25.0, 34.0, 27.0),
                       box: bool = True, disc_radius_px: float = 20.0, edge_jitter_px: float = 0.0,
                       edge_bumps: float = 0.0) -> np.ndarray:
    """An under-exposed floor (30 DN, noise 1 DN) with a dark green paint disc of ``disc_radius_px`` at (220, 240)
    and (``box``) a parallelogram of 20 px discs' area in the same paint at (420, 240) (an occluder box seen
    obliquely), 4x4 supersampled.  Their raw chroma, by default 9 levels over a floor of 0 (its noise common to the
    channels), lies between 0.75 and 1 of BlobParams.min_raw_contrast_dn.  ``edge_jitter_px``: the disc's radius
    varies by that standard deviation from pixel to pixel (a ragged edge); ``edge_bumps``: it varies round the disc
    by the harmonics 5-9 of the angle, each of that relative amplitude, at random phases (an edge that noise and a
    threshold have made ragged over several pixels)."""
    rng = np.random.default_rng(seed)
    floor = np.array([30.0, 30.0, 30.0], np.float32)
    img = floor + rng.normal(0.0, 1.0, (480, 640, 1)).astype(np.float32)
    if edge_bumps > 0.0:
        phases = rng.uniform(0.0, 2.0 * math.pi, 5)

        def radius(x, y):
            theta = np.arctan2(y - 240.0, x - 220.0)
            return disc_radius_px * (1.0 + edge_bumps * sum(np.cos(k * theta + ph) for k, ph in zip(range(5, 10),
                                                                                               phases)))
        shapes = [_coverage(lambda x, y: np.hypot(x - 220.0, y - 240.0) <= radius(x, y))]
    elif edge_jitter_px > 0.0:
        jitter = rng.normal(0.0, edge_jitter_px, (480, 640)).astype(np.float32)
        shapes = [_coverage(lambda x, y: np.hypot(x - 220.0, y - 240.0)
                            <= disc_radius_px + jitter[y.astype(int), x.astype(int)])]
    else:
        shapes = [_disc_coverage((220.0, 240.0), disc_radius_px)]
    if box:
        shapes.append(_parallelogram_coverage((420.0, 240.0), 20.0))
    for cov in shapes:
        img = _painted(img, floor=floor, paint=paint, cov=cov[..., None])
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_large_blob_with_an_elliptical_outline_needs_fewer_noise_sigmas():
    """EllipticalOutlineParams: in a dark frame the raw-chroma noise term sets the contrast floor; a dark green disc
    whose contrast lies under it (at 4 sigmas) but above 3 sigmas is found by its elliptical outline, and not with
    the rule off; a parallelogram of the same paint and area is not found (its outline's spread), though it would
    be with the spread limit lifted."""
    import dataclasses

    from vision.detector import DetectorParams, EllipticalOutlineParams, MarkerDetector, OutlineShapeParams
    P = DetectorParams()

    def with_outline(outline):
        return MarkerDetector(params=dataclasses.replace(P, blob=dataclasses.replace(P.blob, elliptical=outline)))

    off = with_outline(EllipticalOutlineParams(contrast_noise_k=P.blob.contrast_noise_k))
    no_spread_limit = with_outline(EllipticalOutlineParams(outline=OutlineShapeParams(max_radius_spread=1.0)))
    for seed in range(3):
        img = _dark_disc_and_box(seed=seed)
        dets = MarkerDetector().detect(img)
        # measured: one green detection at (220.0, 240.0), semi-major 20.2-20.3 px
        assert [d.color for d in dets] == ["green"], dets
        assert math.hypot(dets[0].u_px - 220.0, dets[0].v_px - 240.0) < 0.1
        assert abs(dets[0].radius_px - 20.0) < 1.0
        dets, rejected = off.detect_with_rejections(img)
        assert dets == [] and rejected.get("contrast") == 2, (dets, rejected)
        assert sorted(round(d.u_px) for d in no_spread_limit.detect(img)) == [220, 420]


def test_elliptical_outline_needs_two_noise_sigmas_not_three():
    """EllipticalOutlineParams.contrast_noise_k = 2 (3 until the twenty-eighth session): the dark green disc of
    ``_dark_disc_and_box`` with a raw chroma of 6 levels (paint 27 / 33 / 28 DN on 30), between 2 and 3 sigmas of
    the raw floor, is found at its centre, and not at 3 sigmas."""
    import dataclasses

    from vision.detector import DetectorParams, EllipticalOutlineParams, MarkerDetector
    P = DetectorParams()
    three = MarkerDetector(params=dataclasses.replace(P, blob=dataclasses.replace(
        P.blob, elliptical=EllipticalOutlineParams(contrast_noise_k=3.0))))
    for seed in range(3):
        img = _dark_disc_and_box(seed=seed, paint=(27.0, 33.0, 28.0), box=False)
        (d,) = MarkerDetector().detect(img)        # measured at (220.0, 240.0), semi-major 19.9 px
        assert d.color == "green" and math.hypot(d.u_px - 220.0, d.v_px - 240.0) < 0.1, d
        dets, rejected = three.detect_with_rejections(img)
        assert dets == [] and rejected.get("contrast") == 1, (dets, rejected)


def test_elliptical_outline_spread_is_of_the_smoothed_radius():
    """OutlineShapeParams.smooth_fraction (Detector item 17): a dark green disc of 12 px whose edge
    is ragged (its radius jitters by 2 px from pixel to pixel, as a chroma threshold through a noisy soft edge
    cuts it) has an outline radius spread around the limit of 0.09 (masks of such discs: 0.087-0.102); the moving
    mean over 0.04 of the outline takes most of the jitter out (0.056-0.072), and the disc is found near its
    centre; with the smoothing off it fails the contrast test.  Squares and parallelograms keep a smoothed spread
    over 0.10 (``test_outline_radius_spread_tells_every_view_of_a_disc_from_a_square``)."""
    import dataclasses

    from vision.detector import DetectorParams, EllipticalOutlineParams, MarkerDetector, OutlineShapeParams
    P = DetectorParams()
    off = MarkerDetector(params=dataclasses.replace(P, blob=dataclasses.replace(
        P.blob, elliptical=EllipticalOutlineParams(outline=OutlineShapeParams(smooth_fraction=0.0),
                                                   large_min_fill=math.inf))))   # item 25 would take it
    for seed in range(4):
        img = _dark_disc_and_box(seed=seed, box=False, disc_radius_px=12.0, edge_jitter_px=2.0)
        (d,) = MarkerDetector().detect(img)        # measured 0.2-0.5 px from (220, 240), radius 12.6-13.0 px
        assert d.color == "green" and math.hypot(d.u_px - 220.0, d.v_px - 240.0) < 1.0, d
        dets, rejected = off.detect_with_rejections(img)
        assert dets == [] and rejected.get("contrast") == 1, (dets, rejected)


def test_large_blob_with_a_ragged_outline_and_no_corners_needs_fewer_noise_sigmas():
    """EllipticalOutlineParams.large (Detector item 25): the dark green disc of ``_dark_disc_and_box`` whose edge
    bulges by 8-10 % over the angle's harmonics 5-9 (outline spread 0.10-0.13 of its paint's coverage, over item
    17's 0.09) is found at its centre by the looser spread limit for blobs of 400 px and more, and lost without it;
    the parallelogram of the same paint beside it has a spread of 0.10 too, but its corners (outline_corner_amplitude
    0.13-0.14, the disc's 0.002-0.011) keep it out, and it is found once the corner limit is lifted."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    P = DetectorParams()

    def with_large(**changes):
        return MarkerDetector(params=dataclasses.replace(P, blob=dataclasses.replace(
            P.blob, elliptical=dataclasses.replace(P.blob.elliptical, **changes))))

    off, cornered = with_large(large_min_fill=math.inf), with_large(large_max_corner_amplitude=1.0)
    for amplitude, seed in ((0.08, 0), (0.08, 1), (0.1, 2), (0.1, 3)):
        img = _dark_disc_and_box(seed=seed, edge_bumps=amplitude)
        (d,) = MarkerDetector().detect(img)        # measured 0.1-0.3 px from (220, 240), semi-major 21-22 px
        assert d.color == "green" and math.hypot(d.u_px - 220.0, d.v_px - 240.0) < 0.5, d
        assert abs(d.radius_px - 21.5) < 1.0, d
        dets, rejected = off.detect_with_rejections(img)
        assert dets == [] and rejected.get("contrast") == 2, (dets, rejected)
        assert sorted(round(d.u_px) for d in cornered.detect(img)) == [220, 420]


def test_elliptical_outline_grants_fewer_sigmas_against_a_noisy_surround_too():
    """EllipticalOutlineParams.local_noise_relief (Detector item 28): a smooth green paint disc of 20 px (60 -/+ 10
    DN on a 60 DN floor, noise 1 DN) inside a 120 px square of colour noise (9 DN per channel) passes the frame's
    noise test at BlobParams.contrast_noise_k and fails its surround's; its elliptical outline grants the fewer
    sigmas there as well, and it is found at its centre.  With the relief off it is rejected as ``local_noise``
    and nothing is found; the noise square alone gives no detection either way."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    P = DetectorParams()
    off = MarkerDetector(params=dataclasses.replace(P, blob=dataclasses.replace(
        P.blob, elliptical=dataclasses.replace(P.blob.elliptical, local_noise_relief=False))))
    on = MarkerDetector()
    yy, xx = np.mgrid[0:480, 0:640]
    square = (np.abs(xx - 320) < 60) & (np.abs(yy - 240) < 60)
    cov = _disc_coverage((320.0, 240.0), 20.0)[..., None]
    for seed in range(3):
        rng = np.random.default_rng(seed)
        floor = 60.0 + rng.normal(0.0, 1.0, (480, 640, 3)).astype(np.float32)
        noisy = floor.copy()
        noisy[square] += rng.normal(0.0, 9.0, (int(square.sum()), 3)).astype(np.float32)
        paint = np.array([50.0, 70.0, 50.0], np.float32) + (floor - 60.0)      # the paint covers the noise
        img, plain = (np.clip(np.rint(f), 0, 255).astype(np.uint8)
                      for f in (noisy * (1.0 - cov) + paint * cov, noisy))
        (d,) = on.detect(img)                       # measured 0.12-0.17 px from (320, 240), semi-major 20.7-21.1 px
        assert d.color == "green" and math.hypot(d.u_px - 320.0, d.v_px - 240.0) < 0.5, d
        assert abs(d.radius_px - 21.0) < 1.0, d
        dets, rejected = off.detect_with_rejections(img)
        assert dets == [] and rejected.get("local_noise") == 1, (dets, rejected)
        assert on.detect(plain) == [] and off.detect(plain) == []


def _red_ghost_on_a_shadow_edge(*, seed: int, paint: bool) -> np.ndarray:
    """A floor (100 DN, noise 2 DN) whose part right of x = 338.2 (0.7 of the disc's radius past its centre) is
    sunlit (+40 DN), with either a soft red lens ghost of 26 px at (320, 240) (the generator's logistic profile,
    adding (80, 11, 10) DN at its centre) or a red paint disc (4x4 supersampled coverage) in its place."""
    rng = np.random.default_rng(seed)
    lit = _coverage(lambda x, y: x >= 320.0 + 0.7 * 26.0)
    img = np.repeat((100.0 + 40.0 * lit)[..., None] + rng.normal(0.0, 2.0, (480, 640, 1)).astype(np.float32), 3, axis=2)
    if paint:
        cov = _disc_coverage((320.0, 240.0), 26.0)
        img = img * (1.0 - cov[..., None]) + np.array([190.0, 45.0, 40.0], np.float32) * cov[..., None]
    else:
        img += _logistic_ghost((320.0, 240.0), 26.0)[..., None] * np.array([80.0, 11.0, 10.0], np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("growth, test_off, reason", [
    (False, "max_min_lift_over_ring_median_dn", "lift"),
    (True, "grown_lift_median_dn", "grown_light"),
])
def test_red_ghost_whose_ring_reaches_into_sunlight_is_light_not_paint(growth, test_off, reason):
    """A red ghost over a shadow's edge: the sunlit quarter of its ring lifts the ring's mean and its upper
    quartile above the ghost's min channel, so the mean lift and the q75 test let it through; its median min
    channel still stands 4-5 above the ring's median.  With growth off the calibrated mask's blob is judged
    (BlobParams.max_min_lift_over_ring_median_dn); with growth on the loose mask takes in the ghost's halo and the
    grown blob passes HysteresisParams' darkening test, but it is light with no darker part that passes as paint
    (BlobParams.grown_lift_median_dn).  Either way no marker, with ``test_off`` a red detection; the paint disc in
    its place is found."""
    import dataclasses

    from vision.detector import DetectorParams, HysteresisParams, MarkerDetector
    params = DetectorParams() if growth else dataclasses.replace(DetectorParams(),
                                                                 hysteresis=HysteresisParams(enabled=False))
    # the faint and pale tests off too: they catch it as well
    without = MarkerDetector(params=dataclasses.replace(params, blob=dataclasses.replace(
        params.blob, faint_margin=0.0, pale_margin=0.0, **{test_off: math.inf})))
    detector = MarkerDetector(params=params)
    for seed in range(3):
        ghost = _red_ghost_on_a_shadow_edge(seed=seed, paint=False)
        assert [d.color for d in without.detect(ghost)] == ["red"]
        dets, rejected = detector.detect_with_rejections(ghost)
        assert dets == [] and rejected.get(reason) == 1, (dets, rejected)
        paint = detector.detect(_red_ghost_on_a_shadow_edge(seed=seed, paint=True))
        assert [d.color for d in paint] == ["red"]
        assert math.hypot(paint[0].u_px - 320.0, paint[0].v_px - 240.0) < 0.3


def _red_paint_on_a_pink_ghost(*, seed: int, paint: bool, offset_px: float) -> np.ndarray:
    """A gray floor (120 DN, noise 2 DN), a red paint disc of 24 px at (330, 250) (4x4 supersampled coverage) if
    ``paint``, and over it a soft pink lens ghost of 40 px (the generator's logistic profile, adding (90, 45, 40)
    DN at its centre) centred ``offset_px`` up and to the left of the disc's centre along the diagonal."""
    rng = np.random.default_rng(seed)
    img = np.full((480, 640, 3), 120.0, np.float32) + rng.normal(0.0, 2.0, (480, 640, 1)).astype(np.float32)
    if paint:
        cov = _disc_coverage((330.0, 250.0), 24.0)
        img = img * (1.0 - cov[..., None]) + np.array([190.0, 45.0, 40.0], np.float32) * cov[..., None]
    c = offset_px / math.sqrt(2.0)
    img += _logistic_ghost((330.0 - c, 250.0 - c), 40.0)[..., None] * np.array([90.0, 45.0, 40.0], np.float32)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def test_marker_merged_with_a_pink_ghost_in_a_grown_blob_is_its_darker_part():
    """A red marker under a pink ghost's flank: the loose mask grows the marker into the ghost, and the merged
    blob passes every test, centred between the two.  Its median min channel stands above its ring's
    (BlobParams.grown_lift_median_dn): it stands only as its darker min-channel class, the paint, which is found
    where the marker is and at its size.  (The ghost alone fails the contrast test, with or without it.)"""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    params = DetectorParams()
    without = MarkerDetector(params=dataclasses.replace(params, blob=dataclasses.replace(
        params.blob, grown_lift_median_dn=math.inf)))
    detector = MarkerDetector(params=params)
    for seed in range(3):
        for offset_px in (25.0, 35.0):
            img = _red_paint_on_a_pink_ghost(seed=seed, paint=True, offset_px=offset_px)
            merged = without.detect(img)
            # measured: the merged blob 14-20 px off the marker, semi-major 44-50 px
            assert [d.color for d in merged] == ["red"]
            assert math.hypot(merged[0].u_px - 330.0, merged[0].v_px - 250.0) > 10.0 and merged[0].radius_px > 40.0
            dets = detector.detect(img)
            # measured: within 0.6 px, semi-major 24.1 px
            assert [(d.color, d.source) for d in dets] == [("red", "merged")], dets
            assert math.hypot(dets[0].u_px - 330.0, dets[0].v_px - 250.0) < 1.0
            assert dets[0].radius_px == pytest.approx(24.0, abs=1.0)
            assert detector.detect(_red_paint_on_a_pink_ghost(seed=seed, paint=False, offset_px=offset_px)) == []


def _red_disc_at_the_floor(*, seed: int, paint: bool, ghost_red_dn: float = 54.0) -> np.ndarray:
    """A gray floor (120 DN, noise 2 DN) with, at (320, 240) and 26 px, either a soft lens ghost of pure red light
    (the generator's logistic profile, adding ``ghost_red_dn`` of red only, so no channel's level drops or rises but
    red's) or a faded red paint disc (122, 102, 99) DN (4x4 supersampled coverage): both near the contrast floor."""
    return _red_ghost_or_paint(seed=seed, paint=paint, ghost_rgb=(ghost_red_dn, 0.0, 0.0),
                               paint_rgb=(122.0, 102.0, 99.0))


def test_red_blob_near_the_contrast_floor_must_absorb():
    """Red discs whose ring contrast lies near the floor (20): ghosts of red light, whose min channel stands at its
    ring's level (seeds 0-1 measured contrasts 21.9-22.0 and 24.7), and faded paint, whose min channel lies 20 below
    (contrast 20.1-20.2).  Where the chroma barely passes (within BlobParams.faint_margin) paint must absorb
    faint_min_absorbed_dn; within pale_margin it must absorb at all (pale_min_absorbed_dn).  The ghosts are light
    with no darker part, no marker; with both margins 0 (off) they are red detections, with pale_margin 0 only the
    weaker one is caught.  The paint is found either way."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    params = DetectorParams()

    def with_margins(**margins) -> MarkerDetector:
        return MarkerDetector(params=dataclasses.replace(params, blob=dataclasses.replace(params.blob, **margins)))

    off, faint_only, detector = with_margins(faint_margin=0.0, pale_margin=0.0), with_margins(pale_margin=0.0), \
        MarkerDetector(params=params)
    for seed in range(3):
        weak, strong = (_red_disc_at_the_floor(seed=seed, paint=False, ghost_red_dn=g) for g in (54.0, 60.0))
        for ghost in (weak, strong):
            assert [d.color for d in off.detect(ghost)] == ["red"]
            dets, rejected = detector.detect_with_rejections(ghost)
            assert dets == [] and rejected.get("light") == 1, (dets, rejected)
        assert faint_only.detect(weak) == [] and [d.color for d in faint_only.detect(strong)] == ["red"]
        paint = _red_disc_at_the_floor(seed=seed, paint=True)
        for found in (detector.detect(paint), off.detect(paint)):
            assert [d.color for d in found] == ["red"]
            assert math.hypot(found[0].u_px - 320.0, found[0].v_px - 240.0) < 0.3


def _overexposed_frame(*, with_green: bool) -> np.ndarray:
    """A gray floor (linear albedo 0.22) with light blue paint (0.08 / 0.40 / 0.60) at (220, 120) and, if
    ``with_green``, green paint (0.05 / 0.30 / 0.07) at (90, 120), three times over-exposed in linear light: the
    blue reads cyan, G and B clipped ([134, 254, 253]), the green keeps its B far from the clip ([109, 245, 127]);
    1 level of noise."""
    from tests.photo_synth import linear_to_srgb

    H, W = 240, 320
    yy, xx = np.mgrid[0:H, 0:W].astype(np.float64)
    albedo = np.full((H, W, 3), 0.22)

    def disc(cx: float, cy: float) -> np.ndarray:
        return (xx - cx) ** 2 + ((yy - cy) / 0.8) ** 2 <= 20.0 ** 2

    if with_green:
        albedo[disc(90, 120)] = (0.05, 0.30, 0.07)
    albedo[disc(220, 120)] = (0.08, 0.40, 0.60)
    noise = np.random.default_rng(5).normal(0.0, 1.0, (H, W, 3))
    return np.clip(linear_to_srgb(np.clip(3.0 * albedo, 0.0, 1.0)) * 255.0 + noise, 0, 255).round().astype(np.uint8)


def test_cyan_clipped_blob_is_blue_where_a_green_marker_shows_green_paint_does_not_clip_blue():
    """Over-exposed light blue paint clips G and B alike and its hue (cyan) falls in green's range: read as a second
    green beside the green marker.  That marker's B stays unclipped under the same exposure, so green paint does not
    clip B here and the cyan blob is relabelled blue.  Alone in the frame (no green to witness the exposure) it stays
    green: a cyan-clipped blob alone could be either paint."""
    import dataclasses

    from vision.detector import MarkerDetector
    on = MarkerDetector()
    off = MarkerDetector(params=dataclasses.replace(on.params, blob=dataclasses.replace(
        on.params.blob, clipped_pair_min_frac=2.0)))
    both = _overexposed_frame(with_green=True)
    found, rejected = on.detect_with_rejections(both)
    by_colour = {d.color: d for d in found}
    assert sorted(by_colour) == ["blue", "green"] and len(found) == 2
    assert abs(by_colour["blue"].u_px - 220.5) < 1.0 and abs(by_colour["blue"].v_px - 120.5) < 1.0
    assert abs(by_colour["green"].u_px - 90.5) < 1.0
    assert rejected.get("relabelled_clipped") == 1
    assert sorted(d.color for d in off.detect(both)) == ["green", "green"]
    alone = on.detect(_overexposed_frame(with_green=False))
    assert [d.color for d in alone] == ["green"] and abs(alone[0].u_px - 220.5) < 1.0


def test_a_second_blob_on_the_same_marker_does_not_witness_the_exposure():
    """_relabelled_by_clipping relabels a blob that clips both paints' channels only where another detection of its
    colour, on another marker, leaves the other paint's channel unclipped.  A blue blob clipping G and B ([60, 255,
    255]) beside a second blue blob whose G is unclipped: 6 px from its centre, inside its 10 px semi-major (its
    own rim), it stays blue; 40 px away (another blue marker), it is relabelled green."""
    from vision.detector import BlobParams, MarkerDetection, _relabelled_by_clipping

    img = np.full((100, 120, 3), 128, np.uint8)
    yy, xx = np.mgrid[0:100, 0:120]
    img[(xx - 40) ** 2 + (yy - 50) ** 2 <= 10 ** 2] = (60, 255, 255)
    for witness_u in (40.0, 80.0):
        img_w = img.copy()
        rim = (xx - witness_u) ** 2 + (yy - 56) ** 2 <= 4 ** 2
        img_w[rim] = (60, 150, 250)                      # the witness: G unclipped
        clipped = MarkerDetection(color="blue", u_px=40.0, v_px=50.0, radius_px=10.0, score=0.9)
        witness = MarkerDetection(color="blue", u_px=witness_u, v_px=56.0, radius_px=4.0, score=0.5)
        disc = ((xx - 40) ** 2 + (yy - 50) ** 2 <= 10 ** 2) & ~rim
        x_w = int(witness_u) - 4
        blobs = {id(clipped): (30, 40, disc[40:61, 30:51].astype(np.uint8)),
                 id(witness): (x_w, 52, rim[52:61, x_w:x_w + 9].astype(np.uint8))}
        counted = []
        out = _relabelled_by_clipping([clipped, witness], img=img_w, blobs=blobs, params=BlobParams(),
                                      count=counted.append)
        expected = "blue" if witness_u == 40.0 else "green"
        assert [d.color for d in out] == [expected, "blue"], (witness_u, out)
        assert counted == ([] if expected == "blue" else ["relabelled_clipped"]), counted


def _under_a_red_ghost(*, patch: str, ghost_rgb=(1.0, 0.15, 0.08), ghost_level: float = 0.2) -> np.ndarray:
    """A gray floor (linear albedo 0.22) with a red marker at (80, 170) and, at (210, 110), a ground disc of 20 px
    seen at 49 degrees of ``"blue"`` paint (0.04 / 0.10 / 0.35), ``"green"`` paint (0.05 / 0.30 / 0.07),
    ``"yellow"`` paint (0.45 / 0.38 / 0.03), ``"light"`` (blue light added, +0.03 / 0.06 / 0.3) or ``"nothing"``,
    under a soft disc of lens-flare light (``ghost_level`` x ``ghost_rgb``, radius 45 px) centred on it, in linear
    light; 1 level of noise."""
    yy, xx, albedo = _floor_with_a_red_marker()
    disc = (xx - 210) ** 2 + ((yy - 110) / 0.75) ** 2 <= 20.0 ** 2
    light = np.zeros_like(albedo)
    paints = {"blue": (0.04, 0.10, 0.35), "green": (0.05, 0.30, 0.07), "yellow": (0.45, 0.38, 0.03)}
    if patch in paints:
        albedo[disc] = paints[patch]
    elif patch == "light":
        light[disc] = (0.03, 0.06, 0.3)
    ghost = ghost_level / (1.0 + np.exp(np.minimum((np.hypot(xx - 210, yy - 110) - 45.0) / 5.0, 50.0)))
    return _srgb8_with_noise(albedo + light + ghost[..., None] * np.array(ghost_rgb))


def _tinted(**changes):
    """The default detector with TintedPaintParams changed by ``changes``; frame_surround=False also turns the
    frame-surround search off (it finds some of the same paint)."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    p = DetectorParams()
    fs = changes.pop("frame_surround", True)
    return MarkerDetector(params=dataclasses.replace(p, tinted=dataclasses.replace(p.tinted, **changes),
                                                     frame_surround=dataclasses.replace(p.frame_surround, enabled=fs)))


def test_paint_between_two_colour_ranges_is_classified_by_its_difference_from_its_ring():
    """Blue paint under a red flare ghost reads purple (a hue between blue's range and red's): no colour mask holds
    it, and its difference from its ring, where the ghost's light cancels, is blue's: a "tinted" blue detection at
    the disc's centre.  Blue light added in its place (a ghost inside the ghost) reads as purple and differs from
    its ring as blue does, but lifts the min channel where paint absorbs: not a marker, though it is one without
    that test (TintedPaintParams.min_absorbed_dn).  Nothing there: nothing found."""
    default, off, no_absorption = (_tinted(frame_surround=False), _tinted(enabled=False, frame_surround=False),
                                   _tinted(min_absorbed_dn=-255.0, frame_surround=False))
    for patch in ("blue", "light", "nothing"):
        img = _under_a_red_ghost(patch=patch)
        blues = _found_beside_the_marker(img, {"default": default, "off": off, "no_absorption": no_absorption},
                                         color="blue", marker="red")
        assert blues["off"] == [], blues
        if patch == "nothing":
            assert blues["default"] == blues["no_absorption"] == [], blues
            continue
        if patch == "blue":
            (d,) = blues["default"]                        # measured at (210.5, 110.5), the disc's centre
            assert d.source == "tinted" and d.score == 0.3 and math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 1.0, d
            assert abs(d.radius_px - 20.0) < 2.0, d
        else:
            assert blues["default"] == [], blues
            (d,) = blues["no_absorption"]
            assert d.source == "tinted" and math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 1.0, d


def test_green_paint_read_yellow_under_red_light_is_relabelled_green():
    """Green paint under a red flare ghost (+0.2 x (1, 0.05, 0)) reads yellow: its pixels pass yellow's mask and
    tests.  Its difference from its ring is green's (the ghost cancels): relabelled green, at its centre.  Yellow
    paint under the same light stays yellow: it reflects red as well as green, so its difference stays yellow's."""
    default, off = _tinted(), _tinted(relabel_pairs=())
    for paint in ("green", "yellow"):
        img = _under_a_red_ghost(patch=paint, ghost_rgb=(1.0, 0.05, 0.0))
        found = {name: [(d.color, d.source) for d in det.detect(img) if d.color != "red"]
                 for name, det in (("default", default), ("off", off))}
        assert found["off"] == [("yellow", "blob")], found
        assert found["default"] == [(paint, "blob")], found
        (d,) = [d for d in default.detect(img) if d.color == paint]
        assert math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 1.0, d


@pytest.mark.parametrize("ghost_rgb, ghost_level, rule", [((1.0, 0.3, 0.3), 0.3, "read_as_search"),
                                                         ((1.0, 0.15, 0.08), 0.7, "read_as_past")],
                         ids=["pink_ghost_reads_yellow", "strong_red_ghost_reads_orange"])
def test_green_paint_that_no_green_blob_holds_under_coloured_light_is_found_by_its_difference(ghost_rgb, ghost_level,
                                                                                               rule):
    """Green paint under a coloured flare ghost that no green or yellow blob passes as, found by its difference from
    its ring (the ghost cancels there): green's, a "tinted" green at the disc's centre, and without ``rule``
    nothing.  Yellow paint under the same ghost stays one yellow detection, and the ghost alone gives nothing.

    - ``read_as_search``: under a pink ghost (+0.3 x (1, 0.3, 0.3)) green paint reads yellow, but its ring, lit by
      the same ghost, is as chromatic as it is: no yellow blob passes the ring contrast and there is nothing to
      relabel.  With green not found yet, the blobs of yellow's hue range are classified by their difference.
    - ``read_as_past``: under a strong red ghost (+0.7 x (1, 0.15, 0.08), the generator's ghost colour) green paint
      reads orange, its pixel hue (24 on the 0-255 scale) between red's range and yellow's, a gap that borders
      neither green nor blue.  Yellow borders it, and green paint reads yellow under red light (the pair ("yellow",
      "green")), so the blob may pass as green too."""
    default, off = _tinted(), _tinted(**{rule: False})
    for patch in ("green", "yellow", "nothing"):
        img = _under_a_red_ghost(patch=patch, ghost_rgb=ghost_rgb, ghost_level=ghost_level)
        found = {name: [d for d in det.detect(img) if d.color != "red"] for name, det in (("default", default),
                                                                                           ("off", off))}
        if patch == "green":
            assert found["off"] == [], found
            (d,) = found["default"]                      # measured at (210.5, 110.5), radius 20.0 / 21.0
            assert (d.color, d.source) == ("green", "tinted"), d
            assert math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 1.0 and abs(d.radius_px - 20.0) < 2.0, d
        elif patch == "yellow":
            for name in found:
                (d,) = found[name]
                assert (d.color, d.source) == ("yellow", "blob") and math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 1.0
        else:
            assert found == {"default": [], "off": []}, found


def test_tinted_paint_needs_difference_ranges_and_valid_pairs():
    """The stage needs ColorThresholds.difference (the calibration's step 3b) and pairs of two colours: refused at
    construction with a message saying what to do."""
    import dataclasses

    from vision.detector import ColorThresholds, MarkerDetector
    th = ColorThresholds.load()
    with pytest.raises(ValueError, match="vision.calibrate"):
        MarkerDetector(thresholds=dataclasses.replace(th, difference={}))
    with pytest.raises(ValueError, match="relabel_pairs"):
        _tinted(relabel_pairs=(("yellow", "purple"),))
    assert _tinted(enabled=False).params.tinted.enabled is False


def test_hue_gaps_are_the_hues_between_neighbouring_ranges_wrapping_through_zero():
    """The tinted-paint stage's gaps: every hue in no range, numbered upward from the lowest range's upper end,
    each with the colours below and above it; one gap may wrap through 0."""
    from vision.detector import ColorRange, _hue_gaps
    ranges = (("a", ColorRange(hue_lo=20, hue_hi=60, sat_min=0, val_min=0)),
              ("b", ColorRange(hue_lo=100, hue_hi=200, sat_min=0, val_min=0)))
    gap, index, neighbours = _hue_gaps(ranges)
    assert neighbours == (("a", "b"), ("b", "a"))
    assert set(np.flatnonzero(index == 0)) == set(range(61, 100))
    assert set(np.flatnonzero(index == 1)) == set(range(201, 256)) | set(range(0, 20))
    assert set(np.flatnonzero(gap == 255)) == set(np.flatnonzero(index >= 0))


def _veiled_green_disc_alone(*, paint: bool, edge_bumps: float = 0.0, seed: int = 0) -> np.ndarray:
    """:func:`_veiled_green_frame`'s veiled green paint (or nothing) without the red marker: a frame with no colour
    blob that passes, the glare photographs' case.  ``edge_bumps``: the disc's radius varies round it by the
    harmonics 5-9 of the angle, each of that relative amplitude, at phases drawn from ``seed`` (a ragged edge
    without corners, as a glare lobe's clipping cuts it)."""
    yy, xx = np.mgrid[0:240, 0:320].astype(np.float64)
    albedo = np.full((240, 320, 3), 0.22)
    if paint:
        theta = np.arctan2((yy - 110) / 0.75, xx - 210)
        phases = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, 5)
        radius = 18.0 * (1.0 + edge_bumps * sum(np.cos(k * theta + ph) for k, ph in zip(range(5, 10), phases)))
        albedo[(xx - 210) ** 2 + ((yy - 110) / 0.75) ** 2 <= radius ** 2] = (0.05, 0.30, 0.07)
    veil = 0.3 + 0.6 * np.exp(-(((xx - 250) / 70.0) ** 2 + ((yy - 100) / 60.0) ** 2))
    return _srgb8_with_noise(albedo + veil[..., None])


def test_a_photograph_with_nothing_found_is_searched_whole_for_elliptical_paint():
    """Veiled green paint alone in the frame: the colour masks find nothing, so there is no marker to search
    around; FrameSurroundParams.whole_frame_if_none_found searches the whole photograph (blobs with an
    elliptical outline only) and finds it, measured 1.3 px from the disc's centre.  Without it, nothing; with
    nothing painted, nothing either way."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    p = DetectorParams()
    default = MarkerDetector()
    off = MarkerDetector(params=dataclasses.replace(p, frame_surround=dataclasses.replace(
        p.frame_surround, whole_frame_if_none_found=False)))
    (d,) = default.detect(_veiled_green_disc_alone(paint=True))
    assert d.color == "green" and d.source == "frame_surround" and math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 2.0
    assert off.detect(_veiled_green_disc_alone(paint=True)) == []
    empty = _veiled_green_disc_alone(paint=False)
    assert default.detect(empty) == off.detect(empty) == []


def test_a_photograph_with_nothing_found_is_searched_whole_for_ragged_paint_last():
    """FrameSurroundParams.whole_frame_ragged (Detector item 30): the veiled green disc alone with an edge bulging
    by 8-10 % over the angle's harmonics 5-9 (no corners; item 25's ragged outline) fails the whole-frame search's
    elliptical outline; the last pass with ragged outlines finds it, measured 1.4-1.6 px from the disc's centre.
    With the pass off, nothing; with nothing painted, nothing either way."""
    import dataclasses

    from vision.detector import DetectorParams, MarkerDetector
    p = DetectorParams()
    default = MarkerDetector()
    off = MarkerDetector(params=dataclasses.replace(p, frame_surround=dataclasses.replace(
        p.frame_surround, whole_frame_ragged=False)))
    for amplitude, seed in ((0.08, 0), (0.08, 1), (0.1, 2)):
        img = _veiled_green_disc_alone(paint=True, edge_bumps=amplitude, seed=seed)
        (d,) = default.detect(img)
        assert d.color == "green" and d.source == "frame_surround", d
        assert math.hypot(d.u_px - 210.5, d.v_px - 110.5) < 2.0, d
        assert off.detect(img) == []
    empty = _veiled_green_disc_alone(paint=False)
    assert default.detect(empty) == off.detect(empty) == []
