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
