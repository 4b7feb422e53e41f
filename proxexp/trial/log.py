"""The per-step log of a trial: one row per 30 Hz tick, in the units of ``docs/results.md``;
and its reading back, one row (with the particle snapshot of its moment) at a time, which
``proxexp show --run`` and the analysis' Fig. 4 both draw from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from proxexp import portable
from proxexp.control.brakes import config_index
from proxexp.estimation.cloud import CloudShape
from proxexp.objects import ALIGNED, ObjectShape
from proxexp.world import Action, Observation

M_TO_MM = 1e3
MM = 1e-3

_NAN2 = np.full(2, np.nan)
_NAN22 = np.full((2, 2), np.nan)


class StepLog:
    """Collects the rows of ``steps.csv`` as a trial runs.

    Args:
        shape: the run's object; one whose orientation matters (a box) adds the ``*theta*``
            columns, so a cylinder's log is the same as before theta existed.
    """

    def __init__(self, shape: ObjectShape) -> None:
        self._shape = shape
        self._rows: list[dict[str, Any]] = []

    def __len__(self) -> int:
        return len(self._rows)

    def add(
        self,
        obs: Observation,
        action: Action,
        phase: str,
        t_contact: float | None,
        brake_config: int,
        estimate: np.ndarray | None = None,
        orientation: float | None = None,
        covariance: np.ndarray | None = None,
        ess: float | None = None,
        fiducial_estimate: np.ndarray | None = None,
        cloud: CloudShape | None = None,
    ) -> dict[str, Any]:
        """Append the row for one tick and return it.

        ``estimate`` is a filter's (proximity, tactile); ``fiducial_estimate`` the fiducial
        modality's Kalman-filtered tracker pose, kept in its own columns because it is the
        reference, not an estimate Table I scores. ``orientation`` is the filter's theta [rad]
        beside ``estimate`` (None for a cylinder). ``cloud`` is the particle cloud's shape,
        measured on control ticks only; its columns are empty (NaN) on every other row and for
        modalities without a filter.
        """
        est = _NAN2 if estimate is None else np.asarray(estimate)
        cov = _NAN22 if covariance is None else np.asarray(covariance)
        fid = _NAN2 if obs.fiducial_xy is None else np.asarray(obs.fiducial_xy)
        pose_err = float(portable.norm(est - obs.true_xy)) if estimate is not None else math.nan
        pose_err_fid = (
            float(portable.norm(est - fid))
            if estimate is not None and obs.fiducial_xy is not None
            else math.nan
        )
        fid_est = _NAN2 if fiducial_estimate is None else np.asarray(fiducial_estimate)
        fid_est_err = (
            float(portable.norm(fid_est - obs.true_xy))
            if fiducial_estimate is not None
            else math.nan
        )
        row: dict[str, Any] = {
            "t_s": obs.t,
            "t_contact_s": math.nan if t_contact is None else obs.t - t_contact,
            "phase": phase,
            "true_x_mm": obs.true_xy[0] * M_TO_MM,
            "true_y_mm": obs.true_xy[1] * M_TO_MM,
            "fid_x_mm": fid[0] * M_TO_MM,
            "fid_y_mm": fid[1] * M_TO_MM,
            "est_x_mm": est[0] * M_TO_MM,
            "est_y_mm": est[1] * M_TO_MM,
            "est_cov_xx_mm2": cov[0, 0] * M_TO_MM**2,
            "est_cov_xy_mm2": cov[0, 1] * M_TO_MM**2,
            "est_cov_yy_mm2": cov[1, 1] * M_TO_MM**2,
            "ess": math.nan if ess is None else ess,
            "pose_err_mm": pose_err * M_TO_MM,
            "pose_err_fid_mm": pose_err_fid * M_TO_MM,
            "fid_est_x_mm": fid_est[0] * M_TO_MM,
            "fid_est_y_mm": fid_est[1] * M_TO_MM,
            "fid_est_err_mm": fid_est_err * M_TO_MM,
        }
        if self._shape.oriented:
            row.update(self._orientation_columns(obs, orientation))
        q = np.degrees(obs.joint_angles)
        q_true = np.degrees(obs.true_joint_angles)
        for j in range(6):
            row[f"q{j}_deg"] = q[j]
        for j in range(6):
            row[f"qtrue{j}_deg"] = q_true[j]
        for m in range(2):
            row[f"motor{m}_rad"] = obs.motor_positions[m]
        for m in range(2):
            row[f"cmd{m}_rad"] = action.motor_targets[m]
        row["brake_config"] = brake_config
        for j in range(6):
            row[f"brake{j}"] = int(bool(action.brakes[j]))
        ranges_mm = np.rint(np.asarray(obs.ranges) * M_TO_MM)
        for s in range(len(ranges_mm)):
            row[f"tof{s}_mm"] = int(ranges_mm[s])
        row["contact_left"] = int(bool(obs.contacts[0]))
        row["contact_right"] = int(bool(obs.contacts[1]))
        row["cloud_along_mm"] = math.nan if cloud is None else cloud.along * M_TO_MM
        row["cloud_across_mm"] = math.nan if cloud is None else cloud.across * M_TO_MM
        row["cloud_split"] = math.nan if cloud is None else float(cloud.split)
        self._rows.append(row)
        return row

    def _orientation_columns(self, obs: Observation, orientation: float | None) -> dict:
        """The theta columns [deg]: truth, the tag's reading, the estimate and its error
        (wrapped to the shape's symmetry, signed; NaN without an estimate)."""
        est = math.nan if orientation is None else float(orientation)
        fid = math.nan if obs.fiducial_theta is None else float(obs.fiducial_theta)
        err = float(self._shape.orientation_error(est, obs.true_theta))
        return {
            "true_theta_deg": math.degrees(obs.true_theta),
            "fid_theta_deg": math.degrees(fid),
            "est_theta_deg": math.degrees(est),
            "theta_err_deg": math.degrees(err),
        }

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self._rows)


def brake_config_of(brakes: np.ndarray) -> int:
    """Index of a brake vector among the nine configurations, or -1 for any other."""
    try:
        return config_index(brakes)
    except ValueError:
        return -1


# ------------------------------------------------------------------ reading a log back

# A snapshot is taken on a row's tick, at that row's t_s; a time that lost digits on its way
# through a CSV still finds its own snapshot, and 1 ms is far below the 33 ms between rows.
SNAPSHOT_MATCH_S = 1e-3


@dataclass(frozen=True)
class ParticleSnapshots:
    """A trial's ``particles.npz``: the filter's cloud, kept every 0.5 s after contact.

    Attributes:
        t: ``(K,)`` trial time of each snapshot [s], increasing.
        particles: ``(K, N, 2)`` particle positions [m].
        theta: ``(K, N)`` each particle's orientation [rad] for a shape whose orientation
            matters (a box); None for a cylinder and for logs from before theta was kept.
    """

    t: np.ndarray
    particles: np.ndarray
    theta: np.ndarray | None

    def latest(self, t: float) -> int | None:
        """Index of the latest snapshot at or before ``t`` [s]; None before the first.

        Never a later one: a replay that showed the cloud of a moment still to come would
        show the filter knowing what it had not yet measured.
        """
        k = int(np.searchsorted(self.t, t + SNAPSHOT_MATCH_S, side="right")) - 1
        return k if k >= 0 else None


def read_particles(path: Path) -> ParticleSnapshots | None:
    """A trial's particle snapshots; None when the file is absent or holds none.

    Raises:
        ValueError: the file is unreadable or its arrays are not ``(K,)``, ``(K, N, 2)`` and
            (where kept) ``theta_deg`` ``(K, N)``; the message says which.
    """
    if not path.is_file():
        return None
    try:
        with np.load(path) as data:
            t = np.asarray(data["t_s"], dtype=float)
            particles = np.asarray(data["particles_mm"], dtype=float) * MM
            theta = (
                np.radians(np.asarray(data["theta_deg"], dtype=float))
                if "theta_deg" in data.files
                else None
            )
    except Exception as err:  # zipfile.BadZipFile, KeyError, ValueError, OSError: unusable
        raise ValueError(f"unreadable ({type(err).__name__}: {err})") from None
    shape = particles.shape
    if t.ndim != 1 or len(shape) != 3 or shape[0] != len(t) or shape[2] != 2:
        raise ValueError(f"particles_mm has shape {shape}, not (K, N, 2) for K = {len(t)} times")
    if theta is not None and theta.shape != shape[:2]:
        raise ValueError(f"theta_deg has shape {theta.shape}, not (K, N) = {shape[:2]}")
    if len(t) == 0:
        return None
    return ParticleSnapshots(t, particles, theta)


@dataclass(frozen=True)
class LoggedStep:
    """One row of ``steps.csv`` as a picture shows it, in SI units.

    Attributes:
        t: trial time [s]; t_contact: time since first contact [s], NaN before it.
        phase: ``approach``, ``control`` or ``regrasp``.
        q: ``(6,)`` joint angles [rad] (see :func:`logged_joint_angles`).
        ranges: ``(S,)`` the readings as reported [m], or None when not logged.
        object_xy: ``(2,)`` the true object (the tracker's where no truth is logged) [m].
        object_theta: its orientation [rad] (the tracker's where no truth is logged);
            :data:`~proxexp.objects.ALIGNED` in a log without theta (a cylinder's).
        estimate_xy: ``(2,)`` the modality's estimate [m], or None (none yet, or fiducial).
        estimate_theta: the estimate's orientation [rad], or None where it has none.
        particles: ``(N, 2)`` the latest snapshot at or before ``t`` [m], or None.
        particles_theta: ``(N,)`` that snapshot's orientations [rad], or None (a cylinder).
        particles_t: that snapshot's time [s], NaN without one.
    """

    t: float
    t_contact: float
    phase: str
    q: np.ndarray
    ranges: np.ndarray | None
    object_xy: np.ndarray | None
    object_theta: float
    estimate_xy: np.ndarray | None
    estimate_theta: float | None
    particles: np.ndarray | None
    particles_theta: np.ndarray | None
    particles_t: float


def logged_joint_angles(row: pd.Series) -> np.ndarray:
    """``(6,)`` joint angles [rad] of a logged row: the exact ones (``qtrue*_deg``).

    A replay shows the hand as it was, where the world cast its beams and pushed the object,
    so the picture's beams start where the readings were taken. The encoders' angles
    (``q*_deg``: quantised, noisy) are what the filter and the controller saw; they stand in
    only where a log has no exact angles (the real hand's encoders are its only angles).

    Raises:
        ValueError: the row has neither set of angles, finite.
    """
    for prefix in ("qtrue", "q"):
        cols = [f"{prefix}{j}_deg" for j in range(6)]
        if all(c in row.index for c in cols):
            q_deg = row[cols].to_numpy(dtype=float)
            if np.all(np.isfinite(q_deg)):
                return np.radians(q_deg)
    raise ValueError("no joint angles (qtrue0_deg..qtrue5_deg or q0_deg..q5_deg)")


def logged_step(
    steps: pd.DataFrame, row: int, n_sensors: int, snapshots: ParticleSnapshots | None = None
) -> LoggedStep:
    """Row ``row`` of a trial's ``steps.csv`` (read as a table) with its moment's particles.

    Args:
        steps: the table, columns as written (mm, degrees).
        row: its row index (0-based).
        n_sensors: the hand's ToF modules (``tof0_mm``...).
        snapshots: the trial's particle snapshots, or None.

    Raises:
        ValueError: the row has no joint angles.
    """
    r = steps.iloc[row]
    tof = [f"tof{j}_mm" for j in range(n_sensors)]
    ranges = r[tof].to_numpy(dtype=float) * MM if all(c in r.index for c in tof) else None
    object_xy = _finite_xy(r, "true_x_mm", "true_y_mm")
    if object_xy is None:
        object_xy = _finite_xy(r, "fid_x_mm", "fid_y_mm")
    object_theta = _finite_angle(r, "true_theta_deg")
    if object_theta is None:
        object_theta = _finite_angle(r, "fid_theta_deg")
    t = float(r["t_s"]) if "t_s" in r.index else math.nan
    k = snapshots.latest(t) if snapshots is not None and math.isfinite(t) else None
    return LoggedStep(
        t=t,
        t_contact=float(r["t_contact_s"]) if "t_contact_s" in r.index else math.nan,
        phase=str(r["phase"]) if "phase" in r.index else "?",
        q=logged_joint_angles(r),
        ranges=ranges,
        object_xy=object_xy,
        object_theta=ALIGNED if object_theta is None else object_theta,
        estimate_xy=_finite_xy(r, "est_x_mm", "est_y_mm"),
        estimate_theta=_finite_angle(r, "est_theta_deg"),
        particles=None if k is None else snapshots.particles[k],
        particles_theta=None if k is None or snapshots.theta is None else snapshots.theta[k],
        particles_t=math.nan if k is None else float(snapshots.t[k]),
    )


def _finite_xy(row: pd.Series, x: str, y: str) -> np.ndarray | None:
    if x not in row.index or y not in row.index:
        return None
    xy = np.array([row[x], row[y]], dtype=float)
    return xy * MM if np.all(np.isfinite(xy)) else None


def _finite_angle(row: pd.Series, column: str) -> float | None:
    """A logged angle [deg] in radians; None where the column is absent or empty."""
    if column not in row.index or not math.isfinite(float(row[column])):
        return None
    return math.radians(float(row[column]))
