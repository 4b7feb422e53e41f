"""A run: ``cfg.trials`` trials into one run folder, resumable, with progress on the terminal."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
from omegaconf import DictConfig
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from proxexp.config import TrialAbort
from proxexp.trial.build import Components
from proxexp.trial.results import RunFolder
from proxexp.trial.trial import run_trial
from proxexp.validation import validate

SUMMARY_METRICS = [
    ("avg_pose_err_mm", "avg pose err", "mm"),
    ("goal_dist_mm", "goal dist", "mm"),
    ("exec_time_s", "exec time", "s"),
]


def trial_seed(base_seed: int, trial: int) -> int:
    """Trial ``k`` of seed ``s`` is trial 0 of seed ``s + k``: any trial reruns on its own."""
    return base_seed + trial


def run_experiment(
    cfg: DictConfig,
    run_dir: Path,
    overrides: list[str] | None = None,
    console: Console | None = None,
) -> pd.DataFrame:
    """Run (or resume) the trials of ``cfg`` into ``run_dir``; returns ``trials.csv``'s table."""
    console = console or Console(stderr=True)
    validate(cfg)
    parts = Components.from_config(cfg)
    folder = RunFolder(run_dir)
    folder.start(cfg, overrides or [])
    done = folder.finished_trials()
    wanted = range(cfg.first_trial, cfg.first_trial + cfg.trials)
    console.print(
        f"[bold]proxexp[/] {cfg.modality.name} / {cfg.controller.name} / {cfg.backend.name}: "
        f"{cfg.trials} trials -> {folder.path}"
    )
    if done & set(wanted):
        console.print(f"resuming: {len(done & set(wanted))} trials already finished")
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=True,
    ) as progress:
        bar = progress.add_task("trials", total=cfg.trials)
        for trial in wanted:
            if trial in done:
                progress.advance(bar)
                continue
            record = run_trial(parts, trial, trial_seed(cfg.seed, trial))
            folder.write_trial(trial, record)
            progress.console.print(_trial_line(record.summary))
            progress.advance(bar)
            if record.fault is not None:
                progress.console.print(f"[red]trial {trial} aborted:[/] {record.fault}")
                if cfg.trial_abort == TrialAbort.stop:
                    progress.console.print("trial_abort=stop: the run ends here")
                    break
    table = folder.write_index()
    table = table[table["trial"].isin(wanted)]
    console.print(summary_text(table))
    return table


def _trial_line(row: dict) -> str:
    outcome = "[green]success[/]" if row["success"] else "[red]failure[/]"
    parts = [f"trial {row['trial']:>3} (seed {row['seed']}): {outcome}"]
    parts.append(f"goal dist {row['goal_dist_mm']:.1f} mm")
    if not _missing(row["exec_time_s"]):
        parts.append(f"exec {row['exec_time_s']:.1f} s")
    if not _missing(row["avg_pose_err_mm"]):
        parts.append(f"pose err {row['avg_pose_err_mm']:.2f} mm")
    parts.append(f"wall {row['wall_time_s']:.1f} s")
    if row["status"] != "ok":
        parts.append(f"[yellow]{row['status']}[/]")
    return ", ".join(parts)


def summary_text(table: pd.DataFrame) -> str:
    """Successes and mean ± std of each metric over the run's finished trials."""
    n = len(table)
    lines = [f"summary: {int(table['success'].sum()) if n else 0}/{n} successful"]
    for column, label, unit in SUMMARY_METRICS:
        values = pd.to_numeric(table[column], errors="coerce").dropna()
        if len(values):
            std = values.std(ddof=1) if len(values) > 1 else 0.0
            lines.append(f"  {label}: {values.mean():.2f} ± {std:.2f} {unit} (n={len(values)})")
    return "\n".join(lines)


def _missing(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))
