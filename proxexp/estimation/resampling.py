"""Seeded resampling for the particle filter.

filterpy's resamplers draw from numpy's global random state, which would make a trial depend
on whatever else touched that state; these take the trial's ``numpy.random.Generator``.
"""

from __future__ import annotations

import numpy as np


def systematic_resample(weights: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Systematic (low-variance) resampling: one uniform draw, ``N`` evenly spaced pointers.

    Each particle ``i`` gets ``floor(N w_i)`` or ``ceil(N w_i)`` offspring, so the expected
    count is exactly ``N w_i`` (unbiased) with the least variance of the common schemes.

    Args:
        weights: ``(N,)`` non-negative weights; normalised here (need not sum to 1).
        rng: source of the single uniform draw.

    Returns:
        ``(N,)`` int indices of the surviving particles, sorted ascending.

    Raises:
        ValueError: if the weights are empty, negative, non-finite or all zero.
    """
    w = np.asarray(weights, dtype=float)
    if w.ndim != 1 or w.size == 0:
        raise ValueError(f"weights must be a non-empty 1-D array, got shape {w.shape}")
    total = w.sum()
    if not np.isfinite(total) or total <= 0.0 or np.any(w < 0.0):
        raise ValueError("weights must be finite, non-negative and not all zero")
    n = w.size
    positions = (rng.random() + np.arange(n)) / n
    cumulative = np.cumsum(w) / total
    cumulative[-1] = 1.0  # guard against round-off leaving the last pointer unmatched
    return np.searchsorted(cumulative, positions, side="right")


def effective_sample_size(weights: np.ndarray) -> float:
    """``1 / sum(w_i^2)`` of the normalised weights: N for uniform, 1 for a single survivor.

    Args:
        weights: ``(N,)`` non-negative weights (normalised here).
    """
    w = np.asarray(weights, dtype=float)
    w = w / w.sum()
    return float(1.0 / np.sum(w * w))
