"""The run folder: atomic trials, trials.csv rebuilt from them, resume, refusal to mix runs."""

import json

import numpy as np
import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from proxexp.cli import CONF_DIR
from proxexp.trial.results import TRIAL_COLUMNS, RunFolder, RunFolderError, TrialRecord


def _cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def _record(trial: int) -> TrialRecord:
    summary = {key: None for key in TRIAL_COLUMNS}
    summary.update(
        trial=trial,
        seed=trial,
        modality="proximity",
        success=1,
        goal_dist_mm=0.5,
        status="ok",
        avg_pose_err_mm=np.float64(2.5),
    )
    steps = pd.DataFrame({"t_s": [0.0, 1 / 30], "phase": ["approach", "control"]})
    particles = {
        "t_s": np.zeros(1),
        "particles_mm": np.zeros((1, 3, 2)),
        "weights": np.ones((1, 3)),
    }
    return TrialRecord(summary, steps, particles)


def test_trials_are_written_whole_and_indexed(tmp_path):
    folder = RunFolder(tmp_path)
    folder.start(_cfg(), ["trials=2"])
    assert (tmp_path / "config.yaml").is_file()
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["overrides"] == ["trials=2"] and info["git_commit"]
    folder.write_trial(1, _record(1))
    folder.write_trial(0, _record(0))
    table = pd.read_csv(tmp_path / "trials.csv")
    assert list(table.columns) == TRIAL_COLUMNS
    assert table["trial"].tolist() == [0, 1]
    assert table["avg_pose_err_mm"].tolist() == [2.5, 2.5]
    for trial in (0, 1):
        d = tmp_path / "trials" / f"trial_{trial:04d}"
        assert {p.name for p in d.iterdir()} == {"steps.csv", "particles.npz", "summary.json"}
    assert not list((tmp_path / "trials").glob(".*tmp"))


def test_a_half_written_trial_does_not_count_as_finished(tmp_path):
    folder = RunFolder(tmp_path)
    folder.start(_cfg(), [])
    folder.write_trial(0, _record(0))
    # A crash mid-trial leaves only a temporary folder behind.
    (tmp_path / "trials" / ".trial_0001.tmp").mkdir()
    (tmp_path / "trials" / ".trial_0001.tmp" / "steps.csv").write_text("t_s\n0\n")
    assert folder.finished_trials() == {0}
    folder.write_trial(1, _record(1))
    assert folder.finished_trials() == {0, 1}


def test_resuming_with_another_config_is_refused(tmp_path):
    folder = RunFolder(tmp_path)
    folder.start(_cfg("modality=proximity"), [])
    folder.write_trial(0, _record(0))
    RunFolder(tmp_path).start(_cfg("modality=proximity", "trials=20"), [])  # more trials: fine
    with pytest.raises(RunFolderError, match="modality"):
        RunFolder(tmp_path).start(_cfg("modality=tactile"), [])
