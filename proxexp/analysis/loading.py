"""Find run folders and read their trials, tolerating whatever a crash or a bad disk left behind.

Analysis reads only what the runner wrote (``docs/results.md``): ``config.yaml``,
``trials.csv``, ``trials/trial_NNNN/{steps.csv, summary.json, particles.npz}``. It never reruns
a trial. Every file that cannot be used becomes a :class:`Problem` naming the file and why, and
the rest is still analysed; only when nothing usable is left does :func:`load_results` raise.

Files speak millimetres; everything returned here is in SI units (metres, seconds).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from proxexp.analysis.dataset import Problem, Results, Run, Trial
from proxexp.analysis.grouping import assign_groups
from proxexp.config import with_current_names
from proxexp.trial.results import DRAWN_PREFIX

MM = 1e-3

# Table I reads these from trials.csv; a file without them cannot say how a trial went.
REQUIRED_TRIAL_COLUMNS = ("trial", "success", "goal_dist_mm")
# Fig. 6 reads these from steps.csv.
POSE_TRACK_COLUMNS = ("t_s", "t_contact_s", "pose_err_mm")
# And this one where it is there: only an object whose orientation matters (a box) logs it.
THETA_TRACK_COLUMN = "theta_err_deg"
# Trials stopped by the hardware, not by the task: not an outcome of the manipulation.
EXCLUDED_STATUSES = ("aborted",)


class AnalysisError(RuntimeError):
    """Analysis cannot go on; the message says which files and why (the CLI exits 2)."""


class NoResultsError(AnalysisError):
    """Nothing usable was found under the paths given to analysis."""


def is_run_folder(path: Path) -> bool:
    """A run folder holds ``trials.csv`` or a ``trials/`` folder (docs/results.md)."""
    return (path / "trials.csv").is_file() or (path / "trials").is_dir()


def find_run_folders(paths: list[Path], problems: list[Problem]) -> list[Path]:
    """Run folders at or below ``paths`` (a sweep folder holds one per job), each once.

    A path that does not exist, or holds no run folder, is recorded in ``problems``.
    """
    found: list[Path] = []
    seen: set[Path] = set()
    for raw in paths:
        path = Path(raw)
        if path.is_file() and path.name == "trials.csv":
            path = path.parent
        if not path.exists():
            problems.append(Problem(path, "does not exist"))
            continue
        if not path.is_dir():
            problems.append(Problem(path, "is not a folder (give a run or sweep folder)"))
            continue
        here = _walk_run_folders(path)
        if not here:
            problems.append(Problem(path, "holds no run folder (no trials.csv or trials/)"))
        for run in here:
            key = run.resolve()
            if key not in seen:
                seen.add(key)
                found.append(run)
    return found


def _walk_run_folders(path: Path) -> list[Path]:
    if is_run_folder(path):
        return [path]  # a run folder's own subfolders are trials, never runs
    runs: list[Path] = []
    for child in sorted(p for p in path.iterdir() if p.is_dir()):
        # Hydra's own copies and analysis outputs never hold runs.
        if child.name.startswith(".") or child.name == "analysis":
            continue
        runs.extend(_walk_run_folders(child))
    return runs


def load_results(paths: list[Path], problems: list[Problem] | None = None) -> Results:
    """Load every run folder at or below ``paths``.

    Args:
        paths: run folders, sweep folders, or folders holding either.
        problems: list to append problems to (a new one if None).

    Returns:
        The usable runs and every problem found.

    Raises:
        NoResultsError: when no trial at all could be used; the message lists the problems.
    """
    problems = [] if problems is None else problems
    folders = find_run_folders(paths, problems)
    runs = [load_run(folder, problems) for folder in folders]
    runs = [r for r in runs if r.trials]
    if not runs:
        detail = "\n".join(f"  - {p}" for p in problems) or "  (no problems recorded)"
        where = ", ".join(str(p) for p in paths) or "(no paths)"
        raise NoResultsError(f"no usable trials found under {where}:\n{detail}")
    conditions = assign_groups(runs)
    _flag_repeated_seeds(runs, problems)
    return Results(runs=runs, problems=problems, scanned=folders, conditions=conditions)


def _flag_repeated_seeds(runs: list[Run], problems: list[Problem]) -> None:
    """Name simulated trials that repeat another run's (same group, seed and backend).

    A simulated trial is reproducible bit for bit from its seed, so two copies are one
    trial counted twice (two overlapping sweeps, a run copied into a sweep). They are kept,
    since analysis cannot know which copy the user meant, but the report says so.
    """
    first_seen: dict[tuple[str, int], Path] = {}
    repeats: dict[tuple[Path, Path], int] = {}
    for run in runs:
        for t in run.trials:
            if t.seed is None or t.backend != "sim":
                continue
            key = (t.group, t.seed)
            where = first_seen.setdefault(key, run.path)
            if where != run.path:
                repeats[(where, run.path)] = repeats.get((where, run.path), 0) + 1
    for (first, again), n in repeats.items():
        problems.append(
            Problem(
                again,
                f"{n} simulated trial(s) repeat the condition and seed of trials in {first}; "
                "each copy is counted (analyse one of the two folders to avoid it)",
            )
        )


def load_config(run_dir: Path, problems: list[Problem]) -> DictConfig | None:
    """The run's resolved ``config.yaml``, or None (with a problem) if missing or unreadable;
    an option renamed since the run is read under its new name (``hand=paper`` as
    ``hand=pinning``)."""
    path = run_dir / "config.yaml"
    if not path.is_file():
        problems.append(Problem(path, "missing; modality must come from trials.csv"))
        return None
    try:
        cfg = OmegaConf.load(path)
    except Exception as err:  # yaml.YAMLError, UnicodeDecodeError, OSError: all mean unusable
        problems.append(Problem(path, f"unreadable YAML ({type(err).__name__}: {err})"))
        return None
    if not isinstance(cfg, DictConfig):
        problems.append(Problem(path, "is not a mapping of config groups"))
        return None
    return with_current_names(cfg)


def config_modality(cfg: DictConfig | None) -> str | None:
    """``modality.name`` of a run's config, or None if absent."""
    if cfg is None:
        return None
    name = OmegaConf.select(cfg, "modality.name", default=None)
    return str(name) if name is not None else None


def load_run(run_dir: Path, problems: list[Problem]) -> Run:
    """Read one run folder: its config, ``trials.csv`` and trial folders.

    ``trials.csv`` is the primary record. A trial folder missing from it (the runner
    crashed between renaming the folder and rewriting the table) is read from its
    ``summary.json``; a listed trial without its folder or ``steps.csv`` keeps its Table I
    row but cannot contribute to Fig. 6. Every such case is recorded in ``problems``.
    """
    cfg = load_config(run_dir, problems)
    fallback_modality = config_modality(cfg)
    trials_dir = run_dir / "trials"
    folders = _trial_folders(trials_dir, problems)

    rows: dict[int, dict[str, str]] = {}
    table = run_dir / "trials.csv"
    if table.is_file():
        rows = _read_trials_csv(table, problems)
    else:
        problems.append(Problem(table, "missing; trials read from their summary.json files"))

    for number, folder in sorted(folders.items()):
        if number in rows:
            continue
        summary = folder / "summary.json"
        row = _read_summary(summary, problems)
        if row is not None:
            if table.is_file():
                problems.append(
                    Problem(folder, "no usable row in trials.csv; used its summary.json")
                )
            row["_source"] = str(summary)
            rows[number] = row

    run = Run(path=run_dir, config=cfg, info=_read_run_info(run_dir / "run.json", problems))
    for number in sorted(rows):
        source = Path(rows[number].get("_source", table))
        trial = _parse_trial(rows[number], run_dir, fallback_modality, source, problems)
        if trial is None:
            continue
        if trial.status in EXCLUDED_STATUSES:
            problems.append(
                Problem(source, f"trial {number} has status {trial.status!r}; left out")
            )
            continue
        trial.trial_dir = folders.get(number)
        if trial.trial_dir is None:
            problems.append(
                Problem(
                    trials_dir / f"trial_{number:04d}",
                    f"trial {number} is listed in trials.csv but its folder is missing; "
                    "its Table I row is used, it is left out of the figures",
                )
            )
        else:
            _attach_pose_track(trial, problems)
        run.trials.append(trial)
    return run


def _read_run_info(path: Path, problems: list[Problem]) -> dict[str, Any]:
    """``run.json`` (git commit, version, start time, overrides); {} when missing or bad."""
    if not path.is_file():
        problems.append(Problem(path, "missing; the run's commit and overrides are unknown"))
        return {}
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        problems.append(Problem(path, f"unreadable JSON ({type(err).__name__}: {err})"))
        return {}
    if not isinstance(info, dict):
        problems.append(Problem(path, "is not a JSON object"))
        return {}
    return info


def _trial_folders(trials_dir: Path, problems: list[Problem]) -> dict[int, Path]:
    folders: dict[int, Path] = {}
    if not trials_dir.is_dir():
        return folders
    for child in sorted(trials_dir.iterdir()):
        if not child.is_dir():
            continue
        if child.name.startswith(".trial_") and child.name.endswith(".tmp"):
            problems.append(Problem(child, "a trial that never finished (in flight); ignored"))
            continue
        if not child.name.startswith("trial_"):
            continue
        try:
            folders[int(child.name[len("trial_") :])] = child
        except ValueError:
            problems.append(Problem(child, "not named trial_NNNN; ignored"))
    return folders


def _read_trials_csv(path: Path, problems: list[Problem]) -> dict[int, dict[str, str]]:
    """Rows of ``trials.csv`` by trial number; malformed rows are skipped with a problem."""
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            lines = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        problems.append(Problem(path, f"unreadable ({type(err).__name__}: {err})"))
        return {}
    if not lines or not any(cell.strip() for cell in lines[0]):
        problems.append(Problem(path, "empty (no header)"))
        return {}
    header = [h.strip() for h in lines[0]]
    missing = [c for c in REQUIRED_TRIAL_COLUMNS if c not in header]
    if missing:
        problems.append(Problem(path, f"missing column(s) {', '.join(missing)}; file not used"))
        return {}
    rows: dict[int, dict[str, str]] = {}
    for line_no, cells in enumerate(lines[1:], start=2):
        if not any(c.strip() for c in cells):
            continue
        if len(cells) != len(header):
            problems.append(
                Problem(
                    path,
                    f"line {line_no} has {len(cells)} fields, the header {len(header)} "
                    "(truncated or corrupted); row skipped",
                )
            )
            continue
        row = dict(zip(header, (c.strip() for c in cells), strict=True))
        try:
            number = int(row["trial"])
        except ValueError:
            problems.append(
                Problem(path, f"line {line_no}: trial {row['trial']!r} is not an integer; skipped")
            )
            continue
        if number in rows:
            problems.append(Problem(path, f"trial {number} listed twice; the later row is used"))
        row["_line"] = str(line_no)
        rows[number] = row
    return rows


def _read_summary(path: Path, problems: list[Problem]) -> dict[str, str] | None:
    if not path.is_file():
        problems.append(Problem(path, "missing; the trial cannot be used"))
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        problems.append(Problem(path, f"unreadable JSON ({type(err).__name__}: {err})"))
        return None
    if not isinstance(data, dict):
        problems.append(Problem(path, "is not a JSON object"))
        return None
    return {k: "" if v is None else str(v) for k, v in data.items()}


def _parse_float(text: Any) -> float:
    """A CSV cell as float; empty means NaN (a metric that does not apply)."""
    text = "" if text is None else str(text).strip()
    if text == "" or text.lower() in ("nan", "none", "null"):
        return math.nan
    return float(text)


def _parse_bool(text: str) -> bool:
    value = str(text).strip().lower()
    if value in ("1", "true", "1.0"):
        return True
    if value in ("0", "false", "0.0"):
        return False
    raise ValueError(f"success {text!r} is neither 0 nor 1")


def _parse_trial(
    row: dict[str, str],
    run_dir: Path,
    fallback_modality: str | None,
    source: Path,
    problems: list[Problem],
) -> Trial | None:
    where = f"line {row['_line']}" if "_line" in row else "summary"
    number = row.get("trial", "?")
    try:
        trial = int(number)
        success = _parse_bool(row.get("success", ""))
        goal_dist = _parse_float(row.get("goal_dist_mm")) * MM
        exec_time = _parse_float(row.get("exec_time_s"))
        pose_err = _parse_float(row.get("avg_pose_err_mm")) * MM
        pose_err_fid = _parse_float(row.get("avg_pose_err_fid_mm")) * MM
        theta_err = math.radians(_parse_float(row.get("avg_theta_err_deg")))
        control_time = _parse_float(row.get("control_time_s"))
        seed_text = row.get("seed", "")
        seed = int(float(seed_text)) if str(seed_text).strip() else None
        drawn = {
            key.removeprefix(DRAWN_PREFIX): _parse_float(value)
            for key, value in row.items()
            if key.startswith(DRAWN_PREFIX)
        }
    except (ValueError, TypeError) as err:
        problems.append(Problem(source, f"{where} (trial {number}): {err}; row skipped"))
        return None
    if not math.isfinite(goal_dist) or goal_dist < 0:
        problems.append(
            Problem(source, f"{where} (trial {number}): goal_dist_mm is not a distance; skipped")
        )
        return None
    modality = (row.get("modality") or "").strip() or fallback_modality
    if not modality:
        problems.append(
            Problem(source, f"{where} (trial {number}): no modality in the row or config.yaml")
        )
        return None
    if fallback_modality and modality != fallback_modality:
        problems.append(
            Problem(
                source,
                f"{where} (trial {number}): modality {modality!r} differs from config.yaml's "
                f"{fallback_modality!r}; the row's is used",
            )
        )
    if success and not math.isfinite(exec_time):
        problems.append(Problem(source, f"{where} (trial {number}): successful but no exec_time_s"))
    if not success:
        exec_time = math.nan  # the paper's exec time is over successful trials only
    return Trial(
        run_dir=run_dir,
        trial=trial,
        seed=seed,
        modality=modality,
        status=(row.get("status") or "ok").strip(),
        backend=(row.get("backend") or "").strip(),
        success=success,
        goal_dist=goal_dist,
        exec_time=exec_time,
        avg_pose_err=pose_err,
        avg_pose_err_fid=pose_err_fid,
        avg_theta_err=theta_err,
        control_time=control_time,
        drawn=drawn,
    )


def read_steps(
    path: Path, problems: list[Problem], columns=None, control_time: float = math.nan
) -> pd.DataFrame | None:
    """A trial's ``steps.csv`` (mm, as written), or None with a problem when unusable.

    A log cut short (a copy or disk that stopped mid-file) is unusable: drawn, it would show
    a trial that stopped early. It is recognised by a last line without its line end (the
    runner ends every line) or by a last row before the trial's end, ``control_time``.

    Args:
        path: the ``steps.csv`` file.
        problems: where to record why the file is unusable.
        columns: columns that must be present (None: any).
        control_time: first contact to the trial's end [s] (``trials.csv``'s
            ``control_time_s``); NaN: unknown, not checked.

    Returns:
        The table with every column numeric where it parses (``phase`` stays text).
    """
    if not path.is_file():
        problems.append(Problem(path, "missing; the trial is left out of the figures"))
        return None
    try:
        raw = path.read_bytes()
        try:
            steps = pd.read_csv(io.BytesIO(raw), on_bad_lines="error")
        except pd.errors.ParserError as err:
            # One garbled line should not cost the whole log: keep the well-formed rows.
            steps = pd.read_csv(io.BytesIO(raw), on_bad_lines="skip")
            problems.append(Problem(path, f"malformed line(s) skipped ({err})".strip()))
    except pd.errors.EmptyDataError:
        problems.append(Problem(path, "empty (no header); left out of the figures"))
        return None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError) as err:
        problems.append(
            Problem(path, f"unparseable ({type(err).__name__}: {err}); left out of the figures")
        )
        return None
    missing = [c for c in (columns or ()) if c not in steps.columns]
    if missing:
        problems.append(
            Problem(path, f"missing column(s) {', '.join(missing)}; left out of the figures")
        )
        return None
    if steps.empty:
        problems.append(Problem(path, "has a header but no rows; left out of the figures"))
        return None
    for col in steps.columns:
        if col != "phase":
            steps[col] = pd.to_numeric(steps[col], errors="coerce")
    cut = _cut_short(steps, partial_last_line=not raw.endswith(b"\n"), control_time=control_time)
    if cut:
        problems.append(Problem(path, f"cut short: {cut}; left out of the figures"))
        return None
    return steps


def _cut_short(steps: pd.DataFrame, partial_last_line: bool, control_time: float) -> str:
    """Why a parsed ``steps.csv`` is not the whole trial, or "" when it is."""
    if partial_last_line:
        return "its last line has no line end (the file stops mid-line)"
    if not math.isfinite(control_time) or "t_contact_s" not in steps:
        return ""
    t_contact = steps["t_contact_s"].to_numpy(dtype=float)
    t_contact = t_contact[np.isfinite(t_contact)]
    if len(t_contact) == 0:
        return f"it ends before first contact, and the trial ran {control_time:.2f} s after it"
    # The last row is logged at the trial's end; losing even one row puts it a whole
    # logging interval earlier, so half an interval separates the two beyond any rounding.
    intervals = np.diff(t_contact)
    slack = 0.5 * float(np.median(intervals)) if len(intervals) else 0.0
    end = float(t_contact.max())
    if end < control_time - slack:
        return f"it ends {end:.2f} s after first contact, the trial ran {control_time:.2f} s"
    return ""


def _attach_pose_track(trial: Trial, problems: list[Problem]) -> None:
    """Check the trial's log is whole (``steps_usable``, for Fig. 4 and Fig. 6) and keep its
    pose error from first contact on, for Fig. 6 (filter modalities only), and where the log
    has one (a box's) its absolute orientation error too."""
    steps = read_steps(trial.steps_path, problems, POSE_TRACK_COLUMNS, trial.control_time)
    if steps is None:
        return
    trial.steps_usable = True
    t = steps["t_contact_s"].to_numpy(dtype=float)
    trial.pose_err_t, trial.pose_err = _since_contact(t, steps["pose_err_mm"] * MM)
    if THETA_TRACK_COLUMN in steps:
        theta_err = np.radians(steps[THETA_TRACK_COLUMN].abs())
        trial.theta_err_t, trial.theta_err = _since_contact(t, theta_err)


def _since_contact(
    t_contact: np.ndarray, values: pd.Series
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(times, values)`` of the rows from first contact on where the value was logged, in
    time order; ``(None, None)`` when there is none (no estimate)."""
    values = values.to_numpy(dtype=float)
    keep = np.isfinite(t_contact) & np.isfinite(values)
    if not keep.any():
        return None, None
    order = np.argsort(t_contact[keep], kind="stable")
    return t_contact[keep][order], values[keep][order]
