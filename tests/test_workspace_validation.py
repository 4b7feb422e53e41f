"""Validation refuses a start, goal or radius the hand cannot perform, naming the key.

Before any trial: a start or a goal the hand cannot grasp, an object too big for either end,
and a path whose middle the hand cannot hold.
"""

import json

import numpy as np
import pytest
from cli_fixtures import compose_config
from test_validation import searched_poses
from typer.testing import CliRunner

import proxexp.validation as validation
from proxexp.cli import CONF_DIR, app
from proxexp.validation import ConfigError, validate


@pytest.mark.parametrize(
    ("overrides", "key", "words"),
    [
        # Too far out for the fingers at one end only: that end is named.
        (["hand=pinning", "task.start_mm=[-110,45]", "task.goal_mm=[45,45]"], "task.start_mm",
         "does not fit"),
        (["hand=pinning", "task.goal_mm=[110,45]"], "task.goal_mm", "does not fit"),
        (["hand=opposed", "task.goal_mm=[100,45]"], "task.goal_mm", "does not fit"),
        # Too big at both ends: the radius is what does not fit.
        (["hand=pinning", "object.radius_mm=90", "task.start_mm=[-45,95]"], "object.radius_mm",
         "does not fit"),
        (["hand=opposed", "object.radius_mm=70"], "object.radius_mm", "does not fit"),
        (["hand.finger_mount_deg=[10]"], "hand.finger_mount_deg", "[left, right]"),
        (["hand.joint_zero_offsets_deg=[0,0]"], "hand.joint_zero_offsets_deg", "[j0, j1, j2]"),
    ],
)  # fmt: skip
def test_infeasible_condition_is_refused_naming_its_key(overrides, key, words):
    with pytest.raises(ConfigError) as err:
        validate(compose_config(*overrides))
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
        validate(compose_config())
    assert err.value.key == "task.goal_mm"
    assert "half-way" in str(err.value) and "(0.0, 45.0) mm" in str(err.value)


@pytest.mark.parametrize("hand", ["pinning", "opposed"])
def test_the_papers_task_is_feasible_for_both_hands(monkeypatch, hand):
    searched = searched_poses(monkeypatch)
    validate(compose_config(f"hand={hand}"))
    # A grasp was found at the start, the goal and half-way: (-45, 45), (45, 45), (0, 45) mm.
    assert [xy for xy, _ in searched] == [[-45.0, 45.0], [45.0, 45.0], [0.0, 45.0]]


def test_cli_refuses_an_infeasible_start_before_any_trial(tmp_path):
    result = CliRunner().invoke(
        app, ["run", "hand=opposed", "task.start_mm=[-100,45]", f"hydra.run.dir={tmp_path}/run"]
    )
    assert result.exit_code == 2, result.output
    assert "task.start_mm" in result.output
    assert not (tmp_path / "run").exists()


def _sweep_jobs(experiment: str) -> list[list[str]]:
    """Every job's overrides of an experiment file's sweep (as the CLI's precheck sees it)."""
    from omegaconf import OmegaConf

    from proxexp.cli import _expand_sweeps

    params = OmegaConf.load(CONF_DIR / "experiment" / f"{experiment}.yaml").hydra.sweeper.params
    return _expand_sweeps([f"{key}={value}" for key, value in params.items()])


@pytest.mark.parametrize("hand", ["pinning", "opposed"])
def test_workspace_sweep_spans_nine_pairs_not_only_mirrors_and_radii_30_to_50(hand):
    jobs = _sweep_jobs(f"workspace_{hand}")
    values = [dict(o.split("=", 1) for o in job) for job in jobs]
    pairs = {(v["task.start_mm"], v["task.goal_mm"]) for v in values}
    assert len(pairs) >= 9
    xy = [(json.loads(s), json.loads(g)) for s, g in pairs]
    not_mirrored = [(s, g) for s, g in xy if s != [-g[0], g[1]]]
    assert len(not_mirrored) >= 6
    assert {float(v["object.radius_mm"]) for v in values} == {30.0, 40.0, 50.0}


@pytest.mark.parametrize("hand", ["pinning", "opposed"])
def test_every_condition_of_the_workspace_sweep_is_feasible_for_its_hand(monkeypatch, hand):
    # The largest object is the hardest: if it fits at every pair, so do the smaller ones
    # (checked once when the sweeps were chosen; the sweep's precheck checks them all).
    searched = searched_poses(monkeypatch)
    pairs = []
    for job in _sweep_jobs(f"workspace_{hand}"):
        if "object.radius_mm=50" in job and "modality=fiducial" in job:
            cfg = compose_config(f"hand={hand}", *(o for o in job if not o.startswith("modality")))
            validate(cfg)
            pairs.append([list(cfg.task.start_mm), list(cfg.task.goal_mm)])
    # Every pair was searched at both ends and half-way, each time with a grasp found.
    assert len(pairs) >= 9
    ends = [xy for xy, _ in searched]
    assert [ends[k : k + 2] for k in range(0, len(ends), 3)] == pairs
