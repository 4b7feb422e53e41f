"""`proxexp run` end to end into a temporary folder: files, resume, reproducibility."""

import json
import subprocess
import sys

import pandas as pd
import pytest

from proxexp.trial.results import TRIAL_COLUMNS


def proxexp(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "proxexp.cli", *args], capture_output=True, text=True
    )


SHORT = ["controller=scripted", "task.timeout_s=2"]


@pytest.fixture(scope="module")
def scripted_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("scripted") / "run"
    result = proxexp("run", *SHORT, "trials=2", f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, result.stderr
    return run_dir, result


def test_scripted_run_writes_the_results_layout(scripted_run):
    run_dir, _ = scripted_run
    table = pd.read_csv(run_dir / "trials.csv")
    assert list(table.columns) == TRIAL_COLUMNS
    assert table["trial"].tolist() == [0, 1]
    assert set(table["modality"]) == {"proximity"} and set(table["controller"]) == {"scripted"}
    assert table["goal_dist_mm"].notna().all()
    assert table["avg_pose_err_mm"].notna().all()  # proximity: the filter ran
    info = json.loads((run_dir / "run.json").read_text())
    assert info["git_commit"]
    assert "name: scripted" in (run_dir / "config.yaml").read_text()
    for trial in (0, 1):
        steps = pd.read_csv(run_dir / "trials" / f"trial_{trial:04d}" / "steps.csv")
        assert set(steps["phase"]) == {"approach", "control"}
        for column in ["true_x_mm", "q5_deg", "tof7_mm", "cmd1_rad", "brake5", "est_x_mm"]:
            assert column in steps.columns
        control = steps[steps["phase"] == "control"]
        assert control["t_contact_s"].max() == pytest.approx(2.0, abs=0.05)
        assert control["est_x_mm"].notna().all()
        assert steps["tof0_mm"].between(0, 255).all()


def test_terminal_shows_a_line_per_trial_and_a_summary(scripted_run):
    _, result = scripted_run
    assert "trial   0 (seed 0)" in result.stderr and "trial   1 (seed 1)" in result.stderr
    assert "summary: " in result.stderr and "goal dist" in result.stderr


def test_same_seed_same_numbers_other_seed_other_numbers(scripted_run, tmp_path):
    run_dir, _ = scripted_run
    again = tmp_path / "again"
    assert proxexp("run", *SHORT, "trials=1", f"hydra.run.dir={again}").returncode == 0
    first = pd.read_csv(run_dir / "trials" / "trial_0000" / "steps.csv")
    repeat = pd.read_csv(again / "trials" / "trial_0000" / "steps.csv")
    pd.testing.assert_frame_equal(first, repeat)
    other = tmp_path / "other"
    assert proxexp("run", *SHORT, "trials=1", "seed=7", f"hydra.run.dir={other}").returncode == 0
    different = pd.read_csv(other / "trials" / "trial_0000" / "steps.csv")
    assert not first["tof0_mm"].equals(different["tof0_mm"]) or not first["true_x_mm"].equals(
        different["true_x_mm"]
    )


def test_interrupted_run_resumes_and_skips_finished_trials(tmp_path):
    run_dir = tmp_path / "run"
    assert proxexp("run", *SHORT, "trials=1", f"hydra.run.dir={run_dir}").returncode == 0
    summary = run_dir / "trials" / "trial_0000" / "summary.json"
    before = summary.read_text()
    # A crash in the middle of trial 1 leaves a temporary folder behind.
    (run_dir / "trials" / ".trial_0001.tmp").mkdir()
    result = proxexp("run", *SHORT, "trials=2", f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, result.stderr
    assert "resuming: 1 trials already finished" in result.stderr
    assert summary.read_text() == before  # trial 0 was not rerun
    table = pd.read_csv(run_dir / "trials.csv")
    assert table["trial"].tolist() == [0, 1]
    assert not (run_dir / "trials" / ".trial_0001.tmp").exists()


def test_resuming_into_a_folder_of_another_modality_is_refused(tmp_path):
    run_dir = tmp_path / "run"
    assert proxexp("run", *SHORT, "trials=1", f"hydra.run.dir={run_dir}").returncode == 0
    result = proxexp("run", *SHORT, "modality=tactile", "trials=1", f"hydra.run.dir={run_dir}")
    assert result.returncode == 2
    assert "modality" in result.stderr


def test_a_shard_of_trials_reproduces_the_same_trials_of_a_whole_run(tmp_path):
    shard, alone = tmp_path / "shard", tmp_path / "alone"
    result = proxexp("run", *SHORT, "trials=1", "first_trial=3", f"hydra.run.dir={shard}")
    assert result.returncode == 0
    assert proxexp("run", *SHORT, "trials=1", "seed=3", f"hydra.run.dir={alone}").returncode == 0
    table = pd.read_csv(shard / "trials.csv")
    assert table["trial"].tolist() == [3] and table["seed"].tolist() == [3]
    pd.testing.assert_frame_equal(
        pd.read_csv(shard / "trials" / "trial_0003" / "steps.csv"),
        pd.read_csv(alone / "trials" / "trial_0000" / "steps.csv"),
    )
