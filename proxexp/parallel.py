"""Running a batch's independent parts on the cores a run has, with the same bits as one.

MPPI's rollouts and the filter's motion model are each one compiled call over a batch whose
members do not depend on one another (:mod:`proxexp.control.costs`,
:mod:`proxexp.dynamics.substep`). Those calls release the GIL, so the batch is cut into
parts that Python threads run at once. A batch is cut only where one call over all of it
starts afresh too (any particle; a rollout that shares no first sub-steps with the one
before it), and each part writes only its own rows: the result is that one call's, bit for
bit, however many threads there are.

A run uses the cores it may run on (:func:`os.sched_getaffinity`). A sweep's jobs on one
machine share them (``proxexp run -m`` with the joblib launcher, ``hydra.launcher.n_jobs``
jobs at once): each then takes its share, one core each for as many jobs as cores
(:func:`share_cores`).
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

# Parts a batch is cut into per thread (pieces).
PIECES_PER_THREAD = 4

_pool: ThreadPoolExecutor | None = None
_pool_size = 0  # the pool's threads (the calling thread is the batch's other one)
_threads: int | None = None


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def threads() -> int:
    """How many threads a batch is run on: the process's cores unless :func:`set_threads`
    said otherwise."""
    return cores() if _threads is None else _threads


def pieces() -> int:
    """How many parts to cut a batch into: a few per thread, so that parts of unequal work
    even out among the threads (:func:`run_parts`); one on one thread."""
    n = threads()
    return 1 if n == 1 else PIECES_PER_THREAD * n


def set_threads(count: int | None) -> None:
    """Run batches on ``count`` threads (1: in the calling thread alone; None: every core)."""
    global _threads, _pool
    if count is not None and count < 1:
        raise ValueError(f"threads must be >= 1, got {count}")
    _threads = count
    if _pool is not None and threads() - 1 < _pool_size:
        _pool.shutdown(wait=True)
        _pool = None


def share_cores(concurrent_jobs: int) -> None:
    """Take this process's share of the cores, ``concurrent_jobs`` processes running at once
    on them (at least one thread)."""
    set_threads(max(1, cores() // max(1, concurrent_jobs)))


def run_parts(parts: Sequence[Callable[[], None]]) -> None:
    """Call every one of ``parts`` (functions that release the GIL for their work): on
    :func:`threads` threads at once, the calling thread among them, each taking the next
    part not yet taken when it is done with one (parts of unequal work then even out); one
    after the other when there is one thread. An exception in any part is raised once they
    have all ended."""
    n = min(threads(), len(parts))
    if n <= 1:
        for part in parts:
            part()
        return
    global _pool, _pool_size
    if _pool is None or _pool_size < n - 1:
        _pool_size = threads() - 1
        _pool = ThreadPoolExecutor(max_workers=_pool_size, thread_name_prefix="proxexp-batch")
    todo = iter(parts)
    lock = threading.Lock()

    def take_parts() -> None:
        while True:
            with lock:
                part = next(todo, None)
            if part is None:
                return
            part()

    helpers = [_pool.submit(take_parts) for _ in range(n - 1)]
    try:
        take_parts()
    finally:
        for helper in helpers:
            helper.result()


def cut(weights: Sequence[float], allowed: Sequence[bool], pieces: int) -> list[int]:
    """Where to cut a batch into at most ``pieces`` runs of about equal weight, only before
    a member ``allowed`` to start one: the start indices, 0 first, then the cuts, then the
    batch's length. The ``k``-th cut is at the first allowed member after the last cut with
    at least ``k / pieces`` of the weight before it.

    Args:
        weights: each member's work.
        allowed: whether a run may start at each member (the first always may).
        pieces: the runs wanted.
    """
    weights = np.asarray(weights, dtype=float)
    n = len(weights)
    if pieces <= 1 or n == 0:
        return [0, n]
    before = np.cumsum(weights) - weights  # the work before each member
    total = float(weights.sum())
    starts = np.flatnonzero(np.asarray(allowed, dtype=bool))
    bounds = [0]
    for k in range(1, pieces):
        goal = total * k / pieces
        candidates = starts[(starts > bounds[-1]) & (before[starts] >= goal)]
        if len(candidates) == 0:
            break
        bounds.append(int(candidates[0]))
    bounds.append(n)
    return bounds
