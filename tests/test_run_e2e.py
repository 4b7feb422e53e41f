"""`proxexp run` end to end into a temporary folder: files, logs, resume, reproducibility."""

import json
import logging
import os
import re
import select
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from cli_fixtures import TERMINAL_OVERRIDES, compose_config, proxexp_process

from proxexp import __file__ as PACKAGE_FILE
from proxexp.trial import runner
from proxexp.trial.results import GIT_LOCATION_VARIABLES, RECORDED_LIBRARIES, TRIAL_COLUMNS

SHORT = ["controller=scripted", "task.timeout_s=2"]


@pytest.fixture(scope="module")
def scripted_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("scripted") / "run"
    result = proxexp_process("run", *SHORT, "trials=2", f"hydra.run.dir={run_dir}")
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
    assert info["git_commit"] == _checkout_head()
    assert set(info["versions"]) == {"python", "libc", *RECORDED_LIBRARIES}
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
    assert "orientation" not in result.stderr  # a cylinder has none to report


def test_the_run_says_when_its_kernels_are_ready_and_a_finished_run_compiles_none(scripted_run):
    """How long building and compiling took is the first line after the header (the first
    run after an install spends its compile there); a run with nothing left to do skips it."""
    run_dir, result = scripted_run
    ready = [line for line in result.stderr.splitlines() if "numerical kernels ready:" in line]
    assert len(ready) == 1 and ready[0].endswith(" s"), ready
    again = proxexp_process("run", *SHORT, "trials=2", f"hydra.run.dir={run_dir}")
    assert again.returncode == 0, again.stderr
    assert "resuming: 2 trials already finished" in again.stderr
    assert "numerical kernels ready" not in again.stderr


def test_the_run_folders_log_holds_the_terminals_lines_naming_the_job(scripted_run):
    run_dir, result = scripted_run
    log_lines = (run_dir / "proxexp.log").read_text().splitlines()
    # PyBullet's C code prints its build time straight to the stream, past logging.
    shown = [line for line in result.stderr.splitlines() if not line.startswith("pybullet")]
    trial_lines = [line for line in shown if "(seed " in line]
    assert len(trial_lines) == 2 and any("summary: " in line for line in shown)
    assert all(f"[{run_dir.name}]" in line for line in shown)  # no terminal: lines name the job
    assert set(shown) <= set(log_lines)  # what the terminal showed is in the file
    assert all(f"[{run_dir.name}][INFO]" in line for line in log_lines)
    # No terminal: no bar, so neither stream holds its redraws or colours.
    assert "\x1b" not in result.stderr and "\r" not in result.stderr
    assert not any("\x1b" in line or "\r" in line for line in log_lines)


def test_on_a_terminal_a_bar_shows_the_time_remaining(tmp_path):
    run_dir = tmp_path / "run"
    shown, code = _on_a_terminal("run", *SHORT, "trials=2", f"hydra.run.dir={run_dir}")
    assert code == 0, shown
    plain = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", shown)
    # After the first trial the bar extrapolates a time remaining (h:mm:ss, not -:--:--).
    assert re.search(r"1/2 .*remaining \d+:\d\d:\d\d", plain), plain
    # The line gives the outcome trials.csv records for that trial.
    recorded = pd.read_csv(run_dir / "trials.csv").set_index("trial").loc[1]
    outcome = "success" if recorded["success"] else "failure"
    assert f"trial   1 (seed 1): {outcome}, goal dist {recorded['goal_dist_mm']:.1f} mm" in plain
    log_text = (run_dir / "proxexp.log").read_text()
    assert "\x1b" not in log_text and "remaining" not in log_text  # the bar stays off the file
    assert len(re.findall(r"\]\[run\]\[INFO\] trial +\d \(seed \d\)", log_text)) == 2


@pytest.mark.parametrize(
    ("stop", "said"),
    [(KeyboardInterrupt(), "interrupted"), (FloatingPointError("nan pose"), "failed with")],
)
def test_a_trial_that_stops_the_run_is_named_in_the_log(tmp_path, monkeypatch, caplog, stop, said):
    real_trial = runner.run_trial

    def trial_one_stops(parts, trial, seed):
        if trial == 1:
            raise stop
        return real_trial(parts, trial, seed)

    monkeypatch.setattr(runner, "run_trial", trial_one_stops)
    cfg = compose_config(*SHORT, "trials=3", "seed=5")
    with pytest.raises(type(stop)), caplog.at_level(logging.INFO, logger="proxexp"):
        runner.run_experiment(cfg, tmp_path / "run")
    last = caplog.records[-1]
    assert last.levelname == "ERROR"
    assert last.getMessage().startswith(f"trial 1 (seed 6) {said}")
    assert "1 finished trials are kept" in last.getMessage()
    assert (tmp_path / "run" / "trials" / "trial_0000" / "summary.json").is_file()


def _on_a_terminal(*args: str, timeout_s: float = 120) -> tuple[str, int]:
    """Runs ``proxexp ARGS`` with stderr on a pseudo-terminal; returns what it drew."""
    master, slave = os.openpty()
    env = {k: v for k, v in os.environ.items() if k not in TERMINAL_OVERRIDES}
    env.update(TERM="xterm-256color", COLUMNS="120")
    child = subprocess.Popen(
        [sys.executable, "-m", "proxexp.cli", *args],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=slave,
        env=env,
    )
    os.close(slave)
    drawn, deadline = b"", time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            if not select.select([master], [], [], 1.0)[0]:
                if child.poll() is not None:
                    break
                continue
            try:
                chunk = os.read(master, 65536)
            except OSError:  # the child closed the terminal
                break
            if not chunk:
                break
            drawn += chunk
    finally:
        os.close(master)
        if child.poll() is None:
            child.kill()
    return drawn.decode(errors="replace"), child.wait()


def _checkout_head() -> str:
    """HEAD of the checkout proxexp runs from here (these tests run from it)."""
    env = {k: v for k, v in os.environ.items() if k not in GIT_LOCATION_VARIABLES}

    def git(where, *args):
        out = subprocess.run(["git", *args], cwd=where, env=env, capture_output=True, text=True)
        return out.stdout.strip()

    top = git(Path(__file__).parent, "rev-parse", "--show-toplevel")
    if not top or not Path(PACKAGE_FILE).resolve().is_relative_to(Path(top).resolve()):
        pytest.skip("proxexp is not imported from this checkout (a wheel install)")
    return git(top, "rev-parse", "HEAD")


def test_same_seed_same_numbers_other_seed_other_numbers(scripted_run, tmp_path):
    run_dir, _ = scripted_run
    again = tmp_path / "again"
    assert proxexp_process("run", *SHORT, "trials=1", f"hydra.run.dir={again}").returncode == 0
    first = pd.read_csv(run_dir / "trials" / "trial_0000" / "steps.csv")
    repeat = pd.read_csv(again / "trials" / "trial_0000" / "steps.csv")
    pd.testing.assert_frame_equal(first, repeat)
    other = tmp_path / "other"
    assert (
        proxexp_process("run", *SHORT, "trials=1", "seed=7", f"hydra.run.dir={other}").returncode
        == 0
    )
    different = pd.read_csv(other / "trials" / "trial_0000" / "steps.csv")
    assert not first["tof0_mm"].equals(different["tof0_mm"]) or not first["true_x_mm"].equals(
        different["true_x_mm"]
    )


def test_interrupted_run_resumes_and_skips_finished_trials(tmp_path):
    run_dir = tmp_path / "run"
    assert proxexp_process("run", *SHORT, "trials=1", f"hydra.run.dir={run_dir}").returncode == 0
    summary = run_dir / "trials" / "trial_0000" / "summary.json"
    before = summary.read_text()
    # A crash in the middle of trial 1 leaves a temporary folder behind.
    (run_dir / "trials" / ".trial_0001.tmp").mkdir()
    result = proxexp_process("run", *SHORT, "trials=2", f"hydra.run.dir={run_dir}")
    assert result.returncode == 0, result.stderr
    assert "resuming: 1 trials already finished" in result.stderr
    assert summary.read_text() == before  # trial 0 was not rerun
    table = pd.read_csv(run_dir / "trials.csv")
    assert table["trial"].tolist() == [0, 1]
    assert not (run_dir / "trials" / ".trial_0001.tmp").exists()


def test_resuming_into_a_folder_of_another_modality_is_refused(tmp_path):
    run_dir = tmp_path / "run"
    assert proxexp_process("run", *SHORT, "trials=1", f"hydra.run.dir={run_dir}").returncode == 0
    result = proxexp_process(
        "run", *SHORT, "modality=tactile", "trials=1", f"hydra.run.dir={run_dir}"
    )
    assert result.returncode == 2
    assert "modality" in result.stderr


def test_a_shard_of_trials_reproduces_the_same_trials_of_a_whole_run(tmp_path):
    shard, alone = tmp_path / "shard", tmp_path / "alone"
    result = proxexp_process("run", *SHORT, "trials=1", "first_trial=3", f"hydra.run.dir={shard}")
    assert result.returncode == 0
    assert (
        proxexp_process("run", *SHORT, "trials=1", "seed=3", f"hydra.run.dir={alone}").returncode
        == 0
    )
    table = pd.read_csv(shard / "trials.csv")
    assert table["trial"].tolist() == [3] and table["seed"].tolist() == [3]
    pd.testing.assert_frame_equal(
        pd.read_csv(shard / "trials" / "trial_0003" / "steps.csv"),
        pd.read_csv(alone / "trials" / "trial_0000" / "steps.csv"),
    )


def test_a_box_trial_runs_end_to_end_and_its_run_folder_reloads_the_box(tmp_path):
    # The world builds the box, the grasp search finds its preset grasp, the filter tracks its
    # position and orientation for 2 s under the default hand's controller for it (MPPI on
    # hand=opposed: the gait is written for hand=pinning); the terminal reports both errors;
    # the run folder names the object, the hand and the controller.
    from omegaconf import OmegaConf

    from proxexp.analysis.figures import shape_of
    from proxexp.objects import Box

    run_dir = tmp_path / "box"
    result = proxexp_process(
        "run", "object=box", "task.timeout_s=2", "trials=1", f"hydra.run.dir={run_dir}"
    )
    assert result.returncode == 0, result.stderr
    table = pd.read_csv(run_dir / "trials.csv")
    assert table["status"].tolist() == ["ok"]
    assert table["controller"].tolist() == ["mppi"]
    assert table["avg_pose_err_mm"].iloc[0] < 10.0
    theta_err = table["avg_theta_err_deg"].iloc[0]
    assert 0.0 < theta_err < 10.0
    assert f"orientation err {theta_err:.2f} deg" in result.stderr
    assert "avg orientation err: " in result.stderr
    steps = pd.read_csv(run_dir / "trials" / "trial_0000" / "steps.csv")
    assert set(steps["phase"]) == {"approach", "control"}  # the fingertips reached the box
    saved = OmegaConf.load(run_dir / "config.yaml")
    assert isinstance(shape_of(saved), Box)
    assert (saved.hand.name, saved.dynamics.substep_s) == ("opposed", 0.025)
