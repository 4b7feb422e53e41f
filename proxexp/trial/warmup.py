"""A first run's compile in two processes, one per core.

numba compiles in the process that calls a kernel, on one core, and holds a lock while it
does: a first run after an install compiles with the machine's other cores idle.
:func:`compile_ahead` then starts a second process (this module,
``python -m proxexp.trial.warmup OVERRIDE...``) that composes the same run and compiles the
world's and the estimator's kernels, while the run compiles the controller's
(:meth:`proxexp.trial.build.Components.compile_ahead` does the controller's first). numba
caches each kernel on disk when it is compiled, so the run, coming to the estimator's
kernels, loads those the other process has written and compiles only what it has not
reached yet. The two compile the same model sub-step (the controller's rollouts and the
filter's motion model both step it), so a first run is shortened by less than half
(decision 0026 in the docs has the measurements).

Nothing depends on the second process: it writes only numba's cache, which numba writes
file by file with a rename, and the run stops it once its own compile is done (it would go
on only to compile what the run has already loaded). If it cannot start or fails, the run
compiles everything itself, as it would without it.
"""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from proxexp import parallel
from proxexp.config import ContactSolve, DynamicsConfig

if TYPE_CHECKING:
    from proxexp.trial.build import Components


def compile_ahead(parts: Components, overrides: Sequence[str] | None) -> None:
    """:meth:`Components.compile_ahead <proxexp.trial.build.Components.compile_ahead>` of the
    run ``overrides`` composed, beside a second process where it pays
    (:func:`worth_a_helper`; never without the overrides to compose the run again), which is
    stopped when the run's own compile ends, or fails."""
    helper = None
    if overrides is not None and worth_a_helper(parts.dynamics):
        helper = start_helper(overrides)
    try:
        parts.compile_ahead()
    finally:
        if helper is not None:
            stop_helper(helper)


def _index_path(dispatcher) -> Path | None:
    """Where numba keeps the cache index of ``dispatcher`` (None where numba does not say)."""
    try:
        return Path(dispatcher._cache._cache_file._index_path)
    except AttributeError:  # a numba that keeps its cache otherwise: no second process
        return None


def cache_is_cold(dynamics: DynamicsConfig) -> bool:
    """Has no run with this contact solve been compiled into numba's cache yet? Judged by the
    index files of this solve's two largest kernels, the controller's rollouts and the
    filter's motion model, which a run writes as it compiles them. A cache with either (a
    fiducial run's rollouts, say), or with an older source's (which numba compiles again),
    counts as warm, and the run compiles alone.
    """
    from proxexp.control.costs import ROLLOUT_COSTS_PART
    from proxexp.dynamics.substep import PREDICT_PART

    joint = ContactSolve(dynamics.contact) is ContactSolve.joint
    indexes = [_index_path(ROLLOUT_COSTS_PART[joint]), _index_path(PREDICT_PART[joint])]
    return all(path is not None and not path.exists() for path in indexes)


def worth_a_helper(dynamics: DynamicsConfig) -> bool:
    """A second process pays when the cache is cold and this run has a core to spare (a
    sweep's jobs each take one core, :func:`proxexp.parallel.share_cores`)."""
    return parallel.threads() > 1 and cache_is_cold(dynamics)


def start_helper(overrides: Sequence[str]) -> subprocess.Popen | None:
    """Start compiling the run of ``overrides``'s world and estimator in a second process
    (None if it cannot start: the run then compiles all of it)."""
    try:
        return subprocess.Popen(
            [sys.executable, "-m", __name__, *overrides],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    except OSError:
        return None


def stop_helper(helper: subprocess.Popen) -> None:
    """Stop the second process, if it still runs, and reap it."""
    if helper.poll() is None:
        helper.terminate()
    try:
        helper.wait(timeout=10)
    except subprocess.TimeoutExpired:
        helper.kill()
        helper.wait()


def main(overrides: Sequence[str]) -> None:
    """Compile the world's and the estimator's kernels of the run ``overrides`` composes."""
    from proxexp.config import compose_run_config
    from proxexp.trial.build import Components

    parts = Components.from_config(compose_run_config(overrides))
    parts.compile_world_ahead()
    parts.compile_estimator_ahead()


if __name__ == "__main__":
    main(sys.argv[1:])
