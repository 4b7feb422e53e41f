"""How sure a result is: bootstrap intervals, effect sizes with intervals, and power (design §6).

Everything random draws from ``numpy.random.Generator`` objects seeded from
:attr:`ConfidenceSettings.seed` and the name of what they resample (:func:`generator_for`),
so an analysis is reproducible bit for bit and adding a group or a metric does not change
the intervals of the others.

- **Table I cells** (mean pose error, goal distance, execution time): percentile bootstrap
  interval of the mean, resampling the group's trials with replacement.
- **Success rate**: Wilson score interval. A bootstrap of 10/10 successes resamples only
  successes and would claim [1, 1]; Wilson's interval says what ten successes can and
  cannot exclude (10/10: [0.72, 1]).
- **Effect sizes** of a comparison of group 1 with group 2: the rank-biserial correlation
  ``r = 1 - 2U/(n1 n2)`` (> 0: group 1 smaller, as in ``stats.csv``), the difference of
  means ``mean_1 - mean_2`` and the ratio ``mean_2 / mean_1``, each with a percentile
  bootstrap interval that resamples both groups independently. With complete separation
  (every value of one group below every value of the other) every resample of r is ±1 and
  its interval collapses to a point; the power then says more about a rerun.
- **Success rates** are compared with Fisher's exact test (two-sided); its power is found the
  same way, by drawing ``power_n`` outcomes with replacement from each group's trials.
- **Power** of an experiment with :attr:`ConfidenceSettings.power_n` trials per group to
  find the difference at :attr:`ConfidenceSettings.alpha`: draw ``power_n`` trials with
  replacement from each group's trials at hand, run the two-sided Mann–Whitney U test, and
  report the share of draws with p < alpha. This treats the observed trials as the
  population, so it says how often a ten-trial rerun of *this* experiment would find *this*
  difference, not what the true difference is.
- **Too few trials**: with fewer than :attr:`ConfidenceSettings.min_group_n` trials in a
  group, none of the above is estimated (NaN): a percentile bootstrap and a resampled power
  treat the trials at hand as the population, and a handful of trials is not one. The
  Wilson interval of a success rate is not a resampling and is kept at any size.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ConfidenceSettings:
    """How the intervals and the power are estimated (the one home of these defaults).

    Attributes:
        level: coverage of every interval (0.95: 95 % intervals).
        n_resamples: bootstrap resamples per interval; 4000 puts the Monte Carlo error of a
            95 % percentile bound well below the one decimal Table I shows.
        power_n: trials per group of the experiment whose power is estimated (the paper's
            ten).
        alpha: significance level of that experiment's test.
        power_resamples: simulated experiments per power estimate; 2000 gives a standard
            error of at most 0.011.
        seed: seed of the analysis's generator; fixed so ``proxexp analyze`` is reproducible.
        min_group_n: the fewest trials per group from which a bootstrap interval, a
            resampled power or a verdict is given (see below).
    """

    level: float = 0.95
    n_resamples: int = 4000
    power_n: int = 10
    alpha: float = 0.05
    power_resamples: int = 2000
    seed: int = 0
    # Chernick, Bootstrap Methods: A Guide for Practitioners and Researchers (2nd ed., Wiley
    # 2008, ch. 8, "Too small of a sample size"): the bootstrap is not to be trusted on
    # fewer than about ten observations, whose empirical distribution is too coarse a
    # stand-in for the population. Hesterberg, "What teachers should know about the
    # bootstrap" (The American Statistician 69(4), 2015): a percentile interval of a mean is
    # too narrow in small samples, like a z interval with the divisor-n deviation; for
    # normal data that makes a nominal 95 % interval cover about 90 % at n = 10, 85 % at 5
    # and 60 % at 2. Ten is also the power's experiment size (power_n): fewer trials would
    # simulate a ten-trial rerun from repeats of the same few.
    min_group_n: int = 10

    def __post_init__(self) -> None:
        if not 0.0 < self.level < 1.0:
            raise ValueError(f"confidence level must lie in (0, 1), got {self.level}")
        if not 0.0 < self.alpha < 1.0:
            raise ValueError(f"alpha must lie in (0, 1), got {self.alpha}")
        for name in ("n_resamples", "power_n", "power_resamples", "min_group_n"):
            if getattr(self, name) < 2:
                raise ValueError(f"{name} must be at least 2, got {getattr(self, name)}")


def generator_for(settings: ConfidenceSettings, *names: str) -> np.random.Generator:
    """The generator for one quantity, e.g. ``("Goal dist", "proximity", "tactile")``.

    Seeded by the settings' seed and a CRC-32 of the names (Python's ``hash`` of a string
    changes between interpreter runs), so it depends on nothing else in the analysis.
    """
    key = zlib.crc32("\x1f".join(names).encode("utf-8"))
    return np.random.default_rng([settings.seed, key])


def _percentiles(samples: np.ndarray, level: float) -> tuple[float, float]:
    """The two-sided percentile interval of bootstrap ``samples`` (NaN-free)."""
    tail = 100.0 * (1.0 - level) / 2.0
    lo, hi = np.percentile(samples, [tail, 100.0 - tail])
    return float(lo), float(hi)


def bootstrap_mean_interval(
    values: np.ndarray, rng: np.random.Generator, settings: ConfidenceSettings
) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``(n,)`` values.

    Returns:
        ``(lo, hi)``; NaN, NaN with fewer than ``settings.min_group_n`` values.
    """
    values = np.asarray(values, dtype=float)
    n = len(values)
    if n < settings.min_group_n:
        return math.nan, math.nan
    idx = rng.integers(0, n, size=(settings.n_resamples, n))
    return _percentiles(values[idx].mean(axis=1), settings.level)


def wilson_interval(k: int, n: int, level: float) -> tuple[float, float]:
    """Wilson score interval of a success rate from ``k`` successes in ``n`` trials.

    Returns:
        ``(lo, hi)`` within [0, 1]; NaN, NaN when ``n == 0``.
    """
    if n == 0:
        return math.nan, math.nan
    if not 0 <= k <= n:
        raise ValueError(f"successes must lie in 0..{n}, got {k}")
    from scipy.stats import norm  # imported when used: it takes a second

    z = float(norm.ppf(0.5 + level / 2.0))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # At k = 0 or k = n the bound is exactly 0 or 1; rounding must not move it off.
    lo = 0.0 if k == 0 else max(0.0, centre - half)
    hi = 1.0 if k == n else min(1.0, centre + half)
    return lo, hi


def rank_biserial(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Rank-biserial correlation ``1 - 2U/(n1 n2)`` of samples batched on the leading axis.

    Args:
        x: ``(..., n1)`` first samples.
        y: ``(..., n2)`` second samples.

    Returns:
        ``(...)`` r; > 0 when x tends to be the smaller (U counts pairs with x > y, ties 1/2).
    """
    x = np.asarray(x, dtype=float)[..., :, None]
    y = np.asarray(y, dtype=float)[..., None, :]
    u = (x > y).sum(axis=(-2, -1)) + 0.5 * (x == y).sum(axis=(-2, -1))
    return 1.0 - 2.0 * u / (x.shape[-2] * y.shape[-1])


@dataclass(frozen=True)
class Effect:
    """Effect sizes of group 1 against group 2, each with its bootstrap interval.

    Attributes:
        r, r_lo, r_hi: rank-biserial correlation (> 0: group 1 smaller).
        diff, diff_lo, diff_hi: ``mean_1 - mean_2`` in the metric's unit.
        ratio, ratio_lo, ratio_hi: ``mean_2 / mean_1`` (NaN where mean_1's resamples reach 0).
    """

    r: float
    r_lo: float
    r_hi: float
    diff: float
    diff_lo: float
    diff_hi: float
    ratio: float
    ratio_lo: float
    ratio_hi: float


def effect_intervals(
    x: np.ndarray, y: np.ndarray, rng: np.random.Generator, settings: ConfidenceSettings
) -> Effect:
    """Effect sizes of ``x`` (group 1) against ``y`` (group 2) with bootstrap intervals.

    Both groups are resampled independently, as two separate sets of trials.

    Args:
        x: ``(n1,)`` group 1's values, n1 >= 1.
        y: ``(n2,)`` group 2's values, n2 >= 1.
        rng: the generator to resample with.
        settings: resample count and level.

    Returns:
        The point estimates and their intervals; intervals are NaN when either group has
        fewer than ``settings.min_group_n`` values.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(x) == 0 or len(y) == 0:
        raise ValueError(f"effect sizes need both groups non-empty (got {len(x)} and {len(y)})")
    r = float(rank_biserial(x, y))
    diff = float(x.mean() - y.mean())
    ratio = float(y.mean() / x.mean()) if x.mean() != 0 else math.nan
    if min(len(x), len(y)) < settings.min_group_n:
        nan = math.nan
        return Effect(r, nan, nan, diff, nan, nan, ratio, nan, nan)
    b = settings.n_resamples
    xs = x[rng.integers(0, len(x), size=(b, len(x)))]
    ys = y[rng.integers(0, len(y), size=(b, len(y)))]
    r_lo, r_hi = _percentiles(rank_biserial(xs, ys), settings.level)
    mx, my = xs.mean(axis=1), ys.mean(axis=1)
    diff_lo, diff_hi = _percentiles(mx - my, settings.level)
    if np.any(mx == 0):
        ratio_lo = ratio_hi = math.nan
    else:
        ratio_lo, ratio_hi = _percentiles(my / mx, settings.level)
    return Effect(r, r_lo, r_hi, diff, diff_lo, diff_hi, ratio, ratio_lo, ratio_hi)


def resampled_power(
    x: np.ndarray, y: np.ndarray, rng: np.random.Generator, settings: ConfidenceSettings
) -> float:
    """Power of a ``power_n``-per-group Mann–Whitney experiment, by resampling the trials.

    Draws ``power_n`` values with replacement from each of ``x`` and ``y``,
    ``power_resamples`` times, and tests each pair of draws two-sided. Draws with
    replacement nearly always hold ties, so the test is the normal approximation with tie
    and continuity correction, which is also what ``stats.csv`` uses for ten trials.

    Args:
        x: ``(n1,)`` group 1's values, n1 >= 1.
        y: ``(n2,)`` group 2's values, n2 >= 1.
        rng: the generator to draw with.
        settings: ``power_n``, ``alpha`` and ``power_resamples``.

    Returns:
        The share of simulated experiments with p < alpha; NaN when either group has fewer
        than ``settings.min_group_n`` values.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(x) == 0 or len(y) == 0:
        raise ValueError(f"power needs both groups non-empty (got {len(x)} and {len(y)})")
    if min(len(x), len(y)) < settings.min_group_n:
        return math.nan
    shape = (settings.power_resamples, settings.power_n)
    xs = x[rng.integers(0, len(x), size=shape)]
    ys = y[rng.integers(0, len(y), size=shape)]
    from scipy.stats import mannwhitneyu

    p = mannwhitneyu(xs, ys, alternative="two-sided", method="asymptotic", axis=1).pvalue
    # A draw whose values are all equal has no ranks to compare: scipy gives NaN; no finding.
    return float(np.mean(np.nan_to_num(p, nan=1.0) < settings.alpha))


def success_test(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided Fisher exact p-value of ``k1``/``n1`` successes against ``k2``/``n2``."""
    if n1 == 0 or n2 == 0:
        raise ValueError(f"a success test needs both groups non-empty (got {n1} and {n2})")
    from scipy.stats import fisher_exact

    return float(fisher_exact([[k1, n1 - k1], [k2, n2 - k2]]).pvalue)


def resampled_success_power(
    k1: int, n1: int, k2: int, n2: int, rng: np.random.Generator, settings: ConfidenceSettings
) -> float:
    """Power of a ``power_n``-per-group Fisher test to tell the two success rates apart.

    Drawing ``power_n`` trials with replacement from a group with ``k`` successes in ``n``
    trials gives a Binomial(``power_n``, k/n) count of successes; each simulated experiment
    is a pair of such counts.

    Returns:
        The share of simulated experiments with p < alpha; NaN when either group has fewer
        than ``settings.min_group_n`` trials.
    """
    if min(n1, n2) < settings.min_group_n:
        return math.nan
    m = settings.power_n
    shape = settings.power_resamples
    c1 = rng.binomial(m, k1 / n1, size=shape)
    c2 = rng.binomial(m, k2 / n2, size=shape)
    # Only (m + 1)^2 distinct outcomes exist: test each once.
    p = np.array([[success_test(a, m, b, m) for b in range(m + 1)] for a in range(m + 1)])
    return float(np.mean(p[c1, c2] < settings.alpha))
