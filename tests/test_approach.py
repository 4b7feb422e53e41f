"""Joint-position approach with motors and brakes only (proxexp.control.approach)."""

import numpy as np
import pytest

from proxexp.config import SimBackendConfig, TaskConfig
from proxexp.control.approach import CLOSING, JointPositionApproach
from proxexp.hand.poses import contact_pose
from proxexp.objects import CylinderConfig, shape_from_config
from proxexp.world.base import Action, Observation
from proxexp.world.sim import SimWorld

CYLINDER = shape_from_config(CylinderConfig())  # the paper's object

FAR = np.array([0.0, 1.0])


def fake_obs(t, q) -> Observation:
    q = np.asarray(q, dtype=float)
    return Observation(
        t=t,
        joint_angles=q,
        motor_positions=np.zeros(2),
        ranges=np.full(8, 0.255),
        fiducial_xy=None,
        true_xy=np.zeros(2),
        true_joint_angles=q,
        contacts=np.zeros(2, dtype=bool),
    )


def test_one_brake_off_per_finger_proximal_first_then_the_next(hand):
    target = np.radians([20, 10, 5, 15, 0, 30])
    ap = JointPositionApproach(hand, target, settle_samples=2)
    q = np.zeros(6)
    a = ap.action(fake_obs(0.0, q))
    assert a.brakes.tolist() == [False, True, True, False, True, True]
    # left joint 0 reaches its target and stays there: after settling, joint 1 is released
    q[0] = target[0]
    ap.action(fake_obs(1 / 30, q))
    a = ap.action(fake_obs(2 / 30, q))
    assert a.brakes.tolist() == [True, False, True, False, True, True]
    assert ap.stage.tolist() == [1, 0]
    assert not ap.done()


def test_feedforward_balances_the_spring_at_the_target(hand):
    act = hand.actuation
    target = np.radians([30, 0, 0, 0, 0, 0])
    ap = JointPositionApproach(hand, target)
    theta = ap.feedforward(0, np.zeros(6))
    stretch = act.pulley_radius * theta - act.moment_arms[0] * target[0]
    tension = act.tendon_stiffness * stretch
    spring = act.spring_stiffness[0] * target[0] + act.spring_preload
    assert act.moment_arms[0] * tension == pytest.approx(spring)


def test_targets_are_clipped_to_the_joint_limits(hand):
    ap = JointPositionApproach(hand, np.radians([120, -10, 0, 0, 0, 0]))
    assert ap.target_q[0] == pytest.approx(hand.joint_max)
    assert ap.target_q[1] == pytest.approx(hand.joint_min)


@pytest.mark.parametrize(
    "target_deg", [[15, 10, 25, 10, 10, 20], [5, 30, 40, 20, 0, 35], [0, 0, 0, 0, 0, 0]]
)
def test_approach_reaches_the_target_pose_in_the_world(hand, target_deg):
    world = SimWorld(hand, CYLINDER, TaskConfig(), SimBackendConfig(), np.random.default_rng(1))
    obs = world.reset()
    world.set_state(np.zeros(6), FAR)
    obs = world.step(Action(np.zeros(2), np.ones(6, dtype=bool)))
    target = np.radians(target_deg)
    ap = JointPositionApproach(hand, target, close_max_rad=0.0)  # nothing to close onto
    while not ap.done(obs) and obs.t < 10.0:
        obs = world.step(ap.action(obs))
    assert ap.done(obs)
    # the pose is held by the brakes once done
    for _ in range(30):
        obs = world.step(ap.action(obs))
    world.close()
    err = np.degrees(np.abs(obs.true_joint_angles - target))
    assert err.max() < 2.0, err


def test_guarded_close_stops_at_contact_and_gives_up_after_its_range(hand):
    target = np.radians([20, 10, 5, 15, 0, 30])
    # A range that is not a whole number of close steps (1/3 deg per tick): the last is cut.
    close_max = np.radians(6.2)
    ap = JointPositionApproach(hand, target, settle_samples=1, close_max_rad=close_max)
    q = target.copy()
    obs = fake_obs(0.0, q)
    ap.action(obs)  # joint 0 of each finger settles
    for k in range(1, 3):
        ap.action(fake_obs(k / 30, q))
    assert ap.stage.tolist() == [3, 3]
    # closing: the last joint the preset pose moves is free (left j2, right j2)
    a = ap.action(fake_obs(3 / 30, q))
    assert a.brakes.tolist() == [True, True, False, True, True, False]
    touching = Observation(**{**fake_obs(4 / 30, q).__dict__, "contacts": np.array([True, False])})
    ap.action(touching)
    assert ap.stage.tolist() == [4, 3]
    assert ap.active_target(1) > target[5]
    closed, gave_up_at = [], None
    for k in range(5, 40):  # 6.2 deg at 10 deg/s: gives up within a second
        a = ap.action(fake_obs(k / 30, q))
        if ap.stage[1] == CLOSING:
            closed.append(ap.active_target(1) - target[5])
        elif gave_up_at is None:
            gave_up_at = k / 30
    assert ap.done()
    # The untouched finger closed its whole range and no further, at the close speed from
    # the tick the close began (3/30 s), then gave up; every brake now holds the pose.
    assert max(closed) == pytest.approx(close_max)
    assert gave_up_at - 3 / 30 == pytest.approx(6.2 / 10.0, abs=1.5 / 30)
    assert a.brakes.all()


def test_approach_to_the_contact_pose_touches_an_object_placed_a_little_off(hand):
    task = TaskConfig()
    start = np.asarray(task.start_mm) * 1e-3
    radius = CYLINDER.radius
    target = contact_pose(hand, start, CYLINDER)
    touched = []
    # one placement sigma (2 mm) off nominal in the directions that matter most; the nominal
    # start rests on the palm, so the object can only be placed off it upward
    assert start[1] == pytest.approx(hand.palm_surface_y + radius)
    for offset in ([0.0, 0.0], [-0.002, 0.0], [0.002, 0.0], [-0.002, 0.002]):
        world = SimWorld(hand, CYLINDER, task, SimBackendConfig(), np.random.default_rng(0))
        obs = world.reset()
        world.set_state(np.zeros(6), start + np.asarray(offset))
        ap = JointPositionApproach(hand, target)
        while not ap.done(obs) and not obs.contacts.all() and obs.t < task.approach_timeout_s:
            obs = world.step(ap.action(obs))
        touched.append(obs.contacts.all())
        # the object was touched, not shoved away: across the hand it stays put; it may be
        # pressed down onto the palm, not into it
        placed = start + np.asarray(offset)
        assert abs(obs.true_xy[0] - placed[0]) < 0.003
        assert placed[1] + 0.001 >= obs.true_xy[1] >= hand.palm_surface_y + radius - 0.001
        world.close()
    assert all(touched), touched
