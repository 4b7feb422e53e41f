"""A sweep end to end: three modalities x 2 trials on both cores, then `proxexp analyze`."""

import pandas as pd
import pytest
from cli_fixtures import proxexp_process
from hydra import compose, initialize_config_dir
from hydra.core.override_parser.overrides_parser import OverridesParser

from proxexp.cli import CONF_DIR

# A tuning seed (100 and up, never reported) that is easy on hand=pinning, the hand it was
# chosen on: of seeds 100-109 with a 10 s timeout, proximity and tactile both reach the goal on
# seed 107, in 2.3 and 3.5 s with pose errors of 1.7 and 2.1 mm. A trial is the same on every
# machine, so a sweep that runs but does not manipulate fails here, inside TIMEOUT_S, and the
# code as it is passes anywhere.
HAND = "hand=pinning"
EASY_SEED = 107
TIMEOUT_S = 10.0
# Table I (docs/findings.md): filter errors of 1-2 mm; a tracking filter stays well below this.
POSE_ERR_BOUND_MM = 3.0


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    sweep_dir = tmp_path_factory.mktemp("sweep") / "sweep"
    result = proxexp_process(
        "run",
        "-m",
        "modality=proximity,tactile,fiducial",
        HAND,
        "trials=2",
        f"seed={EASY_SEED}",
        f"task.timeout_s={TIMEOUT_S}",
        f"hydra.sweep.dir={sweep_dir}",
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return sweep_dir


def test_sweep_writes_one_run_folder_per_job_and_says_which_ran_what(sweep):
    jobs = pd.read_csv(sweep / "jobs.csv")
    assert len(jobs) == 3
    for _, job in jobs.iterrows():
        run = sweep / job["run_dir"]
        modality = job["overrides"].split("modality=")[1].split()[0]
        assert run.name.endswith(modality)
        trials = pd.read_csv(run / "trials.csv")
        assert trials["trial"].tolist() == [0, 1]
        assert set(trials["modality"]) == {modality}
        assert set(trials["controller"]) == {"mppi"}


def test_the_filter_modalities_reach_the_goal_on_an_easy_seed(sweep):
    for modality in ("proximity", "tactile"):
        (run,) = sweep.glob(f"*_{modality}")
        easy = pd.read_csv(run / "trials.csv").set_index("seed").loc[EASY_SEED]
        outcome = f"{modality}, seed {EASY_SEED}: {easy.to_dict()}"
        assert easy.success == 1, outcome
        assert easy.exec_time_s < TIMEOUT_S, outcome
        assert easy.goal_dist_mm < 2.0, outcome  # success is < 1 mm across the hand
        assert easy.avg_pose_err_mm < POSE_ERR_BOUND_MM, outcome


def test_sweep_end_leaves_the_analysis_in_the_sweep_folder(sweep):
    analysis = sweep / "analysis"
    for name in [
        "table1.md",
        "table1.csv",
        "table1.tex",
        "stats.csv",
        "stats.md",
        "fig5.png",
        "fig5.pdf",
        "fig6.png",
        "fig6.pdf",
        "report.md",
    ]:
        assert (analysis / name).is_file(), name
    table = pd.read_csv(analysis / "table1.csv")
    assert len(table) == 3


def test_analyze_redoes_it_on_the_sweep_folder(sweep, tmp_path):
    out = tmp_path / "again"
    result = proxexp_process("analyze", str(sweep), "--out", str(out))
    assert result.returncode == 0, result.stderr
    report = (out / "report.md").read_text()
    assert "Table I" in report and "Proximity" in report and "Tactile" in report
    assert (out / "fig4_proximity.png").is_file()


def test_table1_experiment_composes_to_three_modalities_of_ten_trials():
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            config_name="config", overrides=["+experiment=table1"], return_hydra_config=True
        )
    assert cfg.hydra.mode.name == "MULTIRUN"
    params = dict(cfg.hydra.sweeper.params)
    sweeps = {
        o.get_key_element(): list(o.sweep_string_iterator())
        for o in OverridesParser.create().parse_overrides([f"{k}={v}" for k, v in params.items()])
    }
    assert sorted(sweeps["modality"]) == ["fiducial", "proximity", "tactile"]
    trials = [
        first + k for first in map(int, sweeps.get("first_trial", ["0"])) for k in range(cfg.trials)
    ]
    assert sorted(trials) == list(range(10)), "each modality runs trials 0-9 exactly once"


def test_an_interrupted_sweep_rerun_into_its_folder_resumes(tmp_path):
    sweep_dir = tmp_path / "sweep"
    common = ["controller=scripted", "task.timeout_s=2", f"hydra.sweep.dir={sweep_dir}"]
    first = proxexp_process("run", "-m", "modality=proximity,fiducial", "trials=1", *common)
    assert first.returncode == 0, first.stderr[-2000:]
    before = {p: p.read_text() for p in sweep_dir.glob("*/trials/trial_0000/summary.json")}
    assert len(before) == 2
    again = proxexp_process("run", "-m", "modality=proximity,fiducial", "trials=2", *common)
    assert again.returncode == 0, again.stderr[-2000:]
    assert again.stderr.count("resuming: 1 trials already finished") == 2
    for path, text in before.items():
        assert path.read_text() == text  # finished trials are not rerun
    for run in {p.parents[2] for p in before}:
        assert pd.read_csv(run / "trials.csv")["trial"].tolist() == [0, 1]
    assert len(pd.read_csv(sweep_dir / "analysis" / "table1.csv")) == 2
