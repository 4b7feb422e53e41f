"""Bad overrides fail before any trial starts, naming the key and what is allowed."""

import pytest
from typer.testing import CliRunner

from proxexp.cli import app

runner = CliRunner()


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("trials=abc", ["trials", "Integer"]),
        ("trials=-1", ["trials", ">= 1"]),
        ("trials=0", ["trials", ">= 1"]),
        ("seed=-3", ["seed", ">= 0"]),
        ("modality=fiducal", ["modality/fiducal", "fiducial", "proximity", "tactile"]),
        ("controller=mpi", ["controller/mpi", "mppi", "scripted"]),
        ("foo=1", ["foo"]),
        ("task.object_radius=40", ["object_radius"]),
        ("object.radius_mm=120", ["object.radius_mm", "does not fit"]),
        ("object.radius_mm=abc", ["object.radius_mm", "Float"]),
        ("object=sphere", ["object/sphere", "box", "cylinder"]),
        # The radius moved to the object group; the old key is refused naming the new one.
        ("task.object_radius_mm=30", ["task.object_radius_mm moved to object.radius_mm"]),
        ("task.object_height_mm=100", ["object.height_mm"]),
        ("controller.rollouts=100", ["controller.rollouts", "multiple of 9"]),
        ("hand.tof.model=laser", ["model", "line", "cone"]),
        ("hand.tof.cone_rays=0", ["hand.tof.cone_rays", ">= 1"]),
        # The beam's shape moved to the hand (hand.tof); the old key is refused, not ignored.
        ("backend.tof.cone_rays=7", ["cone_rays"]),
    ],
)
def test_bad_override_exits_nonzero_naming_the_key(override, expected, tmp_path):
    result = runner.invoke(app, ["run", override, f"hydra.run.dir={tmp_path}/run"])
    assert result.exit_code == 2, result.output
    for text in expected:
        assert text in result.output
    assert "_schema" not in result.output
    assert not (tmp_path / "run").exists(), "nothing may be written for a bad override"


def test_bad_value_inside_a_sweep_fails_before_any_job(tmp_path):
    result = runner.invoke(
        app, ["run", "-m", "modality=proximity,fiducal", f"hydra.sweep.dir={tmp_path}/sweep"]
    )
    assert result.exit_code == 2
    assert "modality/fiducal" in result.output
    assert not (tmp_path / "sweep").exists()


def test_run_help_lists_config_groups_and_options():
    result = runner.invoke(app, ["run", "--help"])
    assert result.exit_code == 0
    output = " ".join(result.output.split())  # as wrapped for the terminal
    for text in [
        "modality: fiducial, proximity, tactile",
        "hand: lab, opposed, pinning (default: opposed)",
        # The box brings the gait on the hands it is written for; hand=opposed names MPPI.
        "controller: gait, mppi, scripted (default: mppi; object=box on hand=lab or "
        "hand=pinning: gait)",
        "backend: real, sim",
        "hydra/launcher",
    ]:
        assert text in output


def test_cfg_job_prints_the_composed_config():
    import subprocess
    import sys

    out = subprocess.run(
        [
            sys.executable,
            "-m",
            "proxexp.cli",
            "run",
            "--cfg",
            "job",
            "modality=tactile",
            "trials=3",
        ],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "truncate_mm: 18.0" in out
    assert "trials: 3" in out


@pytest.mark.parametrize(
    ("shards", "expected"),
    [
        ("first_trial=0,5,-5", ["first_trial=-5", "must be a whole number >= 0"]),
        ("first_trial=0,abc", ["first_trial=abc", "Integer"]),
    ],
)
def test_a_bad_shard_of_a_sweep_fails_before_any_job(shards, expected, tmp_path):
    """A sweep's shards are composed once; a bad start in a later one is still caught."""
    result = runner.invoke(
        app, ["run", "-m", "trials=1", shards, f"hydra.sweep.dir={tmp_path}/sweep"]
    )
    assert result.exit_code == 2, result.output
    for text in expected:
        assert text in result.output
    assert not (tmp_path / "sweep").exists()


def test_a_shard_composed_once_is_the_config_hydra_composes():
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from proxexp.cli import _compose_job
    from proxexp.config import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        composed = {}
        first = _compose_job(["hand=opposed", "first_trial=0"], composed)
        later = _compose_job(["hand=opposed", "first_trial=25"], composed)
        hydra_later = compose(config_name="config", overrides=["hand=opposed", "first_trial=25"])
    assert OmegaConf.to_container(later) == OmegaConf.to_container(hydra_later)
    assert first.first_trial == 0 and later.first_trial == 25
    assert OmegaConf.get_type(later) is OmegaConf.get_type(hydra_later)


# hand=paper was renamed hand=pinning (decision 0022): the old name is refused naming the new
# one wherever an override is read, before any trial or any printed config.
RENAMED = "hand=paper was renamed hand=pinning (its palm pins the object"


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["hand=paper"], [RENAMED, "write hand=pinning"]),
        (["-m", "hand=paper,opposed"], [RENAMED, "write hand=pinning,opposed"]),
        (["-m", "modality=tactile", "hand=choice(opposed,paper)"], [RENAMED]),
        (["--cfg", "job", "hand=paper"], [RENAMED]),
        (["--info", "defaults", "hand=paper"], [RENAMED]),
        (
            ["+experiment=workspace_paper"],
            [
                "+experiment=workspace_paper was renamed +experiment=workspace_pinning",
                "write +experiment=workspace_pinning",
            ],
        ),
    ],
)
def test_a_renamed_option_is_refused_naming_the_new_one(args, expected, tmp_path):
    result = runner.invoke(
        app,
        ["run", *args, f"hydra.run.dir={tmp_path}/run", f"hydra.sweep.dir={tmp_path}/sweep"],
    )
    assert result.exit_code == 2, result.output
    assert result.output.startswith("proxexp run: error: ")
    for text in expected:
        assert text in result.output
    assert "Could not find" not in result.output
    assert not (tmp_path / "run").exists() and not (tmp_path / "sweep").exists()


def test_an_experiment_file_naming_a_renamed_option_is_refused_naming_the_new_one(tmp_path):
    # A user's own experiment files, found through Hydra's search path: a sweep over hands,
    # and a defaults list that picks a hand.
    experiments = tmp_path / "conf" / "experiment"
    experiments.mkdir(parents=True)
    (experiments / "hands.yaml").write_text(
        "# @package _global_\nhydra:\n  mode: MULTIRUN\n  sweeper:\n    params:\n"
        "      hand: opposed,paper\n"
    )
    (experiments / "old.yaml").write_text(
        "# @package _global_\ndefaults:\n  - override /hand: paper\n"
    )
    search = f"hydra.searchpath=[file://{tmp_path / 'conf'}]"
    for experiment in ("hands", "old"):
        result = runner.invoke(
            app, ["run", f"+experiment={experiment}", search, f"hydra.sweep.dir={tmp_path}/s"]
        )
        assert result.exit_code == 2, result.output
        assert RENAMED in result.output
        assert not (tmp_path / "s").exists()


def test_emulate_refuses_a_renamed_option_too():
    result = runner.invoke(app, ["emulate", "hand=paper"])
    assert result.exit_code == 2, result.output
    assert "proxexp emulate: error: " + RENAMED in result.output


def test_every_renamed_option_names_one_that_exists_in_place_of_one_that_does_not():
    from proxexp.config import CONF_DIR, RENAMED_OPTIONS

    for (group, old), (new, why) in RENAMED_OPTIONS.items():
        assert (CONF_DIR / group / f"{new}.yaml").is_file(), (group, new)
        assert not (CONF_DIR / group / f"{old}.yaml").exists(), (group, old)
        assert why and not why.endswith(".")
