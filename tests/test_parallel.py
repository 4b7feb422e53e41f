"""Batches run on several threads give the bits one call gives (proxexp.parallel)."""

import threading
from functools import partial

import numpy as np
import pytest
from cli_fixtures import compose_config
from hydra.types import RunMode
from omegaconf import OmegaConf

import proxexp.control.costs as costs
from proxexp import cli, parallel
from proxexp.dynamics import make_state
from proxexp.hand import joint_first
from proxexp.trial.build import Components
from proxexp.world import Action


@pytest.fixture
def two_threads():
    before = parallel._threads
    parallel.set_threads(2)
    yield
    parallel.set_threads(before)


def test_cuts_fall_only_where_allowed_and_share_the_work():
    weights = [1.0] * 100
    allowed = [i % 10 == 0 for i in range(100)]
    # A cut at the first allowed member once the work before it reaches its share.
    assert parallel.cut(weights, allowed, 4) == [0, 30, 50, 80, 100]
    assert parallel.cut(weights, [True] + [False] * 99, 4) == [0, 100]
    assert parallel.cut([5.0, 1.0, 1.0, 1.0], [True] * 4, 2) == [0, 1, 4]


def test_parts_run_at_once_on_two_threads_and_a_failure_is_raised_after_all_end(two_threads):
    both = threading.Barrier(2, timeout=10)  # broken (an error) unless two parts meet
    ran = []

    def part(name):
        both.wait()
        ran.append(name)

    parallel.run_parts([partial(part, "a"), partial(part, "b")])
    assert sorted(ran) == ["a", "b"]

    ended = []

    def fails():
        raise RuntimeError("part failed")

    def slow():
        threading.Event().wait(0.2)
        ended.append(True)

    with pytest.raises(RuntimeError, match="part failed"):
        parallel.run_parts([slow, fails])
    assert ended == [True]


def test_threads_must_be_at_least_one():
    with pytest.raises(ValueError, match="threads must be >= 1, got 0"):
        parallel.set_threads(0)


@pytest.mark.parametrize("overrides", [["hand=opposed"], ["hand=opposed", "object=box"]])
def test_rollouts_costed_in_parts_on_two_threads_cost_what_one_part_does(overrides, two_threads):
    parts = Components.from_config(compose_config(*overrides))
    hand_mppi = parts.make_controller(np.random.default_rng(0))._mppi
    mppi, model = hand_mppi.mppi, hand_mppi.model
    rng = np.random.default_rng(3)
    q = parts.contact_q
    state = make_state(
        q, hand_mppi.hand.actuation.slack_motor(joint_first(q)) + 0.05, parts.nominal_start
    )
    sequences = state[16:18] + rng.normal(0.0, 0.7, (mppi.rollouts, mppi.horizon, 2))
    modes = np.repeat(mppi.modes, mppi.samples, axis=0)
    n_sub, h = model.sub_steps(model.dt)
    args = (model.constants, state, sequences, modes)
    order, shares = costs.rollout_plan(*args, n_sub, h)
    whole = np.empty(len(sequences))
    for part in costs.rollout_cost_parts(
        *args, order, shares, [0, len(order)], n_sub, h, model.dt, hand_mppi._cost, whole
    ):
        part()  # the whole batch in one call
    # Cuts inside runs of rollouts that share their start too, which a part computes again.
    inside = [p for p in range(1, len(order)) if shares[p] > 0][::40]
    assert inside, "no rollout shares a start: the cuts below test nothing"
    bounds = [0, *inside, len(order)]
    cut_up = np.full(len(sequences), np.nan)
    parallel.run_parts(
        costs.rollout_cost_parts(
            *args, order, shares, bounds, n_sub, h, model.dt, hand_mppi._cost, cut_up
        )
    )
    np.testing.assert_array_equal(cut_up.view(np.int64), whole.view(np.int64))
    # And the controller's own call, which cuts where rollouts share nothing.
    mine = hand_mppi._rollout_costs(state, sequences, modes)
    np.testing.assert_array_equal(mine.view(np.int64), whole.view(np.int64))


@pytest.mark.parametrize("overrides", [["hand=opposed"], ["hand=pinning", "object=box"]])
def test_the_motion_model_on_two_threads_predicts_what_one_thread_does(overrides):
    parts = Components.from_config(compose_config(*overrides))
    model = parts.motion_model()
    q = parts.contact_q
    motors = parts.hand.actuation.slack_motor(joint_first(q))
    action = Action(motors + [0.3, -0.1], np.array([True, False, True, False, True, True]))
    rng = np.random.default_rng(4)
    poses = np.column_stack(
        [parts.nominal_start + 0.004 * rng.standard_normal((1000, 2)), rng.normal(0, 0.2, 1000)]
    )
    before = parallel._threads
    try:
        predicted = {}
        for n in (1, 2):
            parallel.set_threads(n)
            predicted[n] = model.predict_object(poses, q, motors, action, 1 / 30)
    finally:
        parallel.set_threads(before)
    assert not np.array_equal(predicted[1][:, :2], poses[:, :2]), "nothing moved"
    np.testing.assert_array_equal(predicted[2].view(np.int64), predicted[1].view(np.int64))


JOBLIB = "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher"
BASIC = "hydra._internal.core_plugins.basic_launcher.BasicLauncher"


@pytest.mark.parametrize(
    ("mode", "target", "n_jobs", "threads"),
    [
        (RunMode.MULTIRUN, JOBLIB, 2, 2),
        (RunMode.MULTIRUN, JOBLIB, 8, 1),
        (RunMode.MULTIRUN, BASIC, 1, 4),
        (RunMode.RUN, JOBLIB, 2, 4),
    ],
)
def test_a_sweeps_jobs_on_one_machine_share_its_cores(monkeypatch, mode, target, n_jobs, threads):
    monkeypatch.setattr(parallel, "cores", lambda: 4)
    before = parallel._threads
    parallel.set_threads(None)
    try:
        hydra_cfg = OmegaConf.create({"mode": mode, "launcher": {"_target_": target}})
        hydra_cfg.launcher.n_jobs = n_jobs
        cli._share_cores_with_the_sweep(hydra_cfg)
        assert parallel.threads() == threads
    finally:
        parallel.set_threads(before)
