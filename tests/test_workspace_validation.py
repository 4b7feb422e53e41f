"""Validation refuses a start, goal or radius the hand cannot perform, naming the key.

Before any trial: an object placed into the palm, a start or a goal the hand cannot grasp, an
object too big for either end, and a path whose middle the hand cannot hold.
"""

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from typer.testing import CliRunner

import proxexp.validation as validation
from proxexp.cli import CONF_DIR, app
from proxexp.validation import ConfigError, validate


def _cfg(*overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


@pytest.mark.parametrize(
    ("overrides", "key", "words"),
    [
        # hand=paper's palm is 5 mm above the bases: a 40 mm object 35 mm up is in it.
        (["task.start_mm=[-45,35]"], "task.start_mm", "into the palm"),
        (["task.goal_mm=[45,30]"], "task.goal_mm", "into the palm"),
        (["hand=opposed", "task.start_mm=[0,-10]"], "task.start_mm", "into the palm"),
        # Too far out for the fingers at one end only: that end is named.
        (["task.start_mm=[-110,45]", "task.goal_mm=[45,45]"], "task.start_mm", "does not fit"),
        (["task.goal_mm=[110,45]"], "task.goal_mm", "does not fit"),
        (["hand=opposed", "task.goal_mm=[100,45]"], "task.goal_mm", "does not fit"),
        # Too big at both ends: the radius is what does not fit.
        (["task.object_radius_mm=90", "task.start_mm=[-45,95]"], "task.object_radius_mm",
         "does not fit"),
        (["hand=opposed", "task.object_radius_mm=70"], "task.object_radius_mm", "does not fit"),
        (["hand.finger_mount_deg=[10]"], "hand.finger_mount_deg", "[left, right]"),
        (["hand.joint_zero_offsets_deg=[0,0]"], "hand.joint_zero_offsets_deg", "[j0, j1, j2]"),
    ],
)  # fmt: skip
def test_infeasible_condition_is_refused_naming_its_key(overrides, key, words):
    with pytest.raises(ConfigError) as err:
        validate(_cfg(*overrides))
    assert err.value.key == key
    assert words in str(err.value)


def test_a_path_whose_middle_the_hand_cannot_hold_is_refused(monkeypatch):
    # A hand with a hole in its workspace half-way across: its grasp search fails there only.
    search = validation.contact_pose

    def holed(hand, xy, radius, *args, **kwargs):
        if np.allclose(xy, [0.0, 0.045]):
            raise ValueError("no pose within the joint limits lets the left fingertip touch")
        return search(hand, xy, radius, *args, **kwargs)

    monkeypatch.setattr(validation, "contact_pose", holed)
    with pytest.raises(ConfigError) as err:
        validate(_cfg())
    assert err.value.key == "task.goal_mm"
    assert "half-way" in str(err.value) and "(0.0, 45.0) mm" in str(err.value)


@pytest.mark.parametrize("hand", ["paper", "opposed"])
def test_the_papers_task_is_feasible_for_both_hands(hand):
    validate(_cfg(f"hand={hand}"))


def test_cli_refuses_an_infeasible_start_before_any_trial(tmp_path):
    result = CliRunner().invoke(
        app, ["run", "hand=opposed", "task.start_mm=[-100,45]", f"hydra.run.dir={tmp_path}/run"]
    )
    assert result.exit_code == 2, result.output
    assert "task.start_mm" in result.output
    assert not (tmp_path / "run").exists()
