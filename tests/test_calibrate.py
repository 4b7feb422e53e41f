"""proxexp calibrate: the model's beliefs fitted to logged trials of either backend."""

from __future__ import annotations

import re
import shutil

import pytest
from bus_fixtures import emulated_bus
from cli_fixtures import compose_config
from omegaconf import OmegaConf
from test_world_real import real_cfg
from typer.testing import CliRunner

from proxexp.cli import app
from proxexp.config import CONF_DIR, DynamicsConfig
from proxexp.trial.runner import run_experiment

# Short trials whose model believes the palm and the fingertips twenty times as rough as the
# defaults do (its ten-step error half as large again as at the defaults): the logs are the
# world's, so a fit has a known error in the beliefs to find.
WRONG_BELIEFS = ["dynamics.palm_friction=1.0", "dynamics.tip_friction=1.0"]
SHORT = ["task.timeout_s=5", "controller=scripted", *WRONG_BELIEFS]
# The simulation's runs on hand=pinning, whose fingertips press the object onto the palm.
SIM_HAND = "hand=pinning"

LINE = re.compile(
    r"(?P<label>[a-z -]+), (?P<what>no motion|before|after): one step mean (?P<one>[0-9.]+) "
    r"median [0-9.]+ mm, ten steps mean (?P<ten>[0-9.]+) median [0-9.]+ mm"
)


def errors_of(output: str) -> dict[tuple[str, str], tuple[float, float]]:
    """``(runs, no motion|before|after) -> (one-step mean, ten-step mean)`` [mm] as printed."""
    return {
        (m["label"], m["what"]): (float(m["one"]), float(m["ten"])) for m in LINE.finditer(output)
    }


def calibrate(*args: str):
    result = CliRunner().invoke(app, ["calibrate", *args])
    return result.exit_code, result.output


@pytest.fixture(scope="module")
def sim_runs(tmp_path_factory):
    """A fitting run and a held-out run of the simulation, other seeds."""
    folder = tmp_path_factory.mktemp("calibrate")
    runs = []
    for name, seed in (("fit", 0), ("held", 50)):
        cfg = compose_config(SIM_HAND, *SHORT, "trials=2", f"seed={seed}")
        run_experiment(cfg, folder / name)
        runs.append(folder / name)
    return runs


def test_the_fit_predicts_held_out_trials_better_and_writes_its_option(sim_runs, tmp_path):
    fit, held = sim_runs
    target = tmp_path / "fitted.yaml"
    code, output = calibrate(
        str(fit), "--holdout", str(held), "--name", "fitted", "--out", str(target),
        "--max-evaluations", "400",
    )  # fmt: skip
    assert code == 0, output
    errors = errors_of(output)
    assert set(errors) == {
        (runs, what)
        for runs in ("fitting runs", "held-out runs")
        for what in ("no motion", "before", "after")
    }
    before, after = errors[("fitting runs", "before")], errors[("fitting runs", "after")]
    # Better ten steps ahead, by a margin no search that left the beliefs could give.
    assert after[1] < 0.9 * before[1], (before, after)
    before, after = errors[("held-out runs", "before")], errors[("held-out runs", "after")]
    assert after[1] < before[1], (before, after)
    saved = OmegaConf.load(target)
    assert saved.name == "fitted" and list(saved.defaults) == ["dynamics_schema", "_self_"]
    values = {key: value for key, value in saved.items() if key != "defaults"}
    fitted = OmegaConf.merge(OmegaConf.structured(DynamicsConfig), values)
    assert (fitted.palm_friction, fitted.tip_friction) != (1.0, 1.0)  # the wrong beliefs moved
    text = target.read_text()
    assert text.startswith("# The model's beliefs fitted by proxexp calibrate")
    assert f"#   {fit.as_posix()}" in text and "# held-out runs, after" in text
    assert f"wrote {target}" in output


def test_the_written_option_is_a_dynamics_choice_for_a_run(sim_runs, tmp_path):
    fit, _ = sim_runs
    target = tmp_path / "conf" / "dynamics" / "fitted_here.yaml"
    code, output = calibrate(str(fit), "--out", str(target), "--max-evaluations", "5")
    assert code == 0, output
    # Put where Hydra finds options, it composes as the dynamics group's choice.
    installed = CONF_DIR / "dynamics" / "fitted_here.yaml"
    shutil.copy(target, installed)
    try:
        cfg = compose_config("dynamics=fitted_here")
        assert cfg.dynamics.name == "fitted_here"
        assert cfg.dynamics.support_friction == OmegaConf.load(target).support_friction
    finally:
        installed.unlink()


def test_runs_of_the_real_hand_over_the_emulated_bus_are_fitted(tmp_path):
    """The real hand's logs (encoders, tracker) fit as the simulation's do. Only the fitting
    runs' error is asserted: a bus stepped in wall-clock time gives other trials under load,
    and a held-out run of one short trial moves too little to say more."""
    runs = []
    for name in ("fit", "held"):
        with emulated_bus() as emu:
            cfg = real_cfg(emu, "trials=1", "modality=fiducial", *SHORT, "task.timeout_s=8")
            run_experiment(cfg, tmp_path / name)
        runs.append(tmp_path / name)
    code, output = calibrate(
        str(runs[0]), "--holdout", str(runs[1]), "--out", str(tmp_path / "real.yaml"),
        "--max-evaluations", "400",
    )  # fmt: skip
    assert code == 0, output
    errors = errors_of(output)
    before, after = errors[("fitting runs", "before")], errors[("fitting runs", "after")]
    # What the fit minimises: each horizon's mean error against predicting no motion's, summed
    # (one of the two may get worse where the other gains more).
    still = errors[("fitting runs", "no motion")]
    assert sum(a / s for a, s in zip(after, still, strict=True)) < sum(
        b / s for b, s in zip(before, still, strict=True)
    ), (before, after, still)
    assert ("held-out runs", "after") in errors


@pytest.mark.parametrize(
    "args, said",
    [
        (["{missing}"], "nothing: not a run folder (no config.yaml)"),
        (["{fit}", "--name", "a/b"], "--name 'a/b': letters, digits and _ only"),
        (["{fit}", "--name", "ours", "--out", "{missing}.yaml"], "must be a file named ours.yaml"),
        (["{fit}", "--max-evaluations", "0"], "--max-evaluations must be >= 1"),
    ],
)
def test_bad_input_is_refused_naming_it(sim_runs, tmp_path, args, said):
    fit, _ = sim_runs
    args = [a.format(fit=fit, missing=tmp_path / "nothing") for a in args]
    code, output = calibrate(*args)
    assert code == 2
    assert output.startswith("proxexp calibrate: error: ") and said in output


def test_runs_of_another_hand_are_not_fitted_together(sim_runs, tmp_path):
    fit, _ = sim_runs
    other = tmp_path / "other"
    shutil.copytree(fit, other)
    config = OmegaConf.load(other / "config.yaml")
    config.hand.name = "opposed"
    OmegaConf.save(config, other / "config.yaml")
    code, output = calibrate(str(fit), str(other), "--out", str(tmp_path / "calibrated.yaml"))
    assert code == 2
    assert "its hand differs" in output and "(name)" in output
    assert "one model is fitted to one hand and object" in output


def test_a_run_saved_under_the_hands_old_name_is_fitted_with_its_new_name(sim_runs, tmp_path):
    # A copy of the fitting run as saved before hand=paper became hand=pinning (decision 0022).
    fit, _ = sim_runs
    old = tmp_path / "old"
    shutil.copytree(fit, old)
    config = OmegaConf.load(old / "config.yaml")
    assert config.hand.name == "pinning"
    config.hand.name = "paper"
    OmegaConf.save(config, old / "config.yaml")
    target = tmp_path / "calibrated.yaml"
    code, output = calibrate(str(fit), str(old), "--out", str(target), "--max-evaluations", "5")
    assert code == 0, output


def test_held_out_runs_of_another_object_are_refused(sim_runs, tmp_path):
    fit, held = sim_runs
    other = tmp_path / "other"
    shutil.copytree(held, other)
    config = OmegaConf.load(other / "config.yaml")
    config.object.radius_mm = config.object.radius_mm + 5
    OmegaConf.save(config, other / "config.yaml")
    code, output = calibrate(
        str(fit), "--holdout", str(other), "--out", str(tmp_path / "calibrated.yaml")
    )
    assert code == 2
    assert "its object differs" in output and "(radius_mm)" in output


def test_the_fit_searches_the_friction_the_runs_contact_solve_reads(tmp_path):
    # The joint solve's fingertips stick and slide at fingertip_friction and never read
    # tip_friction: a fit to its runs moves the first, and leaves the second as it was.
    cfg = compose_config(
        SIM_HAND,
        "task.timeout_s=5",
        "controller=scripted",
        "dynamics.contact=joint",
        "dynamics.fingertip_friction=2.5",
        "dynamics.tip_friction=1.0",
        "trials=2",
    )
    run_experiment(cfg, tmp_path / "joint")
    target = tmp_path / "joint_fit.yaml"
    code, output = calibrate(
        str(tmp_path / "joint"), "--out", str(target), "--max-evaluations", "60"
    )
    assert code == 0, output
    saved = OmegaConf.load(target)
    assert saved.contact == "joint"
    assert saved.tip_friction == 1.0, "a belief the joint solve does not read was searched"
    assert saved.fingertip_friction != 2.5, "the joint solve's friction was not fitted"
    assert 0.0 <= saved.fingertip_friction <= 3.0


def test_the_sequential_solve_fits_the_fingertips_sticking_friction_only_with_tip_stick():
    from proxexp.dynamics.calibrate import beliefs_of

    def keys(**values):
        return {b.key for b in beliefs_of(DynamicsConfig(**values))}

    assert "fingertip_friction" not in keys() and "tip_friction" in keys()
    assert {"fingertip_friction", "tip_friction"} <= keys(tip_stick=True)
    assert "tip_friction" not in keys(contact="joint") and "fingertip_friction" in keys(
        contact="joint"
    )


def test_set_fits_another_model_to_the_runs(sim_runs, tmp_path):
    fit, _ = sim_runs  # logged with the sequential solve
    target = tmp_path / "as_joint.yaml"
    code, output = calibrate(
        str(fit), "--set", "contact=joint", "--out", str(target), "--max-evaluations", "40"
    )
    assert code == 0, output
    assert OmegaConf.load(target).contact == "joint"
    assert "fingertip_friction=" in output and "tip_friction=" not in output.replace(
        "fingertip_friction=", ""
    )


@pytest.mark.parametrize(
    "value, said",
    [("contcat=joint", "contcat"), ("contact=both", "both"), ("contact", "KEY=VALUE")],
)
def test_a_bad_set_is_refused_naming_it(sim_runs, tmp_path, value, said):
    code, output = calibrate(str(sim_runs[0]), "--set", value, "--out", str(tmp_path / "x.yaml"))
    assert code == 2 and said in output, output
    assert not (tmp_path / "x.yaml").exists()


def test_it_says_which_folders_it_fits_and_which_it_holds_out(sim_runs, tmp_path):
    fit, held = sim_runs
    # `--holdout A B` holds out A only: B is one more folder to fit, and the output says so.
    code, output = calibrate(
        str(fit), "--holdout", str(held), str(held), "--out", str(tmp_path / "x.yaml"),
        "--max-evaluations", "20",
    )  # fmt: skip
    assert code == 0, output
    assert f"fitting to: {fit.as_posix()}, {held.as_posix()}" in output
    assert f"holding out: {held.as_posix()}" in output
