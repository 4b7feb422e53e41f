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
    _CHECKED.add(tuple(job))


def unchecked(batch: Sequence[Sequence[str]]) -> list[Sequence[str]]:
    """The jobs of ``batch`` not marked checked (an override list in another order is another
    job here: later overrides of a key win, so the order is part of what was checked)."""
    return [job for job in batch if tuple(job) not in _CHECKED]


def forget() -> None:
    """Forget every checked job (a new command line in this process)."""
    _CHECKED.clear()
