"""The jobs of this process's sweep whose configs ``proxexp run`` has already composed and
validated (:func:`proxexp.cli.precheck`).

Hydra's sweeper composes every job's config once more before it launches any, to catch a
config that cannot be composed before work starts: a third of a second a job, in one
process. Jobs checked here need not be: the sweeper (``hydra_plugins/proxexp_sweeper``)
asks this module and composes only the others.
"""

from __future__ import annotations

from collections.abc import Sequence

_CHECKED: set[tuple[str, ...]] = set()


def mark_checked(job: Sequence[str]) -> None:
    """Remember that ``job``'s overrides, in this order, compose and validate."""
    _CHECKED.add(_task_part(job))


def unchecked(batch: Sequence[Sequence[str]]) -> list[Sequence[str]]:
    """The jobs of ``batch`` not marked checked (an override list in another order is another
    job here: later overrides of a key win, so the order is part of what was checked)."""
    return [job for job in batch if _task_part(job) not in _CHECKED]


def _task_part(job: Sequence[str]) -> tuple[str, ...]:
    """``job`` without its overrides of Hydra's own config (``hydra.sweep.dir=...``,
    ``hydra/launcher=...``): Hydra sets those once for the whole sweep and leaves them out of
    the jobs its sweeper checks and launches, so a job is known by the rest."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(list(job))
    return tuple(text for text, o in zip(job, parsed, strict=True) if not o.is_hydra_override())


def forget() -> None:
    """Forget every checked job (a new command line in this process)."""
    _CHECKED.clear()
