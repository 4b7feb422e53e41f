"""The re-grasp: when it is due, how it drives the hand, and a simulated trial that uses it."""

import numpy as np
import pytest
from cli_fixtures import compose_config

from proxexp.config import RegraspConfig
from proxexp.control.regrasp import Regrasp, Stage
from proxexp.trial.build import Components
from proxexp.trial.trial import run_trial
from proxexp.validation import ConfigError, validate
from proxexp.world import Observation

MM = 1e-3


@pytest.fixture(scope="module")
def parts() -> Components:
    return Components.from_config(compose_config("modality=fiducial"))


def regrasp(parts: Components, **settings) -> Regrasp:
    cfg = RegraspConfig(**({"after_s": 2.0, "progress_mm": 2.0} | settings))
    return Regrasp(parts.hand, parts.shape, float(parts.goal_xy[0]), cfg, 10.0)


def observation(t: float, q: np.ndarray, contacts=(False, False)) -> Observation:
    xy = np.zeros(2)
    return Observation(
        t=t,
        joint_angles=np.asarray(q, dtype=float),
        motor_positions=np.zeros(2),
        ranges=np.full(8, 0.1),
        fiducial_xy=xy,
        true_xy=xy,
        true_joint_angles=np.asarray(q, dtype=float),
        contacts=np.asarray(contacts, dtype=bool),
    )


def test_no_regrasp_while_the_object_keeps_coming_closer_to_the_goal(parts):
    rg = regrasp(parts)
    start = parts.nominal_start
    rg.watch(0.0, start)
    # 1.5 mm toward the goal every 0.5 s: 2 mm closer within every 2 s.
    due = [rg.due(0.5 * i, start + [1.5 * MM * i, 0.0]) for i in range(1, 40)]
    assert not any(due)


def test_a_regrasp_is_due_once_the_object_has_stalled_for_after_s(parts):
    rg = regrasp(parts)
    start = parts.nominal_start
    rg.watch(0.0, start)
    # 1 mm closer (less than progress_mm) does not restart the clock.
    assert [rg.due(t, start + [1.0 * MM, 0.0]) for t in (0.5, 1.0, 1.9)] == [False] * 3
    assert rg.due(2.0, start + [1.0 * MM, 0.0])


def test_no_more_regrasps_than_max_count(parts):
    rg = regrasp(parts, max_count=1)
    start = parts.nominal_start
    rg.watch(0.0, start)
    assert rg.due(3.0, start)
    assert rg.start(3.0, start, None)
    rg.stage = Stage.idle  # as if it had finished
    rg.watch(10.0, start)
    assert not rg.due(20.0, start)


def test_an_object_out_of_every_grasp_is_not_regrasped_and_the_clock_restarts(parts):
    rg = regrasp(parts)
    far = np.array([0.0, 0.5])  # half a metre up the fingers: nothing reaches it
    rg.watch(0.0, far)
    assert rg.due(2.5, far)
    assert not rg.start(2.5, far, None)
    assert rg.stage is Stage.idle and rg.count == 0
    assert not rg.due(4.0, far)
    assert rg.due(4.5, far)


def test_the_hand_opens_then_approaches_the_grasp_of_the_estimate(parts):
    rg = regrasp(parts)
    start = parts.nominal_start
    assert rg.start(3.0, start, None)
    curled = np.radians([40.0, 30.0, 60.0, 40.0, 30.0, 60.0])
    opening = rg.action(3.1, observation(3.1, curled))
    assert not opening.brakes.any()  # every joint let go
    np.testing.assert_array_equal(opening.motor_targets, parts.hand.actuation.motor_min)
    assert not rg.finished(3.1, observation(3.1, curled))
    # Joints back at zero: the approach takes over, one free joint per finger.
    approach = rg.action(3.5, observation(3.5, np.zeros(6)))
    assert rg.stage is Stage.approaching
    assert approach.brakes.sum() == 4 and not approach.brakes[0] and not approach.brakes[3]
    # Both fingertips on the object: the re-grasp is over.
    assert rg.finished(4.0, observation(4.0, np.zeros(6), contacts=(True, True)))
    assert rg.stage is Stage.idle and not rg.active


def test_the_opening_gives_up_waiting_after_open_max_s(parts):
    rg = regrasp(parts, open_max_s=1.0)
    assert rg.start(0.0, parts.nominal_start, None)
    stuck = np.radians([40.0, 30.0, 60.0, 40.0, 30.0, 60.0])
    rg.action(0.5, observation(0.5, stuck))
    assert rg.stage is Stage.opening
    rg.action(1.0, observation(1.0, stuck))
    assert rg.stage is Stage.approaching


@pytest.mark.parametrize(
    "override, key",
    [
        ("controller.regrasp.after_s=0", "controller.regrasp.after_s"),
        ("controller.regrasp.progress_mm=-1", "controller.regrasp.progress_mm"),
        ("controller.regrasp.max_count=-1", "controller.regrasp.max_count"),
    ],
)
def test_bad_regrasp_settings_are_refused_naming_the_key(override, key):
    with pytest.raises(ConfigError) as err:
        validate(compose_config(override))
    assert err.value.key == key


def test_a_simulated_trial_regrasps_and_hands_back_to_mppi(tmp_path):
    # progress_mm beyond any push: a re-grasp 1 s after the hand-over, and only one.
    cfg = compose_config(
        "modality=fiducial",
        "task.timeout_s=20",
        "controller.regrasp.after_s=1.0",
        "controller.regrasp.progress_mm=500",
        "controller.regrasp.max_count=1",
    )
    record = run_trial(Components.from_config(cfg), 0, 100)
    steps = record.steps
    phases = steps["phase"].tolist()
    runs = [p for i, p in enumerate(phases) if i == 0 or phases[i - 1] != p]
    assert runs == ["approach", "control", "regrasp", "control"]
    regrasping = steps[steps["phase"] == "regrasp"]
    assert (regrasping["brake_config"] == -1).all()
    # It opens the hand (every brake off at its start) and ends with both fingertips on the
    # object, where MPPI takes over again.
    first = regrasping.index[0]
    assert not steps.loc[first, [f"brake{j}" for j in range(6)]].astype(bool).any()
    last = regrasping.index[-1]
    assert steps.loc[last + 1, ["contact_left", "contact_right"]].astype(bool).all()
    # The re-grasp's time is the trial's: it ends at its timeout, counted from first contact.
    summary = record.summary
    assert summary["success"] == 1 or summary["control_time_s"] >= 20.0
    assert summary["control_time_s"] < 20.0 + 0.1
