"""The fiducial modality's Kalman filter tracks a pushed object without lag, along either axis."""

import numpy as np
import pytest

from proxexp.config import HandConfig, ModalityConfig, TrackerConfig
from proxexp.estimation.fiducial import FiducialEstimator

DT = 1.0 / HandConfig().tof_rate_hz  # the tracker is fused once per 30 Hz tick, as in a trial
SIGMA_Z = TrackerConfig().sigma_mm * 1e-3  # the tracker's default noise, 0.5 mm
ACCEL_SIGMA = ModalityConfig().kf_accel_sigma_mps2  # what the fiducial modality runs with
PUSH_SPEED = 10e-3  # [m/s], about the speed MPPI moves the object across the hand
REST_S = 2.0  # the hand holds still after first contact before the push starts
PUSH_S = 4.0
SETTLE_S = 1.0  # the push's onset transient, excluded from the steady-state bound
N_PUSHES = 20


def steady_state_position_sigma(dt: float, accel_sigma: float, meas_sigma: float) -> float:
    """The filter's own steady-state position std after an update, in closed form.

    A constant-velocity Kalman filter with discrete white-noise acceleration reaches the
    alpha-beta filter of Kalata (1984): with the tracking index ``lam = accel_sigma dt^2 /
    meas_sigma``, ``r = (4 + lam - sqrt(8 lam + lam^2)) / 4`` and ``alpha = 1 - r^2``, and the
    updated position variance is ``alpha meas_sigma^2``. Written out here, not taken from
    filterpy, so a filter assembled wrongly cannot agree with it by construction.
    """
    lam = accel_sigma * dt**2 / meas_sigma
    r = (4.0 + lam - np.sqrt(8.0 * lam + lam**2)) / 4.0
    return float(np.sqrt(1.0 - r**2) * meas_sigma)


def push_errors(axis: int, rng: np.random.Generator) -> np.ndarray:
    """``(N_PUSHES * ticks, 2)`` estimate - truth [m] over the steady part of the pushes.

    Each push: the object rests for ``REST_S``, then moves at ``PUSH_SPEED`` along ``axis``
    for ``PUSH_S``; the tracker reads the truth plus ``N(0, SIGMA_Z)`` per axis every tick.
    """
    n_rest, n_push = round(REST_S / DT), round(PUSH_S / DT)
    t = np.arange(n_rest + n_push + 1) * DT
    truth = np.zeros((len(t), 2))
    truth[:, axis] = PUSH_SPEED * np.maximum(t - REST_S, 0.0)
    errors = []
    for _ in range(N_PUSHES):
        readings = truth + rng.normal(0.0, SIGMA_Z, truth.shape)
        kf = FiducialEstimator(DT, SIGMA_Z, ACCEL_SIGMA)
        kf.update(readings[0])  # the first reading initialises it, as at first contact
        est = np.empty_like(truth)
        est[0] = kf.estimate()
        for k in range(1, len(t)):
            kf.update(readings[k])
            est[k] = kf.estimate()
        steady = t >= REST_S + SETTLE_S
        errors.append(est[steady] - truth[steady])
    return np.concatenate(errors)


@pytest.mark.parametrize("axis", [0, 1], ids=["push_along_x", "push_along_y"])
def test_filter_tracks_a_constant_velocity_push_within_its_steady_state_sigma(axis):
    """Bound: the filter's own steady-state position std, sqrt(alpha) sigma_z = 0.31 mm.

    A constant velocity is exactly the filter's model, so once the push's onset has died out
    the estimate has no lag and its error is the measurement noise filtered by the
    steady-state gain. The truth has no random acceleration while the filter allows for
    some (``accel_sigma``), so the actual error std is below the filter's sqrt(alpha)
    sigma_z (0.28 mm here); that margin, ~10 %, is several times the sampling scatter of an
    RMS over 20 pushes x 90 ticks. The onset: the steady-state closed-loop poles have modulus
    sqrt(1 - alpha) = 0.79 per tick, so after 30 ticks (SETTLE_S) under 1e-3 of the ~1 mm
    onset lag remains. With the process noise in filterpy's per-axis order the x velocity,
    almost noiseless, stays at the rest's zero (~5 mm lag along x) and y's position gets the
    velocity noise (RMS ~0.46 mm along y): either direction fails.
    """
    kf = FiducialEstimator(DT, SIGMA_Z, ACCEL_SIGMA)
    bound = steady_state_position_sigma(DT, kf.accel_sigma, SIGMA_Z)
    errors = push_errors(axis, np.random.default_rng(11))
    rms = np.sqrt(np.mean(errors**2, axis=0))
    assert rms[axis] < bound, f"RMS {rms[axis] * 1e3:.2f} mm along the push"
    assert rms[1 - axis] < bound, f"RMS {rms[1 - axis] * 1e3:.2f} mm across the push"
