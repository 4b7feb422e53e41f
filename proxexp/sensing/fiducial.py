"""The external fiducial tracker: the object's true pose plus noise, late by a latency."""

from __future__ import annotations

from collections import deque

import numpy as np

from proxexp.config import FiducialConfig

MM = 1e-3


class FiducialTracker:
    """Samples the true pose at its rate and releases each sample ``latency_s`` later.

    A pose is ``(x, y)``, or ``(x, y, theta)`` for an object whose orientation matters (a tag
    on it gives both); the orientation's noise is ``theta_sigma_deg``.

    Args:
        cfg: noise [mm, deg], latency [s] and rate [Hz].
        rng: the generator every draw comes from.
    """

    def __init__(self, cfg: FiducialConfig, rng: np.random.Generator) -> None:
        self.sigma = cfg.sigma_mm * MM
        self.theta_sigma = np.deg2rad(cfg.theta_sigma_deg)
        self.latency = float(cfg.latency_s)
        self.period = 1.0 / cfg.rate_hz
        self.rng = rng
        self.reset()

    def reset(self, t: float = 0.0) -> None:
        """Forget all samples; the next sample is due at ``t``."""
        self._pending: deque[tuple[float, np.ndarray]] = deque()
        self._latest: np.ndarray | None = None
        self._next_t = t

    def due(self, t: float) -> bool:
        """Whether a sample should be taken at time ``t`` [s]."""
        return t >= self._next_t - 1e-9

    def sample(self, t: float, true_pose: np.ndarray) -> None:
        """Take a noisy sample of ``true_pose`` at time ``t``; it is seen later.

        Args:
            t: [s].
            true_pose: ``(2,)`` position [m], or ``(3,)`` with the orientation [rad] last.
        """
        pose = np.asarray(true_pose, dtype=float)
        spread = np.array([self.sigma, self.sigma, self.theta_sigma])[: len(pose)]
        noisy = pose + spread * self.rng.standard_normal(len(pose))
        self._pending.append((t + self.latency, noisy))
        self._next_t += self.period

    def reading(self, t: float) -> np.ndarray | None:
        """The newest sample released by time ``t``, or None before the first one."""
        while self._pending and self._pending[0][0] <= t + 1e-9:
            self._latest = self._pending.popleft()[1]
        return None if self._latest is None else self._latest.copy()
