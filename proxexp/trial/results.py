"""The run folder: written trial by trial, atomically, so a crash loses at most one trial.

Layout (``docs/results.md``): ``config.yaml`` and ``run.json`` once per run;
``trials/trial_NNNN/`` per trial, built under a temporary name and renamed when complete;
``trials.csv`` rebuilt from the trials' ``summary.json`` files and swapped in atomically.
"""

from __future__ import annotations

import json
import logging
import os
import platform
import shutil
import subprocess
from dataclasses import dataclass
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

import proxexp
from proxexp.config import with_current_names

log = logging.getLogger(__name__)

TRIAL_COLUMNS = [
    "trial",
    "seed",
    "modality",
    "backend",
    "controller",
    "success",
    "goal_dist_mm",
    "exec_time_s",
    "avg_pose_err_mm",
    "avg_pose_err_fid_mm",
    "split_share",
    "final_x_mm",
    "final_y_mm",
    "control_time_s",
    "wall_time_s",
    "status",
]
# Written only for an object whose orientation matters (a box), each after its kin, so a
# cylinder's trials.csv is as it was before theta: column -> the column it follows.
# The columns of what a trial drew (proxexp/trial/draws.py) start with this.
DRAWN_PREFIX = "drawn_"
ORIENTATION_COLUMNS = {"avg_theta_err_deg": "avg_pose_err_fid_mm", "final_theta_deg": "final_y_mm"}

# A trial's bits are the same on every CPU (proxexp/portable.py) but not with every version of
# the libraries its numbers pass through, so run.json records those (distribution names).
RECORDED_LIBRARIES = (
    "numpy",
    "scipy",
    "pandas",
    "pybullet",
    "hydra-core",
    "filterpy",
    "numba",
    "llvmlite",
)

# A git call that hangs (a network filesystem, a lock) must not hold up the run for long.
GIT_TIMEOUT_S = 5
GIT_LOCATION_VARIABLES = ("GIT_DIR", "GIT_WORK_TREE", "GIT_INDEX_FILE")

# Keys that may differ when a run folder is resumed: more trials, where it is written.
_RESUMABLE_KEYS = {"trials", "first_trial"}


class RunFolderError(RuntimeError):
    """The run folder cannot take this run (it holds another run's results)."""


@dataclass
class TrialRecord:
    """Everything a finished trial writes.

    Attributes:
        summary: the trial's row of ``trials.csv`` (keys :data:`TRIAL_COLUMNS`).
        steps: the per-step log, one row per 30 Hz tick.
        particles: ``t_s``, ``particles_mm``, ``weights`` snapshots, or None.
        fault: why an ``aborted`` trial ended (device and fault), written to ``fault.txt``.
        ends_run: the fault leaves no backend for a later trial (a lost port).
    """

    summary: dict[str, Any]
    steps: pd.DataFrame
    particles: dict[str, np.ndarray] | None = None
    fault: str | None = None
    ends_run: bool = False


class RunFolder:
    """One run's output folder."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.trials_dir = self.path / "trials"

    def trial_dir(self, trial: int) -> Path:
        return self.trials_dir / f"trial_{trial:04d}"

    def start(self, cfg: DictConfig, overrides: list[str]) -> None:
        """Write the resolved config and run info, or check they match a run being resumed.

        Raises:
            RunFolderError: if the folder holds finished trials of a different config.
        """
        self.trials_dir.mkdir(parents=True, exist_ok=True)
        resolved = OmegaConf.to_container(cfg, resolve=True, enum_to_str=True)
        config_path = self.path / "config.yaml"
        resuming = bool(self.finished_trials())
        if config_path.exists() and resuming:
            # Saved before an option was renamed (hand=paper), it resumes as the new name.
            saved = with_current_names(OmegaConf.load(config_path))
            previous = OmegaConf.to_container(saved, resolve=True)
            changed = sorted(_differing_keys(previous, resolved) - _RESUMABLE_KEYS)
            if changed:
                raise RunFolderError(
                    f"{self.path} already holds trials of a run whose config differs in "
                    f"{', '.join(changed)}; resume it with the same config or choose another "
                    f"folder (hydra.run.dir=PATH)"
                )
        _atomic_write_text(config_path, OmegaConf.to_yaml(OmegaConf.create(resolved)))
        commit, dirty = source_commit()
        info = {
            "git_commit": commit,
            "git_dirty": dirty,
            "versions": library_versions(),
            "proxexp_version": proxexp.__version__,
            "started_utc": datetime.now(UTC).isoformat(timespec="seconds"),
            "overrides": list(overrides),
        }
        if resuming:
            self._warn_if_provenance_changed(info)
        _atomic_write_text(self.path / "run.json", json.dumps(info, indent=2) + "\n")

    def _warn_if_provenance_changed(self, info: dict[str, Any]) -> None:
        """Say (in the run's log) when new trials come from other code or libraries.

        run.json describes the latest start only, so the log is where a resumed run's mix of
        commits or library versions stays on record.
        """
        try:
            previous = json.loads((self.path / "run.json").read_text())
        except (OSError, ValueError):
            return
        if not isinstance(previous, dict):
            return
        before, now = _provenance(previous), _provenance(info)
        changed = [
            f"{key} {before.get(key)} -> {now[key]}" for key in now if before.get(key) != now[key]
        ]
        if changed:
            log.warning(
                "resuming %s, whose finished trials ran with other code or libraries: %s",
                self.path,
                "; ".join(changed),
            )

    def finished_trials(self) -> set[int]:
        """Indices of trials whose folders are complete."""
        if not self.trials_dir.is_dir():
            return set()
        done = set()
        for child in self.trials_dir.iterdir():
            if child.name.startswith("trial_") and (child / "summary.json").is_file():
                try:
                    done.add(int(child.name.removeprefix("trial_")))
                except ValueError:
                    continue
        return done

    def write_trial(self, trial: int, record: TrialRecord) -> None:
        """Write a finished trial atomically, then refresh ``trials.csv``."""
        final = self.trial_dir(trial)
        tmp = self.trials_dir / f".trial_{trial:04d}.tmp"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir(parents=True)
        record.steps.to_csv(tmp / "steps.csv", index=False, float_format="%.6g")
        if record.particles is not None:
            np.savez_compressed(tmp / "particles.npz", **record.particles)
        if record.fault is not None:
            (tmp / "fault.txt").write_text(record.fault + "\n")
        columns = trial_columns([record.summary])
        summary = {key: _plain(record.summary.get(key)) for key in columns}
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
        if final.exists():
            shutil.rmtree(final)
        os.replace(tmp, final)
        self.write_index()

    def summaries(self) -> list[dict[str, Any]]:
        """The finished trials' summaries, by trial index."""
        rows = []
        for trial in sorted(self.finished_trials()):
            rows.append(json.loads((self.trial_dir(trial) / "summary.json").read_text()))
        return rows

    def write_index(self) -> pd.DataFrame:
        """Rebuild ``trials.csv`` from the trial folders (atomic replace)."""
        summaries = self.summaries()
        table = pd.DataFrame(summaries, columns=trial_columns(summaries))
        tmp = self.path / ".trials.csv.tmp"
        table.to_csv(tmp, index=False, float_format="%.6g")
        os.replace(tmp, self.path / "trials.csv")
        return table


def trial_columns(summaries: list[dict[str, Any]]) -> list[str]:
    """The columns of ``trials.csv`` for these summaries: :data:`TRIAL_COLUMNS`, and each of
    :data:`ORIENTATION_COLUMNS` that any of them has, after the column it follows."""
    present = {key for summary in summaries for key in summary}
    columns = []
    for key in TRIAL_COLUMNS:
        columns.append(key)
        columns += [c for c, after in ORIENTATION_COLUMNS.items() if after == key and c in present]
    # A trial's drawn conditions (proxexp/trial/draws.py), last, in the order they were drawn.
    drawn = dict.fromkeys(k for s in summaries for k in s if k.startswith(DRAWN_PREFIX))
    return columns + list(drawn)


def source_commit(package_dir: Path | None = None) -> tuple[str | None, bool | None]:
    """The commit of the git checkout proxexp's source runs from, and whether it is dirty.

    Only a work tree that tracks the package's own files counts (an editable install or a
    run from a checkout): a wheel installed into a virtualenv that happens to sit inside some
    other repository belongs to no commit, so the answer is ``(None, None)``, never the
    enclosing or the current directory's repository.

    Args:
        package_dir: the package's folder (default: where ``proxexp`` was imported from).

    Returns:
        ``(commit, dirty)``: the checkout's HEAD, and True when proxexp's files in it differ
        from that commit (uncommitted or untracked changes), so the commit alone does not
        reproduce the run; ``(None, None)`` when there is no such checkout.
    """
    package_dir = Path(package_dir or Path(proxexp.__file__).parent).resolve()
    tracked = _git(package_dir, "ls-files", "--", "__init__.py")
    commit = _git(package_dir, "rev-parse", "--verify", "HEAD")
    if not tracked or not commit:
        return None, None
    changes = _git(package_dir, "status", "--porcelain", "--", ".")
    return commit, None if changes is None else bool(changes)


def library_versions() -> dict[str, str | None]:
    """Python's version and each :data:`RECORDED_LIBRARIES` distribution's (None: absent)."""
    versions: dict[str, str | None] = {"python": platform.python_version()}
    # The C library's sin, exp and log are what proxexp.portable computes with.
    libc, libc_version = platform.libc_ver()
    versions["libc"] = f"{libc} {libc_version}" if libc else None
    for name in RECORDED_LIBRARIES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def _git(where: Path, *args: str) -> str | None:
    """``git args`` run in ``where``: its stripped output, or None when git fails there."""
    # Inside a git hook these point git at the hook's repository instead of ``where``.
    env = {k: v for k, v in os.environ.items() if k not in GIT_LOCATION_VARIABLES}
    try:
        out = subprocess.run(
            ["git", *args],
            cwd=where,
            env=env,
            capture_output=True,
            text=True,
            timeout=GIT_TIMEOUT_S,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def _provenance(info: dict[str, Any]) -> dict[str, Any]:
    """What in ``run.json`` decides a trial's numbers besides the config, flattened."""
    flat = {key: info.get(key) for key in ("git_commit", "git_dirty", "proxexp_version")}
    versions = info.get("versions")
    flat.update(versions if isinstance(versions, dict) else {})
    return flat


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _differing_keys(a: Any, b: Any, prefix: str = "") -> set[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        keys = set()
        for key in set(a) | set(b):
            keys |= _differing_keys(a.get(key), b.get(key), f"{prefix}{key}.")
        return keys
    return set() if a == b else {prefix.rstrip(".")}
