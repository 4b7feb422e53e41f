"""Hybrid MPPI: a toy point mass, per-mode averaging, the switching rule, the paper's cost,
and the hand controller's joint limits."""

import numpy as np
import pytest
from cli_fixtures import compose_config

from proxexp.config import DynamicsConfig, HandConfig, MPPIConfig, TaskConfig, goal_of
from proxexp.control.brakes import BRAKE_CONFIGS
from proxexp.control.mppi import (
    HandMPPI,
    HybridMPPI,
    paper_cost,
    per_mode_average,
    select_mode,
)
from proxexp.dynamics import CONTACT, NX, OBJ_XY, HandDynamics, Q, make_action, make_state
from proxexp.hand import HandDescription, joint_first
from proxexp.hand.poses import contact_pose
from proxexp.objects import CylinderConfig, shape_from_config
from proxexp.trial.build import Components

CYLINDER = shape_from_config(CylinderConfig())  # the paper's object

HAND = HandDescription.from_config(HandConfig())
TASK = TaskConfig()
GOAL = np.array([1.0, -0.5])


def point_mass(state, action):
    """2-D point mass with velocity command; mode column scales the command (a 'gear')."""
    return state + 0.1 * action[:, :2] * action[:, 2:3]


def point_costs(goal=GOAL):
    running = lambda s, a: 0.01 * np.sum(a[:, :2] ** 2, axis=1)  # noqa: E731
    terminal = lambda s: 10.0 * np.linalg.norm(s - goal, axis=1)  # noqa: E731
    return running, terminal


def make_toy(rng, modes=((1.0,), (0.2,)), **kw):
    running, terminal = point_costs()
    args = dict(
        dynamics=point_mass,
        running_cost=running,
        terminal_cost=terminal,
        modes=np.array(modes),
        noise_sigma=np.array([0.5, 0.5]),
        samples_per_mode=64,
        horizon=10,
        lambda_=0.1,
        rng=rng,
        bounds=(np.array([-1.0, -1.0]), np.array([1.0, 1.0])),
    )
    args.update(kw)
    return HybridMPPI(**args)


def test_point_mass_reaches_goal():
    ctrl = make_toy(np.random.default_rng(0))
    x = np.zeros(2)
    modes = []
    for _ in range(40):
        u, mode = ctrl.command(x)
        assert np.all(np.abs(u) <= 1.0)
        modes.append(mode)
        x = point_mass(x[None], np.concatenate([u, ctrl.modes[mode]])[None])[0]
    assert np.linalg.norm(x - GOAL) < 0.1  # from 1.12 away; the noise keeps it jittering
    assert modes[0] == 0  # the fast gear is cheapest from far away


def test_same_seed_same_commands():
    a, b = make_toy(np.random.default_rng(3)), make_toy(np.random.default_rng(3))
    x = np.array([0.2, 0.1])
    for _ in range(3):
        ua, ma = a.command(x)
        ub, mb = b.command(x)
        np.testing.assert_array_equal(ua, ub)
        assert ma == mb


def test_averaging_never_mixes_modes():
    # Each mode's rollouts only see their own target: mode c wants u = target_c. If averages
    # leaked across modes, the nominal sequences would be pulled toward each other.
    targets = np.array([[0.8, 0.8], [-0.6, 0.3], [0.0, -0.7]])

    def dynamics(state, action):
        mode = action[:, 2].astype(int)
        return np.concatenate(
            [state[:, :1] + np.sum((action[:, :2] - targets[mode]) ** 2, axis=1, keepdims=True)],
            axis=1,
        )

    ctrl = HybridMPPI(
        dynamics=dynamics,
        running_cost=lambda s, a: np.zeros(len(s)),
        terminal_cost=lambda s: s[:, 0],
        modes=np.arange(3.0)[:, None],
        noise_sigma=np.array([0.3, 0.3]),
        samples_per_mode=40,
        horizon=4,
        lambda_=0.05,
        rng=np.random.default_rng(1),
    )
    for _ in range(15):
        ctrl.command(np.zeros(1))
    for c in range(3):
        np.testing.assert_allclose(
            ctrl.nominal[c, :-1], np.broadcast_to(targets[c], (3, 2)), atol=0.1
        )


def test_per_mode_average_weights_and_costs():
    rng = np.random.default_rng(2)
    costs = rng.uniform(1, 2, size=(3, 5))
    costs[1] -= 100.0  # a far cheaper mode must not change the others' weights
    seq = rng.normal(size=(3, 5, 4, 2))
    avg, mode_cost, w = per_mode_average(costs, seq, 0.1)
    np.testing.assert_allclose(w.sum(axis=1), 1.0)
    for c in range(3):
        expected = np.exp(-(costs[c] - costs[c].min()) / 0.1)
        expected /= expected.sum()
        np.testing.assert_allclose(w[c], expected)
        np.testing.assert_allclose(avg[c], np.tensordot(expected, seq[c], axes=1))
        assert mode_cost[c] == pytest.approx(expected @ costs[c])
        assert costs[c].min() <= mode_cost[c] <= costs[c].mean()


@pytest.mark.parametrize("cheaper, expected", [(0.26, 4), (0.24, 2), (0.25, 4)])
def test_switching_threshold(cheaper, expected):
    costs = np.array([5.0, 3.0, 2.0, 9.0, 2.0 * (1 - cheaper), 7.0, 8.0, 6.0, 5.0])
    assert select_mode(costs, current=2, threshold=0.25) == expected


def test_first_choice_is_cheapest_and_staying_is_free():
    costs = np.array([3.0, 1.0, 2.0])
    assert select_mode(costs, None, 0.25) == 1
    assert select_mode(costs, 1, 0.25) == 1
    assert select_mode(np.array([1.0, 0.9, 2.0]), 0, 0.25) == 0


def test_controller_holds_mode_unless_much_cheaper():
    # Two identical gears: costs stay within a few percent of each other, so the first
    # choice must be kept for the whole run.
    ctrl = make_toy(np.random.default_rng(4), modes=((1.0,), (1.0,)))
    x = np.zeros(2)
    first = None
    for _ in range(10):
        u, mode = ctrl.command(x)
        first = mode if first is None else first
        assert mode == first
        x = point_mass(x[None], np.concatenate([u, [1.0]])[None])[0]


def test_warm_start_shifts_the_sequences():
    ctrl = make_toy(np.random.default_rng(5))
    ctrl.command(np.zeros(2))
    before = ctrl.nominal.copy()
    ctrl.sigma = np.zeros(2)  # no exploration: the average is the shifted nominal itself
    ctrl.command(np.zeros(2))
    np.testing.assert_allclose(ctrl.nominal[:, :-2], before[:, 1:-1])


def test_paper_cost_on_hand_made_states():
    goal = np.array([0.045, 0.045])
    running, terminal = paper_cost(goal, c_contact=0.1, c_goal=200.0)
    s = np.zeros((3, NX))
    s[:, CONTACT] = [[1, 1], [1, 0], [0, 0]]
    s[:, OBJ_XY] = [goal, goal + [0.003, 0.004], goal - [0.09, 0.0]]
    np.testing.assert_allclose(running(s, np.zeros((3, 8))), [0.0, 0.1, 0.2])
    np.testing.assert_allclose(terminal(s), [0.0, 200 * 0.005, 200 * 0.09])


def test_goal_height_weight_scales_only_the_heights_part_of_the_goal_distance():
    goal = np.array([0.045, 0.045])
    s = np.zeros((2, NX))
    s[:, OBJ_XY] = [goal + [0.003, 0.004], goal - [0.0, 0.02]]
    paper = paper_cost(goal, c_contact=0.1, c_goal=200.0)[1](s)
    across = paper_cost(goal, c_contact=0.1, c_goal=200.0, height_weight=0.0)[1](s)
    quarter = paper_cost(goal, c_contact=0.1, c_goal=200.0, height_weight=0.25)[1](s)
    np.testing.assert_allclose(paper, [200 * 0.005, 200 * 0.02])
    np.testing.assert_allclose(across, [200 * 0.003, 0.0])
    np.testing.assert_allclose(quarter, [200 * np.hypot(0.003, 0.002), 200 * 0.01])
    np.testing.assert_array_equal(s[:, OBJ_XY], [goal + [0.003, 0.004], goal - [0.0, 0.02]])


def test_brake_configs_limits_the_search_to_the_listed_configurations():
    obj = np.array([-0.045, 0.045])
    q = contact_pose(HAND, obj, CYLINDER)
    state = make_state(q, HAND.actuation.slack_motor(joint_first(q)), obj, contacts=[1, 1])
    every = HandMPPI(
        HAND, CYLINDER, TASK, MPPIConfig(rollouts=27, horizon=3), np.random.default_rng(0)
    )
    corners = HandMPPI(
        HAND,
        CYLINDER,
        TASK,
        MPPIConfig(rollouts=6, horizon=3, brake_configs=[8, 4]),
        np.random.default_rng(0),
    )
    assert every.mppi.rollouts == 27
    assert corners.mppi.rollouts == 6  # 3 per searched configuration, as in every.mppi
    # Searched in ascending order, whatever the order written: [8, 4] is the search [4, 8]
    # (neither at its own position, so a mode index passed off as a configuration fails).
    np.testing.assert_array_equal(corners.configs, [4, 8])
    np.testing.assert_array_equal(
        corners.motor_bounds(state)[1], every.motor_bounds(state)[1][[4, 8]]
    )
    corners.reset()
    chosen = set()
    for _ in range(5):
        cmd = corners.command(state)
        chosen.add(cmd.brake_config)
        assert BRAKE_CONFIGS[cmd.brake_config].tolist() == cmd.brakes.tolist()
        np.testing.assert_array_equal(cmd.mode_costs[[4, 8]], corners.mppi.mode_costs)
        assert np.isnan(np.delete(cmd.mode_costs, [4, 8])).all()
    assert chosen <= {4, 8}


def test_goal_defaults_to_mirrored_start():
    np.testing.assert_allclose(goal_of(TASK), [0.045, 0.045])
    task = TaskConfig(goal_mm=[10.0, 60.0])
    np.testing.assert_allclose(goal_of(task), [0.010, 0.060])


def test_hand_commands_never_leave_joint_limits():
    cfg = MPPIConfig(rollouts=27, horizon=4)  # small: the limits do not depend on K or T
    ctrl = HandMPPI(HAND, CYLINDER, TASK, cfg, np.random.default_rng(0))
    obj = np.array([-0.045, 0.045])
    q = contact_pose(HAND, obj, CYLINDER)
    slack = HAND.actuation.slack_motor(joint_first(q))
    state = make_state(q, slack, obj, contacts=[1, 1])
    plant = HandDynamics(HAND, CYLINDER, TASK, DynamicsConfig(), dt=1.0 / cfg.rate_hz)
    ctrl.reset()
    for _ in range(15):
        cmd = ctrl.command(state)
        assert BRAKE_CONFIGS[cmd.brake_config].tolist() == cmd.brakes.tolist()
        lo, hi = ctrl.motor_bounds(state)
        assert np.all(cmd.motor_targets >= lo[cmd.brake_config] - 1e-12)
        assert np.all(cmd.motor_targets <= hi[cmd.brake_config] + 1e-12)
        assert np.all(ctrl.mppi.nominal <= hi[:, None] + 1e-12)
        # Hold the command long enough to settle: no joint is driven past its limits.
        settled = state[None]
        for _ in range(10):
            settled = plant.step(settled, make_action(cmd.motor_targets, cmd.brakes))
        assert np.all(settled[0, Q] <= HAND.joint_max + 1e-9)
        state = plant.step(state[None], make_action(cmd.motor_targets, cmd.brakes))[0]
        np.testing.assert_array_equal(cmd.action.brakes, cmd.brakes)


def test_rollouts_must_split_evenly():
    with pytest.raises(ValueError, match="multiple of 9"):
        HandMPPI(HAND, CYLINDER, TASK, MPPIConfig(rollouts=100), np.random.default_rng(0))


def test_hand_mppi_pushes_the_object_toward_the_goal_in_its_own_model():
    # Closed loop on the controller's own model from the preset contact pose, the object
    # resting on the palm (where the world's fingers press it): with the paper's numbers the
    # hybrid MPPI must find pushes that carry the object across the hand toward the goal.
    # (Checked to fail without the goal term; it does not separate the model's friction
    # beliefs, whose effect shows only against the world: see the commit that set them.)
    start = np.asarray(TASK.start_mm) * 1e-3
    q = contact_pose(HAND, start, CYLINDER)
    slack = HAND.actuation.slack_motor(joint_first(q))
    ctrl = HandMPPI(HAND, CYLINDER, TASK, MPPIConfig(), np.random.default_rng(0))
    x = make_state(q, slack + 0.05, [start[0], 0.040])
    x[CONTACT] = ctrl.model.contacts(x)[0]
    for _ in range(15):  # 3 s at 5 Hz
        cmd = ctrl.command(x)
        x = ctrl.model.step(x[None], make_action(cmd.motor_targets, cmd.brakes))[0]
    before = abs(start[0] - ctrl.goal_xy[0])
    after = abs(x[12] - ctrl.goal_xy[0])
    assert after < before - 0.03


@pytest.mark.parametrize(
    "overrides",
    [
        ["object=cylinder"],
        ["object=box", "controller=mppi"],
        ["hand=opposed"],
        [
            "hand=opposed",
            "object=box",
            "dynamics.tip_stick=true",
            "controller.goal_height_weight=0.3",
        ],
        ["hand=opposed", "dynamics.contact=joint"],
        ["hand=opposed", "object=box", "dynamics.contact=joint"],
    ],
)
def test_the_compiled_rollouts_cost_what_stepping_the_model_and_summing_the_cost_does(overrides):
    # The hand controller costs its rollouts in one compiled call; the generic path steps the
    # model and sums paper_cost's callables. Same numbers, to the last bit.
    parts = Components.from_config(compose_config(*overrides))
    hand_mppi = parts.make_controller(np.random.default_rng(0))._mppi
    mppi = hand_mppi.mppi
    rng = np.random.default_rng(1)
    q = parts.contact_q
    start = make_state(
        q, hand_mppi.hand.actuation.slack_motor(joint_first(q)) + 0.05, parts.nominal_start
    )
    sequences = start[16:18] + rng.normal(0.0, 0.4, (mppi.rollouts, mppi.horizon, 2))
    modes = np.repeat(mppi.modes, mppi.samples, axis=0)
    compiled = mppi.rollout_costs(start, sequences, modes)
    stepped = mppi._stepped_costs(start, sequences, modes)
    np.testing.assert_array_equal(compiled.view(np.int64), stepped.view(np.int64))
    assert np.ptp(compiled) > 0.0
