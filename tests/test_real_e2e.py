"""`proxexp emulate` in one process, `proxexp run backend=real` and `analyze` in others."""

import json
import subprocess
import sys
import threading

import numpy as np
import pandas as pd
import pytest
from bus_fixtures import free_udp_port
from cli_fixtures import proxexp_process

from proxexp.analysis import analyze
from proxexp.trial.results import TRIAL_COLUMNS

# The physical hand's description, on the emulated bus and in the runs, as the docs' commands.
SHORT = [
    "hand=lab",
    "task.timeout_s=0.5",
    "backend.placement_hold_s=0.1",
    "backend.placement_timeout_s=20",
]


def proxexp(*args: str) -> subprocess.CompletedProcess:
    return proxexp_process(*args, timeout=180)


@pytest.fixture(scope="module")
def emulator(tmp_path_factory):
    """A `proxexp emulate` process: (port, udp port, journal path); stopped at the end."""
    journal = tmp_path_factory.mktemp("emulate") / "journal.jsonl"
    udp = free_udp_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "proxexp.cli", "emulate", f"--journal={journal}", "hand=lab",
         f"backend.fiducial.udp_port={udp}"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.append(proc.stdout.readline()), daemon=True)
    reader.start()
    reader.join(timeout=60)
    try:
        assert lines and lines[0].startswith("port="), f"no port printed: {lines}"
        yield lines[0].strip().removeprefix("port="), udp, journal
    finally:
        proc.terminate()
        proc.wait(timeout=30)


@pytest.fixture(scope="module")
def runs(emulator, tmp_path_factory):
    port, udp, journal = emulator
    root = tmp_path_factory.mktemp("runs")
    results = {}
    for modality, trials in (("fiducial", 2), ("proximity", 1)):
        run_dir = root / modality
        result = proxexp(
            "run", "backend=real", f"backend.port={port}", f"backend.fiducial.udp_port={udp}",
            f"modality={modality}", f"trials={trials}", *SHORT, f"hydra.run.dir={run_dir}",
        )  # fmt: skip
        assert result.returncode == 0, result.stderr
        results[modality] = run_dir
    return results, journal


def test_trials_over_the_emulated_bus_write_the_simulations_layout(runs):
    results, _ = runs
    for modality, trials in (("fiducial", 2), ("proximity", 1)):
        table = pd.read_csv(results[modality] / "trials.csv")
        assert list(table.columns) == TRIAL_COLUMNS
        assert table["trial"].tolist() == list(range(trials))
        assert set(table["backend"]) == {"real"} and set(table["status"]) == {"ok"}
        steps = pd.read_csv(results[modality] / "trials" / "trial_0000" / "steps.csv")
        assert set(steps["phase"]) == {"approach", "control"}
        assert steps["true_x_mm"].notna().all() and steps["tof7_mm"].between(0, 255).all()
        # A fingertip touches where one of its ranges is within the PDMS (15 mm) + 2 mm.
        for side, first in (("left", 0), ("right", 4)):
            near = steps[[f"tof{k}_mm" for k in range(first, first + 4)]].min(axis=1) <= 17
            assert (near == steps[f"contact_{side}"].astype(bool)).all()
        assert steps["contact_left"].any() and steps["contact_right"].any()
        # Paced to 30 Hz of wall clock: a late tick is followed by a short one, not a burst.
        period = steps["t_s"].diff().dropna()
        assert 0.030 <= period.median() <= 0.037 and 0.030 <= period.mean() <= 0.045
    proximity = pd.read_csv(results["proximity"] / "trials.csv")
    assert proximity["avg_pose_err_mm"].notna().all()  # the filter ran on the bus's ranges
    # The goal distance is the tracked pose's from the goal, (45, 45) mm, in x and y.
    for modality in results:
        table = pd.read_csv(results[modality] / "trials.csv")
        dist = np.hypot(table["final_x_mm"] - 45.0, table["final_y_mm"] - 45.0)
        np.testing.assert_allclose(table["goal_dist_mm"], dist, rtol=1e-5)


def test_every_trial_ends_with_torque_off_and_the_plant_re_placed(runs):
    _, journal = runs
    events = [json.loads(line) for line in journal.read_text().splitlines()]
    torque = [e for e in events if e["event"] == "torque"]
    assert [e["value"] for e in torque if e["id"] == 1][-1] == 0
    assert sum(e["event"] == "plant_reset" for e in events) >= 1 + 3  # start + each trial


def test_analyze_reads_the_real_backends_runs(runs, tmp_path):
    results, _ = runs
    out = tmp_path / "analysis"
    result = analyze([results["fiducial"], results["proximity"]], out_dir=out)
    assert not [p for p in result.problems if "aborted" in str(p)]
    table = pd.read_csv(out / "table1.csv")
    assert set(table["modality"]) >= {"fiducial", "proximity"}
