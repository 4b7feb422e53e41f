"""``to_dataclass``: the one conversion of a config node (composed, or read back from a run's
config.yaml) into its schema's dataclass, which the runner, ``show --run``, the analysis'
figures and validation all use."""

import pytest
from omegaconf import OmegaConf
from omegaconf.errors import ConfigKeyError, ValidationError

from proxexp.config import FilterConfig, HandConfig, TaskConfig, ToFModel, to_dataclass


def test_a_saved_group_missing_keys_gets_the_schemas_defaults_and_its_enums_back():
    # An older run's config.yaml: written with enums as text, and without later keys.
    saved = OmegaConf.create({"particles": 200, "expected_model": "line"})
    pf = to_dataclass(saved, FilterConfig)
    assert isinstance(pf, FilterConfig)
    assert pf.particles == 200
    assert pf.expected_model is ToFModel.line
    assert pf.sigma_mm == FilterConfig().sigma_mm


def test_nested_groups_come_back_as_their_dataclasses():
    hand = to_dataclass(OmegaConf.create({"tof": {"cone_rays": 7}}), HandConfig)
    assert hand.tof.cone_rays == 7
    assert hand.tof.model is HandConfig().tof.model


def test_a_key_the_schema_lacks_or_a_wrong_type_is_refused_by_name():
    with pytest.raises(ConfigKeyError, match="object_radius"):
        to_dataclass(OmegaConf.create({"object_radius": 40.0}), TaskConfig)
    with pytest.raises(ValidationError, match="timeout_s"):
        to_dataclass(OmegaConf.create({"timeout_s": "long"}), TaskConfig)


def test_a_run_saved_under_a_renamed_option_reads_under_the_new_name():
    # config.yaml of a run made before hand=paper became hand=pinning (decision 0022), with
    # the gait's list of the hands it is written for.
    from proxexp.config import with_current_names

    saved = OmegaConf.create(
        {
            "hand": {"name": "paper", "palm_surface_mm": 5.0},
            "task": {"name": "paper"},
            "controller": {"name": "gait", "hands": ["paper", "lab"]},
        }
    )
    current = with_current_names(saved)
    assert current.hand == {"name": "pinning", "palm_surface_mm": 5.0}
    assert current.controller.hands == ["pinning", "lab"]
    assert current.task.name == "paper"  # task=paper is the paper's task, not renamed
    assert saved.hand.name == "paper" and saved.controller.hands == ["paper", "lab"]
    today = OmegaConf.create({"hand": {"name": "opposed"}, "controller": {"name": "mppi"}})
    assert with_current_names(today) == today


FITTED_DYNAMICS = ("opposed_cylinder_fitted", "opposed_box_fitted")


@pytest.mark.parametrize("option", FITTED_DYNAMICS)
def test_the_shipped_fitted_beliefs_compose_as_dynamics_options(option):
    from cli_fixtures import compose_config

    from proxexp.validation import validate

    object_name = "box" if "box" in option else "cylinder"
    cfg = compose_config(f"dynamics={option}", f"object={object_name}")
    validate(cfg)
    assert cfg.dynamics.name == option and cfg.dynamics.contact == "joint"
    # Fitted, so not the hand's own beliefs (decision 0025).
    assert cfg.dynamics.fingertip_friction is not None and cfg.dynamics.palm_friction != 0.05
