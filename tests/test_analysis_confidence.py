"""Bootstrap intervals, effect intervals and resampled power on samples with a known answer."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from proxexp.analysis.confidence import (
    ConfidenceSettings,
    bootstrap_mean_interval,
    effect_intervals,
    generator_for,
    rank_biserial,
    resampled_power,
    wilson_interval,
)
from proxexp.analysis.stats import mann_whitney

FAST = ConfidenceSettings(n_resamples=1000, power_resamples=1000)


def test_bootstrap_interval_covers_the_true_mean_about_95_percent_of_the_time():
    # 400 experiments of 30 normal trials: the percentile bootstrap is known to under-cover a
    # little at n = 30 (about 93-94 %); a broken interval (too narrow, off-centre) falls far off.
    true_mean = 5.0
    covered = 0
    for seed in range(400):
        sample = np.random.default_rng(seed).normal(true_mean, 2.0, 30)
        lo, hi = bootstrap_mean_interval(sample, np.random.default_rng(1000 + seed), FAST)
        covered += lo <= true_mean <= hi
    assert 0.90 <= covered / 400 <= 0.98


def test_bootstrap_interval_width_matches_the_standard_error():
    # For a normal sample the 95 % interval of the mean is about ±1.96 s/√n.
    sample = np.random.default_rng(3).normal(0.0, 1.0, 200)
    lo, hi = bootstrap_mean_interval(sample, np.random.default_rng(4), ConfidenceSettings())
    half = 1.96 * sample.std(ddof=1) / math.sqrt(len(sample))
    assert (hi - lo) / 2 == pytest.approx(half, rel=0.1)
    assert (lo + hi) / 2 == pytest.approx(sample.mean(), abs=0.2 * half)


def test_bootstrap_is_reproducible_from_the_seed_and_changes_with_it():
    sample = np.random.default_rng(0).normal(0.0, 1.0, 10)
    settings = ConfidenceSettings(seed=7)
    first = bootstrap_mean_interval(sample, generator_for(settings, "x"), settings)
    again = bootstrap_mean_interval(sample, generator_for(settings, "x"), settings)
    other_seed = ConfidenceSettings(seed=8)
    other = bootstrap_mean_interval(sample, generator_for(other_seed, "x"), other_seed)
    other_name = bootstrap_mean_interval(sample, generator_for(settings, "y"), settings)
    assert first == again
    assert first != other
    assert first != other_name


def test_bootstrap_of_fewer_than_two_values_is_undefined():
    rng = np.random.default_rng(0)
    assert all(math.isnan(v) for v in bootstrap_mean_interval(np.array([3.0]), rng, FAST))
    assert all(math.isnan(v) for v in bootstrap_mean_interval(np.array([]), rng, FAST))


def test_wilson_interval_known_values():
    # Reference values of the Wilson score interval at 95 % (z = 1.95996).
    assert wilson_interval(10, 10, 0.95) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert wilson_interval(5, 10, 0.95) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson_interval(0, 10, 0.95) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert all(math.isnan(v) for v in wilson_interval(0, 0, 0.95))
    with pytest.raises(ValueError, match="successes must lie in 0..10"):
        wilson_interval(11, 10, 0.95)


def test_rank_biserial_agrees_with_the_u_test_batched_and_unbatched():
    rng = np.random.default_rng(5)
    x = rng.integers(0, 6, (20, 7)).astype(float)  # integer values: ties on purpose
    y = rng.integers(1, 7, (20, 9)).astype(float)
    batched = rank_biserial(x, y)
    assert batched.shape == (20,)
    for i in range(20):
        assert batched[i] == pytest.approx(mann_whitney(x[i], y[i]).r)


def test_effect_interval_of_a_known_shift_covers_it():
    rng = np.random.default_rng(11)
    x = rng.normal(10.0, 1.0, 300)
    y = rng.normal(12.0, 1.0, 300)
    effect = effect_intervals(x, y, np.random.default_rng(12), FAST)
    assert effect.diff_lo < -2.0 < effect.diff_hi
    assert effect.diff_hi - effect.diff_lo < 0.5
    assert effect.ratio_lo < 1.2 < effect.ratio_hi
    # Normal shift of 2 sd: P(x < y) = Φ(2/√2) = 0.921, so r = 2·0.921 − 1 = 0.843.
    assert effect.r_lo < 0.843 < effect.r_hi
    assert effect.r == pytest.approx(mann_whitney(x, y).r)


def test_power_of_a_huge_effect_is_one_and_of_no_effect_about_alpha():
    rng = np.random.default_rng(21)
    x = rng.normal(0.0, 1.0, 30)
    y = rng.normal(10.0, 1.0, 30)
    assert resampled_power(x, y, np.random.default_rng(1), FAST) == 1.0
    # Both groups drawn from one large pool: the test should reject at about its level.
    pool = rng.normal(0.0, 1.0, 5000)
    none = resampled_power(pool, pool, np.random.default_rng(2), ConfidenceSettings())
    assert 0.03 <= none <= 0.07


def test_power_of_a_moderate_effect_matches_direct_simulation():
    # A one-sd shift, ten per group: simulate the experiment from the true distributions and
    # compare with resampling a large sample of them (about 0.53 for Mann-Whitney).
    rng = np.random.default_rng(31)
    direct = mannwhitneyu(
        rng.normal(0.0, 1.0, (4000, 10)), rng.normal(1.0, 1.0, (4000, 10)), axis=1
    ).pvalue
    direct_power = float(np.mean(direct < 0.05))
    x, y = rng.normal(0.0, 1.0, 5000), rng.normal(1.0, 1.0, 5000)
    power = resampled_power(x, y, np.random.default_rng(32), ConfidenceSettings())
    assert 0.4 < direct_power < 0.65
    assert power == pytest.approx(direct_power, abs=0.05)


def test_power_grows_with_the_trials_per_group():
    rng = np.random.default_rng(41)
    x, y = rng.normal(0.0, 1.0, 40), rng.normal(0.8, 1.0, 40)
    small = resampled_power(x, y, np.random.default_rng(1), ConfidenceSettings(power_n=5))
    large = resampled_power(x, y, np.random.default_rng(1), ConfidenceSettings(power_n=30))
    assert small < large


def test_power_is_reproducible():
    rng = np.random.default_rng(51)
    x, y = rng.normal(0.0, 1.0, 10), rng.normal(1.0, 1.0, 10)
    settings = ConfidenceSettings(seed=3)
    first = resampled_power(x, y, generator_for(settings, "p"), settings)
    assert first == resampled_power(x, y, generator_for(settings, "p"), settings)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("level", 1.0, "confidence level"),
        ("alpha", 0.0, "alpha"),
        ("power_n", 1, "power_n"),
        ("n_resamples", 0, "n_resamples"),
    ],
)
def test_bad_settings_are_refused_by_name(field, value, message):
    with pytest.raises(ValueError, match=message):
        ConfidenceSettings(**{field: value})
