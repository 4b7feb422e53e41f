"""Two-sided Mann–Whitney U tests between modalities, with stars and effect sizes (design §6).

Tests compare groups (:mod:`proxexp.analysis.grouping`): in a Table I sweep, the modalities;
in a sweep over other config values, the modalities *within* each condition.

Effect size is the rank-biserial correlation ``r = 1 - 2 U / (n1 n2)``, where ``U`` is the
statistic of the *first* group of the pair (the number of pairs in which the first group's
value is the larger, ties counting one half). Sign convention: ``r > 0`` means the first
group tends to have the *smaller* values (for errors and times: the better one); ``r = 1``
when every value of the first is below every value of the second.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import combinations

import numpy as np
import pandas as pd

from proxexp.analysis.confidence import (
    ConfidenceSettings,
    effect_intervals,
    generator_for,
    resampled_power,
)
from proxexp.analysis.dataset import Results


@dataclass(frozen=True)
class Metric:
    """A per-trial metric analysis compares.

    Attributes:
        key: column of :meth:`Results.frame` holding it (SI units).
        label: human name, as in Table I.
        unit: the unit it is shown in.
        scale: factor from SI to ``unit``.
        successful_only: use only successful trials (the paper's exec time).
    """

    key: str
    label: str
    unit: str
    scale: float
    successful_only: bool = False


POSE_ERROR = Metric("avg_pose_err_m", "Avg. pose error", "mm", 1e3)
GOAL_DIST = Metric("goal_dist_m", "Goal dist", "mm", 1e3)
EXEC_TIME = Metric("exec_time_s", "Exec. time", "s", 1.0, successful_only=True)
METRICS = (POSE_ERROR, GOAL_DIST, EXEC_TIME)
# Against the tracker's reading, as the paper measured it on the real hand (table1.csv only).
POSE_ERROR_FID = Metric("avg_pose_err_fid_m", "Avg. pose error vs. fiducial", "mm", 1e3)
# Only a shape whose orientation matters (a box) has one; the paper's cylinder has none.
THETA_ERROR = Metric("avg_theta_err_rad", "Avg. orientation error", "deg", 180.0 / math.pi)
# What the tests compare: the paper's metrics and, beside the pose error, the orientation
# error. A metric no group has values of is left out, so a cylinder's tests are the paper's.
TESTED_METRICS = (POSE_ERROR, THETA_ERROR, GOAL_DIST, EXEC_TIME)

STATS_COLUMNS = (
    "metric",
    "unit",
    "group_1",
    "group_2",
    "n1",
    "n2",
    "median_1",
    "median_2",
    "U",
    "p",
    "stars",
    "r_rank_biserial",
    "method",
    # How sure (proxexp.analysis.confidence): bootstrap intervals at `level`, power by
    # resampling power_n trials per group.
    "r_lo",
    "r_hi",
    "diff_mean",
    "diff_lo",
    "diff_hi",
    "ratio_mean",
    "ratio_lo",
    "ratio_hi",
    "level",
    "power",
    "power_n",
    "alpha",
)


def metric_values(frame: pd.DataFrame, metric: Metric, group: str) -> np.ndarray:
    """Finite values of ``metric`` for one group, in the metric's display unit.

    Args:
        frame: :meth:`Results.frame`.
        metric: which metric.
        group: which group's trials (a modality, possibly with a condition).

    Returns:
        ``(n,)`` values, NaN (not applicable) entries dropped.
    """
    rows = frame[frame["group"] == group]
    if metric.successful_only:
        rows = rows[rows["success"].astype(bool)]
    values = rows[metric.key].to_numpy(dtype=float) * metric.scale
    return values[np.isfinite(values)]


def has_values(frame: pd.DataFrame, metric: Metric) -> bool:
    """Whether any trial has a value of ``metric`` (a cylinder's have no orientation error).

    Args:
        frame: :meth:`Results.frame`.
        metric: which metric.
    """
    return bool(np.isfinite(frame[metric.key].to_numpy(dtype=float)).any())


def stars(p: float) -> str:
    """``***`` p < 0.001, ``**`` p < 0.01, ``*`` p < 0.05, else ``n.s.`` (NaN: ``n/a``)."""
    if not math.isfinite(p):
        return "n/a"
    if p < 0.001:
        return "***"
    if p < 0.01:
        return "**"
    if p < 0.05:
        return "*"
    return "n.s."


@dataclass(frozen=True)
class UTest:
    """One two-sided Mann–Whitney U test of sample 1 against sample 2.

    Attributes:
        n1, n2: sample sizes.
        u: U statistic of sample 1.
        p: two-sided p-value.
        r: rank-biserial correlation ``1 - 2 U / (n1 n2)`` (> 0: sample 1 smaller).
        method: scipy's method, ``exact`` or ``asymptotic``.
    """

    n1: int
    n2: int
    u: float
    p: float
    r: float
    method: str

    @property
    def stars(self) -> str:
        return stars(self.p)


def mann_whitney(x: np.ndarray, y: np.ndarray) -> UTest:
    """Two-sided Mann–Whitney U test of ``x`` against ``y``.

    scipy picks the exact distribution for small samples without ties and the normal
    approximation with continuity correction otherwise; we report which it used.

    Args:
        x: ``(n1,)`` first sample, n1 >= 1.
        y: ``(n2,)`` second sample, n2 >= 1.

    Returns:
        The test's U (of ``x``), p, effect size and method.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n1, n2 = len(x), len(y)
    if n1 == 0 or n2 == 0:
        raise ValueError(f"Mann-Whitney U needs both samples non-empty (got {n1} and {n2})")
    has_ties = len(np.unique(np.concatenate([x, y]))) < n1 + n2
    # Mirrors scipy's 'auto' rule so the method we report is the one it used.
    method = "exact" if min(n1, n2) <= 8 and not has_ties else "asymptotic"
    from scipy.stats import mannwhitneyu  # imported when used: it takes a second

    res = mannwhitneyu(x, y, alternative="two-sided", method=method)
    u = float(res.statistic)
    return UTest(n1, n2, u, float(res.pvalue), 1.0 - 2.0 * u / (n1 * n2), method)


def pairwise_tests(
    results: Results, metrics=TESTED_METRICS, confidence: ConfidenceSettings | None = None
) -> pd.DataFrame:
    """Mann–Whitney U between every pair of groups of the same condition, for every metric.

    Pairs where either group has no value of the metric (the fiducial modality has no
    pose error) are left out.

    Args:
        results: the loaded trials.
        metrics: which metrics to compare.
        confidence: how effect intervals and power are estimated (None: the defaults of
            :class:`ConfidenceSettings`).

    Returns:
        One row per (metric, pair), columns :data:`STATS_COLUMNS`; medians, differences and
        their intervals in the metric's display unit.
    """
    confidence = ConfidenceSettings() if confidence is None else confidence
    frame = results.frame()
    groups = results.groups()
    condition = {g: results.conditions.get(g, {}) for g in groups}
    pairs = [(a, b) for a, b in combinations(groups, 2) if condition[a] == condition[b]]
    rows = []
    for metric in metrics:
        for first, second in pairs:
            x = metric_values(frame, metric, first)
            y = metric_values(frame, metric, second)
            if len(x) == 0 or len(y) == 0:
                continue
            test = mann_whitney(x, y)
            effect = effect_intervals(
                x, y, generator_for(confidence, "effect", metric.label, first, second), confidence
            )
            power = resampled_power(
                x, y, generator_for(confidence, "power", metric.label, first, second), confidence
            )
            rows.append(
                {
                    "metric": metric.label,
                    "unit": metric.unit,
                    "group_1": first,
                    "group_2": second,
                    "n1": test.n1,
                    "n2": test.n2,
                    "median_1": float(np.median(x)),
                    "median_2": float(np.median(y)),
                    "U": test.u,
                    "p": test.p,
                    "stars": test.stars,
                    "r_rank_biserial": test.r,
                    "method": test.method,
                    "r_lo": effect.r_lo,
                    "r_hi": effect.r_hi,
                    "diff_mean": effect.diff,
                    "diff_lo": effect.diff_lo,
                    "diff_hi": effect.diff_hi,
                    "ratio_mean": effect.ratio,
                    "ratio_lo": effect.ratio_lo,
                    "ratio_hi": effect.ratio_hi,
                    "level": confidence.level,
                    "power": power,
                    "power_n": confidence.power_n,
                    "alpha": confidence.alpha,
                }
            )
    return pd.DataFrame(rows, columns=list(STATS_COLUMNS))


def stats_markdown(stats: pd.DataFrame, confidence: ConfidenceSettings | None = None) -> str:
    """The tests as a Markdown table with a note on the conventions.

    Args:
        stats: :func:`pairwise_tests`.
        confidence: the settings ``stats`` was computed with (None: the defaults), for the
            fewest trials per group that get an interval and a power.
    """
    confidence = ConfidenceSettings() if confidence is None else confidence
    n_power = int(stats["power_n"].iloc[0]) if not stats.empty else None
    lines = [
        "| metric | group 1 | group 2 | n1 | n2 | median 1 | median 2 | U | p | sig. | r [95 % CI] "
        "| mean 1 − mean 2 [95 % CI] | power at n = "
        f"{n_power if n_power is not None else '–'} |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in stats.itertuples(index=False):
        lines.append(
            f"| {row.metric} ({row.unit}) | {row.group_1} | {row.group_2} | {row.n1} | "
            f"{row.n2} | {row.median_1:.2f} | {row.median_2:.2f} | {row.U:g} | "
            f"{_format_p(row.p)} | {row.stars} | "
            f"{row.r_rank_biserial:+.2f} {format_interval(row.r_lo, row.r_hi, '+.2f')} | "
            f"{row.diff_mean:+.2f} {format_interval(row.diff_lo, row.diff_hi, '+.2f')} | "
            f"{_format_power(row.power)} |"
        )
    if stats.empty:
        lines.append("| (no pair of groups has values to compare) ||||||||||||| ")
    level = f"{100 * stats['level'].iloc[0]:g} %" if not stats.empty else "95 %"
    alpha = f"{stats['alpha'].iloc[0]:g}" if not stats.empty else "0.05"
    lines += [
        "",
        "Two-sided Mann–Whitney U tests (scipy.stats.mannwhitneyu; exact for small samples "
        "without ties, else the normal approximation with continuity correction), no "
        "correction for multiple comparisons; groups are compared only within one condition. "
        "U is the statistic of group 1. "
        "Stars: * p < 0.05, ** p < 0.01, *** p < 0.001, n.s. otherwise. "
        "r is the rank-biserial correlation 1 − 2U/(n1·n2): r > 0 means group 1 tends to "
        "have the smaller values (lower error, shorter time), r = ±1 complete separation. "
        "Exec. time compares successful trials only. "
        f"Intervals are {level} percentile bootstrap intervals (each group's trials "
        "resampled with replacement, seeded, reproducible); stats.csv also has the ratio "
        "mean 2 / mean 1 with its interval. "
        f"Power: the share of simulated experiments with p < {alpha} when that many trials "
        "per group are drawn with replacement from the trials at hand, i.e. how often a "
        "rerun of that size would find this difference. "
        f"A pair with fewer than {confidence.min_group_n} trials in either group has its "
        "medians, U, p and r but no interval and no power (“[–]”, “–”): a percentile bootstrap "
        "and a resampled power treat the trials at hand as the population, and so few trials "
        "are not one (ConfidenceSettings.min_group_n gives the sources).",
    ]
    return "\n".join(lines) + "\n"


def _format_power(power: float) -> str:
    return f"{power:.2f}" if math.isfinite(power) else "–"


def format_interval(lo: float, hi: float, spec: str = ".1f") -> str:
    """``"[5.1, 9.4]"`` with ``spec`` formatting; ``"[–]"`` when undefined."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "[–]"
    return f"[{lo:{spec}}, {hi:{spec}}]"


def _format_p(p: float) -> str:
    if not math.isfinite(p):
        return "–"
    return f"{p:.2e}" if p < 0.001 else f"{p:.3f}"
