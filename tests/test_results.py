"""The run folder: atomic trials, trials.csv rebuilt from them, resume, refusal to mix runs."""

import json
import logging
import os
import platform
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy
from cli_fixtures import compose_config

import proxexp
from proxexp.trial.results import (
    GIT_LOCATION_VARIABLES,
    ORIENTATION_COLUMNS,
    RECORDED_LIBRARIES,
    TRIAL_COLUMNS,
    RunFolder,
    RunFolderError,
    TrialRecord,
    source_commit,
    trial_columns,
)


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
    folder.start(compose_config(), ["trials=2"])
    assert (tmp_path / "config.yaml").is_file()
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["overrides"] == ["trials=2"]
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
    folder.start(compose_config(), [])
    folder.write_trial(0, _record(0))
    # A crash mid-trial leaves only a temporary folder behind.
    (tmp_path / "trials" / ".trial_0001.tmp").mkdir()
    (tmp_path / "trials" / ".trial_0001.tmp" / "steps.csv").write_text("t_s\n0\n")
    assert folder.finished_trials() == {0}
    folder.write_trial(1, _record(1))
    assert folder.finished_trials() == {0, 1}


def test_resuming_with_another_config_is_refused(tmp_path):
    folder = RunFolder(tmp_path)
    folder.start(compose_config("modality=proximity"), [])
    folder.write_trial(0, _record(0))
    more_trials = compose_config("modality=proximity", "trials=20")
    RunFolder(tmp_path).start(more_trials, [])  # fine
    with pytest.raises(RunFolderError, match="modality"):
        RunFolder(tmp_path).start(compose_config("modality=tactile"), [])


def test_a_run_saved_under_the_hands_old_name_resumes_under_its_new_name(tmp_path):
    # Its config.yaml from before hand=paper became hand=pinning (decision 0022).
    cfg = compose_config("hand=pinning", "object=box")
    folder = RunFolder(tmp_path)
    folder.start(cfg, [])
    folder.write_trial(0, _record(0))
    saved = (tmp_path / "config.yaml").read_text()
    old = saved.replace("name: pinning", "name: paper", 1).replace("- pinning\n", "- paper\n")
    assert old.count("paper") == saved.count("paper") + 2
    (tmp_path / "config.yaml").write_text(old)
    RunFolder(tmp_path).start(cfg, [])  # the same run: resumed
    assert "name: pinning" in (tmp_path / "config.yaml").read_text()


def git(where: Path, *args: str) -> str:
    """git in ``where`` with a fixed identity, so commits work on any machine."""
    identity = ["-c", "user.name=test", "-c", "user.email=test@example.invalid"]
    env = {k: v for k, v in os.environ.items() if k not in GIT_LOCATION_VARIABLES}
    out = subprocess.run(
        ["git", *identity, *args], cwd=where, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def checkout_head() -> str:
    """HEAD of the checkout these tests (and, installed editable, proxexp) come from."""
    top = Path(git(Path(__file__).parent, "rev-parse", "--show-toplevel"))
    if not Path(proxexp.__file__).resolve().is_relative_to(top.resolve()):
        pytest.skip("proxexp is not imported from this checkout (a wheel install)")
    return git(top, "rev-parse", "HEAD")


def test_run_json_records_the_checkout_commit_and_library_versions(tmp_path):
    RunFolder(tmp_path).start(compose_config(), [])
    info = json.loads((tmp_path / "run.json").read_text())
    assert info["git_commit"] == checkout_head()
    assert isinstance(info["git_dirty"], bool)
    versions = info["versions"]
    assert set(versions) == {"python", "libc", *RECORDED_LIBRARIES}
    assert {"numpy", "pybullet", "numba", "llvmlite", "filterpy"} <= set(versions)
    assert versions["libc"] == " ".join(platform.libc_ver())
    assert versions["python"] == platform.python_version()
    assert versions["numpy"] == np.__version__ and versions["scipy"] == scipy.__version__
    assert versions["pandas"] == pd.__version__
    assert all(versions.values())  # every recorded library is installed here


def test_a_checkouts_uncommitted_change_marks_it_dirty(tmp_path):
    package = tmp_path / "repo" / "proxexp"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("")
    git(package.parent, "init", "-q")
    git(package.parent, "add", ".")
    git(package.parent, "commit", "-q", "-m", "the package")
    head = git(package.parent, "rev-parse", "HEAD")
    assert source_commit(package) == (head, False)
    (package.parent / "README.md").write_text("not the package\n")  # outside it: still clean
    assert source_commit(package) == (head, False)
    (package / "model.py").write_text("x = 1\n")  # new code that would run: dirty
    assert source_commit(package) == (head, True)
    (package / "model.py").unlink()
    (package / "__init__.py").write_text("changed = True\n")
    assert source_commit(package) == (head, True)


def test_an_installed_package_inside_another_repo_records_no_commit(tmp_path):
    # A wheel installed into a virtualenv that lives inside the user's own repository, run
    # from that repository: neither the enclosing repo's commit nor the cwd's may be taken.
    other = tmp_path / "their_repo"
    site = other / ".venv" / "lib" / "site-packages"
    shutil.copytree(
        Path(proxexp.__file__).parent, site / "proxexp", ignore=shutil.ignore_patterns("*.pyc")
    )
    (other / ".gitignore").write_text(".venv/\n")
    git(other, "init", "-q")
    git(other, "add", ".")
    git(other, "commit", "-q", "-m", "their work")
    run_dir = tmp_path / "run"
    script = (
        "import sys; from pathlib import Path; import proxexp;"
        "from hydra import compose, initialize_config_dir;"
        "from proxexp.cli import CONF_DIR; from proxexp.trial.results import RunFolder;"
        "ctx = initialize_config_dir(config_dir=str(CONF_DIR), version_base='1.3');"
        "ctx.__enter__();"
        "RunFolder(Path(sys.argv[1])).start(compose(config_name='config'), []);"
        "print(proxexp.__file__)"
    )
    env = dict(os.environ, PYTHONPATH=str(site))
    out = subprocess.run(
        [sys.executable, "-c", script, str(run_dir)],
        cwd=other,
        env=env,
        capture_output=True,
        text=True,
    )
    assert out.returncode == 0, out.stderr
    assert Path(out.stdout.strip()).is_relative_to(site)  # the copy ran, not the checkout
    info = json.loads((run_dir / "run.json").read_text())
    assert info["git_commit"] is None and info["git_dirty"] is None
    assert info["versions"]["numpy"] == np.__version__


def test_resuming_with_other_library_versions_is_logged(tmp_path, caplog):
    folder = RunFolder(tmp_path)
    folder.start(compose_config(), [])
    folder.write_trial(0, _record(0))
    info = json.loads((tmp_path / "run.json").read_text())
    info["versions"]["numpy"] = "1.0.0"
    (tmp_path / "run.json").write_text(json.dumps(info))
    with caplog.at_level(logging.WARNING, logger="proxexp"):
        RunFolder(tmp_path).start(compose_config(), [])
    assert f"numpy 1.0.0 -> {np.__version__}" in caplog.text
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="proxexp"):
        RunFolder(tmp_path).start(compose_config(), [])  # the same libraries again: nothing to say
    assert "resuming" not in caplog.text


def test_a_box_trial_adds_its_orientation_columns_beside_their_kin(tmp_path):
    folder = RunFolder(tmp_path)
    folder.start(compose_config(), [])
    record = _record(0)
    record.summary.update(avg_theta_err_deg=np.float64(1.5), final_theta_deg=-3.0)
    folder.write_trial(0, record)
    table = pd.read_csv(tmp_path / "trials.csv")
    columns = list(table.columns)
    assert columns == trial_columns([record.summary])
    assert columns.index("avg_theta_err_deg") == columns.index("avg_pose_err_fid_mm") + 1
    assert columns.index("final_theta_deg") == columns.index("final_y_mm") + 1
    assert [c for c in columns if c not in ORIENTATION_COLUMNS] == TRIAL_COLUMNS
    assert table["avg_theta_err_deg"].tolist() == [1.5]
    summary = json.loads((tmp_path / "trials" / "trial_0000" / "summary.json").read_text())
    assert summary["final_theta_deg"] == -3.0


def test_a_cylinder_trial_has_exactly_the_columns_it_had_before_theta():
    assert trial_columns([_record(0).summary]) == TRIAL_COLUMNS
