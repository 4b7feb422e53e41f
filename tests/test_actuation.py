"""The hand's actuation: tendon, springs, brakes and motors, and the stages that share it."""

from dataclasses import replace

import numpy as np
import pytest

from proxexp.config import DynamicsConfig, HandConfig, SimBackendConfig, TaskConfig
from proxexp.control.approach import JointPositionApproach
from proxexp.dynamics import MOTOR, HandDynamics, Q, make_action, make_state
from proxexp.hand import Actuation, HandDescription, joint_first, joint_order
from proxexp.hand.actuation import physics_step
from proxexp.objects import CylinderConfig, shape_from_config
from proxexp.world.base import Action
from proxexp.world.sim import SimWorld

CYLINDER = shape_from_config(CylinderConfig())  # the paper's object

CFG = HandConfig()
ACT = Actuation.from_config(CFG)
FAR = np.array([0.0, 1.0])  # the object out of every finger's reach
ONLY_L0_FREE = np.array([False, True, True, True, True, True])


def random_pose(rng, batch=()):
    """Joint angles ``(3, 2, *batch)`` and motor positions ``(2, *batch)`` in range."""
    q = rng.uniform(0.0, np.pi / 2, (3, 2, *batch))
    motor = rng.uniform(0.0, 3.0, (2, *batch))
    return q, motor


def test_constants_are_the_configs_in_si_units():
    assert ACT.pulley_radius == pytest.approx(CFG.motor_pulley_radius_mm * 1e-3)
    np.testing.assert_allclose(ACT.moment_arms, np.array(CFG.tendon_moment_arms_mm) * 1e-3)
    np.testing.assert_allclose(ACT.spring_stiffness, CFG.spring_stiffness_nm_per_rad)
    assert ACT.tendon_stiffness == CFG.tendon_stiffness_n_per_m
    assert ACT.brake_holding_torque == CFG.brake_holding_torque_nm
    hand = HandDescription.from_config(replace(CFG, tendon_stiffness_n_per_m=1234.0))
    assert hand.actuation.tendon_stiffness == 1234.0


def test_joint_first_is_a_view_that_joint_order_undoes():
    q = np.arange(12.0).reshape(2, 6)
    jf = joint_first(q)
    assert jf.shape == (3, 2, 2)
    assert np.shares_memory(jf, q)
    assert jf[2, 1, 0] == q[0, 5]  # right finger's distal joint of the first row
    np.testing.assert_array_equal(joint_order(jf), q)


def test_tension_is_zero_while_the_tendon_is_slack_and_linear_once_taut():
    stretch = np.array([-1e-3, 0.0, 2e-3])
    np.testing.assert_array_equal(ACT.tension(stretch), [0.0, 0.0, ACT.tendon_stiffness * 2e-3])
    # A motor short of the slack position leaves the tendon slack: no tendon torque at all.
    q = np.radians([[20.0, 30.0], [10.0, 0.0], [40.0, 5.0]])
    motor = ACT.slack_motor(q) - 0.1
    assert np.all(ACT.tension(ACT.stretch(motor, q)) == 0.0)
    np.testing.assert_allclose(ACT.joint_torque(0.0, q), -ACT.spring_torque(q))


def test_slack_motor_position_makes_the_stretch_zero():
    q, _ = random_pose(np.random.default_rng(0), (50,))
    slack = ACT.slack_motor(q)
    assert slack.shape == (2, 50)
    np.testing.assert_allclose(ACT.stretch(slack, q), 0.0, atol=1e-15)
    # ...and it is the tendon the joints take up, wound on the pulley.
    q_f = q[:, 0, 0]
    assert slack[0, 0] == pytest.approx(np.dot(ACT.moment_arms, q_f) / ACT.pulley_radius)
    np.testing.assert_allclose(ACT.stretch(ACT.motor_for_stretch(q, 1e-3), q), 1e-3)


def test_spring_and_tendon_torques_on_a_joint():
    q = np.array([0.3, 0.0, 1.0])  # one finger
    tension = 5.0
    expected = ACT.moment_arms * tension - ACT.spring_stiffness * q - ACT.spring_preload
    np.testing.assert_allclose(ACT.joint_torque(tension, q), expected)
    np.testing.assert_allclose(ACT.spring_torque(q), ACT.spring_stiffness * q + ACT.spring_preload)
    # The balancing stretch's tension holds each joint's spring: zero net torque.
    stretch = ACT.balancing_stretch(q)
    for j in range(3):
        assert ACT.joint_torque(ACT.tension(stretch[j]), q)[j] == pytest.approx(0.0, abs=1e-15)


def test_equilibrium_gain_is_the_motor_per_joint_angle_of_a_lone_free_joint():
    q = np.array([0.4, 0.2, 0.6])
    dq = 1e-4
    for j in range(3):
        q2 = q.copy()
        q2[j] += dq
        theta = [ACT.motor_for_stretch(x, ACT.balancing_stretch(x)[j]) for x in (q, q2)]
        assert (theta[1] - theta[0]) / dq == pytest.approx(ACT.equilibrium_gain()[j], rel=1e-6)


def test_braked_joints_hold_below_the_holding_torque_and_slip_with_the_excess():
    h = ACT.brake_holding_torque
    tau = np.array([0.5 * h, -0.9 * h, 1.5 * h, -2.0 * h])
    braked = np.array([True, True, True, False])
    np.testing.assert_allclose(ACT.braked_torque(tau, braked), [0.0, 0.0, 0.5 * h, -2.0 * h])
    np.testing.assert_array_equal(ACT.brake_limits(np.array([True, False])), [h, 0.0])


def test_motors_are_rate_limited_and_clipped_to_their_range():
    motor = np.array([1.0, 1.0])
    out = ACT.motor_step(motor, np.array([5.0, 0.99]), 0.1)
    np.testing.assert_allclose(out, [1.0 + ACT.motor_max_speed * 0.1, 0.99])
    np.testing.assert_array_equal(ACT.clip_motor(np.array([-1.0, 100.0])), [0.0, ACT.motor_max])


def test_the_worlds_compiled_physics_step_gives_the_actuations_bits():
    """The world steps its motors and torques in one compiled call: the same numbers, to the
    last bit, as the actuation's methods that the approach and the docs describe."""
    rng = np.random.default_rng(3)
    for _ in range(500):
        q_first, motor = random_pose(rng)
        q = joint_order(q_first)
        # Slack, taut and exactly-at-zero tendons; motors near and far from their targets.
        motor = motor * rng.choice([0.0, 1.0, 1.0])
        target = np.clip(motor + rng.normal(0.0, 0.3, 2), 0.0, ACT.motor_max)
        qd, extra = rng.normal(0.0, 1.0, 6), rng.normal(0.0, 0.01, 6) * rng.choice([0.0, 1.0])
        h = 1.0 / 240.0
        moved, tau = np.empty(2), np.empty(6)
        physics_step(ACT.packed, motor, target, h, q, qd, extra, moved, tau)
        expected_motor = ACT.motor_step(motor, target, h)
        tension = ACT.tension(ACT.stretch(expected_motor, joint_first(q)))
        expected = joint_order(ACT.joint_torque(tension, joint_first(q)))
        expected = expected - ACT.joint_damping * qd + extra
        np.testing.assert_array_equal(moved, expected_motor)
        np.testing.assert_array_equal(tau, expected)


def test_batched_arrays_give_the_scalar_path_per_finger():
    rng = np.random.default_rng(1)
    q, motor = random_pose(rng, (7,))
    stretch = ACT.stretch(motor, q)
    tension = ACT.tension(stretch)
    tau = ACT.joint_torque(tension, q)
    stiffness = ACT.joint_stiffness(stretch)
    braked = rng.uniform(size=q.shape) > 0.5
    slipped = ACT.braked_torque(tau, braked)
    assert stretch.shape == tension.shape == (2, 7)
    assert tau.shape == stiffness.shape == slipped.shape == (3, 2, 7)
    for f in range(2):
        for b in range(7):
            q_f = q[:, f, b].copy()
            s = ACT.stretch(motor[f, b], q_f)
            assert stretch[f, b] == pytest.approx(s, rel=1e-12, abs=1e-15)
            np.testing.assert_allclose(tau[:, f, b], ACT.joint_torque(ACT.tension(s), q_f))
            np.testing.assert_allclose(stiffness[:, f, b], ACT.joint_stiffness(s))
            np.testing.assert_allclose(
                slipped[:, f, b], ACT.braked_torque(tau[:, f, b], braked[:, f, b])
            )


# ---------------------------------------------------------------- the stages share it
def world_torques(hand, q, motor):
    world = SimWorld(hand, CYLINDER, TaskConfig(), SimBackendConfig(), np.random.default_rng(0))
    try:
        world.set_motor_positions(motor)
        return world.tendon_tensions(q), world.joint_torques(q, np.zeros(6))
    finally:
        world.close()


def settle_model(hand, theta, steps=25):
    """Joint angles after ``steps`` model steps with only left joint 0 free at ``theta``."""
    model = HandDynamics(hand, CYLINDER, TaskConfig(), DynamicsConfig(), dt=0.2)
    x = make_state(np.zeros(6), np.zeros(2), FAR)
    action = make_action([theta, 0.0], ONLY_L0_FREE)
    for _ in range(steps):
        x = model.step(x, action)
    return x[0, Q], x[0, MOTOR]


def settle_world(hand, theta, steps=90):
    world = SimWorld(hand, CYLINDER, TaskConfig(), SimBackendConfig(), np.random.default_rng(0))
    try:
        world.reset()
        world.set_state(np.zeros(6), FAR)
        for _ in range(steps):
            obs = world.step(Action(np.array([theta, 0.0]), ONLY_L0_FREE))
        return obs.true_joint_angles
    finally:
        world.close()


@pytest.mark.parametrize("stiffness", [3000.0, 1000.0])
def test_world_model_and_approach_follow_the_hands_tendon_stiffness(stiffness):
    """A changed tendon in the hand config: the approach's feedforward for a 30 deg target
    changes, and the world and the model, driven to it, both settle at 30 deg."""
    hand = HandDescription.from_config(replace(CFG, tendon_stiffness_n_per_m=stiffness))
    target = np.radians([30.0, 0, 0, 0, 0, 0])
    theta = JointPositionApproach(hand, target).feedforward(0, np.zeros(6))
    act = hand.actuation
    expected = (act.moment_arms[0] * target[0] + act.balancing_stretch(target[:3])[0]) / (
        act.pulley_radius
    )
    assert theta == pytest.approx(expected)
    q_model, _ = settle_model(hand, theta)
    assert q_model[0] == pytest.approx(target[0], abs=np.radians(0.2))
    q_world = settle_world(hand, theta)
    assert q_world[0] == pytest.approx(target[0], abs=np.radians(1.0))
    # The world's torques are the actuation's, tendon stiffness included.
    q = np.radians([30.0, 10.0, 20.0, 5.0, 0.0, 15.0])
    motor = np.array([1.5, 0.2])
    tension, tau = world_torques(hand, q, motor)
    expected_tension = act.tension(act.stretch(motor, joint_first(q)))
    np.testing.assert_allclose(tension, expected_tension)
    np.testing.assert_allclose(tau, joint_order(act.joint_torque(expected_tension, joint_first(q))))
    assert tension[0] == pytest.approx(
        stiffness * (act.pulley_radius * 1.5 - act.moment_arms @ q[:3])
    )


def test_the_stages_read_the_actuation_not_the_raw_config():
    """A hand whose actuation says a softer tendon than its config: all three follow the
    actuation (a stage reading ``hand.config`` raw would not)."""
    hand = HandDescription.from_config(CFG)
    soft = replace(hand, actuation=replace(hand.actuation, tendon_stiffness=1000.0))
    target = np.radians([30.0, 0, 0, 0, 0, 0])
    theta_stiff = JointPositionApproach(hand, target).feedforward(0, np.zeros(6))
    theta_soft = JointPositionApproach(soft, target).feedforward(0, np.zeros(6))
    assert theta_soft > theta_stiff + 0.1  # a softer tendon needs more winding
    for h in (hand, soft):
        theta = theta_soft if h is soft else theta_stiff
        q_model, _ = settle_model(h, theta)
        assert q_model[0] == pytest.approx(target[0], abs=np.radians(0.2))
    q_world = settle_world(soft, theta_soft)
    assert q_world[0] == pytest.approx(target[0], abs=np.radians(1.0))
    # The model's motor limits move with it too: the soft tendon's upper limit is higher.
    limits = [
        HandDynamics(h, CYLINDER, TaskConfig(), DynamicsConfig(), dt=0.2).motor_limits(
            np.zeros(6), ONLY_L0_FREE
        )
        for h in (hand, soft)
    ]
    assert limits[1][0, 1] > limits[0][0, 1]
