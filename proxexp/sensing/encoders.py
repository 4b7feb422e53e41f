"""The AEAT-8800 joint encoders: quantised absolute angles, sampled and held at their rate."""

from __future__ import annotations

import numpy as np


class Encoders:
    """Quantised, optionally noisy joint angle readings, sampled at a fixed rate.

    Readings are signed: an angle a hair below zero reads as a small negative value rather
    than wrapping to nearly 2*pi, which is what the real driver does after unwrapping.

    Args:
        bits: encoder resolution; one count is ``2*pi / 2**bits``.
        noise_sigma_rad: standard deviation of Gaussian noise added before quantisation.
        rate_hz: sampling rate; :meth:`update` holds the last sample in between.
        rng: the generator every draw comes from.
    """

    def __init__(
        self, bits: int, noise_sigma_rad: float, rate_hz: float, rng: np.random.Generator
    ) -> None:
        self.resolution = 2.0 * np.pi / 2**bits
        self.noise_sigma = float(noise_sigma_rad)
        self.period = 1.0 / rate_hz
        self.rng = rng
        self.value: np.ndarray | None = None
        self._next_t = 0.0

    def read(self, q: np.ndarray) -> np.ndarray:
        """One sample of true angles ``q`` ``(..., J)`` [rad] -> readings ``(..., J)`` [rad]."""
        q = np.asarray(q, dtype=float)
        noise = self.rng.standard_normal(q.shape) * self.noise_sigma
        return np.round((q + noise) / self.resolution) * self.resolution

    def reset(self, t: float, q: np.ndarray) -> np.ndarray:
        """Take a sample now and schedule the next one a period later."""
        self.value = self.read(q)
        self._next_t = t + self.period
        return self.value

    def due(self, t: float) -> bool:
        """Whether a sample is due at time ``t`` [s]."""
        # A small tolerance keeps float round-off from skipping a sample on a 30 Hz grid.
        return self.value is None or t >= self._next_t - 1e-9

    def update(self, t: float, q: np.ndarray) -> np.ndarray:
        """Sample ``q`` if a sample is due at time ``t`` [s]; return the held reading."""
        if self.due(t):
            self.value = self.read(q)
            self._next_t += self.period
        return self.value
