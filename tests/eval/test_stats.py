"""Bootstrap intervals: seeded, safe on degenerate data, honest coverage, paired narrower."""

import warnings

import numpy as np
import pytest

from voronav.eval.stats import Estimate, difference_interval, mean_interval


def test_interval_is_seeded_and_brackets_the_plain_mean():
    values = np.random.default_rng(3).random(60)
    est = mean_interval(values, n_resamples=1000, seed=7)
    assert est.value == pytest.approx(values.mean())
    assert est.lo < est.value < est.hi
    assert mean_interval(values, n_resamples=1000, seed=7) == est  # same seed, same interval
    assert mean_interval(values, n_resamples=1000, seed=8) != est
    narrow = mean_interval(values, n_resamples=1000, seed=7, confidence=0.5)
    assert est.lo < narrow.lo < narrow.value < narrow.hi < est.hi
    assert est.scaled(100) == Estimate(100 * est.value, 100 * est.lo, 100 * est.hi)


@pytest.mark.parametrize("values", [[1.0] * 20, [0.0] * 3, [0.42], [1, 1]])
def test_degenerate_data_gives_a_point_interval_without_warnings(values):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        est = mean_interval(values)
    assert est.lo == est.value == est.hi == pytest.approx(np.mean(values))


def test_near_degenerate_data_still_contains_the_mean():
    for values in ([1.0] * 19 + [0.0], [0.0, 1.0], [0.0] * 50 + [30.0]):
        est = mean_interval(values, n_resamples=500)
        assert est.lo <= est.value <= est.hi and est.lo < est.hi


def test_bad_input_is_an_error():
    with pytest.raises(ValueError, match="non-empty"):
        mean_interval([])
    with pytest.raises(ValueError, match="same episodes"):
        difference_interval([1.0, 2.0], [1.0])


def test_coverage_on_bernoulli_successes():
    # 200 seeded trials of 100 episodes with p = 0.8: a 95 % interval should cover the
    # truth in about 95 % of them (binomial spread over 200 trials: about 1.5 points).
    rng = np.random.default_rng(2024)
    covered = 0
    for trial in range(200):
        successes = (rng.random(100) < 0.8).astype(float)
        est = mean_interval(successes, n_resamples=1000, seed=trial)
        covered += est.lo <= 0.8 <= est.hi
    assert 0.90 <= covered / 200 <= 0.99


def test_paired_interval_is_narrower_for_correlated_episodes():
    # Episode difficulty dominates both agents' SPL; B is 3 points better on each episode
    # up to small noise, which only pairing can see.
    rng = np.random.default_rng(5)
    difficulty = rng.uniform(0.1, 0.9, 80)
    a = np.clip(difficulty + rng.normal(0, 0.03, 80), 0, 1)
    b = np.clip(difficulty + 0.03 + rng.normal(0, 0.03, 80), 0, 1)
    paired = difference_interval(a, b, n_resamples=2000)
    unpaired = difference_interval(a, b, paired=False, n_resamples=2000)
    assert paired.value == pytest.approx(np.mean(b - a)) == pytest.approx(unpaired.value)
    assert paired.hi - paired.lo < 0.5 * (unpaired.hi - unpaired.lo)
    assert paired.lo > 0 > unpaired.lo  # the paired interval sees the gain, the unpaired one does not
