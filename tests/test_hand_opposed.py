"""hand=opposed: fingertips that meet the object from nearly opposite sides, off the palm.

The hand's criteria, on the preset grasp the trial's approach drives to: at the paper's start
and goal, for radii 30-50 mm, the contact normals are at least 150 deg apart and neither the
grasp nor the object touches the palm.
"""

import dataclasses

import numpy as np
import pytest
from cli_fixtures import compose_config

from proxexp.config import HandConfig, TaskConfig, goal_of, to_dataclass
from proxexp.hand import HandDescription
from proxexp.hand.poses import contact_pose, finger_clearance
from proxexp.objects import CylinderConfig, shape_from_config
from proxexp.trial.build import Components

CYLINDER = shape_from_config(CylinderConfig())  # the paper's object

MM = 1e-3


def _hand(name: str) -> HandDescription:
    cfg = compose_config(f"hand={name}")
    return HandDescription.from_config(to_dataclass(cfg.hand, HandConfig))


OPPOSED = _hand("opposed")
TASK = TaskConfig()
PLACES = {"start": np.asarray(TASK.start_mm) * MM, "goal": goal_of(TASK)}


def normals_apart_deg(hand, q, xy):
    left, right = hand.fingertip_centers(q) - xy
    cos = left @ right / np.linalg.norm(left) / np.linalg.norm(right)
    return np.degrees(np.arccos(cos))


@pytest.mark.parametrize("radius_mm", [30.0, 40.0, 50.0])
@pytest.mark.parametrize("place", list(PLACES))
def test_opposed_hand_grasps_from_opposite_sides_off_the_palm(place, radius_mm):
    xy, radius = PLACES[place], radius_mm * MM
    q = contact_pose(OPPOSED, xy, dataclasses.replace(CYLINDER, radius=radius))
    assert normals_apart_deg(OPPOSED, q, xy) >= 150.0
    # Off the palm: the object's edge and every shape of the grasp clear the palm's surface.
    assert xy[1] - radius > OPPOSED.palm_surface_y + 10 * MM
    caps = OPPOSED.capsules(q)
    fingers = caps.finger >= 0
    lowest = np.minimum(caps.start[fingers, 1], caps.end[fingers, 1]) - caps.radius[fingers]
    assert lowest.min() > OPPOSED.palm_surface_y
    assert finger_clearance(OPPOSED, q[None])[0] >= 0.0


def test_pinning_hand_cannot_oppose_its_contacts():
    """The reason for hand=opposed: hand=pinning's grasp meets the object ~90 deg apart and
    presses it onto the palm."""
    pinning = _hand("pinning")
    xy = PLACES["start"]
    q = contact_pose(pinning, xy, CYLINDER)
    assert normals_apart_deg(pinning, q, xy) < 120.0
    assert xy[1] - CYLINDER.radius == pytest.approx(pinning.palm_surface_y)


def test_opposed_hand_keeps_the_papers_joints_and_sensors():
    pinning = _hand("pinning")
    for key in ("joint_min", "joint_max", "sensor_arc_radius", "fingertip_radius"):
        assert getattr(OPPOSED, key) == getattr(pinning, key)
    np.testing.assert_allclose(np.diff(OPPOSED.sensor_angles), np.diff(pinning.sensor_angles))
    assert len(OPPOSED.link_lengths) == 3


@pytest.mark.parametrize(
    ("overrides", "sigma"),
    [
        (["hand=pinning"], 0.3),
        (["hand=opposed"], 0.7),
        (["+experiment=workspace_opposed"], 0.7),
        (["hand=opposed", "controller.motor_noise_sigma_rad=0.2"], 0.2),
    ],
)
def test_mppi_noise_follows_the_hand_unless_the_command_line_sets_it(overrides, sigma):
    # hand_controller/opposed_mppi.yaml: the opposed hand's tuned sampling noise (decision 0009)
    cfg = compose_config(*overrides)
    assert cfg.controller.motor_noise_sigma_rad == sigma


@pytest.mark.parametrize(
    ("overrides", "substep"),
    [
        (["hand=pinning"], 0.1),
        (["hand=opposed"], 0.025),
        (["+experiment=workspace_opposed"], 0.025),
        (["hand=opposed", "object=box"], 0.025),
        (["hand=opposed", "dynamics.substep_s=0.1"], 0.1),
        # the file specializes MPPI on this hand: another controller keeps the default model
        (["hand=opposed", "controller=scripted"], 0.1),
    ],
)
def test_the_model_sub_step_follows_mppi_on_the_hand_unless_the_command_line_sets_it(
    overrides, substep
):
    # hand_controller/opposed_mppi.yaml: the finer model MPPI plans with on this hand
    # (decision 0014); the filter's motion model is the same model.
    cfg = compose_config(*overrides)
    assert cfg.dynamics.substep_s == substep
    parts = Components.from_config(cfg)
    assert parts.dynamics.substep_s == substep
    assert parts.motion_model().substep == substep
    if cfg.controller.name == "mppi":  # the model MPPI's rollouts step
        controller = parts.make_controller(np.random.default_rng(0))
        assert controller._mppi.model.substep == substep


@pytest.mark.parametrize(
    ("overrides", "configs", "rollouts"),
    [
        (["hand=pinning"], None, 297),
        # hand_controller/opposed_mppi.yaml leaves the braking configurations the paper's
        (["hand=opposed"], None, 297),
        (["hand=opposed", "object=box"], None, 297),
        (
            ["hand=opposed", "controller.brake_configs=[0,2,6,8]", "controller.rollouts=296"],
            [0, 2, 6, 8],
            296,
        ),
    ],
)
def test_mppi_searches_all_nine_braking_configurations_unless_the_command_line_says(
    overrides, configs, rollouts
):
    cfg = compose_config(*overrides)
    searched = cfg.controller.brake_configs
    assert (None if searched is None else list(searched)) == configs
    assert cfg.controller.rollouts == rollouts


@pytest.mark.parametrize("objects", [[], ["object=box"]])
def test_a_controller_without_a_hand_specific_file_composes_on_the_opposed_hand(objects):
    cfg = compose_config("hand=opposed", "controller=scripted", *objects)
    assert cfg.controller.name == "scripted"
    assert "motor_noise_sigma_rad" not in cfg.controller
    assert "brake_configs" not in cfg.controller
