"""A run logs the cloud's shape on control ticks and the trial's share of split ticks."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

SHORT = ["controller=scripted", "task.timeout_s=1.5", "trials=1"]


def run(tmp_path, *overrides: str):
    run_dir = tmp_path / "run"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "proxexp.cli",
            "run",
            *SHORT,
            *overrides,
            f"hydra.run.dir={run_dir}",
        ],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    steps = pd.read_csv(run_dir / "trials" / "trial_0000" / "steps.csv")
    return pd.read_csv(run_dir / "trials.csv"), steps


def test_filter_run_logs_spread_and_split_at_the_control_rate(tmp_path):
    trials, steps = run(tmp_path, "modality=tactile")
    control = steps[steps["phase"] == "control"]
    measured = control[control["cloud_along_mm"].notna()]
    # 30 Hz ticks, 5 Hz control: one measured row in six, 0.2 s apart.
    assert len(measured) == len(control) // 6
    assert np.diff(measured["t_s"].to_numpy()) == pytest.approx(0.2, abs=1e-6)
    assert (measured["cloud_along_mm"] > 0).all() and (measured["cloud_across_mm"] > 0).all()
    assert set(measured["cloud_split"]) <= {0.0, 1.0}
    assert steps.loc[steps["phase"] == "approach", "cloud_along_mm"].isna().all()
    # The cloud's spread is the covariance seen along two perpendicular axes: together they
    # carry its whole trace.
    trace = (measured["est_cov_xx_mm2"] + measured["est_cov_yy_mm2"]).to_numpy()
    spread = (measured["cloud_along_mm"] ** 2 + measured["cloud_across_mm"] ** 2).to_numpy()
    assert spread == pytest.approx(trace, rel=1e-4)  # steps.csv keeps 6 significant digits
    assert trials.loc[0, "split_share"] == pytest.approx(measured["cloud_split"].mean())


def test_fiducial_run_has_no_cloud_to_measure(tmp_path):
    trials, steps = run(tmp_path, "modality=fiducial")
    assert steps["cloud_along_mm"].isna().all() and steps["cloud_split"].isna().all()
    assert trials["split_share"].isna().all()
