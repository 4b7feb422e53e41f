"""The compiled primitives' cache: a read-only install compiles into the user's cache folder
without error, a run compiles only the primitives it calls, and it compiles them before its
trials."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from golden_trials import CONFIGURATIONS

import proxexp

QUERY = """
import numpy as np
from proxexp.objects import BoxConfig, shape_from_config
box = shape_from_config(BoxConfig())
print(box.disc_penetration(np.zeros(3), np.full(3, 0.01), 0.01, 0.0, 0.0, 0.3).depth)
"""


def _read_only_command(package: Path, command: list[str]) -> list[str]:
    """``command`` run with ``package`` read-only: by its mode, or (root ignores the mode)
    as a read-only bind mount in a mount namespace of its own."""
    if os.geteuid() != 0:
        for folder, _, files in os.walk(package):
            for name in files:
                os.chmod(Path(folder) / name, 0o444)
            os.chmod(folder, 0o555)
        return command
    if shutil.which("unshare") is None:
        pytest.skip("root ignores file modes, and there is no unshare for a read-only mount")
    probe = subprocess.run(["unshare", "-m", "true"], capture_output=True)
    if probe.returncode != 0:
        pytest.skip("root ignores file modes, and no mount namespace may be made here")
    mount = f"mount --bind {package} {package} && mount -o remount,bind,ro {package}"
    return ["unshare", "-m", "sh", "-c", f'{mount} && exec "$@"', "sh", *command]


def test_a_read_only_install_compiles_into_the_user_cache_and_only_what_it_calls(tmp_path):
    install = tmp_path / "install"
    source = Path(proxexp.__file__).parent
    shutil.copytree(source, install / "proxexp", ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE_DIR")}
    env.update(PYTHONPATH=str(install), XDG_CACHE_HOME=str(cache))
    command = _read_only_command(install, [sys.executable, "-c", QUERY])
    # From the temporary folder: ``python -c`` looks in its working directory first.
    result = subprocess.run(
        command, env=env, cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr
    assert "[0.0304" in result.stdout
    assert not list(install.rglob("*.nbi")), "the read-only install was written to"
    compiled = {p.name.split("-")[0] for p in cache.rglob("*.nbi")}
    assert "rectangle.disc_penetrations" in compiled
    # Nothing the query did not call: no capsule test, nothing of the circle.
    assert "rectangle.capsule_penetrations" not in compiled
    assert not any(name.startswith("circle.") for name in compiled)


GOLDEN_SCRIPT = Path(__file__).parent / "golden_trials.py"


@pytest.mark.parametrize("name", list(CONFIGURATIONS))
def test_a_trial_compiles_nothing_its_run_did_not_compile_ahead(name):
    """In a fresh process, a trial of each configuration calls only compiled functions its run
    compiled (or loaded) before the trial: a compile in a control tick stalls a real hand's
    trial while the bus runs on."""
    result = subprocess.run(
        [sys.executable, str(GOLDEN_SCRIPT), "compiles", name],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    compiled_in_trial = json.loads(result.stdout.strip().splitlines()[-1])
    assert compiled_in_trial == [], f"{name}'s trial compiled {compiled_in_trial}"


SOLVES = """
import sys
from proxexp import portable
from proxexp.config import compose_run_config
from proxexp.trial.build import Components
Components.from_config(compose_run_config(sys.argv[1:])).compile_ahead()
kernels = portable.compiled_signatures()
solves = ("joint_substep", "substep")
print(*(kernels[f"proxexp.dynamics.substep.{name}"] for name in solves))
"""


@pytest.mark.parametrize(
    ("overrides", "joint", "sequential"),
    [(["hand=opposed"], 1, 0), (["hand=pinning"], 0, 1)],
    ids=["opposed-joint", "pinning-sequential"],
)
def test_a_run_compiles_only_its_own_contact_solve(tmp_path, overrides, joint, sequential):
    """A run on an empty cache compiles the model's sub-step of its own contact solve and not
    the other's: hand=opposed's MPPI solves the fingertips' contacts jointly, the pinning hand
    one after the other. (From a cache, a kernel's callees are not loaded on their own.)"""
    result = subprocess.run(
        [sys.executable, "-c", SOLVES, *overrides],
        env={**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)},
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    counts = result.stdout.strip().splitlines()[-1]
    assert counts == f"{joint} {sequential}", f"joint, sequential sub-step signatures: {counts}"
