"""Golden trials: a short seed-0 trial of every simulated configuration, and its log's hash.

A trial's per-step log is the same bytes on every x86-64 CPU with AVX2 (``proxexp.portable``),
so its hash is a fingerprint of the code's physics, estimation and control. The hashes kept in
``tests/data/golden_trials.json`` are what today's code gives; a change that moves any trial
fails ``tests/test_golden_trials.py``, which names the configuration.

A change that is meant to move trials records the new ones on purpose:

    python tests/golden_trials.py record

``python tests/golden_trials.py hashes [NAME...]`` prints the hashes as JSON (the CPU
independence test runs it under other BLAS kernels and CPU features).
``python tests/golden_trials.py compiles NAME`` prints, as JSON, the compiled functions that
configuration's short trial compiled after its run compiled ahead (none is the promise).
"""

from __future__ import annotations

import hashlib
import json
import logging
import sys
import tempfile
from pathlib import Path

from proxexp import portable
from proxexp.config import compose_run_config
from proxexp.trial.build import Components
from proxexp.trial.results import library_versions
from proxexp.trial.runner import run_experiment
from proxexp.trial.trial import run_trial

GOLDEN_FILE = Path(__file__).parent / "data" / "golden_trials.json"
RECORD_COMMAND = "python tests/golden_trials.py record"

# Seconds of control after first contact: enough for the filter, the model, MPPI's rollouts,
# the gait's first mode and the scripted steps to run and move the object, short enough that
# every configuration runs under every environment in CI.
CONTROL_S = 1.5

# Every simulated configuration a reported figure comes from: both hands, both objects, the
# three modalities, and each controller (MPPI, the box's gait on hand=pinning, the scripted
# pushes), and both contact solves of the model (hand=pinning's sequential, hand=opposed's
# MPPI's joint). Each names its hand, whichever is the default.
CONFIGURATIONS: dict[str, list[str]] = {
    "pinning_cylinder_proximity": ["hand=pinning"],
    "pinning_cylinder_tactile": ["hand=pinning", "modality=tactile"],
    "pinning_cylinder_fiducial": ["hand=pinning", "modality=fiducial"],
    "pinning_cylinder_scripted": ["hand=pinning", "controller=scripted"],
    "pinning_box_proximity_gait": ["hand=pinning", "object=box"],
    "opposed_cylinder_proximity": ["hand=opposed"],
    "opposed_cylinder_tactile": ["hand=opposed", "modality=tactile"],
    "opposed_cylinder_fiducial": ["hand=opposed", "modality=fiducial"],
    "opposed_box_proximity": ["hand=opposed", "object=box"],
}


def trial_log(name: str, folder: Path) -> bytes:
    """The per-step log (``steps.csv``) of configuration ``name``'s short seed-0 trial."""
    overrides = [*CONFIGURATIONS[name], "trials=1", "seed=0", f"task.timeout_s={CONTROL_S}"]
    cfg = compose_run_config(overrides)
    run_dir = folder / name
    run_experiment(cfg, run_dir, overrides)
    return (run_dir / "trials" / "trial_0000" / "steps.csv").read_bytes()


def compiled_in_trial(name: str) -> list[str]:
    """The compiled functions configuration ``name``'s short trial compiled for argument types
    that :meth:`Components.compile_ahead` had not (in a fresh process: none compiled yet)."""
    overrides = [*CONFIGURATIONS[name], f"task.timeout_s={CONTROL_S}"]
    parts = Components.from_config(compose_run_config(overrides))
    parts.compile_ahead()
    before = portable.compiled_signatures()
    run_trial(parts, 0, 0)
    after = portable.compiled_signatures()
    return sorted(kernel for kernel, count in after.items() if count > before.get(kernel, 0))


def trial_hashes(names: list[str] | None = None) -> dict[str, str]:
    """SHA-256 of each configuration's short-trial log, by name (all when ``names`` is None)."""
    hashes = {}
    with tempfile.TemporaryDirectory() as folder:
        for name in names or CONFIGURATIONS:
            hashes[name] = hashlib.sha256(trial_log(name, Path(folder))).hexdigest()
    return hashes


def recorded_hashes() -> dict[str, str]:
    return json.loads(GOLDEN_FILE.read_text())["steps_csv_sha256"]


def recorded_versions() -> dict[str, str | None]:
    """The library versions (``run.json``'s) the recorded trials were made with."""
    return json.loads(GOLDEN_FILE.read_text())["versions"]


def version_differences() -> list[str]:
    """How the installed libraries differ from the recorded trials' (empty: not at all)."""
    recorded, installed = recorded_versions(), library_versions()
    return [
        f"{name} {recorded.get(name)} recorded, {installed.get(name)} installed"
        for name in sorted(set(recorded) | set(installed))
        if recorded.get(name) != installed.get(name)
    ]


def record() -> None:
    hashes = trial_hashes()
    GOLDEN_FILE.parent.mkdir(parents=True, exist_ok=True)
    document = {
        "about": (
            f"SHA-256 of steps.csv of a {CONTROL_S} s seed-0 trial per configuration "
            f"(tests/golden_trials.py); re-record on purpose with: {RECORD_COMMAND}"
        ),
        "versions": library_versions(),
        "steps_csv_sha256": hashes,
    }
    GOLDEN_FILE.write_text(json.dumps(document, indent=2) + "\n")
    for name, digest in hashes.items():
        print(f"{name}: {digest}")


def main(argv: list[str]) -> int:
    logging.disable(logging.INFO)  # the runner's progress lines would mix with the JSON
    if argv[:1] == ["record"]:
        record()
        return 0
    if argv[:1] == ["compiles"] and len(argv) == 2:
        print(json.dumps(compiled_in_trial(argv[1])))
        return 0
    if argv[:1] == ["hashes"]:
        print(json.dumps(trial_hashes(argv[1:] or None)))
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
