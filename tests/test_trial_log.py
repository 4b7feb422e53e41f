"""The per-step log of a trial: the fiducial modality's Kalman estimate has its own columns."""

import numpy as np
import pandas as pd
import pytest
from cli_fixtures import compose_config

from proxexp.trial.build import Components
from proxexp.trial.trial import run_trial

FID_EST = ["fid_est_x_mm", "fid_est_y_mm", "fid_est_err_mm"]


def _steps(*overrides: str) -> pd.DataFrame:
    cfg = compose_config("controller=scripted", *overrides)
    return run_trial(Components.from_config(cfg), trial=0, seed=0).steps


@pytest.fixture(scope="module")
def fiducial_steps() -> pd.DataFrame:
    return _steps("modality=fiducial", "task.timeout_s=3")


def test_fiducial_trial_logs_the_kalman_estimate_and_its_error_against_truth(fiducial_steps):
    steps = fiducial_steps
    approach = steps[steps["phase"] == "approach"]
    control = steps[steps["phase"] == "control"]
    assert len(control) >= 80
    assert approach[FID_EST].isna().all().all()  # no filter before first contact
    assert control[FID_EST].notna().all().all()
    est = control[["fid_est_x_mm", "fid_est_y_mm"]].to_numpy()
    true = control[["true_x_mm", "true_y_mm"]].to_numpy()
    np.testing.assert_allclose(
        control["fid_est_err_mm"], np.linalg.norm(est - true, axis=1), rtol=0, atol=1e-9
    )
    # The tracker is the reference, not an estimate Table I scores: the filter's columns stay
    # empty, so the pose-error statistics still skip this modality.
    assert control[["est_x_mm", "pose_err_mm", "pose_err_fid_mm"]].isna().all().all()


def test_fiducial_kalman_estimate_is_closer_to_the_truth_than_the_raw_readings(fiducial_steps):
    # Smoothing the 0.5 mm tracker noise is what the filter is for. On the scripted slow push
    # both share the tracker's latency, so the difference is the noise the filter removes (a
    # fast, accelerating push can make the filter lag more than the latency alone).
    control = fiducial_steps[fiducial_steps["phase"] == "control"]
    true = control[["true_x_mm", "true_y_mm"]].to_numpy()
    raw = control[["fid_x_mm", "fid_y_mm"]].to_numpy()
    raw_err = np.linalg.norm(raw - true, axis=1).mean()
    assert control["fid_est_err_mm"].mean() < raw_err


def test_filter_trial_leaves_the_fiducial_estimate_columns_empty():
    steps = _steps("modality=proximity", "task.timeout_s=0.5")
    control = steps[steps["phase"] == "control"]
    assert len(control) > 0
    assert control["est_x_mm"].notna().all()
    assert steps[FID_EST].isna().all().all()
