"""The per-step log of a trial: one row per 30 Hz tick, in the units of ``docs/results.md``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from proxexp.control.brakes import config_index
from proxexp.estimation.cloud import CloudShape
from proxexp.world import Action, Observation

M_TO_MM = 1e3

_NAN2 = np.full(2, np.nan)
_NAN22 = np.full((2, 2), np.nan)


class StepLog:
    """Collects the rows of ``steps.csv`` as a trial runs."""

    def __init__(self) -> None:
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
        covariance: np.ndarray | None = None,
        ess: float | None = None,
        fiducial_estimate: np.ndarray | None = None,
        cloud: CloudShape | None = None,
    ) -> dict[str, Any]:
        """Append the row for one tick and return it.

        ``estimate`` is a filter's (proximity, tactile); ``fiducial_estimate`` the fiducial
        modality's Kalman-filtered tracker pose, kept in its own columns because it is the
        reference, not an estimate Table I scores. ``cloud`` is the particle cloud's shape,
        measured on control ticks only; its columns are empty (NaN) on every other row and for
        modalities without a filter.
        """
        est = _NAN2 if estimate is None else np.asarray(estimate)
        cov = _NAN22 if covariance is None else np.asarray(covariance)
        fid = _NAN2 if obs.fiducial_xy is None else np.asarray(obs.fiducial_xy)
        pose_err = float(np.linalg.norm(est - obs.true_xy)) if estimate is not None else math.nan
        pose_err_fid = (
            float(np.linalg.norm(est - fid))
            if estimate is not None and obs.fiducial_xy is not None
            else math.nan
        )
        fid_est = _NAN2 if fiducial_estimate is None else np.asarray(fiducial_estimate)
        fid_est_err = (
            float(np.linalg.norm(fid_est - obs.true_xy))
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

    def frame(self) -> pd.DataFrame:
        return pd.DataFrame(self._rows)


def brake_config_of(brakes: np.ndarray) -> int:
    """Index of a brake vector among the nine configurations, or -1 for any other."""
    try:
        return config_index(brakes)
    except ValueError:
        return -1
