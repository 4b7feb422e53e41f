"""The Hydra callback analyses a finished sweep in place and writes jobs.csv."""

from __future__ import annotations

import csv
import logging

from analysis_fixtures import write_sweep
from hydra.experimental.callback import Callback
from omegaconf import OmegaConf

from proxexp.analysis.callback import AnalyzeOnMultirunEnd, write_jobs_csv


def sweep_config(sweep_dir):
    return OmegaConf.create({"hydra": {"sweep": {"dir": str(sweep_dir)}}})


def test_on_multirun_end_writes_analysis_and_jobs(tmp_path):
    sweep = write_sweep(tmp_path / "sweeps" / "2026-01-01_00-00-00", n_trials=3, seed=2)
    callback = AnalyzeOnMultirunEnd()
    assert isinstance(callback, Callback)
    callback.on_multirun_end(config=sweep_config(sweep))
    analysis = sweep / "analysis"
    for name in ("table1.md", "stats.csv", "fig5.png", "fig6.pdf", "report.md"):
        assert (analysis / name).is_file(), name
    with (sweep / "jobs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["job"] for r in rows] == ["0", "1", "2"]
    assert [r["run_dir"] for r in rows] == ["0_proximity", "1_tactile", "2_fiducial"]
    assert rows[1]["overrides"] == "modality=tactile"
    report = (analysis / "report.md").read_text()
    assert "0_proximity" in report and "2_fiducial" in report


def test_jobs_csv_falls_back_to_run_json_overrides(tmp_path):
    sweep = write_sweep(tmp_path / "sweep", n_trials=1, modalities=("proximity",))
    (sweep / "0_proximity" / ".hydra" / "overrides.yaml").unlink()
    write_jobs_csv(sweep)
    with (sweep / "jobs.csv").open() as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["overrides"] == "modality=proximity"  # the runner's run.json


def test_empty_sweep_logs_an_error_and_writes_nothing(tmp_path, caplog):
    sweep = tmp_path / "sweep"
    (sweep / "0_proximity").mkdir(parents=True)
    with caplog.at_level(logging.ERROR):
        AnalyzeOnMultirunEnd().on_multirun_end(config=sweep_config(sweep))
    assert "holds no job folder" in caplog.text
    assert not (sweep / "analysis").exists() and not (sweep / "jobs.csv").exists()


def test_sweep_of_failed_jobs_logs_which_files(tmp_path, caplog):
    sweep = tmp_path / "sweep"
    run = sweep / "0_tactile"
    (run / "trials").mkdir(parents=True)
    (run / "trials.csv").write_text("trial,success\n")
    with caplog.at_level(logging.ERROR):
        AnalyzeOnMultirunEnd().on_multirun_end(config=sweep_config(sweep))
    assert "found nothing usable" in caplog.text and "missing column(s)" in caplog.text
    assert (sweep / "jobs.csv").is_file()


HYDRA_APP = """
import sys
from pathlib import Path

import hydra
import numpy as np
from hydra.core.hydra_config import HydraConfig

sys.path.insert(0, {tests!r})
from analysis_fixtures import write_run


@hydra.main(version_base=None, config_path=None, config_name=None)
def main(cfg):
    out = Path(HydraConfig.get().runtime.output_dir)
    write_run(out, cfg.modality, 2, np.random.default_rng(cfg.seed))


if __name__ == "__main__":
    main()
"""


def test_hydra_calls_the_callback_after_a_real_multirun(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    app = tmp_path / "app.py"
    app.write_text(HYDRA_APP.format(tests=str(Path(__file__).parent)))
    sweep = tmp_path / "sweep"
    cmd = [
        sys.executable,
        str(app),
        "-m",
        "+modality=proximity,tactile",
        "+seed=1",
        f"hydra.sweep.dir={sweep}",
        "hydra.sweep.subdir=${hydra.job.num}_${modality}",
        "+hydra.callbacks.analyze._target_=proxexp.analysis.callback.AnalyzeOnMultirunEnd",
    ]
    done = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert (sweep / "analysis" / "table1.md").is_file(), done.stderr
    table = (sweep / "analysis" / "table1.md").read_text()
    assert "| Proximity |" in table and "| Tactile |" in table
    with (sweep / "jobs.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["run_dir"] for r in rows] == ["0_proximity", "1_tactile"]
    assert "+modality=tactile" in rows[1]["overrides"]
