"""A run: ``cfg.trials`` trials into one run folder, resumable, reported through ``logging``.

Every message goes to the ``proxexp.trial.runner`` logger, so the run folder's log file holds
what the terminal showed (``proxexp/logs.py``); a progress bar with the time remaining is
drawn only where rich draws those messages on a live terminal.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from proxexp.config import TrialAbort
from proxexp.logs import live_console
from proxexp.trial import warmup
from proxexp.trial.build import Components
from proxexp.trial.draws import trial_conditions
from proxexp.trial.results import RunFolder, TrialRecord
from proxexp.trial.trial import run_trial
from proxexp.validation import validate

log = logging.getLogger(__name__)

SUMMARY_METRICS = [
    ("avg_pose_err_mm", "avg pose err", "mm"),
    # Only a box's trials have it (an object whose orientation matters).
    ("avg_theta_err_deg", "avg orientation err", "deg"),
    ("goal_dist_mm", "goal dist", "mm"),
    ("exec_time_s", "exec time", "s"),
]

# Trials of one run are alike, so the time remaining extrapolates the mean over every trial
# run so far, not rich's default 30 s window (shorter than one trial).
SPEED_ESTIMATE_PERIOD_S = float("inf")


def trial_seed(base_seed: int, trial: int) -> int:
    """Trial ``k`` of seed ``s`` is trial 0 of seed ``s + k``: any trial reruns on its own."""
    return base_seed + trial


def run_trial_of(parts: Components, trial: int, seed: int) -> TrialRecord:
    """Run trial ``trial`` of the run ``parts`` were built for, in its own conditions: the
    run's, or what it draws from its seed (``proxexp/trial/draws.py``), written to its row."""
    conditions = trial_conditions(parts.cfg, seed)
    if not conditions.drawn:
        return run_trial(parts, trial, seed)
    record = run_trial(Components.from_config(conditions.cfg), trial, seed)
    record.summary.update(conditions.drawn)
    return record


def run_experiment(
    cfg: DictConfig, run_dir: Path, overrides: list[str] | None = None
) -> pd.DataFrame:
    """Run (or resume) the trials of ``cfg`` into ``run_dir``; returns ``trials.csv``'s table."""
    validate(cfg)
    built = time.perf_counter()
    parts = Components.from_config(cfg)
    folder = RunFolder(run_dir)
    folder.start(cfg, overrides or [])
    wanted = range(cfg.first_trial, cfg.first_trial + cfg.trials)
    done = folder.finished_trials() & set(wanted)
    log.info(
        "proxexp %s / %s / %s: %d trials -> %s",
        cfg.modality.name,
        cfg.controller.name,
        cfg.backend.name,
        cfg.trials,
        folder.path,
    )
    if done:
        log.info("resuming: %d trials already finished", len(done))
    if len(done) < len(wanted):
        # Compiling is the first run's after an install (numba's cache serves the later ones),
        # in two processes where a core is spare.
        warmup.compile_ahead(parts, overrides)
        log.info("built, numerical kernels ready: %.1f s", time.perf_counter() - built)
    cut_short: RunCutShort | None = None
    with _progress_bar(total=cfg.trials, completed=len(done)) as advance:
        for trial in wanted:
            if trial in done:
                continue
            try:
                record = run_trial_of(parts, trial, trial_seed(cfg.seed, trial))
            except BaseException as err:
                # The log file is the run's record, so it says which trial stopped the run;
                # the traceback itself is Hydra's to print.
                log.error(
                    "trial %d (seed %d) %s: %d finished trials are kept in %s; run the same "
                    "command again to resume",
                    trial,
                    trial_seed(cfg.seed, trial),
                    _stopped_by(err),
                    len(folder.finished_trials() & set(wanted)),
                    folder.path,
                )
                raise
            folder.write_trial(trial, record)
            ok = record.summary["status"] == "ok"
            log.log(logging.INFO if ok else logging.WARNING, _trial_line(record.summary))
            advance()
            if record.fault is not None:
                log.error("trial %d aborted: %s", trial, record.fault)
                if record.ends_run:
                    # trial_abort=next would only open the lost port again for every trial.
                    cut_short = RunCutShort(
                        f"{record.fault.partition(':')[0]} lost in trial {trial}: the run ends "
                        f"here whatever trial_abort says; "
                        f"{len(folder.finished_trials() & set(wanted))} of {cfg.trials} trials "
                        f"are in {folder.path}; reconnect the hand and run the same command "
                        "again to resume"
                    )
                    break
                if cfg.trial_abort == TrialAbort.stop:
                    log.error("trial_abort=stop: the run ends here")
                    break
    table = folder.write_index()
    table = table[table["trial"].isin(wanted)]
    for line in summary_text(table).splitlines():
        log.info(line)
    if cut_short is not None:
        raise cut_short
    return table


class RunCutShort(RuntimeError):
    """A fault no later trial can get past (a lost port) ended the run early: its finished
    trials are written and indexed; the CLI exits with status 3."""


@contextmanager
def _progress_bar(total: int, completed: int) -> Iterator[Callable[[], None]]:
    """Yields ``advance()``: one trial done; draws a bar only on a live terminal."""
    console = live_console(log)
    if console is None:
        yield lambda: None
        return
    with Progress(
        TextColumn("trials"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("remaining"),
        TimeRemainingColumn(),
        console=console,
        transient=True,
        speed_estimate_period=SPEED_ESTIMATE_PERIOD_S,
    ) as progress:
        bar = progress.add_task("trials", total=total, completed=completed)
        # A sample of nothing done at the start, so the first finished trial already gives
        # a speed (rich needs two samples) and resumed trials do not count as instant ones.
        progress.advance(bar, 0)
        yield lambda: progress.advance(bar)


def _stopped_by(err: BaseException) -> str:
    if isinstance(err, KeyboardInterrupt):
        return "interrupted"
    return f"failed with {type(err).__name__}: {err}"


def _trial_line(row: dict) -> str:
    outcome = "success" if row["success"] else "failure"
    parts = [f"trial {row['trial']:>3} (seed {row['seed']}): {outcome}"]
    parts.append(f"goal dist {row['goal_dist_mm']:.1f} mm")
    if not _missing(row["exec_time_s"]):
        parts.append(f"exec {row['exec_time_s']:.1f} s")
    if not _missing(row["avg_pose_err_mm"]):
        parts.append(f"pose err {row['avg_pose_err_mm']:.2f} mm")
    if not _missing(row.get("avg_theta_err_deg")):
        parts.append(f"orientation err {row['avg_theta_err_deg']:.2f} deg")
    parts.append(f"wall {row['wall_time_s']:.1f} s")
    if row["status"] != "ok":
        parts.append(row["status"])
    return ", ".join(parts)


def summary_text(table: pd.DataFrame) -> str:
    """Successes and mean ± std of each metric over the run's finished trials."""
    n = len(table)
    lines = [f"summary: {int(table['success'].sum()) if n else 0}/{n} successful"]
    for column, label, unit in SUMMARY_METRICS:
        if column not in table:
            continue
        values = pd.to_numeric(table[column], errors="coerce").dropna()
        if len(values):
            std = values.std(ddof=1) if len(values) > 1 else 0.0
            lines.append(f"  {label}: {values.mean():.2f} ± {std:.2f} {unit} (n={len(values)})")
    return "\n".join(lines)


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))
