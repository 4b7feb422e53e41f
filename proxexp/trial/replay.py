"""A finished run re-run from its own folder, trial by trial, and checked against its record.

This is how a reader checks a published run on their own machine (``proxexp replay``): the
first K trials run again from the run's ``config.yaml`` with their recorded seeds, through
the same :class:`~proxexp.trial.build.Components` and :func:`~proxexp.trial.runner.run_trial_of`
as the run, into a temporary folder (the run folder is only read). Each trial's
``steps.csv`` is compared byte for byte with the recorded one, and its row of ``trials.csv``
cell by cell, wall-clock columns aside.

Trial outcomes are sensitive to floating-point rounding, so a replay under other library
versions than ``run.json`` records could not tell a difference of libraries from one of the
run: it is refused before any trial runs, as is a run of the real hand (no world to re-run).
"""

from __future__ import annotations

import json
import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException
from rich.console import Console

from proxexp.config import CONF_DIR, compose_run_config, with_current_names
from proxexp.trial.build import Components
from proxexp.trial.results import RunFolder, library_versions, source_commit
from proxexp.trial.runner import run_trial_of, trial_seed
from proxexp.validation import ConfigError, validate

# Columns of trials.csv that measure the machine's clock, not the trial: never equal twice.
WALL_CLOCK_COLUMNS = ("wall_time_s",)

# The groups whose options have schemas of their own (sim or real backend, each controller,
# each object); every other group's options share one schema.
SCHEMA_GROUPS = ("backend", "controller", "object")

STEPS_FILE = "steps.csv"
TRIALS_FILE = "trials.csv"


class ReplayError(Exception):
    """A run folder that cannot be replayed here; the message names the problem."""


@dataclass(frozen=True)
class Difference:
    """Where a replayed file first departs from the recorded one.

    Attributes:
        file: ``steps.csv`` or ``trials.csv``.
        column: the first differing column, or None where the difference is not one cell's.
        recorded, replayed: that column's cells as written (None: the column is absent).
        step: ``steps.csv``'s row index (0-based), None for ``trials.csv``.
        t_s: that step's recorded ``t_s`` [s], NaN where the log has none.
        detail: what differs where it is not one cell (row counts, columns, bytes).
    """

    file: str
    column: str | None = None
    recorded: str | None = None
    replayed: str | None = None
    step: int | None = None
    t_s: float = math.nan
    detail: str | None = None

    def describe(self) -> str:
        where = f"{self.file} differs"
        if self.step is not None:
            where += f" at step {self.step}"
            if math.isfinite(self.t_s):
                where += f" (t={self.t_s:.3f} s)"
        if self.column is None:
            return f"{where}: {self.detail}"
        where += ", column" if self.step is not None else " in column"
        return (
            f"{where} {self.column}: {_cell(self.recorded)} recorded, "
            f"{_cell(self.replayed)} replayed"
        )


@dataclass(frozen=True)
class TrialCheck:
    """One replayed trial against its record.

    Attributes:
        trial, seed: which trial, and the seed it ran with.
        steps_checked: False where the run folder keeps no ``steps.csv`` of it.
        differences: the first difference of its ``steps.csv``, then of its ``trials.csv``
            row; empty when both are identical.
    """

    trial: int
    seed: int
    steps_checked: bool
    differences: tuple[Difference, ...]

    @property
    def identical(self) -> bool:
        return not self.differences

    def line(self) -> str:
        head = f"trial {self.trial} (seed {self.seed})"
        if self.differences:
            return f"{head}: " + "; ".join(d.describe() for d in self.differences)
        if not self.steps_checked:
            return f"{head}: trials.csv row identical (no steps.csv recorded)"
        return f"{head}: identical"


@dataclass(frozen=True)
class ReplayReport:
    """What a replay found, trial by trial."""

    run_dir: Path
    checks: tuple[TrialCheck, ...]

    @property
    def identical(self) -> bool:
        return all(check.identical for check in self.checks)

    @property
    def rows_only(self) -> bool:
        """No trial had a ``steps.csv`` to compare: only ``trials.csv`` was checked."""
        return not any(check.steps_checked for check in self.checks)

    def summary(self) -> str:
        same = sum(check.identical for check in self.checks)
        text = f"replay: {same}/{len(self.checks)} trials identical"
        differing = [str(check.trial) for check in self.checks if not check.identical]
        if differing:
            text += f"; differing: trial {', '.join(differing)}"
        if self.rows_only:
            text += " (trials.csv rows only: the run folder keeps no steps.csv)"
        return text


def replay_run(
    run_dir: Path, trials: int | None = None, console: Console | None = None
) -> ReplayReport:
    """Re-run the first ``trials`` trials of a finished run and compare them with its record.

    Args:
        run_dir: the run folder (``docs/results.md``); only read.
        trials: how many of its recorded trials, in trial order (None: all).
        console: where the lines go (None: a new console on stderr, as ``proxexp analyze``).

    Returns:
        Each replayed trial's check; nothing is written to ``run_dir``.

    Raises:
        ReplayError: the folder is no run folder or cannot be read, ``trials`` is out of
            range, the run was on the real hand, or the installed library versions differ
            from the recorded ones (checked before any trial runs).
    """
    run_dir = Path(run_dir)
    if console is None:
        console = Console(stderr=True)
    if not run_dir.is_dir():
        raise ReplayError(f"{run_dir} is not a folder")
    loaded = _load_config(run_dir)
    recorded_rows = _load_trials_table(run_dir)
    chosen = _first_trials(recorded_rows, trials)
    info = _load_run_info(run_dir)
    backend = OmegaConf.select(loaded, "backend.name", default=None)
    if backend == "real":
        raise ReplayError(
            f"{run_dir} is a run of the real hand (backend: real): there is no world to re-run, "
            "so only simulated runs can be replayed"
        )
    mismatches = version_mismatches(info.get("versions"), library_versions())
    if mismatches:
        raise ReplayError(
            f"{run_dir} was recorded with other versions than are installed here: "
            f"{'; '.join(mismatches)}. Trial outcomes depend on them, so a replay could not "
            "tell the run's numbers from the libraries'; install the recorded versions"
        )
    cfg = _typed_config(loaded, run_dir)
    parts = Components.from_config(cfg)
    steps_kept = (run_dir / "trials").is_dir()
    _say(console, f"replaying {len(chosen)} of {len(recorded_rows)} trials of {run_dir}")
    note = _source_note(info)
    if note is not None:
        _say(console, f"note: {note}", "yellow")
    if not steps_kept:
        _say(console, "the run folder keeps no trials/ folder: checking trials.csv rows only")
    recorded = RunFolder(run_dir)
    checks = []
    with tempfile.TemporaryDirectory(prefix="proxexp-replay-") as scratch_dir:
        scratch = RunFolder(Path(scratch_dir))
        for trial in chosen:
            seed = trial_seed(cfg.seed, trial)
            scratch.write_trial(trial, run_trial_of(parts, trial, seed))
            check = _check_trial(recorded, scratch, recorded_rows, trial, seed)
            _say(console, check.line(), "green" if check.identical else "bold red")
            checks.append(check)
    report = ReplayReport(run_dir, tuple(checks))
    _say(console, report.summary())
    return report


def version_mismatches(recorded: object, installed: dict[str, str | None]) -> list[str]:
    """Each installed library whose version differs from the recorded one, as
    ``numpy 2.3.0 recorded, 2.4.6 installed`` (``not recorded``: run.json lacks it)."""
    recorded = recorded if isinstance(recorded, dict) else {}
    lines = []
    for name, version in installed.items():
        if name not in recorded:
            lines.append(f"{name} not recorded, {_version(version)} installed")
        elif recorded[name] != version:
            lines.append(
                f"{name} {_version(recorded[name])} recorded, {_version(version)} installed"
            )
    return lines


def first_steps_difference(recorded: Path, replayed: Path) -> Difference | None:
    """The first difference of two ``steps.csv`` files, or None when their bytes are equal.

    Cells are compared as written (text), so a difference in the last printed digit counts.
    """
    if recorded.read_bytes() == replayed.read_bytes():
        return None
    try:
        before = _cells(recorded)
    except (ValueError, pd.errors.ParserError) as err:
        return Difference(STEPS_FILE, detail=f"the recorded file is unreadable ({err})")
    after = _cells(replayed)
    t_s = before["t_s"] if "t_s" in before.columns else None
    if list(before.columns) != list(after.columns):
        return Difference(STEPS_FILE, detail=_columns_difference(before.columns, after.columns))
    n = min(len(before), len(after))
    unequal = before.iloc[:n].to_numpy() != after.iloc[:n].to_numpy()
    if unequal.any():
        step, col = (int(i) for i in np.argwhere(unequal)[0])
        return Difference(
            STEPS_FILE,
            column=str(before.columns[col]),
            recorded=before.iat[step, col],
            replayed=after.iat[step, col],
            step=step,
            t_s=_seconds(t_s.iat[step]) if t_s is not None else math.nan,
        )
    if len(before) != len(after):
        return Difference(
            STEPS_FILE,
            step=n,
            t_s=_seconds(t_s.iat[n]) if t_s is not None and n < len(before) else math.nan,
            detail=f"{len(before)} rows recorded, {len(after)} replayed",
        )
    return Difference(STEPS_FILE, detail="its bytes differ, though every cell is the same")


def first_row_difference(recorded: pd.Series, replayed: pd.Series) -> Difference | None:
    """The first column (recorded order) where two ``trials.csv`` rows differ, wall-clock
    columns aside; None when every other cell is the same text."""
    columns = list(recorded.index) + [c for c in replayed.index if c not in recorded.index]
    for column in columns:
        if column in WALL_CLOCK_COLUMNS:
            continue
        before = recorded.get(column)
        after = replayed.get(column)
        if before != after:
            return Difference(TRIALS_FILE, column=str(column), recorded=before, replayed=after)
    return None


def _check_trial(
    recorded: RunFolder,
    scratch: RunFolder,
    recorded_rows: pd.DataFrame,
    trial: int,
    seed: int,
) -> TrialCheck:
    differences = []
    recorded_steps = recorded.trial_dir(trial) / STEPS_FILE
    steps_checked = recorded_steps.is_file()
    if steps_checked:
        found = first_steps_difference(recorded_steps, scratch.trial_dir(trial) / STEPS_FILE)
        if found is not None:
            differences.append(found)
    replayed_rows = _cells(scratch.path / TRIALS_FILE)
    replayed_row = replayed_rows[replayed_rows["trial"] == str(trial)].iloc[0]
    found = first_row_difference(_row_of(recorded_rows, trial), replayed_row)
    if found is not None:
        differences.append(found)
    return TrialCheck(trial, seed, steps_checked, tuple(differences))


def _load_config(run_dir: Path) -> DictConfig:
    path = run_dir / "config.yaml"
    if not path.is_file():
        raise ReplayError(f"{run_dir} has no config.yaml: not a run folder")
    try:
        cfg = OmegaConf.load(path)
    except Exception as err:  # a YAML parser error has no common base class we can name
        raise ReplayError(f"cannot read {path}: {err}") from None
    if not isinstance(cfg, DictConfig):
        raise ReplayError(f"{path} is not a mapping of config groups")
    # A run saved before an option was renamed (hand=paper) replays as the renamed option.
    return with_current_names(cfg)


def _typed_config(loaded: DictConfig, run_dir: Path) -> DictConfig:
    """The run's config with its schemas' types, as the run composed it.

    ``config.yaml`` holds resolved values only; merged onto the config composed with the run's
    own options of the groups whose schemas differ, each value gets the type it ran with (a
    backend's tracker is a ``TrackerConfig``, not a mapping), and a key this proxexp does not
    know is refused instead of ignored.
    """
    choices = [
        f"{group}={loaded[group].name}"
        for group in SCHEMA_GROUPS
        if OmegaConf.select(loaded, f"{group}.name", default=None) is not None
    ]
    # The run's hand too, where this proxexp has its file: a key an older config.yaml lacks
    # then takes that hand's value (and its hand_controller's), not the default hand's.
    hand = OmegaConf.select(loaded, "hand.name", default=None)
    if hand is not None and (CONF_DIR / "hand" / f"{hand}.yaml").is_file():
        choices.append(f"hand={hand}")
    path = run_dir / "config.yaml"
    try:
        cfg = OmegaConf.merge(compose_run_config(choices), loaded)
        validate(cfg)
    except ConfigError as err:
        raise ReplayError(f"{path}: bad value: {err}") from None
    except (HydraException, OmegaConfBaseException, ValueError, TypeError) as err:
        raise ReplayError(f"{path} does not compose with this proxexp: {err}") from None
    return cfg


def _load_trials_table(run_dir: Path) -> pd.DataFrame:
    """``trials.csv`` as text cells, one row per trial, in trial order."""
    path = run_dir / TRIALS_FILE
    if not path.is_file():
        raise ReplayError(f"{run_dir} has no {TRIALS_FILE}: no finished trials to replay")
    try:
        table = _cells(path)
    except (ValueError, UnicodeDecodeError, pd.errors.ParserError) as err:
        raise ReplayError(f"{path} is corrupt: {err}") from None
    if "trial" not in table.columns:
        raise ReplayError(f"{path} is corrupt: it has no 'trial' column")
    numbers = pd.to_numeric(table["trial"], errors="coerce")
    if numbers.isna().any() or (numbers != numbers.round()).any() or (numbers < 0).any():
        bad = table["trial"][numbers.isna() | (numbers != numbers.round()) | (numbers < 0)]
        raise ReplayError(f"{path} is corrupt: trial {bad.iloc[0]!r} is not a trial index")
    if numbers.duplicated().any():
        raise ReplayError(
            f"{path} is corrupt: trial {int(numbers[numbers.duplicated()].iloc[0])} appears twice"
        )
    if table.empty:
        raise ReplayError(f"{path} holds no trials to replay")
    return table.assign(_index=numbers.astype(int)).sort_values("_index", kind="stable")


def _first_trials(table: pd.DataFrame, count: int | None) -> list[int]:
    indices = table["_index"].tolist()
    if count is None:
        return indices
    if count < 1:
        raise ReplayError(f"--trials must be at least 1, got {count}")
    if count > len(indices):
        raise ReplayError(f"--trials {count}: the run recorded only {len(indices)} trials")
    return indices[:count]


def _row_of(table: pd.DataFrame, trial: int) -> pd.Series:
    return table[table["_index"] == trial].drop(columns="_index").iloc[0]


def _load_run_info(run_dir: Path) -> dict:
    path = run_dir / "run.json"
    if not path.is_file():
        raise ReplayError(
            f"{run_dir} has no run.json: the library versions the run was recorded with are "
            "unknown, so a difference could not be told from one of the libraries"
        )
    try:
        info = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise ReplayError(f"cannot read {path}: {err}") from None
    if not isinstance(info, dict) or not isinstance(info.get("versions"), dict):
        raise ReplayError(f"{path} is corrupt: it records no library versions")
    return info


def _source_note(info: dict) -> str | None:
    """What to say when the code replaying may differ from the code that ran (or None).

    Not refused: a reader may well replay with a later commit whose numbers are unchanged.
    """
    commit, dirty = source_commit()
    recorded, recorded_dirty = info.get("git_commit"), info.get("git_dirty")
    said = []
    if recorded != commit:
        said.append(
            f"the run was recorded at commit {recorded or 'unknown'}, proxexp here is at "
            f"{commit or 'no commit'}"
        )
    if recorded_dirty:
        said.append("the recorded run's source had uncommitted changes")
    if dirty:
        said.append("proxexp's source here has uncommitted changes")
    if not said:
        return None
    return "; ".join(said) + ": a difference may come from the code"


def _say(console: Console, text: str, style: str | None = None) -> None:
    # Plain text, never wrapped: a line names files and values a reader may search for.
    console.print(text, style=style, markup=False, highlight=False, soft_wrap=True)


def _cells(path: Path) -> pd.DataFrame:
    """A CSV file's cells as the text written, empty cells as empty strings."""
    return pd.read_csv(path, dtype=str, keep_default_na=False)


def _columns_difference(before: Sequence[str], after: Sequence[str]) -> str:
    for k in range(max(len(before), len(after))):
        a = before[k] if k < len(before) else None
        b = after[k] if k < len(after) else None
        if a != b:
            return f"its columns differ at column {k}: {_cell(a)} recorded, {_cell(b)} replayed"
    return "its columns differ"


def _seconds(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return math.nan


def _cell(text: str | None) -> str:
    if text is None:
        return "absent"
    return text if text != "" else "empty"


def _version(version: str | None) -> str:
    return "not installed" if version is None else str(version)
