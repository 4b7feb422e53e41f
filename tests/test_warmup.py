"""A first run's compile in two processes: when the second one starts, what it compiles, that
the run loads what it wrote, and that the run stops it."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from proxexp import parallel
from proxexp.config import compose_run_config
from proxexp.control.costs import ROLLOUT_COSTS_PART
from proxexp.dynamics.substep import PREDICT_PART
from proxexp.trial import warmup
from proxexp.trial.build import Components

OPPOSED = ["hand=opposed", "modality=proximity"]


@pytest.fixture
def parts():
    return Components.from_config(compose_run_config(OPPOSED))


@pytest.fixture
def threads():
    yield parallel.set_threads
    parallel.set_threads(None)


def test_the_cache_is_cold_until_a_run_of_the_solve_has_written_its_kernels(tmp_path, monkeypatch):
    indexes = {ROLLOUT_COSTS_PART[True]: tmp_path / "a.nbi", PREDICT_PART[True]: tmp_path / "b.nbi"}
    monkeypatch.setattr(warmup, "_index_path", lambda dispatcher: indexes.get(dispatcher))
    dynamics = Components.from_config(compose_run_config(OPPOSED)).dynamics
    assert warmup.cache_is_cold(dynamics)
    indexes[PREDICT_PART[True]].touch()  # a proximity run's filter, say, compiled
    assert not warmup.cache_is_cold(dynamics)


def test_numba_says_where_its_cache_index_is():
    # The cold cache is judged by numba's private names: a numba that renames them must
    # fail here, not silently compile in one process.
    path = warmup._index_path(PREDICT_PART[True])
    assert path is not None
    assert path.suffix == ".nbi"
    assert "_predict_part_joint" in path.name


class _Recorder:
    def __init__(self, monkeypatch, cold: bool):
        self.started: list[list[str]] = []
        self.helpers: list[subprocess.Popen] = []
        self.parts: list[str] = []
        monkeypatch.setattr(warmup, "cache_is_cold", lambda dynamics: cold)
        monkeypatch.setattr(warmup, "start_helper", self.start)
        for part in ("controller", "estimator", "world"):
            monkeypatch.setattr(
                Components, f"compile_{part}_ahead", lambda _, part=part: self.parts.append(part)
            )

    def start(self, overrides):
        self.started.append(list(overrides))
        # A helper that would outlast the run's own compile.
        helper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
        self.helpers.append(helper)
        return helper


def test_a_first_run_with_a_core_to_spare_compiles_beside_a_second_process_and_stops_it(
    parts, monkeypatch, threads
):
    threads(2)
    recorder = _Recorder(monkeypatch, cold=True)
    warmup.compile_ahead(parts, ["hand=opposed", "trials=3"])
    assert recorder.started == [["hand=opposed", "trials=3"]]
    assert recorder.parts == ["controller", "estimator", "world"]
    assert recorder.helpers[0].poll() is not None, "the second process outlived the compile"


def test_the_second_process_is_stopped_when_the_compile_fails(parts, monkeypatch, threads):
    threads(2)
    recorder = _Recorder(monkeypatch, cold=True)

    def fails(_):
        raise RuntimeError("a kernel that does not compile")

    monkeypatch.setattr(Components, "compile_estimator_ahead", fails)
    with pytest.raises(RuntimeError, match="does not compile"):
        warmup.compile_ahead(parts, ["hand=opposed"])
    assert recorder.helpers[0].poll() is not None


@pytest.mark.parametrize(
    ("cold", "cores", "overrides"),
    [
        (False, 2, ["hand=opposed"]),  # a warm cache: nothing to share
        (True, 1, ["hand=opposed"]),  # a sweep's job on its one core
        (True, 2, None),  # built without a run's overrides (benches, tests)
    ],
)
def test_no_second_process_where_it_cannot_pay(parts, monkeypatch, threads, cold, cores, overrides):
    threads(cores)
    recorder = _Recorder(monkeypatch, cold=cold)
    warmup.compile_ahead(parts, overrides)
    assert recorder.started == []
    assert recorder.parts == ["controller", "estimator", "world"]


LOADS = """
import sys
from proxexp.config import compose_run_config
from proxexp.estimation import particle_filter
from proxexp.trial.build import Components
Components.from_config(compose_run_config(sys.argv[1:])).compile_estimator_ahead()
print(sum(particle_filter._log_likelihoods.stats.cache_hits.values()))
"""


def test_the_run_loads_the_estimator_kernels_the_second_process_compiled(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    helper = subprocess.run(
        [sys.executable, "-m", "proxexp.trial.warmup", *OPPOSED],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert helper.returncode == 0, helper.stderr[-3000:]
    cached = {p.name.split("-")[0] for p in (tmp_path / "cache").rglob("*.nbi")}
    assert "particle_filter._log_likelihoods" in cached
    assert "actuation.physics_step" in cached  # the simulated world's
    # The controller's rollouts are the run's own to compile.
    assert not any(name.startswith("costs.") for name in cached)
    loaded = subprocess.run(
        [sys.executable, "-c", LOADS, *OPPOSED], env=env, capture_output=True, text=True
    )
    assert loaded.returncode == 0, loaded.stderr[-3000:]
    assert int(loaded.stdout.split()[-1]) >= 1, "the run compiled the filter's likelihood again"
