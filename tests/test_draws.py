"""A trial's own conditions drawn from its seed: the robustness experiment's variation.

What a user relies on: the same seed draws the same conditions (so a trial reruns, resumes
and replays alone), draws stay in their ranges and are ones the hand can do, the world gets
the drawn support friction while the model keeps the nominal one, the trial's row says what
was drawn, and the analysis counts successes against each drawn quantity.
"""

import math
import shutil

import pandas as pd
import pytest
from cli_fixtures import compose_config
from typer.testing import CliRunner

from proxexp.analysis import analyze
from proxexp.cli import app
from proxexp.publish.blocks import Block
from proxexp.publish.render import render
from proxexp.trial import draws
from proxexp.trial.runner import run_experiment
from proxexp.validation import ConfigError, validate

DRAWING = [
    "draws.object_scale=[0.8,1.2]",
    "draws.placement_sigma_scale=[0.0,2.0]",
    "draws.support_friction_scale=[0.5,1.5]",
    "draws.start_region_mm=[[-50.0,-10.0],[35.0,65.0]]",
    "draws.goal_region_mm=[[10.0,50.0],[35.0,65.0]]",
]
SHORT = ["controller=scripted", "task.timeout_s=1", "trials=3"]


def test_a_run_that_draws_nothing_runs_its_own_config():
    cfg = compose_config()
    conditions = draws.trial_conditions(cfg, 7)
    assert conditions.cfg is cfg and conditions.drawn == {}


def test_the_same_seed_draws_the_same_conditions_in_their_ranges():
    cfg = compose_config(*DRAWING)
    first = [draws.trial_conditions(cfg, seed) for seed in range(4)]
    again = [draws.trial_conditions(cfg, seed) for seed in range(4)]
    assert [c.drawn for c in first] == [c.drawn for c in again]
    assert len({c.drawn["drawn_radius_mm"] for c in first}) == 4  # each seed its own
    for c in first:
        d = c.drawn
        assert 0.8 <= d["drawn_object_scale"] <= 1.2
        assert d["drawn_radius_mm"] == pytest.approx(40.0 * d["drawn_object_scale"])
        assert c.cfg.object.radius_mm == d["drawn_radius_mm"]
        assert 0.0 <= d["drawn_placement_sigma_mm"] <= 4.0
        assert c.cfg.task.placement_sigma_mm == d["drawn_placement_sigma_mm"]
        assert 0.15 <= d["drawn_support_friction"] <= 0.45
        assert -50 <= d["drawn_start_x_mm"] <= -10 and 35 <= d["drawn_start_y_mm"] <= 65
        assert 10 <= d["drawn_goal_x_mm"] <= 50 and 35 <= d["drawn_goal_y_mm"] <= 65
        assert list(c.cfg.task.start_mm) == [d["drawn_start_x_mm"], d["drawn_start_y_mm"]]
        assert list(c.cfg.task.goal_mm) == [d["drawn_goal_x_mm"], d["drawn_goal_y_mm"]]


def test_the_world_gets_the_drawn_friction_and_the_model_keeps_the_nominal_one():
    conditions = draws.trial_conditions(compose_config(*DRAWING), 0)
    assert conditions.cfg.task.support_friction == conditions.drawn["drawn_support_friction"]
    assert conditions.cfg.task.support_friction != 0.3
    assert conditions.cfg.dynamics.support_friction == 0.3


def test_draws_the_hand_cannot_do_are_drawn_again_and_counted():
    # Goals far up: most draws leave the hand's workspace, and validation refuses them.
    cfg = compose_config(*DRAWING, "draws.goal_region_mm=[[10.0,50.0],[35.0,110.0]]")
    refused = [draws.trial_conditions(cfg, seed).drawn["drawn_refused"] for seed in range(6)]
    assert sum(refused) > 0


def test_a_range_the_hand_can_never_hold_fails_naming_the_draws():
    cfg = compose_config("draws.object_scale=[4.0,5.0]", "draws.max_draws=3")
    with pytest.raises(draws.DrawError, match="none of 3 draws.*narrow the ranges in draws"):
        draws.trial_conditions(cfg, 0)


@pytest.fixture(scope="module")
def drawn_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("drawn") / "run"
    run_experiment(compose_config(*SHORT, *DRAWING), run_dir, [*SHORT, *DRAWING])
    return run_dir


def test_each_trial_runs_and_records_its_drawn_conditions(drawn_run):
    table = pd.read_csv(drawn_run / "trials.csv")
    drawn = [c for c in table.columns if c.startswith("drawn_")]
    assert drawn[:2] == ["drawn_object_scale", "drawn_radius_mm"]
    assert table.columns[-len(drawn) :].tolist() == drawn  # after the trial's own columns
    cfg = compose_config(*SHORT, *DRAWING)
    for row in table.itertuples(index=False):
        expected = draws.trial_conditions(cfg, row.seed).drawn
        assert row.drawn_radius_mm == pytest.approx(expected["drawn_radius_mm"], rel=1e-5)
    # The trial ran with its drawn object: the logged start lies where the drawn start is.
    for trial, row in enumerate(table.itertuples(index=False)):
        steps = pd.read_csv(drawn_run / "trials" / f"trial_{trial:04d}" / "steps.csv")
        start = steps[["true_x_mm", "true_y_mm"]].iloc[0].to_numpy()
        drawn_start = (row.drawn_start_x_mm, row.drawn_start_y_mm)
        assert math.dist(start, drawn_start) < 5 * row.drawn_placement_sigma_mm + 1.0


def test_a_replay_runs_each_trial_in_its_drawn_conditions(drawn_run, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(drawn_run, copy)
    result = CliRunner().invoke(app, ["replay", str(copy)], env={"COLUMNS": "1000"})
    assert result.exit_code == 0, result.output
    assert "replay: 3/3 trials identical" in result.output


def test_the_analysis_counts_successes_against_each_drawn_quantity(drawn_run, tmp_path):
    result = analyze([drawn_run], out_dir=tmp_path / "analysis")
    table = pd.read_csv(tmp_path / "analysis" / "draws.csv")
    assert set(table["quantity"]) == {
        "object_scale",
        "placement_sigma_mm",
        "support_friction",
        "path_mm",
    }
    successes = int(pd.read_csv(drawn_run / "trials.csv")["success"].sum())
    for _, rows in table.groupby("quantity"):
        assert rows["n"].sum() == 3 and rows["successes"].sum() == successes
    assert (tmp_path / "analysis" / "fig_draws.png").stat().st_size > 10_000
    assert "fig_draws" in result.figures
    assert "draws.md" in (tmp_path / "analysis" / "report.md").read_text()
    block = Block(kind="draws", args=(str(drawn_run),), line=1, body="")
    assert render(block, tmp_path) == (tmp_path / "analysis" / "draws.md").read_text()


def test_the_robustness_experiment_draws_every_condition():
    cfg = compose_config("+experiment=robustness")
    every = draws.draws_of(cfg)
    assert every.draws_anything()
    assert None not in (
        every.object_scale,
        every.placement_sigma_scale,
        every.support_friction_scale,
        every.start_region_mm,
        every.goal_region_mm,
    )
    assert cfg.trials == 30 and cfg.task.friction_rel_sigma == 0.0


@pytest.mark.parametrize(
    "override, key",
    [
        ("draws.object_scale=[1.2,0.8]", "draws.object_scale"),
        ("draws.support_friction_scale=[-0.5,1.5]", "draws.support_friction_scale"),
        ("draws.start_region_mm=[[-10.0,-50.0],[35.0,65.0]]", "draws.start_region_mm"),
        ("draws.max_draws=0", "draws.max_draws"),
    ],
)
def test_a_malformed_range_is_refused_naming_its_key(override, key):
    with pytest.raises(ConfigError) as err:
        validate(compose_config(override))
    assert err.value.key == key


def test_a_real_bench_cannot_draw_its_object():
    with pytest.raises(ConfigError, match="only the simulation can draw") as err:
        validate(compose_config("hand=lab", "backend=real", "draws.object_scale=[0.9,1.1]"))
    assert err.value.key == "draws"
