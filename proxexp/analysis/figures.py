"""The paper's figures from logged results: Fig. 5 (bars), Fig. 6 (pose error over time) and
Fig. 4-style top-down strips of one trial per group (modality, or modality and condition).

Each ``figure*`` function returns the matplotlib Figure and the artists it drew, grouped, so
callers (and tests) can check what is on the page without parsing pixels. Nothing here
reruns a trial: every number comes from :mod:`proxexp.analysis.loading`.

Figures are bare :class:`~matplotlib.figure.Figure` objects, never pyplot's: importing or
drawing leaves matplotlib's backend and pyplot's figure list as the user had them (a
notebook), and needs no display (a cluster).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.colors import to_rgb
from matplotlib.container import BarContainer
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from omegaconf import DictConfig

from proxexp.analysis.dataset import Problem, Results, Trial
from proxexp.analysis.loading import read_steps
from proxexp.analysis.stats import (
    METRICS,
    THETA_ERROR,
    Metric,
    has_values,
    metric_values,
)
from proxexp.config import HandConfig, TaskConfig, object_config_of, task_node_of, to_dataclass
from proxexp.hand import HandDescription
from proxexp.objects import ObjectShape, shape_from_config
from proxexp.trial.log import ParticleSnapshots, logged_step, read_particles
from proxexp.viz.export import save_figure_file

# One colour per modality across every figure, so a reader matches them at a glance.
MODALITY_COLORS = {"fiducial": "#2ca02c", "proximity": "#1f77b4", "tactile": "#d62728"}
_EXTRA_COLORS = ("#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
PANEL_LETTERS = "abcdefgh"
# A Fig. 4 strip panel's width [in] (its height follows the view: figure4_strip).
STRIP_PANEL_IN = 3.2


def modality_color(modality: str, others: list[str] | None = None) -> str:
    """The modality's colour; modalities beyond the paper's take the next free colour."""
    if modality in MODALITY_COLORS:
        return MODALITY_COLORS[modality]
    extra = sorted(m for m in (others or [modality]) if m not in MODALITY_COLORS)
    index = extra.index(modality) if modality in extra else 0
    return _EXTRA_COLORS[index % len(_EXTRA_COLORS)]


def group_color(group: str, results: Results) -> tuple[float, float, float]:
    """The group's modality colour, darker to lighter across that modality's conditions."""
    modality = results.modality_of(group)
    base = np.array(to_rgb(modality_color(modality, results.modalities())))
    siblings = [g for g in results.groups() if results.modality_of(g) == modality]
    if len(siblings) == 1:
        return tuple(base)
    # From 30 % darker to 45 % lighter: conditions stay distinguishable, modality stays clear.
    f = np.linspace(-0.3, 0.45, len(siblings))[siblings.index(group)]
    shade = base * (1 + f) if f < 0 else base + (1 - base) * f
    return tuple(np.clip(shade, 0.0, 1.0))


def group_tick_label(results: Results, group: str, n: int) -> str:
    """``Proximity\n(n=10)``; with a condition its values only (``Proximity\n3.0\n(n=5)``),
    the keys going once into the axis label (:func:`condition_axis_label`)."""
    lines = [results.modality_of(group).capitalize()]
    condition = results.conditions.get(group, {})
    if condition:
        lines.append(", ".join(_short_value(v) for v in condition.values()))
    return "\n".join(lines + [f"(n={n})"])


def condition_axis_label(results: Results) -> str:
    """The names of the condition values under the bars, or "" for a plain sweep."""
    keys = next((list(c) for c in results.conditions.values() if c), [])
    return ", ".join(keys)


def _short_value(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def save_figure(fig: Figure, out_dir: Path, stem: str) -> list[Path]:
    """Write ``stem.png`` (150 dpi) and ``stem.pdf`` (fonts embedded as TrueType)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    return [
        save_figure_file(fig, out_dir / f"{stem}.png", dpi=150, bbox_inches="tight"),
        save_figure_file(fig, out_dir / f"{stem}.pdf", bbox_inches="tight"),
    ]


# --------------------------------------------------------------------------------- Fig. 5


@dataclass
class BarPanel:
    """One panel of Fig. 5.

    Attributes:
        ax: its axes.
        metric: the metric it shows.
        groups: one per bar, left to right.
        bars: the bar container (one rectangle per group).
        brackets: ``(group_1, group_2, stars)`` of each significance bracket drawn.
    """

    ax: Axes
    metric: Metric
    groups: list[str]
    bars: BarContainer | None
    brackets: list[tuple[str, str, str]] = field(default_factory=list)


def figure5(results: Results, stats: pd.DataFrame, all_brackets_up_to: int = 3):
    """Fig. 5: mean ± 1 std bars per group, one panel per metric, with U-test brackets.

    Individual trials are drawn as dots over the bars, so n and spread are visible. Where
    some trial has an orientation error (a box), a fourth panel shows it, after the paper's
    three, so that a), b) and c) stay the paper's; a cylinder's figure has those three only.

    Args:
        results: the loaded trials.
        stats: :func:`proxexp.analysis.stats.pairwise_tests` of the same results.
        all_brackets_up_to: with at most this many pairs in a panel every pair gets a
            bracket (``n.s.`` included); with more, only significant pairs do, to stay legible.

    Returns:
        ``(figure, panels)`` with one :class:`BarPanel` per metric.
    """
    frame = results.frame()
    groups = results.groups()
    metrics = METRICS
    if has_values(frame, THETA_ERROR):
        metrics = (*METRICS, THETA_ERROR)
    panel_width = max(4.0, 0.8 * len(groups) + 1.2)
    fig = Figure(figsize=(panel_width * len(metrics), 4.4))
    axes = fig.subplots(1, len(metrics))
    panels = []
    for i, (ax, metric) in enumerate(zip(np.atleast_1d(axes), metrics, strict=True)):
        present = [g for g in groups if len(metric_values(frame, metric, g))]
        panel = BarPanel(ax=ax, metric=metric, groups=present, bars=None)
        panels.append(panel)
        title = f"{PANEL_LETTERS[i]}) {metric.label}"
        if metric.successful_only:
            title += " (successful trials)"
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(f"{metric.label} [{metric.unit}]")
        if not present:
            why = "no successful trial" if metric.successful_only else "no values"
            ax.text(0.5, 0.5, why, ha="center", va="center", transform=ax.transAxes)
            ax.set_xticks([])
            continue
        values = [metric_values(frame, metric, m) for m in present]
        means = np.array([v.mean() for v in values])
        stds = np.array([v.std(ddof=1) if len(v) > 1 else 0.0 for v in values])
        x = np.arange(len(present))
        panel.bars = ax.bar(
            x,
            means,
            yerr=stds,
            capsize=5,
            width=0.6,
            color=[group_color(g, results) for g in present],
            alpha=0.8,
            edgecolor="black",
            linewidth=0.6,
            error_kw={"elinewidth": 1.0},
        )
        for xi, v in zip(x, values, strict=True):
            # Even offsets rather than random jitter: the figure is the same on every run.
            offsets = np.linspace(-0.15, 0.15, len(v)) if len(v) > 1 else np.zeros(1)
            ax.scatter(xi + offsets, v, s=9, color="black", alpha=0.6, zorder=3, linewidths=0)
        ax.set_xticks(
            x, [group_tick_label(results, g, len(v)) for g, v in zip(present, values, strict=True)]
        )
        ax.set_xlabel(condition_axis_label(results))
        top = max(float(np.max(means + stds)), max(float(v.max()) for v in values))
        rows = stats[stats["metric"] == metric.label] if len(stats) else stats
        pairs = [
            r for r in rows.itertuples(index=False) if r.group_1 in present and r.group_2 in present
        ]
        if len(pairs) > all_brackets_up_to:
            pairs = [r for r in pairs if r.stars not in ("n.s.", "n/a")]
        step = 0.09 * top if top > 0 else 1.0
        # Narrow brackets first, so wider ones stack above without crossing them.
        pairs.sort(key=lambda r: abs(present.index(r.group_2) - present.index(r.group_1)))
        for level, r in enumerate(pairs):
            a, b = present.index(r.group_1), present.index(r.group_2)
            y = top + step * (0.6 + level)
            ax.plot([a, a, b, b], [y - step * 0.25, y, y, y - step * 0.25], color="black", lw=0.9)
            ax.text((a + b) / 2, y, r.stars, ha="center", va="bottom", fontsize=9)
            panel.brackets.append((r.group_1, r.group_2, r.stars))
        ax.set_ylim(0, top + step * (1.2 + len(pairs)))
        ax.grid(axis="y", linewidth=0.3, alpha=0.6)
        ax.set_axisbelow(True)
    fig.suptitle(
        "Sensing modalities compared: mean ± 1 std, dots = trials; two-sided Mann–Whitney U "
        "(* p<0.05, ** p<0.01, *** p<0.001)",
        fontsize=9,
    )
    fig.tight_layout()
    return fig, panels


# --------------------------------------------------------------------------------- Fig. 6


@dataclass
class PoseErrorTrack:
    """Pose error (or another logged series) of one group's trials on a common time grid.

    Attributes:
        t: ``(G,)`` time since first contact [s].
        mean: ``(G,)`` mean error over the trials still running at ``t`` [m; for another
            series, its unit: rad for the orientation error].
        std: ``(G,)`` sample std over them (same unit), NaN where fewer than two run.
        count: ``(G,)`` number of trials still running at ``t``.
    """

    t: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    count: np.ndarray


def resample_tracks(trials: list[Trial], dt: float) -> PoseErrorTrack | None:
    """Resample each trial's pose error onto one grid and aggregate across trials.

    Args:
        trials: trials with ``pose_err_t``/``pose_err`` (others are ignored).
        dt: grid step [s].

    Returns:
        The aggregate, or None when no trial has a logged error.
    """
    return resample_series(
        [(t.pose_err_t, t.pose_err) for t in trials if t.pose_err_t is not None], dt
    )


def resample_series(
    series: list[tuple[np.ndarray, np.ndarray]], dt: float
) -> PoseErrorTrack | None:
    """Resample ``(times, values)`` series, one per trial, onto one grid and aggregate them.

    A trial contributes from its first to its last logged value (linear interpolation in
    between); trials that ended (succeeded) earlier drop out rather than being padded.

    Returns:
        The aggregate, or None when no series has a value.
    """
    tracks = [(t, e) for t, e in series if len(t)]
    if not tracks:
        return None
    # From the earliest logged error, not from 0: the first estimate after contact comes a
    # tick later, and a grid point before every track would show zero trials running.
    start = min(float(t[0]) for t, _ in tracks)
    end = max(float(t[-1]) for t, _ in tracks)
    grid = start + np.arange(0.0, end - start + 0.5 * dt, dt)
    stacked = np.full((len(tracks), len(grid)), np.nan)
    for k, (t, e) in enumerate(tracks):
        inside = (grid >= t[0] - 1e-9) & (grid <= t[-1] + 1e-9)
        stacked[k, inside] = np.interp(grid[inside], t, e)
    count = np.sum(np.isfinite(stacked), axis=0)
    with np.errstate(invalid="ignore"):
        mean = np.where(count > 0, np.nansum(stacked, axis=0) / np.maximum(count, 1), np.nan)
        dev = np.where(np.isfinite(stacked), stacked - mean, 0.0)
        var = np.sum(dev**2, axis=0) / np.maximum(count - 1, 1)
    std = np.where(count > 1, np.sqrt(var), np.nan)
    return PoseErrorTrack(grid, mean, std, count)


@dataclass
class Fig6Artists:
    """What Fig. 6 drew: per group its mean line, its ±1 std band and its count line, and
    for a box the same of its orientation error (``theta_ax`` is None for a cylinder)."""

    ax: Axes
    count_ax: Axes
    theta_ax: Axes | None = None
    lines: dict[str, Line2D] = field(default_factory=dict)
    bands: dict[str, object] = field(default_factory=dict)
    counts: dict[str, Line2D] = field(default_factory=dict)
    tracks: dict[str, PoseErrorTrack] = field(default_factory=dict)
    theta_lines: dict[str, Line2D] = field(default_factory=dict)
    theta_bands: dict[str, object] = field(default_factory=dict)
    theta_tracks: dict[str, PoseErrorTrack] = field(default_factory=dict)


def figure6(results: Results, dt: float = 0.1):
    """Fig. 6: pose error over time since first contact, mean ± std, one line per group.

    Where the trials logged an orientation error (a box), a panel below shows its absolute
    value the same way. A lower panel shows how many trials are still running, since late
    parts of the curves rest on fewer trials (successful ones end early).

    Args:
        results: the loaded trials.
        dt: resampling grid step [s].

    Returns:
        ``(figure, artists)``; only groups with a logged estimate (filter modalities) get a
        line.
    """
    if results.tracks_orientation:
        fig = Figure(figsize=(7.0, 7.6))
        ax, theta_ax, count_ax = fig.subplots(
            3, 1, sharex=True, gridspec_kw={"height_ratios": [3, 3, 1]}
        )
    else:
        fig = Figure(figsize=(7.0, 5.0))
        ax, count_ax = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
        theta_ax = None
    art = Fig6Artists(ax=ax, count_ax=count_ax, theta_ax=theta_ax)
    for group in results.groups():
        trials = [t for t in results.trials if t.group == group]
        color = group_color(group, results)
        track = resample_tracks(trials, dt)
        if track is not None:
            n = int(track.count.max())
            art.lines[group], art.bands[group] = _draw_track(
                ax, track, 1e3, color, f"{group} (n={n})"
            )
            (art.counts[group],) = count_ax.step(
                track.t, track.count, where="post", color=color, lw=1.2
            )
            art.tracks[group] = track
        theta = resample_series(
            [(t.theta_err_t, t.theta_err) for t in trials if t.theta_err_t is not None], dt
        )
        if theta_ax is not None and theta is not None:
            art.theta_lines[group], art.theta_bands[group] = _draw_track(
                theta_ax, theta, 180.0 / math.pi, color, group
            )
            art.theta_tracks[group] = theta
    ax.set_title("Pose error over time (mean ± 1 std across trials)", fontsize=10)
    ax.set_ylabel("pose error ‖estimate − truth‖ [mm]")
    ax.set_ylim(bottom=0)
    ax.grid(linewidth=0.3, alpha=0.6)
    if art.lines:
        ax.legend(fontsize=8, loc="upper right")
    else:
        ax.text(0.5, 0.5, "no modality logged a pose estimate", ha="center",
                transform=ax.transAxes)  # fmt: skip
    if theta_ax is not None:
        theta_ax.set_title("Orientation error over time (mean ± 1 std across trials)", fontsize=10)
        theta_ax.set_ylabel("orientation error\n|estimate − truth| [deg]")
        theta_ax.set_ylim(bottom=0)
        theta_ax.grid(linewidth=0.3, alpha=0.6)
    count_ax.set_ylabel("trials\nrunning")
    count_ax.set_xlabel("time since first contact [s]")
    count_ax.set_ylim(bottom=0)
    count_ax.grid(linewidth=0.3, alpha=0.6)
    fig.tight_layout()
    return fig, art


def _draw_track(ax: Axes, track: PoseErrorTrack, scale: float, color, label: str):
    """The track's mean line and ±1 std band (where two or more trials run), times ``scale``
    (SI to the axis' unit); returns ``(line, band)``."""
    (line,) = ax.plot(track.t, track.mean * scale, color=color, lw=1.6, label=label)
    spread = np.isfinite(track.std)
    half = np.where(spread, track.std, 0.0)
    band = ax.fill_between(
        track.t,
        (track.mean - half) * scale,
        (track.mean + half) * scale,
        where=spread,
        color=color,
        alpha=0.2,
        linewidth=0,
    )
    return line, band


# ------------------------------------------------------------------------ Fig. 4 strips


def hand_of(cfg: DictConfig) -> HandDescription:
    """The run's hand, from its config.yaml's ``hand`` group merged onto the schema."""
    return HandDescription.from_config(to_dataclass(cfg.hand, HandConfig))


def task_of(cfg: DictConfig) -> TaskConfig:
    """The run's task, from its config.yaml's ``task`` group merged onto the schema."""
    return to_dataclass(task_node_of(cfg), TaskConfig)


def shape_of(cfg: DictConfig) -> ObjectShape:
    """The run's object, from its config.yaml's ``object`` group (or an older run's task)."""
    return shape_from_config(object_config_of(cfg))


def representative_trial(trials: list[Trial]) -> Trial | None:
    """The trial closest to the group's median result, among those with a whole log.

    The median of the average pose error for filter modalities, else of the goal distance,
    so the strip shows a typical trial rather than the best or the worst.
    """
    usable = [t for t in trials if t.steps_usable]
    if not usable:
        return None
    key = "avg_pose_err" if any(math.isfinite(t.avg_pose_err) for t in usable) else "goal_dist"
    scored = [t for t in usable if math.isfinite(getattr(t, key))] or usable
    median = float(np.median([getattr(t, key) for t in scored]))
    return min(scored, key=lambda t: (abs(getattr(t, key) - median), t.trial))


@dataclass
class StripArtists:
    """What a Fig. 4 strip drew: the trial, the snapshot times, their rows of ``steps.csv``
    and one scene per panel."""

    trial: Trial
    times: list[float]
    rows: list[int]
    axes: list[Axes]
    scenes: list[object]


def _load_particles(trial: Trial, problems: list[Problem]) -> ParticleSnapshots | None:
    path = trial.trial_dir / "particles.npz"
    if not path.is_file():
        problems.append(Problem(path, "missing; the Fig. 4 strip is drawn without particles"))
        return None
    try:
        return read_particles(path)
    except ValueError as err:
        problems.append(Problem(path, f"{err}; drawn without particles"))
        return None


def strip_times(steps: pd.DataFrame, snapshot_t: np.ndarray | None, later: int) -> list[int]:
    """Row indices of the snapshots: start, first contact, ``later`` more up to the end.

    Later snapshots use the particle snapshot times when there are some, so each panel
    shows the particles of its own moment.
    """
    t = steps["t_s"].to_numpy(dtype=float)
    tc = steps["t_contact_s"].to_numpy(dtype=float)
    contact = np.flatnonzero(np.isfinite(tc))
    rows = [0]
    if len(contact) == 0:
        return rows
    first = int(contact[0])
    last = int(contact[-1])
    rows.append(first)
    if snapshot_t is not None and len(snapshot_t) > 1:
        picks = np.linspace(0, len(snapshot_t) - 1, later + 1)[1:]
        targets = snapshot_t[np.unique(np.round(picks).astype(int))]
    else:
        targets = np.linspace(t[first], t[last], later + 1)[1:]
    for target in targets:
        rows.append(int(np.argmin(np.abs(t - target))))
    return list(dict.fromkeys(rows))  # drop repeats (very short trials)


def figure4_strip(trial: Trial, cfg: DictConfig, problems: list[Problem], later: int = 3):
    """A Fig. 4-style strip of one trial: top-down snapshots from start to end.

    Drawn with :func:`proxexp.viz.topdown.draw_scene` from each row as
    :func:`proxexp.trial.log.logged_step` reads it for ``proxexp show --run`` too: the hand at
    its exact joint angles, beams (the readings as reported), true object, goal and, for
    filter modalities, estimate and the latest particle snapshot, each object at its logged
    orientation (a box's hypotheses outlined at theirs).

    Args:
        trial: the trial to show (needs its steps.csv).
        cfg: its run's config (hand and task).
        problems: where to record missing or unreadable files.
        later: snapshots after first contact.

    Returns:
        ``(figure, artists)``, or None when the trial's log is unusable.
    """
    from proxexp.config import goal_of  # the runner's own rule for the goal
    from proxexp.viz.topdown import draw_scene

    columns = ("t_s", "t_contact_s", "true_x_mm")
    steps = read_steps(trial.steps_path, problems, columns, trial.control_time)
    if steps is None:
        return None
    hand = hand_of(cfg)
    task = task_of(cfg)
    goal = goal_of(task)
    shape = shape_of(cfg)
    has_estimate = "est_x_mm" in steps and steps["est_x_mm"].notna().any()
    particles = _load_particles(trial, problems) if has_estimate else None
    rows = strip_times(steps, None if particles is None else particles.t, later)

    fig = Figure(figsize=(STRIP_PANEL_IN * len(rows) + 1.8, STRIP_PANEL_IN + 0.4))
    axes = fig.subplots(1, len(rows))
    axes = list(np.atleast_1d(axes))
    scenes = []
    times = []
    for i, (ax, row_idx) in enumerate(zip(axes, rows, strict=True)):
        try:
            # The same reading of a row as ``proxexp show --run``'s, so the two agree.
            logged = logged_step(steps, row_idx, hand.n_sensors, particles)
        except ValueError as err:
            problems.append(Problem(trial.steps_path, f"row {row_idx}: {err}; no Fig. 4 strip"))
            return None
        row = steps.iloc[row_idx]
        tc = row["t_contact_s"]
        if i == 0:
            label = f"start, t = {row['t_s']:.1f} s"
        elif i == 1:
            label = f"first contact, t = {row['t_s']:.1f} s"
        else:
            label = f"{tc:.1f} s after contact"
        if i == len(rows) - 1 and i > 1:
            label += f" (end: {'success' if trial.success else 'failure'})"
        scene = draw_scene(
            ax,
            hand,
            logged.q,
            logged.object_xy,
            shape,
            ranges=logged.ranges,
            goal_xy=goal,
            particles=logged.particles,
            estimate_xy=logged.estimate_xy,
            title=label,
            legend=(i == len(rows) - 1),
            object_theta=logged.object_theta,
            estimate_theta=logged.estimate_theta,
            particles_theta=logged.particles_theta,
        )
        if i:
            ax.set_ylabel("")
        scenes.append(scene)
        times.append(float(row["t_s"]))
    _share_view(axes)
    # Equal aspect keeps the hand's proportions; the figure's height follows the view's, so
    # a wide, low view is not framed by blank space above and below.
    (x0, x1), (y0, y1) = axes[0].get_xlim(), axes[0].get_ylim()
    panel = STRIP_PANEL_IN * min(1.0, (y1 - y0) / (x1 - x0))
    fig.set_size_inches(fig.get_size_inches()[0], panel + 1.3)
    err = (
        f", avg pose error {trial.avg_pose_err * 1e3:.1f} mm"
        if math.isfinite(trial.avg_pose_err)
        else ""
    )
    if math.isfinite(trial.avg_theta_err):
        err += f", avg orientation error {math.degrees(trial.avg_theta_err):.1f} deg"
    fig.suptitle(
        f"{trial.group[:1].upper() + trial.group[1:]}: trial {trial.trial} of "
        f"{trial.run_dir.name}{err}, "
        f"final goal distance {trial.goal_dist * 1e3:.1f} mm",
        fontsize=10,
    )
    fig.tight_layout()
    return fig, StripArtists(trial=trial, times=times, rows=rows, axes=axes, scenes=scenes)


def _share_view(axes: list[Axes]) -> None:
    """One view for every panel, so the object's motion reads across the strip."""
    xs = np.array([ax.get_xlim() for ax in axes])
    ys = np.array([ax.get_ylim() for ax in axes])
    for ax in axes:
        ax.set_xlim(xs[:, 0].min(), xs[:, 1].max())
        ax.set_ylim(ys[:, 0].min(), ys[:, 1].max())
