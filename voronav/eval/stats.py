"""How sure a mean over episodes is: seeded bootstrap confidence intervals.

Agents are compared on 40-110 episodes, where one episode moves Success by 1-2.5 points
and SPL's per-episode spread is about 30 points, so every mean gets an interval. The
resampling is :func:`scipy.stats.bootstrap` (BCa by default) with a seeded generator, so
the same results give the same intervals on every run.

Intervals are in the units of the values given (fractions in, fractions out).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import stats

CONFIDENCE = 0.95
N_RESAMPLES = 9999  # scipy's default; about 10 ms per interval on 100 episodes
SEED = 0


@dataclass(frozen=True)
class Estimate:
    """A mean (or a difference of means) with its bootstrap interval ``[lo, hi]``, in the
    units of the values it came from; ``lo <= value <= hi``."""

    value: float
    lo: float
    hi: float

    def scaled(self, factor: float) -> Estimate:
        """The same estimate in other units (e.g. ``100`` for percent)."""
        return Estimate(self.value * factor, self.lo * factor, self.hi * factor)


def _bootstrap(samples: tuple[np.ndarray, ...], statistic, value: float, *, confidence: float,
               n_resamples: int, seed: int, method: str) -> Estimate:
    """``value`` (the statistic on ``samples``) with scipy's bootstrap interval, each sample
    resampled on its own. Where the bootstrap has nothing to resample (a sample of fewer
    than two values, which scipy refuses, or every sample's values all equal, where every
    resample gives the same statistic and BCa returns NaN with a DegenerateDataWarning)
    the interval is ``[value, value]``."""
    if min(len(s) for s in samples) < 2 or all(np.ptp(s) == 0 for s in samples):
        return Estimate(value, value, value)
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        # Near-degenerate data can still defeat BCa; its NaN is handled below, so its warnings are noise.
        warnings.simplefilter("ignore", stats.DegenerateDataWarning)
        ci = stats.bootstrap(samples, statistic, n_resamples=n_resamples, vectorized=True, confidence_level=confidence,
                             method=method, rng=np.random.default_rng(seed)).confidence_interval
    lo, hi = float(ci.low), float(ci.high)
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return Estimate(value, value, value)
    # The interval comes from a finite number of resamples (and BCa's bias correction), so
    # with very few distinct values it can end a hair short of the sample statistic; the
    # report promises lo <= value <= hi.
    return Estimate(value, min(lo, value), max(hi, value))


def mean_interval(values: np.ndarray, *, confidence: float = CONFIDENCE, n_resamples: int = N_RESAMPLES,
                  seed: int = SEED, method: str = "BCa") -> Estimate:
    """Mean of ``values`` ((n,) per-episode numbers, n >= 1) with a bootstrap interval over
    episodes at level ``confidence``. ``method``: scipy's ``"BCa"``, ``"percentile"`` or
    ``"basic"``."""
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or len(values) == 0:
        raise ValueError(f"mean_interval needs a non-empty 1-D array, got shape {values.shape}")
    return _bootstrap((values,), lambda x, axis: np.mean(x, axis=axis), float(np.mean(values)),
                      confidence=confidence, n_resamples=n_resamples, seed=seed, method=method)


def difference_interval(a: np.ndarray, b: np.ndarray, *, paired: bool = True, confidence: float = CONFIDENCE,
                        n_resamples: int = N_RESAMPLES, seed: int = SEED, method: str = "BCa") -> Estimate:
    """``mean(b) - mean(a)`` with a bootstrap interval.

    paired: ``a`` and ``b`` are (n,) values of the same n episodes (entry i of both is
    episode i), resampled together, so what the episodes share (an easy house, a far
    goal) cancels out of the interval; the estimate is the mean per-episode difference.
    Unpaired: (n_a,) and (n_b,) independent samples, each resampled on its own; wider
    whenever the episodes' values are positively correlated.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim != 1 or b.ndim != 1 or not len(a) or not len(b):
        raise ValueError(f"difference_interval needs non-empty 1-D arrays, got shapes {a.shape} and {b.shape}")
    if paired and a.shape != b.shape:
        raise ValueError(f"a paired difference needs the same episodes on both sides, got {len(a)} and {len(b)}")
    if paired:
        # One sample of per-episode differences: the same interval as resampling the pairs,
        # and the degenerate guard then sees the differences (equal everywhere = no doubt).
        return mean_interval(b - a, confidence=confidence, n_resamples=n_resamples, seed=seed, method=method)
    return _bootstrap((a, b), lambda x, y, axis: np.mean(y, axis=axis) - np.mean(x, axis=axis),
                      float(np.mean(b) - np.mean(a)), confidence=confidence,
                      n_resamples=n_resamples, seed=seed, method=method)
