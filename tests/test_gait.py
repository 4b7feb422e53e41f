"""The contact-mode gait (controller=gait): its phases, ramps and stop, and the box under it."""

import numpy as np
import pandas as pd
import pytest
from cli_fixtures import compose_config, proxexp_process

from proxexp.config import GaitConfig, GaitMode, GaitPhase, GaitStep, to_dataclass
from proxexp.control.gait import GaitController
from proxexp.control.state import ControlState
from proxexp.validation import validate
from proxexp.world import Action

GOAL_X = 0.045
FREE_LEFT_PROXIMAL = [False, True, True, True, True, True]
FREE_LEFT_MIDDLE = [True, False, True, True, True, True]


def gait(**overrides) -> GaitConfig:
    """Two strokes at most, until x >= -12 mm; then a push cycle of two steps, forever."""
    cfg = GaitConfig(
        modes={
            "stroke": GaitMode(FREE_LEFT_PROXIMAL, [4.0, 0.3]),
            "push": GaitMode(FREE_LEFT_MIDDLE, [5.0, 0.3]),
            "open": GaitMode(FREE_LEFT_MIDDLE, [1.0, 0.3]),
        },
        phases=[
            GaitPhase([GaitStep("stroke", 5.0)], until_x_mm=-12.0, max_repeats=2),
            GaitPhase([GaitStep("push", 2.0), GaitStep("open", 4.0, ramp_s=2.0)]),
        ],
    )
    for key, value in overrides.items():
        setattr(cfg, key, value)
    return cfg


def state(t: float, x_mm: float) -> ControlState:
    return ControlState(
        t=t,
        q=np.zeros(6),
        qdot=np.zeros(6),
        motors=np.zeros(2),
        object_xy=np.array([x_mm * 1e-3, 0.045]),
        object_vel=np.zeros(2),
    )


def started(cfg: GaitConfig) -> GaitController:
    controller = GaitController(cfg, goal_x=GOAL_X)
    controller.reset(Action(np.array([1.7, 1.7]), np.ones(6, dtype=bool)))
    return controller


def play(controller: GaitController, xs_mm, period=0.2):
    """Commands at the controller's ticks while the estimate follows ``xs_mm``."""
    return [controller.command(state(i * period, x)) for i, x in enumerate(xs_mm)]


def test_a_phase_repeats_until_the_estimate_crosses_its_threshold():
    # Short of -12 mm after the first stroke: a second stroke; past it: on to the pushes.
    short = started(gait())
    actions = play(short, [-30.0] * 26)  # 0 to 5.0 s
    assert short.phase == 0
    assert all(a.brakes.tolist() == FREE_LEFT_PROXIMAL for a in actions)
    crossed = started(gait())
    play(crossed, [-5.0] * 26)
    assert crossed.phase == 1
    assert crossed.command(state(5.2, -5.0)).brakes.tolist() == FREE_LEFT_MIDDLE


def test_a_phase_ends_after_max_repeats_whatever_the_estimate():
    controller = started(gait())
    play(controller, [-40.0] * 51)  # two strokes of 5 s, never past -12 mm
    assert controller.phase == 1


def test_the_last_phase_repeats_until_the_trial_ends():
    controller = started(gait())
    actions = play(controller, [-5.0] * 300)  # 60 s: a stroke, then cycles from 5, 11 ... 59 s
    assert controller.phase == 1
    pushes = [a.motor_targets[0] == 5.0 for a in actions]
    starts = [i for i in range(1, len(pushes)) if pushes[i] and not pushes[i - 1]]
    assert np.diff(starts).tolist() == [30] * (len(starts) - 1)  # a cycle every 6 s
    assert len(starts) == 10


def test_a_ramp_moves_the_motor_targets_linearly_from_the_previous_steps():
    controller = started(gait())
    play(controller, [-5.0] * 36)  # the stroke to 5 s, the push to 7 s
    ramp = [controller.command(state(7.0 + dt, -5.0)).motor_targets[0] for dt in (0, 1, 2, 3)]
    assert ramp == pytest.approx([5.0, 3.0, 1.0, 1.0])  # 5 -> 1 over 2 s, then held


def test_the_first_step_ramps_from_the_hand_overs_motor_targets():
    cfg = gait()
    cfg.phases[0].steps[0].ramp_s = 2.0
    controller = started(cfg)
    assert controller.command(state(1.0, -40.0)).motor_targets[0] == pytest.approx(2.85)


def test_past_the_goal_every_joint_is_braked_until_the_estimate_falls_short_of_it():
    controller = started(gait(stop_past_goal_mm=5.0, resume_short_mm=5.0))
    play(controller, [-5.0] * 30)
    assert not controller.command(state(6.0, 49.0)).brakes.all()  # past, but by less than 5
    held = controller.command(state(6.2, 50.5))
    assert held.brakes.all() and controller.holding
    assert controller.command(state(6.4, 41.0)).brakes.all()  # short by 4 mm: still held
    resumed = controller.command(state(6.6, 39.0))  # short by 6 mm: the last phase again
    assert not controller.holding and resumed.motor_targets[0] == 5.0
    assert controller.command(state(8.4, 39.0)).motor_targets[0] == 5.0
    opening = controller.command(state(9.6, 39.0)).motor_targets[0]
    assert opening == pytest.approx(3.0)  # its push lasted 2 s; 1 s into the ramp to 1 rad


@pytest.mark.parametrize(
    "change, said",
    [
        (lambda c: setattr(c, "phases", []), r"controller.phases: is empty"),
        (
            lambda c: c.phases[1].steps.append(GaitStep("hook", 1.0)),
            r"controller.phases\[1\]: plays mode 'hook', which controller.modes does not",
        ),
        (
            lambda c: setattr(c.modes["push"], "brakes", [True] * 5),
            r"controller.modes.push: needs 6 brakes and 2 motor targets, has 5 and 2",
        ),
        (
            lambda c: setattr(c.phases[0].steps[0], "duration_s", 0.0),
            r"controller.phases\[0\]: step 'stroke' needs a positive duration_s",
        ),
        (
            lambda c: setattr(c.phases[0], "max_repeats", 0),
            r"controller.phases\[0\]: max_repeats must be at least 1",
        ),
    ],
)
def test_a_gait_that_cannot_be_played_is_refused_naming_the_problem(change, said):
    cfg = gait()
    change(cfg)
    with pytest.raises(ValueError, match=said):
        GaitController(cfg, goal_x=GOAL_X)


def test_a_wrong_gait_override_is_refused_before_any_trial(tmp_path):
    result = proxexp_process(
        "run",
        "hand=pinning",
        "controller=gait",
        "controller.phases.0.steps.0.mode=strok",
        f"hydra.run.dir={tmp_path / 'r'}",
    )
    assert result.returncode != 0
    assert "controller.phases[0]: plays mode 'strok'" in result.stderr
    assert not (tmp_path / "r" / "trials.csv").exists()


def test_the_shipped_gait_composes_and_every_step_names_one_of_its_modes(hand):
    from proxexp.objects import BoxConfig, shape_from_config

    composed = compose_config("hand=pinning", "object=box")
    cfg = to_dataclass(composed.controller, GaitConfig)
    # would raise on a step without its mode
    GaitController(cfg, goal_x=GOAL_X, hand=hand, shape=shape_from_config(BoxConfig()))
    assert [len(phase.steps) for phase in cfg.phases] == [1, 2, 2, 6, 2]


def test_a_task_whose_goal_is_not_to_the_right_is_refused_before_any_trial(tmp_path):
    # The paper's task mirrored: from 30 mm right of the midline to 30 mm left of it.
    result = proxexp_process(
        "run",
        "hand=pinning",
        "controller=gait",
        "task.start_mm=[30,45]",
        f"hydra.run.dir={tmp_path / 'r'}",
    )
    assert result.returncode != 0
    assert "task.goal_mm: controller=gait pushes the object toward +x" in result.stderr
    assert not (tmp_path / "r" / "trials.csv").exists()


def test_under_the_gait_the_first_stroke_drags_the_box_toward_the_goal(tmp_path):
    run_dir = tmp_path / "gait"
    result = proxexp_process(
        "run",
        "hand=pinning",
        "object=box",
        "controller=gait",
        "modality=fiducial",
        "backend.solid_palm=true",
        "task.timeout_s=5",
        "trials=1",
        f"hydra.run.dir={run_dir}",
    )
    assert result.returncode == 0, result.stderr
    steps = pd.read_csv(run_dir / "trials" / "trial_0000" / "steps.csv")
    control = steps[steps["phase"] == "control"]
    brakes = control[[f"brake{k}" for k in range(6)]].to_numpy().astype(bool)
    assert (brakes == [False, True, True, False, True, True]).all()  # the stroke mode
    moved = control["true_x_mm"].iloc[-1] - control["true_x_mm"].iloc[0]
    assert moved > 8.0  # measured: 11-23 mm in the first 5 s on seeds 100-129


def test_the_gait_on_a_palm_the_fingers_pass_through_is_refused_naming_the_fix(tmp_path):
    result = proxexp_process(
        "run",
        "hand=pinning",
        "object=box",
        "backend.solid_palm=false",
        f"hydra.run.dir={tmp_path}/r",
    )
    assert result.returncode != 0
    assert "backend.solid_palm: controller=gait needs a palm the fingers cannot pass" in (
        result.stderr
    )
    assert "drop backend.solid_palm=false" in result.stderr
    assert not (tmp_path / "r" / "trials.csv").exists()


def test_the_gait_on_a_hand_it_was_not_written_for_is_refused_naming_the_fix(tmp_path):
    result = proxexp_process(
        "run", "hand=opposed", "object=box", "controller=gait", f"hydra.run.dir={tmp_path / 'r'}"
    )
    assert result.returncode != 0
    assert "controller: controller=gait's modes are written for hand=pinning or hand=lab; on " in (
        result.stderr
    )
    assert "hand=opposed pass controller=mppi" in result.stderr
    assert not (tmp_path / "r" / "trials.csv").exists()


# ---------------------------------------------------------------- placing the fingertip
def placing_gait(y_mm=40.0) -> GaitConfig:
    cfg = gait()
    cfg.modes["place"] = GaitMode(
        [True] * 3 + [False, True, True], [0.3, 0.3], place_left_at_y_mm=y_mm
    )
    cfg.phases = [GaitPhase([GaitStep("place", 3.0), GaitStep("push", 2.0)])]
    return cfg


def test_a_placing_mode_aims_the_fingertip_at_the_estimated_side_distal_link_down(hand):
    from proxexp.objects import BoxConfig, shape_from_config

    box = shape_from_config(BoxConfig())  # 80 mm across
    controller = GaitController(placing_gait(), goal_x=GOAL_X, hand=hand, shape=box)
    controller.reset(Action(np.array([1.7, 1.7]), np.ones(6, dtype=bool)))
    action = controller.command(state(0.0, 25.0))
    target = controller._placing[1].target_q
    centre = hand.fingertip_centers(target)[0]
    # The box's left side at 25 - 40 = -15 mm; the fingertip's surface 1 mm short of it.
    assert centre * 1e3 == pytest.approx([-15.0 - 30.0 - 1.0, 40.0], abs=2.0)
    heading = hand.link_angles(target)[0, 2]
    assert -np.sin(heading) > 0.9  # the distal link points nearly straight down
    assert target[3:].tolist() == [0.0] * 3  # the right finger is left where it was
    # One left joint free at a time (the approach's way), the right finger as the mode says.
    assert action.brakes[:3].sum() == 2
    assert action.brakes[3:].tolist() == [False, True, True] and action.motor_targets[1] == 0.3


@pytest.mark.parametrize("depth_mm", [56.0, 64.0])
def test_a_corner_placing_mode_hooks_the_estimated_top_left_corner_whatever_the_size(
    hand, depth_mm
):
    from proxexp.objects import BoxConfig, shape_from_config

    box = shape_from_config(BoxConfig(depth_mm=depth_mm))
    cfg = placing_gait()
    cfg.modes["place"].place_left_at_y_mm = None
    cfg.modes["place"].place_on_corner_deg = 38.0
    controller = GaitController(cfg, goal_x=GOAL_X, hand=hand, shape=box)
    controller.reset(Action(np.array([1.7, 1.7]), np.ones(6, dtype=bool)))
    resting = state(0.0, -8.0)
    resting.object_xy[1] = 0.005 + depth_mm / 2 * 1e-3  # on the palm's surface
    controller.command(resting)
    centre = hand.fingertip_centers(controller._placing[1].target_q)[0] * 1e3
    corner = np.array([-8.0 - 40.0, 5.0 + depth_mm])
    reach = 30.0 + 1.0  # the fingertip's radius and the clearance
    towards = np.radians(38.0)
    wanted = corner + reach * np.array([-np.sin(towards), np.cos(towards)])
    assert centre == pytest.approx(wanted, abs=2.0)  # within the placing grid's tolerance


def test_the_readmes_corner_hook_override_turns_the_shipped_hook_into_a_corner_placing(hand):
    from proxexp.config import object_config_of
    from proxexp.objects import shape_from_config

    composed = compose_config(
        "hand=pinning",
        "object=box",
        "object.depth_mm=64",
        "controller.modes.hook.place_on_corner_deg=38",
        "controller.phases.3.steps.0.duration_s=4",
    )
    cfg = to_dataclass(composed.controller, GaitConfig)
    box = shape_from_config(object_config_of(composed))
    controller = GaitController(cfg, goal_x=GOAL_X, hand=hand, shape=box)
    controller.reset(Action(np.array([1.7, 1.7]), np.ones(6, dtype=bool)))
    # The estimate at -10 mm: one stroke (5 s), one more with its release (9 s) since it is
    # past -12 mm, the lift-off (4 s); the hook from 18 s.
    for k in range(91):
        at = state(0.2 * k, -10.0)
        at.object_xy[1] = 0.037  # the 64 mm box on the palm
        controller.command(at)
    assert controller.phase == 3
    centre = hand.fingertip_centers(controller._placing[1].target_q)[0] * 1e3
    towards = np.radians(38.0)
    wanted = np.array([-50.0, 37.0 + 32.0]) + 31.0 * np.array([-np.sin(towards), np.cos(towards)])
    assert centre == pytest.approx(wanted, abs=2.0)


def test_a_mode_that_places_both_ways_is_refused_naming_it():
    cfg = placing_gait()
    cfg.modes["place"].place_on_corner_deg = 38.0
    with pytest.raises(ValueError, match="controller.modes.place: sets both place_left_at_y_mm"):
        GaitController(cfg, goal_x=GOAL_X)


def test_a_placing_mode_without_the_hand_and_object_is_refused():
    with pytest.raises(ValueError, match="controller.modes.place places the fingertip"):
        GaitController(placing_gait(), goal_x=GOAL_X)


def test_in_the_world_a_placing_step_brings_the_fingertip_beside_the_box(tmp_path):
    # The box starts 25 mm right of the midline, where the gait's pushes bring it; the left
    # fingertip is placed beside it from the hand-over's pose, one joint at a time, against a
    # solid palm. (At the paper's start there is no room beside it: the gap to the left finger
    # is narrower than a fingertip.)
    from proxexp.trial.build import Components
    from proxexp.trial.trial import run_trial

    cfg = compose_config(
        "hand=pinning",
        "object=box",
        "controller=gait",
        "modality=fiducial",
        "backend.solid_palm=true",
        "task.timeout_s=4",
        "task.start_mm=[25,45]",
        "task.goal_mm=[60,45]",
        "controller.phases=[{steps:[{mode:place,duration_s:4.0}]}]",
    )
    record = run_trial(Components.from_config(cfg), trial=0, seed=0)
    steps = record.steps[record.steps["phase"] == "control"]
    hand = Components.from_config(cfg).hand
    last = steps.iloc[-1]
    q = np.radians([last[f"qtrue{k}_deg"] for k in range(6)])
    tip = hand.fingertip_centers(q)[0] * 1e3
    gap = (last["true_x_mm"] - 40.0) - (tip[0] + 30.0)  # box's left side to fingertip surface
    # Measured 10.9 mm: the box slides on 5 mm as the grasp lets go, the pose is aimed at it
    # from where it was. At the hand-over the fingertip was on the box's top, at y = 74 mm.
    assert 0.0 < gap < 15.0
    assert tip[1] == pytest.approx(40.0, abs=8.0)  # measured 34.3


@pytest.mark.parametrize(
    "overrides, controller",
    [
        ([], "mppi"),
        # The default hand, hand=opposed: the gait is written for hand=pinning.
        (["object=box"], "mppi"),
        (["object=box", "hand=pinning"], "gait"),
        (["object=box", "hand=lab"], "gait"),
        (["object=box", "hand=opposed"], "mppi"),
        (["object=box", "hand=pinning", "controller=mppi"], "mppi"),
        (["object=box", "hand=pinning", "controller=scripted"], "scripted"),
        (["hand=pinning"], "mppi"),
        (["hand=opposed", "controller=scripted"], "scripted"),
    ],
)
def test_the_box_brings_the_gait_except_on_hand_opposed_and_the_command_line_picks(
    overrides, controller
):
    assert compose_config(*overrides).controller.name == controller


def test_the_box_on_the_default_hand_runs_with_mppi_on_that_hands_model():
    # proxexp run object=box: hand=opposed's MPPI (hand_controller/opposed_mppi.yaml), which
    # validation accepts, not the gait it would refuse on this hand.
    cfg = compose_config("object=box")
    assert (cfg.hand.name, cfg.controller.name) == ("opposed", "mppi")
    assert cfg.dynamics.substep_s == 0.025
    validate(cfg)
