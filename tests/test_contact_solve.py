"""The model's joint contact solve (``dynamics.contact=joint``): the fingertips' contacts with
Coulomb friction, solved with the fingers and the object together.

Each behaviour is checked against what the frictionless sequential solve does in the same
place, and the push against the PyBullet world itself.
"""

from dataclasses import replace

import numpy as np
import pytest
from cli_fixtures import compose_config
from test_dynamics import (
    CYLINDER,
    DYNAMICS,
    HAND,
    ONLY_L0_FREE,
    PERIOD,
    TASK,
    box_push_setup,
    opposed_squeeze,
    push_setup,
    run,
)

from proxexp.config import ContactSolve, DynamicsConfig, SimBackendConfig, to_dataclass
from proxexp.control.brakes import BRAKE_CONFIGS
from proxexp.dynamics import MOTOR, OBJ_THETA, OBJ_XY, HandDynamics, Q, make_action
from proxexp.objects import Box, BoxConfig, shape_from_config
from proxexp.trial.build import Components
from proxexp.world.base import Action
from proxexp.world.sim import SimWorld

JOINT = replace(DYNAMICS, contact=ContactSolve.joint)
BOX = shape_from_config(BoxConfig())


def models(hand, shape, task):
    """The sequential solve (frictionless fingertips, hand=pinning's) and the joint one."""
    return (HandDynamics(hand, shape, task, d, dt=PERIOD) for d in (DYNAMICS, JOINT))


def test_the_joint_solve_is_chosen_by_the_dynamics_group():
    cfg = compose_config("hand=pinning", "dynamics.contact=joint")
    assert to_dataclass(cfg.dynamics, DynamicsConfig).contact == ContactSolve.joint
    # hand=opposed's MPPI plans on the joint solve (decision 0024); the rest stay sequential.
    assert compose_config().dynamics.contact == ContactSolve.joint
    assert compose_config("object=box").dynamics.contact == ContactSolve.joint
    assert compose_config("hand=pinning").dynamics.contact == ContactSolve.sequential
    scripted = compose_config("controller=scripted")
    assert scripted.dynamics.contact == ContactSolve.sequential
    assert compose_config("dynamics.contact=sequential").dynamics.contact == "sequential"


def test_two_fingertips_hold_a_squeezed_object_that_frictionless_ones_let_sink():
    # Every brake engaged on hand=opposed's grasp: the two pushes add up to a net push toward
    # the palm that only the fingertips' friction balances.
    hand, task, state, motors = opposed_squeeze(0.3)
    sequential, joint = models(hand, CYLINDER, task)
    action = make_action(motors, np.ones(6))
    sank = run(sequential, state, action, 5)[0, OBJ_XY] - state[OBJ_XY]
    held = run(joint, state, action, 5)[0, OBJ_XY] - state[OBJ_XY]
    assert sank[1] < -0.2e-3
    # The world holds it to microns; the model's stuck fingertips, whose stretch each model
    # step starts without, let it creep a fiftieth of a millimetre a step.
    assert np.linalg.norm(held) < 5 * 0.03e-3


def test_friction_stops_a_free_joint_swinging_its_fingertip_across_the_object():
    # Configuration 2 (the left proximal and the right distal joint free), tendons pulling.
    hand, task, state, motors = opposed_squeeze(0.3)
    sequential, joint = models(hand, CYLINDER, task)
    action = make_action(motors, BRAKE_CONFIGS[2])
    swung = run(sequential, state, action, 5)[0, 5] - state[5]
    held = run(joint, state, action, 5)
    assert abs(swung) > np.radians(5)
    assert abs(held[0, 5] - state[5]) < 0.25 * abs(swung)
    assert np.linalg.norm(held[0, OBJ_XY] - state[OBJ_XY]) < 0.1e-3


def test_a_squeeze_beyond_the_friction_cones_moves_the_object():
    hand, task, state, motors = opposed_squeeze(0.6)
    _, joint = models(hand, CYLINDER, task)
    pulled = run(joint, state, make_action(motors, BRAKE_CONFIGS[2]), 5)
    assert np.linalg.norm(pulled[0, OBJ_XY] - state[OBJ_XY]) > 0.3e-3


def test_an_object_no_finger_can_move_stops_the_finger():
    stuck = replace(TASK, support_friction=1e4)
    joint = HandDynamics(HAND, CYLINDER, stuck, JOINT, dt=PERIOD)
    start, _ = push_setup()
    x = run(joint, start, make_action([1.5, 0.0], ONLY_L0_FREE), 5)
    np.testing.assert_allclose(x[0, OBJ_XY], start[OBJ_XY], atol=1e-6)
    assert x[0, 0] < 0.05


# The controller periods the pushes below are compared over: the fingertip sweeps the object
# across the hand. Later the world's cylinder stops where the finger's arc wedges it and the
# model's slides on (decision 0023).
PUSH_STEPS = 4


def world_push(shape, start, steps):
    """The PyBullet world's object pose ``(x, y, theta)`` after ``steps`` controller periods
    of the left finger's pull of :func:`push_setup`, from ``start``."""
    world = SimWorld(HAND, shape, TASK, SimBackendConfig(), np.random.default_rng(0))
    try:
        world.reset()
        world.set_state(start[Q], start[OBJ_XY], float(start[OBJ_THETA]))
        world.set_motor_positions(start[MOTOR])
        action = Action(np.array([1.5, 0.0]), ONLY_L0_FREE)
        for _ in range(steps * int(round(PERIOD / world.sensor_period))):
            world.step(action)
        return world.object_pose() if shape.oriented else np.r_[world.object_xy(), 0.0]
    finally:
        world.close()


PUSHES = {
    "cylinder": (CYLINDER, push_setup()[0]),
    # A box pushed below, through and above its centre: it turns with the push and the drag.
    **{
        f"box_{name}": (BOX, box_push_setup(y))
        for name, y in [("above", 0.015), ("centre", 0.0), ("below", -0.015)]
    },
}


@pytest.mark.parametrize("name", list(PUSHES))
def test_a_pushed_object_goes_where_the_world_takes_it(name):
    # The sequential solve's finger meets the object as a wall each sub-step and pushes it a
    # fraction as far; the joint solve's fingertip pushes and drags it (friction carries it
    # down with the fingertip's arc) as the world's does, and turns a box as far.
    shape, start = PUSHES[name]
    world = world_push(shape, start, PUSH_STEPS)
    world_moved = world[:2] - start[OBJ_XY]
    assert np.linalg.norm(world_moved) > 30e-3  # the world pushes it across the hand
    sequential, joint = models(HAND, shape, TASK)
    action = make_action([1.5, 0.0], ONLY_L0_FREE)
    for model, follows in ((joint, True), (sequential, False)):
        end = run(model, start, action, PUSH_STEPS)[0]
        miss = np.linalg.norm(end[OBJ_XY] - world[:2]) / np.linalg.norm(world_moved)
        assert (miss < 0.15) == follows, f"{model.__class__.__name__} missed by {miss:.0%}"
        if follows and shape.oriented:
            assert abs(end[OBJ_THETA] - world[2]) < np.radians(5.0)
            assert np.sign(end[OBJ_THETA]) == np.sign(world[2])


@pytest.mark.parametrize("shape", [CYLINDER, BOX], ids=["cylinder", "box"])
def test_the_filter_predicts_every_hypothesis_as_the_joint_solve_steps_it(shape):
    # The filter's path shares the hand's start across hypotheses: it must give each one
    # what stepping its full state does, bit for bit.
    hand, task, state, motors = opposed_squeeze(0.3)
    _, joint = models(hand, shape, task)
    rng = np.random.default_rng(3)
    xy = state[OBJ_XY] + rng.normal(0.0, 2e-3, (50, 2))
    turns = isinstance(shape, Box)
    poses = np.c_[xy, rng.uniform(-0.3, 0.3, 50)] if turns else xy
    action = make_action(motors, BRAKE_CONFIGS[2])
    predicted = joint.predict_object(poses, state[Q], state[MOTOR], action, PERIOD)
    rows = np.tile(state, (50, 1))
    rows[:, OBJ_XY] = xy
    if turns:
        rows[:, OBJ_THETA] = poses[:, 2]
    stepped = joint.step(rows, action, PERIOD)
    np.testing.assert_array_equal(predicted[:, :2], stepped[:, OBJ_XY])
    if turns:
        np.testing.assert_array_equal(predicted[:, 2], stepped[:, OBJ_THETA])
    assert np.abs(stepped[:, OBJ_XY] - xy).max() > 1e-4  # the fingertips moved some


def test_an_unknown_contact_solve_is_refused_naming_the_choices():
    with pytest.raises(Exception) as caught:
        compose_config("dynamics.contact=sideways")
    messages, error = [], caught.value
    while error is not None:  # the override's error, and the schema's beneath it
        messages.append(str(error))
        error = error.__cause__ or error.__context__
    said = "\n".join(messages)
    assert "dynamics.contact" in said
    assert "'sideways', expected one of [sequential, joint]" in said


def test_a_hypothesis_deep_in_a_fingertip_is_pushed_out_not_lost():
    # A box hypothesis of a proximity trial's filter (hand=opposed, seed 108, horizon 15),
    # 10 mm inside the left fingertip: its push-out met a wrench no stiffness resisted in one
    # direction, and the solve returned nan, which stopped the trial.
    cfg = compose_config("object=box", "dynamics.contact=joint")
    parts = Components.from_config(cfg)
    model = HandDynamics(
        parts.hand, parts.shape, parts.task, to_dataclass(cfg.dynamics, DynamicsConfig), PERIOD
    )
    q = [1.2363885150358267, 0.8697671067311585, 1.0783884938836057]
    q += [1.0400389741864646, 0.3528155812136975, 0.9418642037617837]
    action = make_action(
        [3.4539997449793485, 0.16932660816147915], [False, True, True, True, True, False]
    )
    pose = np.array([[0.024012347956898238, -0.012741314366747497, 1.5381217986697868]])
    motors = np.array([3.1888256200053395, 2.482614873884791])
    predicted = model.predict_object(pose, np.array(q), motors, action, 1 / 30)
    assert np.isfinite(predicted).all()
    assert predicted[0, 1] > pose[0, 1] + 5e-3  # pushed out of the fingertip
