"""`proxexp replay`: a finished run re-run from its folder and checked against its record.

One short run is made per module and copied into each test, which then edits the copy the
way a corrupted or foreign record would differ, and asserts what the user sees: the exit
status and the trial, step, column and values named.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from cli_fixtures import TERMINAL_OVERRIDES, compose_config
from typer.testing import CliRunner

from proxexp.cli import app
from proxexp.trial import replay
from proxexp.trial.results import TRIAL_COLUMNS, library_versions
from proxexp.trial.runner import run_experiment

SHORT = ["controller=scripted", "task.timeout_s=1", "trials=2"]


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory) -> Path:
    run_dir = tmp_path_factory.mktemp("recorded") / "run"
    run_experiment(compose_config(*SHORT), run_dir, SHORT)
    return run_dir


@pytest.fixture
def run_dir(recorded_run, tmp_path) -> Path:
    """A copy of the recorded run this test may edit."""
    copy = tmp_path / "run"
    shutil.copytree(recorded_run, copy)
    return copy


def invoke_replay(*args: str):
    # A wide terminal, so no line the test looks for is wrapped.
    return CliRunner().invoke(app, ["replay", *map(str, args)], env={"COLUMNS": "1000"})


def folder_contents(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def edit_cell(path: Path, row: int, column: str, value: str) -> str:
    """Write ``value`` into one cell of a CSV file as written, keeping every other byte;
    returns the cell's old text."""
    lines = path.read_text().split("\n")
    header = lines[0].split(",")
    cells = lines[row + 1].split(",")
    old = cells[header.index(column)]
    cells[header.index(column)] = value
    lines[row + 1] = ",".join(cells)
    path.write_text("\n".join(lines))
    return old


def steps_of(run_dir: Path, trial: int) -> Path:
    return run_dir / "trials" / f"trial_{trial:04d}" / "steps.csv"


def test_a_replay_of_an_untouched_run_is_identical_and_leaves_the_run_as_it_was(run_dir):
    before = folder_contents(run_dir)
    result = invoke_replay(run_dir)
    assert result.exit_code == 0, result.output
    assert "trial 0 (seed 0): identical" in result.output
    assert "trial 1 (seed 1): identical" in result.output
    assert "replay: 2/2 trials identical" in result.output
    assert folder_contents(run_dir) == before


def test_an_edited_step_is_named_by_its_trial_step_time_and_column(run_dir):
    steps = pd.read_csv(steps_of(run_dir, 1))
    step = int(steps["est_x_mm"].first_valid_index()) + 3  # a row the filter has filled
    replayed = edit_cell(steps_of(run_dir, 1), step, "est_x_mm", "12.3456")
    result = invoke_replay(run_dir)
    assert result.exit_code == 1, result.output
    assert "trial 0 (seed 0): identical" in result.output
    expected = (
        f"trial 1 (seed 1): steps.csv differs at step {step} "
        f"(t={steps['t_s'][step]:.3f} s), column est_x_mm: 12.3456 recorded, {replayed} replayed"
    )
    assert expected in result.output
    assert "replay: 1/2 trials identical; differing: trial 1" in result.output


def test_an_edited_trials_row_is_named_by_its_column(run_dir):
    replayed = edit_cell(run_dir / "trials.csv", 1, "goal_dist_mm", "1.5")
    result = invoke_replay(run_dir)
    assert result.exit_code == 1, result.output
    expected = "trial 1 (seed 1): trials.csv differs in column goal_dist_mm: 1.5 recorded, "
    assert expected + f"{replayed} replayed" in result.output
    assert "steps.csv differs" not in result.output


def test_only_the_wall_time_is_left_out_of_the_rows_comparison():
    assert replay.WALL_CLOCK_COLUMNS == ("wall_time_s",)
    assert set(replay.WALL_CLOCK_COLUMNS) <= set(TRIAL_COLUMNS)
    recorded = pd.Series({"trial": "0", "control_time_s": "2.03333", "wall_time_s": "0.6"})
    assert replay.first_row_difference(recorded, recorded.replace("0.6", "0.7")) is None
    found = replay.first_row_difference(recorded, recorded.replace("2.03333", "2.0"))
    assert (found.column, found.recorded, found.replayed) == ("control_time_s", "2.03333", "2.0")


@pytest.mark.parametrize(
    ("edit", "named"),
    [
        (lambda v: v | {"numpy": "0.0.1"}, "numpy 0.0.1 recorded, {numpy} installed"),
        (lambda v: v | {"pybullet": None}, "pybullet not installed recorded, {pybullet} installed"),
        (lambda v: {k: x for k, x in v.items() if k != "scipy"}, "scipy not recorded"),
        (lambda v: v | {"python": "3.0.0"}, "python 3.0.0 recorded, {python} installed"),
    ],
)
def test_other_library_versions_are_refused_before_any_trial_runs(
    run_dir, monkeypatch, edit, named
):
    def no_trial(*args, **kwargs):
        raise AssertionError("a trial ran despite the version mismatch")

    monkeypatch.setattr(replay, "run_trial_of", no_trial)
    info = json.loads((run_dir / "run.json").read_text())
    info["versions"] = edit(info["versions"])
    (run_dir / "run.json").write_text(json.dumps(info))
    result = invoke_replay(run_dir)
    assert result.exit_code == 2, result.output
    assert named.format(**library_versions()) in result.output
    assert "install the recorded versions" in result.output
    assert "trial 0" not in result.output


def test_a_run_kept_without_its_step_logs_is_checked_on_its_rows(run_dir):
    shutil.rmtree(run_dir / "trials")
    result = invoke_replay(run_dir)
    assert result.exit_code == 0, result.output
    assert "checking trials.csv rows only" in result.output
    assert "trial 1 (seed 1): trials.csv row identical (no steps.csv recorded)" in result.output
    assert "(trials.csv rows only: the run folder keeps no steps.csv)" in result.output
    assert not (run_dir / "trials").exists()


def test_trials_k_replays_only_the_first_k(run_dir, monkeypatch):
    ran = []

    def counted(parts, trial, seed):
        ran.append(trial)
        return real_trial(parts, trial, seed)

    real_trial = replay.run_trial_of
    monkeypatch.setattr(replay, "run_trial_of", counted)
    result = invoke_replay(run_dir, "--trials", "1")
    assert result.exit_code == 0, result.output
    assert ran == [0]
    assert "replaying 1 of 2 trials" in result.output
    assert "trial 0 (seed 0): identical" in result.output and "trial 1" not in result.output
    assert "replay: 1/1 trials identical" in result.output


def test_another_commit_is_noted_and_the_run_still_checked(run_dir):
    info = json.loads((run_dir / "run.json").read_text())
    info["git_commit"] = "0" * 40
    info["git_dirty"] = True
    (run_dir / "run.json").write_text(json.dumps(info))
    result = invoke_replay(run_dir, "--trials", "1")
    assert result.exit_code == 0, result.output
    assert f"note: the run was recorded at commit {'0' * 40}, proxexp here is at" in result.output
    assert "the recorded run's source had uncommitted changes" in result.output
    assert "replay: 1/1 trials identical" in result.output


def _edit_config(run_dir: Path, old: str, new: str) -> None:
    config = run_dir / "config.yaml"
    assert old in config.read_text()
    config.write_text(config.read_text().replace(old, new))


def _real_backend(run_dir: Path) -> None:
    _edit_config(run_dir, "backend:\n  name: sim", "backend:\n  name: real")


def as_saved_before_the_hand_was_renamed(run_dir: Path) -> None:
    """Make a run folder of hand=pinning and the gait what it was when that hand was called
    hand=paper (decision 0022): its config names the old option, its trials are the same."""
    _edit_config(run_dir, "hand:\n  name: pinning", "hand:\n  name: paper")
    _edit_config(run_dir, "hands:\n  - pinning\n", "hands:\n  - paper\n")


def test_a_run_saved_under_the_hands_old_name_replays_identical(tmp_path):
    # The gait, whose list of hands names the hand too, for the shortest trial that uses it.
    overrides = ["hand=pinning", "object=box", "task.timeout_s=0.5", "trials=1"]
    run_dir = tmp_path / "run"
    run_experiment(compose_config(*overrides), run_dir, overrides)
    as_saved_before_the_hand_was_renamed(run_dir)
    result = invoke_replay(run_dir)
    assert result.exit_code == 0, result.output
    assert "replay: 1/1 trials identical" in result.output
    assert "name: paper" in (run_dir / "config.yaml").read_text()  # only read


def test_a_key_an_older_config_lacks_takes_the_runs_hand_value_not_the_default_hands(tmp_path):
    # hand=pinning's motors run at 1 rad/s, the default hand=opposed's at 0.5: a config.yaml
    # written before the key existed replays with its own hand's.
    overrides = ["hand=pinning", "controller=scripted", "task.timeout_s=1", "trials=1"]
    run_dir = tmp_path / "run"
    run_experiment(compose_config(*overrides), run_dir, overrides)
    _edit_config(run_dir, "  motor_max_speed_rad_s: 1.0\n", "")
    result = invoke_replay(run_dir)
    assert result.exit_code == 0, result.output
    assert "replay: 1/1 trials identical" in result.output


@pytest.mark.parametrize(
    ("damage", "args", "said"),
    [
        (lambda d: shutil.rmtree(d), [], "is not a folder"),
        (lambda d: (d / "config.yaml").unlink(), [], "has no config.yaml"),
        (lambda d: (d / "trials.csv").unlink(), [], "has no trials.csv"),
        (lambda d: (d / "run.json").unlink(), [], "has no run.json"),
        (lambda d: None, ["--trials", "3"], "--trials 3: the run recorded only 2 trials"),
        (lambda d: None, ["--trials", "0"], "--trials must be at least 1, got 0"),
        (lambda d: (d / "trials.csv").write_text("seed,success\n0,1\n"), [], "no 'trial' column"),
        (
            lambda d: (d / "trials.csv").write_text("trial,seed\nzero,0\n"),
            [],
            "trial 'zero' is not a trial index",
        ),
        (lambda d: (d / "trials.csv").write_text("trial\n0\n0\n"), [], "trial 0 appears twice"),
        (
            lambda d: (d / "trials.csv").write_text('trial,seed\n0,"1\n'),
            [],
            "trials.csv is corrupt",
        ),
        (lambda d: (d / "trials.csv").write_text(""), [], "trials.csv is corrupt"),
        (lambda d: (d / "config.yaml").write_text("backend: [\n"), [], "cannot read"),
        (_real_backend, [], "is a run of the real hand (backend: real)"),
        (lambda d: (d / "trials.csv").write_text("trial,seed\n"), [], "holds no trials"),
        (
            lambda d: _edit_config(d, "task:\n", "task:\n  planet: mars\n"),
            [],
            "does not compose with this proxexp",
        ),
        (lambda d: _edit_config(d, "\nseed: 0", "\nseed: -1"), [], "bad value: seed"),
    ],
)
def test_bad_input_is_a_usage_error_naming_the_problem(run_dir, damage, args, said):
    damage(run_dir)
    result = invoke_replay(run_dir, *args)
    assert result.exit_code == 2, result.output
    assert "proxexp replay: error: " in result.output and said in result.output
    assert "(seed " not in result.output  # refused before any trial ran


def test_a_run_folder_given_as_a_file_is_not_a_folder(tmp_path):
    (tmp_path / "trials.csv").write_text("trial\n0\n")
    result = invoke_replay(tmp_path / "trials.csv")
    assert result.exit_code == 2 and "is not a folder" in result.output


@pytest.mark.parametrize(
    ("recorded", "replayed", "said"),
    [
        (
            "t_s,a\n0,1\n0.5,2\n",
            "t_s,a\n0,1\n0.5,3\n",
            "differs at step 1 (t=0.500 s), column a: 2 recorded, 3 replayed",
        ),
        ("t_s,a\n0,1\n0.5,\n", "t_s,a\n0,1\n0.5,3\n", "column a: empty recorded, 3 replayed"),
        ("t_s,a\n0,1\n", "t_s,a\n0,1\n0.5,2\n", "differs at step 1: 1 rows recorded, 2 replayed"),
        ("t_s,a\n0,1\n", "t_s,b\n0,1\n", "its columns differ at column 1: a recorded, b replayed"),
        ("t_s,a\r\n0,1\r\n", "t_s,a\n0,1\n", "its bytes differ, though every cell is the same"),
        ("a\n1\n2\n", "a\n1\n3\n", "differs at step 1, column a"),  # no t_s: no time said
        ('t_s,a\n0,"1\n', "t_s,a\n0,1\n", "the recorded file is unreadable"),
    ],
)
def test_the_first_difference_of_two_step_logs_is_found_by_parsing_both(
    tmp_path, recorded, replayed, said
):
    (tmp_path / "recorded.csv").write_bytes(recorded.encode())
    (tmp_path / "replayed.csv").write_bytes(replayed.encode())
    found = replay.first_steps_difference(tmp_path / "recorded.csv", tmp_path / "replayed.csv")
    assert said in found.describe()
    same = replay.first_steps_difference(tmp_path / "replayed.csv", tmp_path / "replayed.csv")
    assert same is None


def test_a_run_made_on_another_openblas_core_replays_identical(tmp_path):
    """Bit-identical trials across CPUs: the run is made with OpenBLAS told it runs on an
    older core (other kernels, other rounding), and replayed here with the default ones."""
    run_dir = tmp_path / "run"
    env = {k: v for k, v in os.environ.items() if k not in TERMINAL_OVERRIDES}
    made = subprocess.run(
        [sys.executable, "-m", "proxexp.cli", "run", *SHORT, f"hydra.run.dir={run_dir}"],
        capture_output=True,
        text=True,
        env=env | {"OPENBLAS_CORETYPE": "Sandybridge"},
    )
    assert made.returncode == 0, made.stderr
    result = invoke_replay(run_dir)
    assert result.exit_code == 0, result.output
    assert "replay: 2/2 trials identical" in result.output
