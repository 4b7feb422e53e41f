"""The fiducial modality's estimate: the tracker's readings smoothed by a Kalman filter.

A constant-velocity Kalman filter (filterpy) over the object's (x, y, vx, vy) takes each
tracker reading; the estimate is its position, optionally predicted ahead by the tracker's
latency along its velocity. No particle filter runs in this modality.
"""

from __future__ import annotations

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter


class FiducialEstimator:
    """Smooths tracker positions with a constant-velocity Kalman filter.

    Args:
        dt: time between tracker readings [s].
        measurement_sigma: the tracker's position noise [m].
        accel_sigma: the object's assumed acceleration noise [m/s^2].
        lead_s: how far ahead of the filter's state the estimate is predicted [s]: the
            tracker's latency, so the estimate is nearer the object's present position than
            the pose the tracker measured (0: none). The simulated tracker's readings are read
            at the next 30 Hz tick after their 50 ms, so a lead of 50 ms leaves 17 ms of lag.
    """

    def __init__(
        self, dt: float, measurement_sigma: float, accel_sigma: float, lead_s: float = 0.0
    ):
        self.dt = dt
        self.accel_sigma = accel_sigma
        self.lead_s = float(lead_s)
        if self.lead_s < 0:
            raise ValueError(f"lead_s must be >= 0, got {lead_s}")
        kf = KalmanFilter(dim_x=4, dim_z=2)
        kf.F = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1]], float)
        kf.H = np.array([[1, 0, 0, 0], [0, 1, 0, 0]], float)
        kf.R = np.eye(2) * max(measurement_sigma, 1e-5) ** 2
        # filterpy orders the blocks per axis, [x, vx, y, vy], unless told the state's
        # order, [x, y, vx, vy]: in its default order x's velocity noise would land on y
        # and x's velocity would barely move, so the estimate lagged along the push.
        kf.Q = Q_discrete_white_noise(
            dim=2, dt=dt, var=accel_sigma**2, block_size=2, order_by_dim=False
        )
        self._kf = kf
        self._initialized = False

    def initialize(self, xy: np.ndarray) -> None:
        """Start at a known position with zero velocity."""
        self._kf.x = np.array([xy[0], xy[1], 0.0, 0.0])
        self._kf.P = np.diag([1e-6, 1e-6, 1e-4, 1e-4])
        self._initialized = True

    def update(self, reading_xy: np.ndarray | None) -> None:
        """Advance one tracker period and fuse a reading (None: predict only)."""
        if not self._initialized:
            if reading_xy is None:
                return
            self.initialize(reading_xy)
            return
        self._kf.predict()
        if reading_xy is not None:
            self._kf.update(np.asarray(reading_xy, dtype=float))

    def estimate(self) -> np.ndarray:
        """``(2,)`` position estimate [m], ``lead_s`` ahead of when the last reading's pose was
        measured."""
        if self.lead_s == 0.0:
            return self._kf.x[:2].copy()
        return self._kf.x[:2] + self.lead_s * self._kf.x[2:]

    def velocity(self) -> np.ndarray:
        """``(2,)`` velocity estimate [m/s]."""
        return self._kf.x[2:].copy()

    def covariance(self) -> np.ndarray:
        """``(2, 2)`` covariance [m^2] of :meth:`estimate`: the state's, carried over the lead
        (the velocity's share included; the process noise over the lead, about 0.06 mm at
        the defaults, left out)."""
        if self.lead_s == 0.0:
            return self._kf.P[:2, :2].copy()
        ahead = np.hstack([np.eye(2), self.lead_s * np.eye(2)])
        return ahead @ self._kf.P @ ahead.T
