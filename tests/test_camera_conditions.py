"""Each imaging condition changes the image the way it claims.

Small images (320x240) unless stated: every check here is a statistic over
the frame or a region of it, which does not depend on the resolution.  The
scene is rendered once per module and the conditions are applied to that
frame through the pipeline (so the same pixels are compared with and
without each condition).
"""
from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from tests.camera_helpers import laplacian_energy, scenario_with
from sim.camera.approach import approach_state, make_state
from sim.camera.conditions import (encode_levels, encode_linear, gain_lut, rotation_from_vector, srgb_decode_lut,
                                   srgb_decode_lut16)
from sim.camera.renderer import CameraRenderer

W, H = 320, 240
SUN_IN_VIEW = ("imaging.sun_azimuth_deg=10", "imaging.sun_elevation_deg=5")      # runway heading is 0
SUN_AHEAD_GLARE = ("imaging.sun_azimuth_deg=0", "imaging.sun_elevation_deg=16")  # reflection on the optical axis


@pytest.fixture(scope="module")
def rig():
    scenario = scenario_with(*SUN_IN_VIEW, width=W, height=H)
    renderer = CameraRenderer.from_scenario(scenario, rng=np.random.default_rng(11))
    state = approach_state(scenario, distance_m=60.0)
    base = renderer.render(state, conditions=())
    yield scenario, renderer, state, base
    renderer.close()


def apply(renderer, frame, conditions, state=None):
    return renderer.pipeline.apply(frame.image_rgb, conditions=conditions, R_cam_to_runway=frame.R_cam_to_runway,
                                   p_cam_runway_m=frame.p_cam_runway_m, state=state)


def luminance(img):
    return cv2.cvtColor(img, cv2.COLOR_RGB2GRAY).astype(np.float64)


def test_camera_srgb_round_trip_is_exact():
    codes = np.arange(256, dtype=np.uint8).reshape(16, 16, 1).repeat(3, axis=2)
    lin = cv2.LUT(codes, srgb_decode_lut())
    assert np.array_equal(encode_linear(lin), codes)
    assert np.array_equal(gain_lut(1.0), np.arange(256, dtype=np.uint8))
    assert np.array_equal(encode_levels(srgb_decode_lut16()), np.arange(256, dtype=np.uint8))


def test_camera_encode_table_lookups_agree(monkeypatch):
    """cv2.LUT on the 16-bit levels (OpenCV 5.0 on) and numpy's take (before) give the same codes for every level."""
    import sim.camera.conditions as conditions
    levels = np.arange(65536, dtype=np.uint16).reshape(256, 256)
    levels = np.stack([levels, levels[::-1], levels.T], axis=-1)          # every level in every channel
    native = encode_levels(levels)
    monkeypatch.setattr(conditions, "cv2_lut_takes_16bit", lambda: False)
    assert np.array_equal(encode_levels(levels), native)
    assert np.array_equal(native[..., 0].reshape(-1), conditions.srgb_encode_lut16())


def test_camera_encode_is_the_exact_curve_but_for_16_bit_quantisation():
    lin = np.random.default_rng(3).uniform(-0.1, 1.2, size=(200, 300, 3)).astype(np.float32)
    lin[:50] *= np.float32(0.01)                       # plenty of near-black values, where the curve is steepest
    c = np.clip(lin.astype(np.float64), 0.0, 1.0)
    exact = np.round(255.0 * np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1.0 / 2.4) - 0.055))
    diff = encode_linear(lin).astype(np.float64) - exact
    assert np.abs(diff).max() <= 1.0
    assert np.count_nonzero(diff) / diff.size < 0.01


def test_camera_normal_leaves_the_frame_alone(rig):
    _, renderer, _, base = rig
    assert np.array_equal(apply(renderer, base, ("normal",)), base.image_rgb)


def test_camera_high_exposure_brightens_and_clips(rig):
    scenario, renderer, _, base = rig
    out = apply(renderer, base, ("high_exposure",))
    assert luminance(out).mean() > luminance(base.image_rgb).mean() + 20
    sat_before = (base.image_rgb == 255).any(axis=2).mean()
    sat_after = (out == 255).any(axis=2).mean()
    assert sat_after > sat_before + 0.15      # the sky and the white paint saturate at +2 EV (share depends on the view)
    # physically: an sRGB code of 0.5 linear radiance (188) doubled per EV clips at +1 EV
    assert gain_lut(2.0 ** scenario.imaging.high_exposure_ev)[188] == 255


def test_camera_low_exposure_and_dim_darken(rig):
    scenario, renderer, _, base = rig
    m0 = luminance(base.image_rgb).mean()
    low = apply(renderer, base, ("low_exposure",))
    dim = apply(renderer, base, ("dim",))
    assert luminance(low).mean() < 0.7 * m0
    assert luminance(dim).mean() < 0.7 * m0
    # dim also desaturates: the chroma (max - min channel) falls more than in proportion to brightness
    def chroma(img):
        f = img.astype(np.float64)
        return (f.max(axis=2) - f.min(axis=2)).mean() / max(f.mean(), 1e-9)
    assert chroma(dim) < chroma(low)
    # EV is exact in linear radiance: -2 EV quarters a mid-grey pixel's radiance
    lut = gain_lut(2.0 ** scenario.imaging.low_exposure_ev)
    dec = srgb_decode_lut()
    assert dec[lut[188]] == pytest.approx(dec[188] / 4.0, rel=0.03)


def test_camera_noise_adds_the_stated_variance(rig):
    scenario, renderer, _, base = rig
    a = scenario.imaging.noise_amplitude_dn
    out = apply(renderer, base, ("noise",)).astype(np.float64)
    src = base.image_rgb.astype(np.float64)
    unclipped = (src > a + 1) & (src < 254 - a)
    diff = (out - src)[unclipped]
    expected = a * a / 3.0 + 1.0 / 12.0        # U(-a, a), then rounding to integer levels
    assert diff.size > 100_000
    assert diff.var() == pytest.approx(expected, rel=0.03)
    assert abs(diff.mean()) < 0.2
    assert np.abs(diff).max() <= a + 0.5


@pytest.mark.parametrize("cond,sign", [("dark_gradient", -1), ("light_gradient", +1)])
def test_camera_gradients_change_brightness_monotonically(rig, cond, sign):
    _, renderer, _, base = rig
    out = apply(renderer, base, (cond,))
    dec = srgb_decode_lut()
    ratio_rows = dec[out].mean(axis=(1, 2)) / np.maximum(dec[base.image_rgb].mean(axis=(1, 2)), 1e-6)
    bands = ratio_rows.reshape(8, -1).mean(axis=1)       # default direction: downwards
    steps = np.diff(bands) * sign
    assert (steps > 0).all(), bands
    assert abs(bands[-1] - bands[0]) > 0.5
    # the stated amount: in linear light each row is scaled by 2**(ev * r), r = 0 at the top edge, 1 at the bottom
    ev = getattr(renderer.pipeline.imaging, f"{cond}_ev")
    lin_in, lin_out = dec[base.image_rgb].astype(np.float64), dec[out].astype(np.float64)
    usable = (lin_in > 0.05) & (lin_out > 0.01) & (lin_out < 0.98)     # well above the quantisation, unclipped
    H_px = out.shape[0]
    for row in (2, H_px // 4, H_px // 2, 3 * H_px // 4, H_px - 3):
        ok = usable[row]
        assert ok.sum() > 100, row
        measured = np.median(lin_out[row][ok] / lin_in[row][ok])
        assert measured == pytest.approx(2.0 ** (ev * (row + 0.5) / H_px), rel=0.03), (row, measured)


def test_camera_glare_washes_out_the_markings_in_the_sun_reflection():
    scenario = scenario_with(*SUN_AHEAD_GLARE, width=W, height=H)
    with CameraRenderer.from_scenario(scenario, rng=np.random.default_rng(2)) as renderer:
        state = approach_state(scenario, distance_m=30.0)
        base = renderer.render(state, conditions=())
        out = apply(renderer, base, ("glare",))
        sun = renderer.geometry.sun_dir_runway
        mirror = sun * np.array([1.0, 1.0, -1.0])
        uv, _ = renderer.camera.project(base.p_cam_runway_m + 1000.0 * mirror[None, :],
                                        R_cam_to_runway=base.R_cam_to_runway, p_cam_runway_m=base.p_cam_runway_m)
    u, v = np.round(uv[0]).astype(int)
    assert 40 <= u < W - 40 and 40 <= v < H - 40
    box = (slice(v - 25, v + 25), slice(u - 25, u + 25))
    far = (slice(H - 30, H), slice(0, 40))      # bottom-left corner, far from the reflection
    g0, g1 = luminance(base.image_rgb), luminance(out)
    assert g1[box].mean() > g0[box].mean() + 60
    assert g1[box].std() < 0.5 * g0[box].std()            # paint vs asphalt contrast is washed out
    assert g1[far].mean() - g0[far].mean() < 0.3 * (g1[box].mean() - g0[box].mean())


def test_camera_lens_flare_puts_coloured_ghosts_on_the_sun_line(rig):
    scenario, renderer, _, base = rig
    sun_uv, vis = renderer.pipeline.sun_image_px(R_cam_to_runway=base.R_cam_to_runway)
    assert sun_uv is not None and vis == 1.0 and 0 <= sun_uv[0] < W and 0 <= sun_uv[1] < H
    out = apply(renderer, base, ("lens_flare",)).astype(np.float64)
    diff = np.clip(out - base.image_rgb.astype(np.float64), 0.0, None)
    centre = np.array([W / 2.0, H / 2.0])
    seen = 0
    for g in renderer.pipeline.ghosts:
        p = centre + g.t_along * (sun_uv - centre)
        if not (2 <= p[0] < W - 2 and 2 <= p[1] < H - 2) or g.ring:
            continue
        d = diff[int(p[1]), int(p[0])]
        assert d.sum() > 10, f"no ghost at {p}"
        seen += 1
    assert seen >= 1   # every in-view filled ghost was checked above; how many fall in view depends on the draw
    # the added light lies along the line through the sun's image and the image centre
    jj, ii = np.mgrid[0:H, 0:W]
    line = (sun_uv - centre) / np.linalg.norm(sun_uv - centre)
    dist = np.abs((ii + 0.5 - centre[0]) * line[1] - (jj + 0.5 - centre[1]) * line[0])
    added = diff.sum(axis=2)
    assert added[dist < 0.1 * math.hypot(W, H)].sum() > 0.6 * added.sum()
    # red palette: most ghosts are red, so red dominates the added light away from the white sun halo
    away = np.hypot(ii + 0.5 - sun_uv[0], jj + 0.5 - sun_uv[1]) > 0.15 * math.hypot(W, H)
    assert diff[away][:, 0].sum() > 1.3 * diff[away][:, 1].sum()


def test_camera_lens_flare_fades_when_the_sun_is_far_out_of_view():
    scenario = scenario_with("imaging.sun_azimuth_deg=180", "imaging.sun_elevation_deg=30", width=W, height=H)
    with CameraRenderer.from_scenario(scenario, rng=np.random.default_rng(2)) as renderer:
        frame = renderer.render(approach_state(scenario, distance_m=60.0), conditions=())
        assert np.array_equal(apply(renderer, frame, ("lens_flare",)), frame.image_rgb)


def _spinning(state, *, q_radps: float):
    return make_state(p_runway_m=state.p_runway_m, R_body_to_runway=state.R_body_to_runway,
                      omega_body_radps=(0.0, q_radps, 0.0))


def _flying(state, *, q_radps: float):
    """The state at its own velocity, pitching at ``q_radps``."""
    return make_state(p_runway_m=state.p_runway_m, R_body_to_runway=state.R_body_to_runway,
                      v_runway_mps=state.v_runway_mps, omega_body_radps=(0.0, q_radps, 0.0))


def test_camera_motion_blur_grows_with_the_motion(rig):
    scenario, renderer, state, base = rig
    T = scenario.imaging.motion_blur_exposure_s
    fx = renderer.camera.fx_px
    energies, extents = [], []
    for q in (0.0, 0.25, 0.5, 1.0):
        moving = _spinning(state, q_radps=q)
        out = apply(renderer, base, ("motion_blur",), state=moving)
        if q == 0.0:
            assert np.array_equal(out, base.image_rgb)
        energies.append(laplacian_energy(out))
        extents.append(renderer.pipeline.blur_extent_px(state=moving))
    # a pure pitch rate q sweeps the image centre by about fx * q * T pixels (more towards the edges)
    for q, ext in zip((0.25, 0.5, 1.0), extents[1:]):
        assert fx * q * T <= ext <= 1.5 * fx * q * T
    assert all(a > b for a, b in zip(energies, energies[1:])), energies
    # pitching blurs vertically: vertical detail is lost more than horizontal detail
    out = apply(renderer, base, ("motion_blur",), state=_spinning(state, q_radps=1.0)).astype(np.float32)
    src = base.image_rgb.astype(np.float32)
    dy = lambda im: np.mean(np.diff(im, axis=0) ** 2)
    dx = lambda im: np.mean(np.diff(im, axis=1) ** 2)
    assert dy(out) / dy(src) < 0.8 * dx(out) / dx(src)


def _direct_blur(pipeline, lin, *, state, samples: int) -> np.ndarray:
    """The plain mean of ``samples`` remaps of the frame along each pixel's sweep from A to B (the reference)."""
    half = pipeline.imaging.motion_blur_exposure_s / 2.0
    size = (lin.shape[1], lin.shape[0])
    full = lambda m: cv2.resize(m.astype(np.float32), size, interpolation=cv2.INTER_LINEAR)
    ax, ay = (full(m) for m in pipeline.warp_to_mid_exposure(state=state, dt_s=-half))
    bx, by = (full(m) for m in pipeline.warp_to_mid_exposure(state=state, dt_s=half))
    acc = np.zeros_like(lin)
    for j in range(samples):
        a = (j + 0.5) / samples
        acc += cv2.remap(lin, (1 - a) * ax + a * bx, (1 - a) * ay + a * by, cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)
    return acc / samples


def _blur_against_direct(pipe, lin, *, state, plan=None) -> tuple[np.ndarray, np.ndarray]:
    """The pipeline's blur of the linear frame and its absolute difference from the direct 64-sample average,
    both encoded (float64); the difference without the border strip of one blur length, where the doubling
    replicates the border differently."""
    fast = encode_linear(pipe._motion_blur(lin.copy(), plan=plan or pipe._blur_plan(state=state))).astype(np.float64)
    ref = encode_linear(_direct_blur(pipe, lin, state=state, samples=64)).astype(np.float64)
    m = int(math.ceil(pipe.blur_extent_px(state=state)))
    return fast, np.abs(fast - ref)[m:-m, m:-m]


@pytest.mark.parametrize("q_radps", [0.0, 0.5])
def test_camera_motion_blur_by_doubling_matches_the_direct_average(rig, q_radps):
    scenario, renderer, state, base = rig
    moving = _flying(state, q_radps=q_radps)
    pipe = renderer.pipeline
    lin = cv2.LUT(base.image_rgb, srgb_decode_lut())
    extent = pipe.blur_extent_px(state=moving)
    bands = pipe.blur_levels(pipe.blur_row_bound_px(state=moving))
    assert 2 ** len(bands) >= extent                  # the most-moving rows get at most 1 px between samples
    assert all(a0 <= a1 and b1 <= b0 for (a0, b0), (a1, b1) in zip(bands, bands[1:]))   # nested levels
    fast, err = _blur_against_direct(pipe, lin, state=moving)
    # measured at 320x240: mean 0.11 (q = 0) and 0.21 (q = 0.5) levels of 255, 99th percentile 1 and 3,
    # against a blur that moves the frame by 0.7 and 2.5 levels on average
    assert err.mean() < 0.5
    assert np.percentile(err, 99) <= 8.0
    assert np.abs(fast - base.image_rgb).mean() > 3.0 * err.mean()


def test_camera_motion_blur_across_a_rolled_horizon_matches_the_direct_average(rig):
    """Rolled 15 degrees and rolling: the horizon crosses rows that blur, where ground pixels take the ground
    homography and sky pixels the sky one (a mixed run of rows in the plan)."""
    scenario, renderer, state, _ = rig
    R = np.asarray(state.R_body_to_runway) @ rotation_from_vector(np.radians([-15.0, 10.0, 0.0]))
    rolling = make_state(p_runway_m=state.p_runway_m, R_body_to_runway=R, v_runway_mps=state.v_runway_mps,
                         omega_body_radps=(2.0, 0.0, 0.0))
    pipe = renderer.pipeline
    lin = cv2.LUT(renderer.render(rolling, conditions=()).image_rgb, srgb_decode_lut())
    plan = pipe._blur_plan(state=rolling)
    assert [kind for *_, kind in plan.split] == ["sky", "mixed", "ground"]
    fast, err = _blur_against_direct(pipe, lin, state=rolling, plan=plan)
    # measured at 320x240: mean 0.23 levels of 255, 99th percentile 3, against a blur that moves 1.9 on average
    assert err.mean() < 0.5
    assert np.percentile(err, 99) <= 8.0
    assert np.abs(fast - encode_linear(lin)).mean() > 3.0 * err.mean()


@pytest.mark.parametrize("q_radps", [0.0, 0.5])
def test_camera_motion_blur_on_16_bit_levels_matches_the_float_blur(rig, q_radps):
    scenario, renderer, state, base = rig
    moving = _flying(state, q_radps=q_radps)
    pipe = renderer.pipeline
    blurred = pipe._motion_blur(cv2.LUT(base.image_rgb, srgb_decode_lut()), plan=pipe._blur_plan(state=moving))
    ref = encode_linear(blurred)
    out = apply(renderer, base, ("motion_blur",), state=moving)      # the encoded frame: blurred on 16-bit levels
    diff = np.abs(out.astype(np.int16) - ref)
    # the levels round to 1/65535 at each remap and average: a code moves by one only near a rounding boundary
    # (measured at 320x240: 0.15 % of the values at q = 0, 0.2 % at q = 0.5)
    assert diff.max() <= 1
    assert np.count_nonzero(diff) / diff.size < 0.01, np.count_nonzero(diff) / diff.size
    # a linear condition after it works on the blurred radiance, back in float32
    gain = np.float32(2.0 ** scenario.imaging.low_exposure_ev)
    darker = apply(renderer, base, ("motion_blur", "low_exposure"), state=moving)
    assert np.abs(darker.astype(np.int16) - encode_linear(blurred * gain)).max() <= 1


def test_camera_motion_blur_comes_from_the_flight_velocity_too(rig):
    scenario, renderer, state, base = rig
    # the approach state flies at the approach airspeed with no rotation: only translation blurs
    ext = renderer.pipeline.blur_extent_px(state=state)
    assert ext > 0.0
    slow = make_state(p_runway_m=state.p_runway_m, R_body_to_runway=state.R_body_to_runway,
                      v_runway_mps=np.asarray(state.v_runway_mps) / 2.0)
    assert renderer.pipeline.blur_extent_px(state=slow) == pytest.approx(ext / 2.0, rel=0.05)


def test_camera_conditions_compose_in_the_listed_order(rig):
    _, renderer, _, base = rig
    a = apply(renderer, base, ("noise", "high_exposure"))
    b = apply(renderer, base, ("high_exposure", "noise"))
    assert not np.array_equal(a, b)
    # noise added after clipping keeps the saturated sky noisy; added before, the sky saturates again
    sky = (slice(0, 10), slice(0, W))
    assert a[sky].std() < b[sky].std()


def test_camera_schedule_switches_conditions_on_height():
    scenario = scenario_with("imaging.schedule.enabled=true", 'imaging.schedule.conditions=["glare"]',
                             "imaging.schedule.below_height_m=10", 'imaging.conditions=["noise"]', width=W, height=H)
    with CameraRenderer.from_scenario(scenario, rng=np.random.default_rng(0)) as renderer:
        pipe = renderer.pipeline
        assert pipe.conditions_at(p_cam_runway_m=np.array([-200.0, 0.0, -25.0]), t_s=3.0) == ("noise",)
        assert pipe.conditions_at(p_cam_runway_m=np.array([-50.0, 0.0, -8.0]), t_s=9.0) == ("noise", "glare")


def test_camera_schedule_needs_every_trigger_and_replaces_on_request():
    """Height, distance to the threshold centre and time must all hold (strictly below, strictly within, from);
    mode = replace puts the scheduled conditions in place of imaging.conditions."""
    scenario = scenario_with("imaging.schedule.enabled=true", 'imaging.schedule.conditions=["glare", "noise"]',
                             "imaging.schedule.below_height_m=12", "imaging.schedule.within_distance_m=100",
                             "imaging.schedule.after_time_s=5", 'imaging.conditions=["dim"]', width=W, height=H)
    with CameraRenderer.from_scenario(scenario, rng=np.random.default_rng(0)) as renderer:
        at = renderer.pipeline.conditions_at
        inside = np.array([-60.0, 0.0, -6.0])                          # 6 m up, 60.3 m from the threshold
        assert at(p_cam_runway_m=inside, t_s=5.0) == ("dim", "glare", "noise")
        assert at(p_cam_runway_m=inside, t_s=4.99) == ("dim",)                         # too early
        assert at(p_cam_runway_m=np.array([-60.0, 0.0, -12.0]), t_s=9.0) == ("dim",)   # not below 12 m
        assert at(p_cam_runway_m=np.array([-99.9, 0.0, -6.0]), t_s=9.0) == ("dim",)    # 100.08 m away
        assert at(p_cam_runway_m=np.array([30.0, 70.0, -6.0]), t_s=9.0) == ("dim", "glare", "noise")  # 76 m, aside
    replace = scenario_with("imaging.schedule.enabled=true", 'imaging.schedule.conditions=["glare"]',
                            "imaging.schedule.mode=replace", "imaging.schedule.after_time_s=5",
                            'imaging.conditions=["dim", "noise"]', width=W, height=H)
    with CameraRenderer.from_scenario(replace, rng=np.random.default_rng(0)) as renderer:
        assert renderer.pipeline.conditions_at(p_cam_runway_m=np.array([-60.0, 0.0, -6.0]), t_s=6.0) == ("glare",)
        assert renderer.pipeline.conditions_at(p_cam_runway_m=np.array([-60.0, 0.0, -6.0]), t_s=1.0) == ("dim",
                                                                                                         "noise")


def test_camera_frames_of_a_run_follow_the_schedule_by_their_own_time_and_pose():
    """A renderer stepped along the glide path with the scheduled switch to high exposure below 8 m: each frame is
    the one rendered with the conditions its capture pose calls for, the frames before the switch plain."""
    scenario = scenario_with("imaging.schedule.enabled=true", 'imaging.schedule.conditions=["high_exposure"]',
                             "imaging.schedule.mode=replace", "imaging.schedule.below_height_m=8",
                             'imaging.conditions=["normal"]', width=W, height=H)
    with CameraRenderer.from_scenario(scenario, rng=np.random.default_rng(0)) as renderer:
        switched = []
        for k, distance_m in enumerate((120.0, 80.0, 60.0, 40.0, 20.0)):
            state = approach_state(scenario, distance_m=distance_m)
            frame = renderer.render(state)                              # conditions from the schedule
            low = -float(frame.p_cam_runway_m[2]) < 8.0
            expected = renderer.render(state, conditions=("high_exposure",) if low else ("normal",))
            assert np.array_equal(frame.image_rgb, expected.image_rgb), distance_m
            switched.append(low)
            if low:
                plain = renderer.render(state, conditions=("normal",)).image_rgb
                assert frame.image_rgb.mean() > plain.mean() + 10
        assert switched == [False, False, False, True, True]            # 8 m is crossed 46 m out (6 deg glide)


def test_camera_consecutive_gains_are_one_product_of_the_conditions(rig):
    """dim, then both exposures and both gradients (applied as one product in one pass): the same codes as
    each condition applied in turn in float64 and encoded by the exact curve, within one level."""
    scenario, renderer, _, base = rig
    im, pipe = scenario.imaging, renderer.pipeline
    conds = ("dim", "high_exposure", "dark_gradient", "low_exposure", "light_gradient")
    out = apply(renderer, base, conds)
    lin = srgb_decode_lut()[base.image_rgb].astype(np.float64)
    f, d = im.dim_light_fraction, im.dim_desaturation
    w = np.array([0.2126, 0.7152, 0.0722])
    lin = lin @ (f * ((1.0 - d) * np.eye(3) + d * np.outer(np.ones(3), w))).T
    lin *= 2.0 ** im.high_exposure_ev
    lin *= pipe.gradient_map(im.dark_gradient_ev)
    lin *= 2.0 ** im.low_exposure_ev
    lin *= pipe.gradient_map(im.light_gradient_ev)
    c = np.clip(lin, 0.0, 1.0)
    exact = np.round(255.0 * np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1.0 / 2.4) - 0.055))
    diff = out.astype(np.float64) - exact
    assert np.abs(diff).max() <= 1.0
    assert np.count_nonzero(diff) / diff.size < 0.01
    assert len(pipe._gain_maps) >= 1                   # the product was formed (and is kept for the next frame)


def test_camera_linear_run_is_each_condition_in_turn(rig):
    """glare, a gradient, dim, lens flare and an exposure (one affine run, applied in three passes): the same
    codes as each condition applied in turn in float64 to the upsampled overlays, within one level but on a
    few values (the run interpolates overlay / gain, not the two apart: measured 6 of 230400 values off by 2)."""
    scenario, renderer, _, base = rig
    im, pipe = scenario.imaging, renderer.pipeline
    R = np.asarray(base.R_cam_to_runway)
    out = apply(renderer, base, ("glare", "dark_gradient", "dim", "lens_flare", "high_exposure"))
    flare = pipe.flare_map(R_cam_to_runway=R)
    assert flare is not None and flare.max() > 0.1          # the sun is in view: the run has both overlays
    glare = cv2.resize(pipe.glare_overlay(R_cam_to_runway=R), (W, H), interpolation=cv2.INTER_LINEAR)
    lin = srgb_decode_lut()[base.image_rgb].astype(np.float64)
    lin += glare
    lin *= pipe.gradient_map(im.dark_gradient_ev)
    f, d = im.dim_light_fraction, im.dim_desaturation
    w = np.array([0.2126, 0.7152, 0.0722])
    lin = lin @ (f * ((1.0 - d) * np.eye(3) + d * np.outer(np.ones(3), w))).T
    lin += flare
    lin *= 2.0 ** im.high_exposure_ev
    c = np.clip(lin, 0.0, 1.0)
    exact = np.round(255.0 * np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1.0 / 2.4) - 0.055))
    diff = np.abs(out.astype(np.float64) - exact)
    assert diff.max() <= 2.0
    assert np.count_nonzero(diff > 1.0) <= 20
    assert np.count_nonzero(diff) / diff.size < 0.01
