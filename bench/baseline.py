"""Timing the working tree's code against a git commit's, alternately, in one run.

A bench given ``--baseline REF`` checks ``REF`` out into a temporary worktree and starts
itself twice as a worker process (``--serve``): once importing the working tree's
``proxexp``, once the baseline's (``PYTHONPATH`` pointing at each). Each worker builds the
same inputs and waits; the parent then asks them in turns to time a number of calls, so
the machine's load falls on both alike, and takes the median of each side's repeats.

The workers run the working tree's bench script against either package, so the bench's own
code is the same on both sides; the baseline must offer the API the bench uses. An option
renamed since the baseline (``proxexp.config.RENAMED_OPTIONS``) is given to its worker by the
name the baseline's config folder has (:func:`as_named_in`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np

# The working tree this bench belongs to.
REPOSITORY = Path(__file__).resolve().parent.parent

# A worker's reply lines start with this, so that anything else the code under test prints
# to stdout is passed over.
_REPLY = "timed "


def serve(fns: dict[str, Callable[[], None]]) -> None:
    """Answer the parent's requests until stdin closes (the worker's side).

    Prints ``timed {"ready": [names]}`` once, then for each request line
    ``{"name": NAME, "calls": N}`` calls ``fns[NAME]`` N times and prints
    ``timed {"seconds": S}``, the wall time of the N calls.
    """
    print(_REPLY + json.dumps({"ready": list(fns)}), flush=True)
    for line in sys.stdin:
        request = json.loads(line)
        fn = fns[request["name"]]
        t0 = time.perf_counter()
        for _ in range(request["calls"]):
            fn()
        print(_REPLY + json.dumps({"seconds": time.perf_counter() - t0}), flush=True)


class Worker:
    """One worker process: the bench ``script`` run with ``--serve`` against ``tree``."""

    def __init__(self, script: Path, argv: Sequence[str], tree: Path) -> None:
        env = dict(os.environ, PYTHONPATH=str(tree))
        self.tree = tree
        self.process = subprocess.Popen(
            [sys.executable, str(script), "--serve", *argv],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        self.names = self._reply()["ready"]

    def _reply(self) -> dict:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            if line.startswith(_REPLY):
                return json.loads(line[len(_REPLY) :])
        raise RuntimeError(f"the worker on {self.tree} ended with {self.process.wait()}")

    def seconds(self, name: str, calls: int) -> float:
        """The wall time [s] of ``calls`` calls of the worker's function ``name``."""
        assert self.process.stdin is not None
        self.process.stdin.write(json.dumps({"name": name, "calls": calls}) + "\n")
        self.process.stdin.flush()
        return float(self._reply()["seconds"])

    def close(self) -> None:
        assert self.process.stdin is not None
        self.process.stdin.close()
        self.process.wait()


@contextmanager
def checked_out(ref: str) -> Iterator[Path]:
    """A temporary worktree of this repository at commit ``ref``, removed afterwards."""
    with tempfile.TemporaryDirectory(prefix="proxexp-baseline-") as folder:
        tree = Path(folder) / "tree"
        git = ["git", "-C", str(REPOSITORY)]
        subprocess.run(
            [*git, "worktree", "add", "--detach", "--quiet", str(tree), ref],
            check=True,
        )
        try:
            yield tree
        finally:
            subprocess.run([*git, "worktree", "remove", "--force", str(tree)], check=True)


# Keys added since older baselines, with the one behaviour those baselines had and a line of
# the schema that has the key: an override asking for that behaviour is left out for a tree
# whose schema lacks the key (its code does nothing else).
ADDED_KEYS = {"dynamics.contact": ("sequential", "contact: ContactSolve")}


def as_named_in(tree: Path, argv: Sequence[str]) -> list[str]:
    """``argv`` as ``tree``'s config knows it, so one command line times the same option on
    both sides: each ``group=option`` that ``tree`` lacks but knew under an older name
    (``proxexp.config.RENAMED_OPTIONS``: ``hand=pinning`` was ``hand=paper``) by that name,
    and each ``key=value`` of :data:`ADDED_KEYS` that asks for what ``tree`` always did left
    out (``dynamics.contact=sequential`` before the joint contact solve)."""
    from proxexp.config import RENAMED_OPTIONS

    older = {(group, new): old for (group, old), (new, _) in RENAMED_OPTIONS.items()}
    conf = tree / "proxexp" / "conf"
    schema = (tree / "proxexp" / "config.py").read_text()
    named = []
    for arg in argv:
        group, _, option = arg.partition("=")
        old = older.get((group.lstrip("+"), option))
        if old is not None and not (conf / group.lstrip("+") / f"{option}.yaml").exists():
            arg = f"{group}={old}"
        added = ADDED_KEYS.get(group.lstrip("+"))
        if added is not None and option == added[0] and added[1] not in schema:
            continue
        named.append(arg)
    return named


def compare(
    script: str, argv: Sequence[str], ref: str, calls: int, repeats: int = 11
) -> dict[str, tuple[float, float]]:
    """Seconds per call of each of the bench's functions, this tree's and ``ref``'s.

    Args:
        script: the bench's own file (``__file__``).
        argv: the bench's arguments without ``--baseline``, given to both workers.
        ref: the baseline commit.
        calls: calls per timed repeat.
        repeats: repeats per side and function; the medians are returned.

    Returns:
        Per function name, ``(ours, baseline)``: the median seconds per call.
    """
    with checked_out(ref) as tree:
        workers = [
            Worker(Path(script), argv, REPOSITORY),
            Worker(Path(script), as_named_in(tree, argv), tree),
        ]
        try:
            names = workers[0].names
            runs: dict[str, list[list[float]]] = {name: [[], []] for name in names}
            for _ in range(repeats):
                for name in names:
                    for side, worker in enumerate(workers):
                        runs[name][side].append(worker.seconds(name, calls) / calls)
        finally:
            for worker in workers:
                worker.close()
    return {name: (float(np.median(a)), float(np.median(b))) for name, (a, b) in runs.items()}


def without_baseline(argv: Sequence[str]) -> list[str]:
    """``argv`` with its ``--baseline REF`` (or ``--baseline=REF``) left out."""
    kept, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg == "--baseline":
            skip = True
        elif not arg.startswith("--baseline="):
            kept.append(arg)
    return kept


def use_threads(count: int | None) -> int:
    """Run the imported ``proxexp``'s batches on ``count`` threads (None: every core), and
    return how many they run on: 1 for a package that has no threads (``proxexp.parallel``
    came after some baselines)."""
    try:
        from proxexp import parallel
    except ImportError:
        return 1
    parallel.set_threads(count)
    return parallel.threads()
