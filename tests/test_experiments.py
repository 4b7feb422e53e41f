"""Every shipped experiment file sweeps only conditions the hand can run (design §9).

Each file's jobs are expanded by the CLI's own pre-check (``proxexp.cli.jobs_of``), counted
against the file's ``hydra.sweeper.params`` read here independently, then composed and
validated one by one, so a sweep that would fail in a job is caught here, not on a cluster.
"""

import math
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.types import RunMode
from omegaconf import OmegaConf
from typer.testing import CliRunner

from proxexp import cli
from proxexp.cli import CONF_DIR, app, jobs_of
from proxexp.validation import validate

REPO = Path(__file__).resolve().parents[1]
EXPERIMENTS = REPO / "experiments"
EXPERIMENT_NAMES = sorted(f.stem for f in EXPERIMENTS.glob("*.yaml"))


@pytest.fixture
def hydra_on_conf():
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        yield


def test_experiments_folder_holds_the_shipped_sweeps():
    # experiments/ is the package's conf/experiment, and the copy the CLI reads (installed from
    # a wheel in CI, or this very folder when editable) holds the same files.
    assert EXPERIMENTS.resolve() == (REPO / "proxexp" / "conf" / "experiment").resolve()
    installed = {f.name: f.read_text() for f in (CONF_DIR / "experiment").glob("*.yaml")}
    assert installed == {f.name: f.read_text() for f in EXPERIMENTS.glob("*.yaml")}
    assert {"table1", "sensor_noise", "object_radius"} <= set(EXPERIMENT_NAMES)


@pytest.mark.parametrize("name", EXPERIMENT_NAMES)
def test_every_job_of_the_experiment_composes_and_validates(name, hydra_on_conf):
    params = OmegaConf.load(EXPERIMENTS / f"{name}.yaml").hydra.sweeper.params
    # Counted by Hydra's own parser: a value list such as "[-25,55],[-20,60]" has commas inside.
    parsed = OverridesParser.create().parse_overrides([f"{k}={v}" for k, v in params.items()])
    expected_jobs = math.prod(len(list(o.sweep_string_iterator())) for o in parsed)
    jobs = list(jobs_of([f"+experiment={name}"], mode=None))
    assert len(jobs) == expected_jobs > 1
    for job in jobs:
        cfg = compose(config_name="config", overrides=job)
        validate(cfg)  # raises ConfigError naming the key if the hand cannot do it


@pytest.mark.parametrize(
    "command_line",
    [
        ["+experiment=table1"],
        ["+experiment=table1", "modality=tactile"],
        ["+experiment=table1", "modality=tactile,fiducial", "seed=3"],
        ["+experiment=object_radius", "object.radius_mm=40"],
    ],
)
def test_jobs_are_those_hydras_basic_sweeper_launches(command_line, hydra_on_conf):
    params = compose(
        config_name="config", overrides=command_line[:1], return_hydra_config=True
    ).hydra.sweeper.params
    hydra_input = [f"{key}={value}" for key, value in params.items()] + command_line
    parsed = OverridesParser.create().parse_overrides(hydra_input)
    (hydras_jobs,) = BasicSweeper.split_arguments(parsed, max_batch_size=None)
    assert list(jobs_of(command_line, mode=None)) == hydras_jobs


def test_command_line_value_replaces_the_experiment_files_sweep(hydra_on_conf):
    jobs = list(jobs_of(["+experiment=table1", "modality=tactile"], mode=None))
    assert [job[:2] for job in jobs] == [
        ["modality=tactile", "first_trial=0"],
        ["modality=tactile", "first_trial=5"],
    ]


def test_bad_value_in_an_experiment_files_sweep_fails_before_any_job(tmp_path):
    # The file's own sweep (first_trial 0 and 5) with one impossible shard: nothing may run.
    result = CliRunner().invoke(
        app,
        [
            "run",
            "+experiment=table1",
            "hydra.sweeper.params.first_trial='0,-5'",
            "trials=1",
            "task.timeout_s=0.5",
            f"hydra.sweep.dir={tmp_path}/sweep",
        ],
    )
    assert result.exit_code == 2, result.output
    assert "first_trial=-5" in result.output
    assert "first_trial: must be a whole number >= 0, got -5" in result.output
    assert not (tmp_path / "sweep").exists(), "no job may start"


def test_a_sweep_longer_than_the_check_says_that_later_jobs_went_unchecked(monkeypatch, capsys):
    monkeypatch.setattr(cli, "PRECHECK_MAX_JOBS", 2)
    cli.precheck(["trials=1,2"], RunMode.MULTIRUN)
    assert "note" not in capsys.readouterr().err
    cli.precheck(["trials=1,2,0"], RunMode.MULTIRUN)  # the third, bad, job is not checked
    assert "the sweep has more than 2 jobs; only the first were checked" in capsys.readouterr().err
    with pytest.raises(cli.BadOverride, match="trials: must be a whole number >= 1, got 0"):
        cli.precheck(["trials=0,1,2"], RunMode.MULTIRUN)


def test_the_sweeper_composes_again_only_the_jobs_the_check_left(monkeypatch):
    from hydra.plugins.sweeper import Sweeper

    from hydra_plugins.proxexp_sweeper.proxexp_sweeper import ProxexpSweeper

    composed = []  # the batches Hydra's own check would compose
    monkeypatch.setattr(
        Sweeper, "validate_batch_is_legal", lambda self, batch: composed.append(batch)
    )
    monkeypatch.setattr(cli, "PRECHECK_MAX_JOBS", 2)
    sweeper = ProxexpSweeper(max_batch_size=None)
    cli.precheck(["trials=1,2,3"], RunMode.MULTIRUN)  # the third job goes unchecked
    sweeper.validate_batch_is_legal([["trials=1"], ["trials=2"], ["trials=3"]])
    assert composed == [[["trials=3"]]]
    composed.clear()
    cli.precheck(["trials=1,2"], RunMode.MULTIRUN)  # a new command line: only its own jobs
    sweeper.validate_batch_is_legal([["trials=1"], ["trials=2"], ["trials=3"]])
    assert composed == [[["trials=3"]]]


def test_the_sweeper_composes_no_job_again_when_the_command_sets_hydras_own_keys(
    monkeypatch, tmp_path
):
    # Hydra hands its sweeper the command line without its own overrides (the sweep's folder,
    # the launcher), so the jobs the check marked must be known without them too.
    from hydra.plugins.sweeper import Sweeper

    from hydra_plugins.proxexp_sweeper.proxexp_sweeper import ProxexpSweeper

    command_line = [
        "+experiment=table1",
        "trials=1",
        f"hydra.sweep.dir={tmp_path}/sweep",
        "hydra/launcher=basic",
    ]
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        hydra_cfg = compose(
            config_name="config", overrides=command_line, return_hydra_config=True
        ).hydra
    params = [f"{key}={value}" for key, value in hydra_cfg.sweeper.params.items()]
    arguments = OverridesParser.create().parse_overrides(params + list(hydra_cfg.overrides.task))
    (batch,) = BasicSweeper.split_arguments(arguments, max_batch_size=None)
    assert len(batch) == 6 and not any(o.startswith("hydra") for job in batch for o in job)
    composed = []
    monkeypatch.setattr(
        Sweeper, "validate_batch_is_legal", lambda self, batch: composed.append(batch)
    )
    cli.precheck(command_line, RunMode.MULTIRUN)
    ProxexpSweeper(max_batch_size=None).validate_batch_is_legal(batch)
    assert composed == []


def test_sweeps_run_through_proxexps_sweeper(hydra_on_conf):
    cfg = compose(config_name="config", return_hydra_config=True)
    assert cfg.hydra.sweeper._target_.endswith("proxexp_sweeper.ProxexpSweeper")
