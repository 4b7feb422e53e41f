"""The benches' baseline harness: its arguments and the workers' request protocol."""

from __future__ import annotations

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parent.parent / "bench"


def _baseline():
    spec = importlib.util.spec_from_file_location("baseline", BENCH / "baseline.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_workers_get_the_arguments_without_the_baseline():
    baseline = _baseline()
    argv = ["--steps", "5", "--baseline", "abc", "hand=opposed", "--baseline=def", "x=1"]
    assert baseline.without_baseline(argv) == ["--steps", "5", "hand=opposed", "x=1"]


def test_a_worker_times_the_calls_it_is_asked_for(tmp_path):
    baseline = _baseline()
    script = tmp_path / "bench.py"
    script.write_text(
        "import sys\n"
        f"sys.path.insert(0, {str(BENCH)!r})\n"
        "import baseline\n"
        "calls = []\n"
        "print('noise the code under test prints')\n"
        "baseline.serve({'count': lambda: calls.append(1), 'sys': lambda: sys.argv})\n"
    )
    worker = baseline.Worker(script, ["a"], tmp_path)
    try:
        assert worker.names == ["count", "sys"]
        assert worker.seconds("count", 3) >= 0.0
    finally:
        worker.close()
    assert worker.process.returncode == 0


def test_a_renamed_option_reaches_an_older_baseline_by_its_old_name(tmp_path):
    baseline = _baseline()
    (tmp_path / "proxexp" / "conf" / "hand").mkdir(parents=True)
    (tmp_path / "proxexp" / "conf" / "hand" / "paper.yaml").write_text("name: paper\n")
    (tmp_path / "proxexp" / "config.py").write_text("")
    argv = ["--steps", "5", "hand=pinning", "object=box"]
    assert baseline.as_named_in(tmp_path, argv) == ["--steps", "5", "hand=paper", "object=box"]
    # A baseline that has the new name keeps it.
    (tmp_path / "proxexp" / "conf" / "hand" / "pinning.yaml").write_text("name: pinning\n")
    assert baseline.as_named_in(tmp_path, argv) == argv


def test_asking_for_what_an_older_baseline_always_did_leaves_the_key_out_there(tmp_path):
    baseline = _baseline()
    (tmp_path / "proxexp" / "conf").mkdir(parents=True)
    (tmp_path / "proxexp" / "config.py").write_text("class DynamicsConfig:\n    substep_s: float\n")
    argv = ["hand=opposed", "dynamics.contact=sequential"]
    assert baseline.as_named_in(tmp_path, argv) == ["hand=opposed"]
    # What it could not do is passed on (and refused there); a baseline with the key keeps it.
    assert baseline.as_named_in(tmp_path, ["dynamics.contact=joint"]) == ["dynamics.contact=joint"]
    (tmp_path / "proxexp" / "config.py").write_text("    contact: ContactSolve = x\n")
    assert baseline.as_named_in(tmp_path, argv) == argv
