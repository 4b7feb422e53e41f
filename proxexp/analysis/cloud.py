"""The particle cloud's shape over the analysed trials: the mechanism behind the pose error.

Reads the columns ``cloud_along_mm, cloud_across_mm, cloud_split`` that a filter modality
logs on control ticks (``docs/results.md``; measures defined in
:mod:`proxexp.estimation.cloud`) and gives:

- per group, the share of control ticks with a split cloud and the mean spread along and
  across the contact line, each as a mean over trials with a bootstrap 95 % interval
  (``cloud.csv``, ``cloud.md``, report.md), and Mann–Whitney tests between the modalities
  of one condition;
- Fig. 6's companion (``fig6_cloud``): the spreads over time since first contact, mean ± std
  across trials, and the share of running trials whose cloud is split.

Logs written before the cloud was measured have no such columns; their trials are simply
not part of these numbers (no problem is reported, since the file is whole).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import combinations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from proxexp.analysis.confidence import (
    ConfidenceSettings,
    bootstrap_mean_interval,
    generator_for,
)
from proxexp.analysis.dataset import Problem, Results
from proxexp.analysis.figures import group_color, resample_series
from proxexp.analysis.loading import MM, read_steps
from proxexp.analysis.stats import format_interval, mann_whitney

CLOUD_COLUMNS = ("t_contact_s", "cloud_along_mm", "cloud_across_mm", "cloud_split")
SUMMARY_COLUMNS = (
    "group",
    "n_trials",
    "split_share_mean",
    "split_share_ci_lo",
    "split_share_ci_hi",
    "across_mean_mm",
    "across_ci_lo_mm",
    "across_ci_hi_mm",
    "along_mean_mm",
    "along_ci_lo_mm",
    "along_ci_hi_mm",
)
# (key in CloudTrack, label, column prefix in SUMMARY_COLUMNS, scale to display)
_MEASURES = (
    ("split", "split-cloud share", "split_share", 1.0),
    ("across", "spread across the contact line (mm)", "across", 1e3),
    ("along", "spread along the contact line (mm)", "along", 1e3),
)


@dataclass
class CloudTrack:
    """One trial's logged cloud shape, on its control ticks. SI units.

    Attributes:
        t: ``(S,)`` time since first contact [s].
        along: ``(S,)`` spread along the contact line [m].
        across: ``(S,)`` spread across it [m].
        split: ``(S,)`` 1.0 where the cloud was split, else 0.0.
    """

    t: np.ndarray
    along: np.ndarray
    across: np.ndarray
    split: np.ndarray

    def per_trial(self, key: str) -> float:
        """The trial's mean of one measure (``split``: its share of split ticks)."""
        return float(np.mean(getattr(self, key)))


def load_cloud_tracks(results: Results) -> dict[str, list[CloudTrack]]:
    """Every trial's cloud track, by group; groups without any are left out."""
    # Unreadable logs are already reported by loading (Fig. 6 reads the same files).
    scratch: list[Problem] = []
    tracks: dict[str, list[CloudTrack]] = {}
    for trial in results.trials:
        if trial.steps_path is None or not trial.steps_path.is_file():
            continue
        steps = read_steps(trial.steps_path, scratch)
        if steps is None or any(c not in steps.columns for c in CLOUD_COLUMNS):
            continue
        rows = steps[np.isfinite(steps["cloud_along_mm"]) & np.isfinite(steps["t_contact_s"])]
        if rows.empty:
            continue
        tracks.setdefault(trial.group, []).append(
            CloudTrack(
                t=rows["t_contact_s"].to_numpy(dtype=float),
                along=rows["cloud_along_mm"].to_numpy(dtype=float) * MM,
                across=rows["cloud_across_mm"].to_numpy(dtype=float) * MM,
                split=rows["cloud_split"].to_numpy(dtype=float),
            )
        )
    return {g: tracks[g] for g in results.groups() if g in tracks}


def cloud_summary(
    tracks: dict[str, list[CloudTrack]], confidence: ConfidenceSettings
) -> pd.DataFrame:
    """Per group: the mean over trials of each measure with its bootstrap interval.

    Returns:
        Columns :data:`SUMMARY_COLUMNS` (spreads in mm, the split share in 0..1).
    """
    rows = []
    for group, group_tracks in tracks.items():
        row: dict[str, object] = {"group": group, "n_trials": len(group_tracks)}
        for key, _, prefix, scale in _MEASURES:
            values = np.array([t.per_trial(key) for t in group_tracks]) * scale
            lo, hi = bootstrap_mean_interval(
                values, generator_for(confidence, "cloud", key, group), confidence
            )
            unit = "" if key == "split" else "_mm"
            row[f"{prefix}_mean{unit}"] = float(np.mean(values))
            row[f"{prefix}_ci_lo{unit}"] = lo
            row[f"{prefix}_ci_hi{unit}"] = hi
        rows.append(row)
    return pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))


def cloud_markdown(
    results: Results, tracks: dict[str, list[CloudTrack]], summary: pd.DataFrame
) -> str:
    """The summary as Markdown, with Mann–Whitney tests between groups of one condition."""
    if summary.empty:
        return (
            "No analysed trial logged the particle cloud's shape (fiducial runs have no "
            "cloud; logs from before the measure existed lack its columns).\n"
        )
    lines = [
        "| group | trials | split-cloud share | spread across (mm) | spread along (mm) |",
        "|---|---|---|---|---|",
    ]
    for row in summary.itertuples(index=False):
        lines.append(
            f"| {row.group} | {row.n_trials} | {row.split_share_mean:.2f} "
            f"{format_interval(row.split_share_ci_lo, row.split_share_ci_hi, '.2f')} | "
            f"{row.across_mean_mm:.2f} "
            f"{format_interval(row.across_ci_lo_mm, row.across_ci_hi_mm, '.2f')} | "
            f"{row.along_mean_mm:.2f} "
            f"{format_interval(row.along_ci_lo_mm, row.along_ci_hi_mm, '.2f')} |"
        )
    lines += [
        "",
        "Per trial: the share of control ticks whose cloud is split (two clusters, each with "
        "≥ 20 % of the weight, more than 4 within-cluster std and 2 mm apart along the "
        "cloud's principal axis) and the mean weighted std of the particles along and across "
        "the line between the two fingertip contacts; the table gives the mean over trials "
        "with its 95 % bootstrap interval.",
        "",
    ]
    tests = []
    for first, second in combinations(list(tracks), 2):
        if results.conditions.get(first, {}) != results.conditions.get(second, {}):
            continue
        for key, label, _, scale in _MEASURES[:2]:
            x = np.array([t.per_trial(key) for t in tracks[first]]) * scale
            y = np.array([t.per_trial(key) for t in tracks[second]]) * scale
            test = mann_whitney(x, y)
            tests.append(
                f"- {label}: {first} {np.mean(x):.2f} vs {second} {np.mean(y):.2f}, "
                f"Mann–Whitney p = {test.p:.2g} ({test.stars}), r = {test.r:+.2f}"
            )
    if tests:
        lines += ["Between groups of one condition (r > 0: the first has smaller values):", ""]
        lines += tests + [""]
    return "\n".join(lines)


@dataclass
class CloudFigureArtists:
    """What the cloud figure drew: per measure panel and group, the mean line."""

    axes: dict[str, object]
    lines: dict[tuple[str, str], object] = field(default_factory=dict)


def figure_cloud(tracks: dict[str, list[CloudTrack]], results: Results, dt: float = 0.2):
    """Fig. 6's companion: the cloud's spread over time, and how often it is split.

    Args:
        tracks: :func:`load_cloud_tracks`.
        results: the loaded trials (for the groups' colours).
        dt: resampling grid step [s] (the control period, at which the shape is logged).

    Returns:
        ``(figure, artists)``, or None when no group logged the cloud.
    """
    if not tracks:
        return None
    fig = Figure(figsize=(7.0, 7.0))
    axes = fig.subplots(3, 1, sharex=True)
    art = CloudFigureArtists(axes=dict(zip(("across", "along", "split"), axes, strict=True)))
    panels = (
        ("across", "spread across the\ncontact line [mm]", 1e3),
        ("along", "spread along the\ncontact line [mm]", 1e3),
        ("split", "share of trials\nwith a split cloud", 1.0),
    )
    for key, ylabel, scale in panels:
        ax = art.axes[key]
        for group, group_tracks in tracks.items():
            track = resample_series([(t.t, getattr(t, key)) for t in group_tracks], dt)
            if track is None:
                continue
            color = group_color(group, results)
            (line,) = ax.plot(track.t, track.mean * scale, color=color, lw=1.5, label=group)
            art.lines[(key, group)] = line
            if key != "split":
                band = np.isfinite(track.std)
                ax.fill_between(
                    track.t,
                    (track.mean - np.where(band, track.std, 0.0)) * scale,
                    (track.mean + np.where(band, track.std, 0.0)) * scale,
                    where=band,
                    color=color,
                    alpha=0.2,
                    linewidth=0,
                )
        ax.set_ylabel(ylabel)
        ax.set_ylim(bottom=0)
        ax.grid(linewidth=0.3, alpha=0.6)
    art.axes["split"].set_ylim(0, 1.05)
    art.axes["across"].set_title(
        "Particle cloud over time (mean ± 1 std across trials)", fontsize=10
    )
    art.axes["across"].legend(fontsize=8, loc="upper right")
    art.axes["split"].set_xlabel("time since first contact [s]")
    fig.tight_layout()
    return fig, art
