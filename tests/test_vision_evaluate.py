"""The intervals the detector bench reads its accuracy and false-positive figures against (vision.evaluate)."""
import math

import numpy as np
import pytest

from vision.evaluate import poisson_rate_interval, wilson_interval


def test_wilson_interval_matches_the_published_values():
    # Brown, Cai and DasGupta (2001) / Newcombe (1998), 95 %: 5 of 10 -> 0.2366-0.7634, 0 of 10 -> 0-0.2775
    assert wilson_interval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = wilson_interval(10, 10)
    assert lo == pytest.approx(0.7225, abs=1e-4) and hi == 1.0
    assert all(math.isnan(x) for x in wilson_interval(0, 0))
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(11, 10)


def test_wilson_interval_covers_the_true_rate_about_as_often_as_it_claims():
    # 290 of 300 is the bench's scale: simulate 4000 sets of 300 markers at a 97 % detection rate
    rng = np.random.default_rng(7)
    k = rng.binomial(300, 0.97, size=4000)
    covered = np.mean([lo <= 0.97 <= hi for lo, hi in (wilson_interval(int(x), 300) for x in k)])
    assert 0.93 <= covered <= 0.97


def test_poisson_rate_interval_is_garwoods():
    # chi-square form: k = 0 -> (0, 3.689); k = 5 -> (1.6235, 11.668) events (Garwood 1936; standard tables)
    assert poisson_rate_interval(0, 1.0) == pytest.approx((0.0, 3.6889), abs=1e-4)
    assert poisson_rate_interval(5, 1.0) == pytest.approx((1.6235, 11.6683), abs=1e-4)
    lo, hi = poisson_rate_interval(5, 300.0)          # 5 false positives in 300 images
    assert lo == pytest.approx(1.6235 / 300, rel=1e-4) and hi == pytest.approx(11.6683 / 300, rel=1e-4)
    with pytest.raises(ValueError, match="exposure"):
        poisson_rate_interval(1, 0.0)


def test_poisson_rate_interval_is_conservative():
    # exact intervals cover at least the nominal share: 3000 sets of 300 images at 0.017 false positives each
    rng = np.random.default_rng(11)
    k = rng.poisson(0.017 * 300, size=3000)
    covered = np.mean([lo <= 0.017 <= hi for lo, hi in (poisson_rate_interval(int(x), 300.0) for x in k)])
    assert covered >= 0.95


def _disc_truth(*, color: str, u_px: float, v_px: float, radius_px: int, visible_fraction: float = 1.0):
    """A ground-truth marker as vision.evaluate reads it: a disc mask in its bounding box."""
    from types import SimpleNamespace
    x0, y0 = int(u_px) - radius_px, int(v_px) - radius_px
    yy, xx = np.mgrid[y0:y0 + 2 * radius_px + 1, x0:x0 + 2 * radius_px + 1]
    mask = (xx + 0.5 - u_px) ** 2 + (yy + 0.5 - v_px) ** 2 <= radius_px ** 2
    return SimpleNamespace(color=color, u_px=u_px, v_px=v_px, bbox=(x0, y0, x0 + 2 * radius_px + 1,
                                                                      y0 + 2 * radius_px + 1),
                           mask=mask, scored=True, visible_fraction=visible_fraction)


def test_a_match_records_how_far_its_centre_landed():
    # two markers: one found 3-4-5 px off its centre (still inside its disc), one missed; a detection elsewhere
    from sim.messages import MarkerDetection
    from vision.evaluate import SetResult, score_image
    truths = [_disc_truth(color="red", u_px=100.5, v_px=80.5, radius_px=10),
              _disc_truth(color="blue", u_px=200.5, v_px=80.5, radius_px=10, visible_fraction=0.5)]
    dets = [MarkerDetection(color="red", u_px=103.5, v_px=84.5, radius_px=10.0, score=0.9),
            MarkerDetection(color="blue", u_px=300.0, v_px=300.0, radius_px=5.0, score=0.8)]
    s = score_image(dets, truths)
    assert s.found == (True, False) and s.n_false_positives == 1
    assert s.centre_error_px[0] == pytest.approx(5.0) and math.isnan(s.centre_error_px[1])
    # the set keeps the errors of the markers found, and apart those of the unoccluded ones
    res = SetResult.empty(("red", "blue"))
    from types import SimpleNamespace
    res.add(SimpleNamespace(markers=truths, condition="normal", occluded=False), dets, 1.0)
    found_half = [MarkerDetection(color="blue", u_px=201.5, v_px=80.5, radius_px=10.0, score=0.9)]
    res.add(SimpleNamespace(markers=truths, condition="normal", occluded=True), found_half, 1.0)
    assert res.centre_errors_px == pytest.approx([5.0, 1.0])
    assert res.centre_errors_unoccluded_px == pytest.approx([5.0])


def test_pooled_results_equal_one_result_over_both_sets():
    from types import SimpleNamespace
    from sim.messages import MarkerDetection
    from vision.evaluate import SetResult
    photos = [SimpleNamespace(markers=[_disc_truth(color="red", u_px=100.5, v_px=80.5, radius_px=10)],
                              condition="normal", occluded=False),
              SimpleNamespace(markers=[_disc_truth(color="red", u_px=60.5, v_px=60.5, radius_px=8,
                                                   visible_fraction=0.3)], condition="glare", occluded=True)]
    dets = [[MarkerDetection(color="red", u_px=101.5, v_px=80.5, radius_px=10.0, score=0.9)],
            [MarkerDetection(color="red", u_px=20.0, v_px=20.0, radius_px=8.0, score=0.9)]]
    one, a, b = (SetResult.empty(("red",)) for _ in range(3))
    for p, d in zip(photos, dets):
        one.add(p, d, 1.0)
    a.add(photos[0], dets[0], 1.0)
    b.add(photos[1], dets[1], 1.0)
    a.extend(b)
    assert a == one
    assert (a.per_color_found["red"], a.per_color_total["red"], a.n_false_positives) == (1, 2, 1)
