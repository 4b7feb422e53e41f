"""Seeded systematic resampling: unbiased, low-variance, reproducible."""

from __future__ import annotations

import numpy as np
import pytest

from proxexp.estimation import effective_sample_size, systematic_resample


def _weights(n: int, seed: int) -> np.ndarray:
    w = np.random.default_rng(seed).gamma(0.5, size=n)
    return w / w.sum()


def test_offspring_counts_are_floor_or_ceil_of_n_w():
    # Systematic resampling's defining property: each count is within one of N w_i.
    n = 200
    w = _weights(n, 0)
    for seed in range(20):
        counts = np.bincount(systematic_resample(w, np.random.default_rng(seed)), minlength=n)
        assert counts.sum() == n
        assert np.all(counts >= np.floor(n * w - 1e-9))
        assert np.all(counts <= np.ceil(n * w + 1e-9))


def test_offspring_counts_are_unbiased():
    n, runs = 50, 4000
    w = _weights(n, 1)
    rng = np.random.default_rng(2)
    counts = np.zeros(n)
    for _ in range(runs):
        counts += np.bincount(systematic_resample(w, rng), minlength=n)
    mean = counts / runs
    # The fractional part of N w_i decides floor vs ceil: a Bernoulli with variance <= 1/4.
    bound = 5.0 * 0.5 / np.sqrt(runs)
    np.testing.assert_array_less(np.abs(mean - n * w), bound)


def test_reproducible_with_seed_and_seed_matters():
    w = _weights(500, 3)
    a = systematic_resample(w, np.random.default_rng(7))
    b = systematic_resample(w, np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    others = [systematic_resample(w, np.random.default_rng(s)) for s in range(8, 12)]
    assert any(not np.array_equal(a, o) for o in others)


def test_zero_weights_never_survive_and_unnormalised_input():
    w = np.array([0.0, 3.0, 0.0, 1.0, 0.0])
    idx = systematic_resample(w, np.random.default_rng(0))
    assert set(idx.tolist()) <= {1, 3}
    assert np.count_nonzero(idx == 1) in (3, 4)
    assert np.all(np.diff(idx) >= 0)


def test_single_survivor():
    w = np.zeros(10)
    w[6] = 1.0
    np.testing.assert_array_equal(systematic_resample(w, np.random.default_rng(0)), [6] * 10)


@pytest.mark.parametrize("bad", [[], [0.0, 0.0], [1.0, -0.5], [1.0, np.nan], [[0.5, 0.5]]])
def test_bad_weights_raise(bad):
    with pytest.raises(ValueError):
        systematic_resample(np.array(bad, dtype=float), np.random.default_rng(0))


def test_effective_sample_size():
    assert effective_sample_size(np.ones(100)) == pytest.approx(100.0)
    assert effective_sample_size(np.eye(1, 100)[0]) == pytest.approx(1.0)
    assert effective_sample_size(np.array([1.0, 1.0, 0.0, 0.0])) == pytest.approx(2.0)
