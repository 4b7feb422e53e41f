"""What each kind of generated block renders, from run records, with the analysis' own code.

Every kind but ``config`` and ``bench`` reads run or sweep folders as ``proxexp analyze``
does (:func:`proxexp.analysis.load_results`), so a block shows the same Table I, tests and
verdicts as the analysis of those folders. Records need only their small files
(``trials.csv``, ``run.json``, ``config.yaml``; ``analysis/cloud.csv`` for the cloud): the
per-step logs are not read.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pandas as pd

from proxexp.publish.blocks import Block


class RenderError(ValueError):
    """A block that cannot be rendered: an unknown kind or missing arguments."""


def not_committed(paths: list[Path]) -> str:
    """What a block shows until its records exist: said, not left stale or empty."""
    names = ", ".join(f"`{p.as_posix()}`" for p in paths)
    return f"*Not generated yet: no records at {names}.*"


def _results(paths: list[Path]):
    from proxexp.analysis import load_results

    return load_results(paths, problems=[])  # missing per-step logs are expected here


def table1_block(paths: list[Path]) -> str:
    from proxexp.analysis.table import table1, table1_markdown

    return table1_markdown(table1(_results(paths)))


def stats_block(paths: list[Path]) -> str:
    from proxexp.analysis.stats import pairwise_tests, stats_markdown

    return stats_markdown(pairwise_tests(_results(paths)))


def findings_block(paths: list[Path]) -> str:
    from proxexp.analysis.findings import findings_markdown
    from proxexp.analysis.stats import pairwise_tests
    from proxexp.analysis.table import table1

    results = _results(paths)
    return findings_markdown(results, table1(results), pairwise_tests(results))


def workspace_block(paths: list[Path]) -> str:
    """Table I of a workspace sweep, its conditions (starts, goals, radii) pooled per modality."""
    from proxexp.analysis.table import table1, table1_markdown

    results = _results(paths)
    for trial in results.trials:
        trial.group = trial.modality
    results.conditions = {}
    return table1_markdown(table1(results))


def draws_block(paths: list[Path]) -> str:
    """Successes per bin of each drawn condition (the robustness experiment's trials)."""
    from proxexp.analysis.draws import draws_markdown, success_by_bin

    return draws_markdown(success_by_bin(_results(paths)))


def cloud_block(paths: list[Path]) -> str:
    """The cloud's summary as the analysis wrote it (``analysis/cloud.csv`` of each folder):
    the particle snapshots it was computed from are not among the committed records."""
    from proxexp.analysis.cloud import cloud_markdown

    frames = []
    for path in paths:
        csv = path / "analysis" / "cloud.csv"
        if not csv.is_file():
            raise RenderError(f"{csv.as_posix()} is missing: run `proxexp analyze {path}` first")
        frames.append(pd.read_csv(csv))
    summary = pd.concat(frames, ignore_index=True)
    return cloud_markdown(_results(paths), {}, summary)


def bench_block(paths: list[Path]) -> str:
    """A benchmark's saved output as a table: one row per line of ``key=value`` pairs, an
    option renamed since it was saved (``hand=paper``) under its new name."""
    from proxexp.config import RENAMED_OPTIONS

    rows = []
    for path in paths:
        for line in path.read_text(encoding="utf-8").splitlines():
            pairs = [w.split("=", 1) for w in line.split() if "=" in w]
            if pairs:
                rows.append({k: RENAMED_OPTIONS.get((k, v), (v,))[0] for k, v in pairs})
    if not rows:
        return f"*{paths[0].as_posix()} holds no `key=value` line.*"
    keys = list(dict.fromkeys(k for row in rows for k in row))
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(row.get(k, "") for k in keys) + " |" for row in rows]
    return "\n".join(lines)


def config_block(paths: list[Path]) -> str:
    from proxexp.publish.config_reference import reference_markdown

    return reference_markdown()


# kind -> (renderer, whether it needs at least one path)
KINDS: dict[str, tuple[Callable[[list[Path]], str], bool]] = {
    "table1": (table1_block, True),
    "stats": (stats_block, True),
    "findings": (findings_block, True),
    "workspace": (workspace_block, True),
    "cloud": (cloud_block, True),
    "draws": (draws_block, True),
    "bench": (bench_block, True),
    "config": (config_block, False),
}


def render(block: Block, base: Path) -> str:
    """The Markdown of ``block``, its paths taken relative to ``base``.

    Raises:
        RenderError: an unknown kind, or a kind that needs paths given none.
    """
    if block.kind not in KINDS:
        raise RenderError(
            f"line {block.line}: unknown block kind {block.kind!r}; known: {', '.join(KINDS)}"
        )
    renderer, needs_paths = KINDS[block.kind]
    if needs_paths and not block.args:
        raise RenderError(f"line {block.line}: {block.kind} needs the records to render from")
    paths = [base / arg for arg in block.args]
    missing = [Path(arg) for arg, p in zip(block.args, paths, strict=True) if not p.exists()]
    if missing:
        return not_committed(missing)
    return renderer(paths)
