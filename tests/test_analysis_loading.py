"""Loading tolerates partial and corrupted results: each problem is named, the rest is used."""

from __future__ import annotations

import io
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from analysis_fixtures import turn_into_box, write_run, write_sweep
from rich.console import Console

from proxexp.analysis import AnalysisError, NoResultsError, analyze, default_target
from proxexp.analysis.loading import load_results

N = 4  # trials per modality


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    return write_sweep(tmp_path_factory.mktemp("pristine") / "sweep", n_trials=N, seed=5)


@pytest.fixture
def sweep(pristine, tmp_path) -> Path:
    return Path(shutil.copytree(pristine, tmp_path / "sweep"))


def counts(results) -> dict[str, int]:
    out: dict[str, int] = {}
    for t in results.trials:
        out[t.modality] = out.get(t.modality, 0) + 1
    return out


def reasons(results, path: Path) -> list[str]:
    return [p.reason for p in results.problems if p.path == path]


def test_pristine_sweep_has_no_problems(sweep):
    results = load_results([sweep])
    assert results.problems == []
    assert counts(results) == {"proximity": N, "tactile": N, "fiducial": N}
    filters = [t for t in results.trials if t.modality != "fiducial"]
    assert all(t.pose_err is not None and len(t.pose_err) > 10 for t in filters)
    assert all(t.pose_err is None for t in results.trials if t.modality == "fiducial")


def test_logged_pose_errors_agree_with_the_trial_summary(sweep):
    trial = next(t for t in load_results([sweep]).trials if t.modality == "tactile")
    assert trial.pose_err.mean() == pytest.approx(trial.avg_pose_err, rel=1e-3)
    assert trial.pose_err_t[0] == pytest.approx(0.0)


def test_a_cylinders_trials_carry_no_orientation_error(sweep):
    assert all(t.theta_err is None for t in load_results([sweep]).trials)


def test_a_boxs_logged_orientation_errors_agree_with_the_trial_summary(tmp_path):
    rng = np.random.default_rng(4)
    for modality in ("proximity", "fiducial"):
        turn_into_box(write_run(tmp_path / modality, modality, 2, rng), rng)
    results = load_results([tmp_path])
    assert results.problems == []
    for trial in results.trials:
        if trial.modality == "fiducial":  # no estimate, so no error to draw
            assert trial.theta_err is None and trial.theta_err_t is None
            continue
        assert trial.theta_err_t[0] == pytest.approx(0.0)
        assert len(trial.theta_err) == len(trial.pose_err)
        # The absolute error (the log's is signed), whose mean trials.csv reports.
        assert (trial.theta_err >= 0).all()
        assert trial.theta_err.mean() == pytest.approx(trial.avg_theta_err, rel=1e-6)


def test_truncated_row_is_reported_and_recovered_from_summary_json(sweep):
    table = sweep / "0_proximity" / "trials.csv"
    text = table.read_text()
    table.write_text(text[: len(text) - 25])  # cut the last row mid-way, as a crash would
    results = load_results([sweep])
    msgs = reasons(results, table)
    assert any("line 5 has" in m and "truncated" in m for m in msgs), msgs
    folder = sweep / "0_proximity" / "trials" / "trial_0003"
    assert any("summary.json" in m for m in reasons(results, folder))
    assert counts(results)["proximity"] == N  # nothing lost


def test_truncated_row_without_summary_loses_only_that_trial(sweep):
    run = sweep / "1_tactile"
    text = (run / "trials.csv").read_text()
    (run / "trials.csv").write_text(text[: len(text) - 25])
    (run / "trials" / "trial_0003" / "summary.json").unlink()
    results = load_results([sweep])
    assert counts(results) == {"proximity": N, "tactile": N - 1, "fiducial": N}
    assert reasons(results, run / "trials" / "trial_0003" / "summary.json")


@pytest.mark.parametrize(
    ("content", "why"),
    [
        (b"\x00\xff\xfe binary junk\n", "unreadable (UnicodeDecodeError"),
        (b"trial,seed,modality\n0,1,fiducial\n", "missing column(s) success, goal_dist_mm"),
        (b"", "empty (no header)"),
    ],
)
def test_unusable_trials_csv_falls_back_to_summaries(sweep, content, why):
    table = sweep / "2_fiducial" / "trials.csv"
    table.write_bytes(content)
    results = load_results([sweep])
    assert any(why in m for m in reasons(results, table)), reasons(results, table)
    assert counts(results)["fiducial"] == N


def test_bad_values_in_a_row_are_named_and_skipped(sweep):
    table = sweep / "0_proximity" / "trials.csv"
    lines = table.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[2].split(",")
    cells[header.index("goal_dist_mm")] = "twelve"
    lines[2] = ",".join(cells)
    table.write_text("\n".join(lines) + "\n")
    (sweep / "0_proximity" / "trials" / "trial_0001" / "summary.json").unlink()
    results = load_results([sweep])
    assert any("line 3" in m and "twelve" in m for m in reasons(results, table))
    assert counts(results)["proximity"] == N - 1


def test_listed_trial_without_folder_keeps_its_row_but_not_its_curve(sweep):
    folder = sweep / "1_tactile" / "trials" / "trial_0002"
    shutil.rmtree(folder)
    results = load_results([sweep])
    assert any(
        "listed in trials.csv but its folder is missing" in m for m in reasons(results, folder)
    )
    tactile = [t for t in results.trials if t.modality == "tactile"]
    assert len(tactile) == N  # Table I still counts it
    missing = next(t for t in tactile if t.trial == 2)
    assert missing.trial_dir is None and missing.pose_err is None


def test_missing_and_empty_steps_csv_are_named(sweep):
    gone = sweep / "0_proximity" / "trials" / "trial_0000" / "steps.csv"
    gone.unlink()
    empty = sweep / "0_proximity" / "trials" / "trial_0001" / "steps.csv"
    empty.write_text(empty.read_text().splitlines()[0] + "\n")
    blank = sweep / "0_proximity" / "trials" / "trial_0002" / "steps.csv"
    blank.write_text("")
    results = load_results([sweep])
    assert any("missing" in m for m in reasons(results, gone))
    assert any("no rows" in m for m in reasons(results, empty))
    assert any("empty" in m for m in reasons(results, blank))
    assert counts(results)["proximity"] == N


def test_garbled_line_in_steps_csv_is_skipped_and_named(sweep):
    steps = sweep / "1_tactile" / "trials" / "trial_0000" / "steps.csv"
    lines = steps.read_text().splitlines()
    n_rows = len(lines) - 1
    lines.insert(40, "1,2,3," * 40)  # far more fields than the header
    steps.write_text("\n".join(lines) + "\n")
    results = load_results([sweep])
    assert any("malformed line(s) skipped" in m for m in reasons(results, steps))
    trial = next(t for t in results.trials if t.modality == "tactile" and t.trial == 0)
    # Rows after contact (t_contact_s set), less the garbled line, which also "has" one.
    n_control = sum(1 for line in lines[1:] if line.split(",")[1] != "")
    assert trial.pose_err is not None and len(trial.pose_err) == n_control - 1
    assert n_rows > 40


def test_bad_config_yaml_is_named_and_modality_comes_from_trials_csv(sweep):
    cfg = sweep / "1_tactile" / "config.yaml"
    cfg.write_text("hand: [unclosed\n  : :\n")
    results = load_results([sweep])
    assert any("unreadable YAML" in m for m in reasons(results, cfg))
    run = next(r for r in results.runs if r.path.name == "1_tactile")
    assert run.config is None
    assert counts(results)["tactile"] == N


def test_missing_or_bad_run_json_is_named(sweep):
    (sweep / "0_proximity" / "run.json").unlink()
    (sweep / "1_tactile" / "run.json").write_text("{not json")
    results = load_results([sweep])
    assert any("commit" in m for m in reasons(results, sweep / "0_proximity" / "run.json"))
    assert any("unreadable JSON" in m for m in reasons(results, sweep / "1_tactile" / "run.json"))
    assert counts(results) == {"proximity": N, "tactile": N, "fiducial": N}
    fiducial = next(r for r in results.runs if r.path.name == "2_fiducial")
    assert fiducial.git_commit == "0" * 40


def test_empty_and_in_flight_folders(sweep):
    empty = sweep / "3_proximity"
    (empty / "trials").mkdir(parents=True)
    in_flight = sweep / "0_proximity" / "trials" / ".trial_0009.tmp"
    in_flight.mkdir()
    results = load_results([sweep])
    assert any("missing" in m for m in reasons(results, empty / "trials.csv"))
    assert any("never finished" in m for m in reasons(results, in_flight))
    assert empty in results.scanned and empty not in [r.path for r in results.runs]


def test_aborted_trials_are_left_out_and_named(sweep):
    table = sweep / "2_fiducial" / "trials.csv"
    table.write_text(table.read_text().replace(",ok\n", ",aborted\n", 1))
    results = load_results([sweep])
    assert any("aborted" in m for m in reasons(results, table))
    assert counts(results)["fiducial"] == N - 1


def test_nothing_usable_raises_naming_the_files(tmp_path):
    bad = tmp_path / "bad_run"
    (bad / "trials").mkdir(parents=True)
    (bad / "trials.csv").write_text("trial,success\n")  # no goal_dist_mm column
    with pytest.raises(NoResultsError) as err:
        load_results([bad, tmp_path / "nowhere"])
    message = str(err.value)
    assert "trials.csv: missing column(s) goal_dist_mm" in message
    assert "nowhere: does not exist" in message
    assert isinstance(err.value, AnalysisError)  # what the CLI turns into exit code 2


def test_analyze_on_corrupted_sweep_reports_and_still_writes_everything(sweep):
    table = sweep / "0_proximity" / "trials.csv"
    table.write_text(table.read_text()[:-25])
    (sweep / "0_proximity" / "trials" / "trial_0003" / "summary.json").unlink()
    shutil.rmtree(sweep / "1_tactile" / "trials" / "trial_0001")
    buffer = io.StringIO()
    result = analyze([sweep], console=Console(file=buffer, width=200))
    out = sweep / "analysis"
    assert result.out_dir == out
    for name in ("table1.md", "table1.csv", "table1.tex", "stats.csv", "stats.md", "fig5.png",
                 "fig5.pdf", "fig6.png", "fig6.pdf", "report.md"):  # fmt: skip
        assert (out / name).is_file(), name
    for modality in ("proximity", "tactile", "fiducial"):
        assert (out / f"fig4_{modality}.png").is_file()
    printed = buffer.getvalue()
    assert "trials.csv: line 5 has" in printed
    assert "trial_0001: trial 1 is listed in trials.csv but its folder is missing" in printed
    report = (out / "report.md").read_text()
    assert "## Problems found" in report and "truncated or corrupted" in report
    table1_md = (out / "table1.md").read_text()
    assert re.search(rf"\| Proximity \| [^|]+ \| \d/{N - 1} [\[|]", table1_md), table1_md
    assert re.search(rf"\| Tactile \| [^|]+ \| \d/{N} [\[|]", table1_md), table1_md
    assert (
        f"`{sweep / '0_proximity'}` (proximity: {N - 1}; backend sim; commit {'0' * 40}" in report
    )
    assert "| Proximity | ours (sim) |" in report


def test_the_same_simulated_trials_twice_are_flagged(sweep, tmp_path):
    copy = Path(shutil.copytree(sweep / "1_tactile", tmp_path / "elsewhere" / "1_tactile"))
    results = load_results([sweep, copy])
    assert counts(results)["tactile"] == 2 * N  # kept: analysis cannot know which is meant
    assert any(f"{N} simulated trial(s) repeat" in m for m in reasons(results, copy))
    assert not reasons(results, sweep / "1_tactile")


def test_several_paths_write_to_their_common_parent(tmp_path, pristine):
    import numpy as np

    a = write_run(tmp_path / "a" / "run", "proximity", 3, np.random.default_rng(1))
    b = write_run(tmp_path / "b" / "run", "tactile", 3, np.random.default_rng(2))
    result = analyze([a, b, a], console=Console(file=io.StringIO()))
    assert result.out_dir == tmp_path.resolve() / "analysis"
    assert len(result.results.runs) == 2  # the repeated path is read once


def test_default_target_prefers_the_newest_sweep(tmp_path):
    import numpy as np

    root = tmp_path / "results"
    with pytest.raises(NoResultsError, match="no sweep"):
        default_target(root)
    old_run = write_run(root / "2026-01-01" / "10-00-00_proximity", "proximity", 1,
                        np.random.default_rng(0))  # fmt: skip
    assert default_target(root) == old_run
    first = write_sweep(root / "sweeps" / "first", n_trials=1, modalities=("tactile",))
    second = write_sweep(root / "sweeps" / "second", n_trials=1, modalities=("tactile",))
    (root / "sweeps" / "empty").mkdir()
    stamp = (first / "0_tactile" / "trials.csv").stat().st_mtime
    os.utime(first / "0_tactile" / "trials.csv", (stamp + 100, stamp + 100))
    assert default_target(root) == first  # newest results, not newest name
    os.utime(second / "0_tactile" / "trials.csv", (stamp + 200, stamp + 200))
    assert default_target(root) == second
    newer_run = write_run(root / "2026-01-02" / "10-00-00_tactile", "tactile", 1,
                          np.random.default_rng(0))  # fmt: skip
    assert default_target(root) == second  # a sweep wins over any single run
    shutil.rmtree(root / "sweeps")
    os.utime(newer_run / "trials.csv", (stamp + 300, stamp + 300))
    assert default_target(root) == newer_run


def test_a_steps_csv_one_row_short_of_the_trial_is_named_and_not_drawn(sweep):
    steps = sweep / "1_tactile" / "trials" / "trial_0002" / "steps.csv"
    lines = steps.read_text().splitlines(keepends=True)
    steps.write_text("".join(lines[:-1]))  # cut at a line end: only the trial's time tells
    results = load_results([sweep])
    (why,) = reasons(results, steps)
    last = float(lines[-2].split(",")[1])
    assert why.startswith(f"cut short: it ends {last:.2f} s after first contact, the trial ran")
    assert "left out of the figures" in why
    trial = next(t for t in results.trials if t.modality == "tactile" and t.trial == 2)
    assert trial.pose_err is None and not trial.steps_usable
    assert counts(results)["tactile"] == N  # its Table I row still counts


def test_a_steps_csv_cut_mid_line_is_named_and_not_drawn(sweep):
    steps = sweep / "0_proximity" / "trials" / "trial_0001" / "steps.csv"
    steps.write_bytes(steps.read_bytes()[:-7])
    results = load_results([sweep])
    assert reasons(results, steps) == [
        "cut short: its last line has no line end (the file stops mid-line); "
        "left out of the figures"
    ]
    trial = next(t for t in results.trials if t.modality == "proximity" and t.trial == 1)
    assert trial.pose_err is None


def test_without_control_time_only_a_partial_line_shows_a_cut(sweep):
    # trials.csv from before control_time_s was written: a cut at a line end cannot be seen.
    run = sweep / "0_proximity"
    table = run / "trials.csv"
    table.write_text(table.read_text().replace("control_time_s", "control_time_old"))
    for n in range(N):
        (run / "trials" / f"trial_{n:04d}" / "summary.json").unlink()
    whole_cut = run / "trials" / "trial_0000" / "steps.csv"
    whole_cut.write_text("".join(whole_cut.read_text().splitlines(keepends=True)[:-3]))
    mid_cut = run / "trials" / "trial_0001" / "steps.csv"
    mid_cut.write_bytes(mid_cut.read_bytes()[:-3])
    results = load_results([sweep])
    assert reasons(results, whole_cut) == []
    assert "no line end" in reasons(results, mid_cut)[0]


def test_figures_leave_out_a_log_cut_short(sweep):
    from proxexp.analysis.figures import figure6, representative_trial

    tactile = [t for t in load_results([sweep]).trials if t.modality == "tactile"]
    chosen = representative_trial(tactile)
    steps = chosen.steps_path
    steps.write_text("".join(steps.read_text().splitlines(keepends=True)[:-20]))
    results = load_results([sweep])
    tactile = [t for t in results.trials if t.modality == "tactile"]
    again = representative_trial(tactile)
    assert again is not None and again.trial != chosen.trial  # Fig. 4 shows a whole trial
    _, art = figure6(results)
    assert int(art.tracks["tactile"].count.max()) == N - 1  # Fig. 6 rests on whole logs
    result = analyze([sweep], console=Console(file=io.StringIO()))
    where = f"1_tactile/trials/trial_{chosen.trial:04d}/steps.csv`: cut short: it ends"
    assert where in (result.out_dir / "report.md").read_text()


def test_report_names_each_runs_commit_and_library_versions(sweep, tmp_path):
    versions = {"python": "3.11.9", "numpy": "2.4.6", "pybullet": "3.2.7", "filterpy": None}
    for name, commit, numpy in [("0_proximity", "a" * 40, "2.4.6"), ("1_tactile", None, "1.26.4")]:
        path = sweep / name / "run.json"
        info = json.loads(path.read_text())
        info.update(git_commit=commit, git_dirty=None, versions={**versions, "numpy": numpy})
        path.write_text(json.dumps(info))
    analyze([sweep], out_dir=tmp_path / "out", console=Console(file=io.StringIO()))
    report = (tmp_path / "out" / "report.md").read_text()
    folders = report.split("## Folders analysed")[1]
    assert f"commit {'a' * 40}" in folders
    assert "no git checkout recorded" in folders  # a wheel's null, never "commit None"
    assert "None" not in folders.split("## Library versions")[0]
    section = report.split("## Library versions")[1]
    assert "different library versions" in section
    assert "numpy 2.4.6, pybullet 3.2.7, filterpy not installed: `0_proximity`" in section
    assert "numpy 1.26.4" in section and "`1_tactile`" in section
    assert "not recorded" in section and "`2_fiducial`" in section  # the fixture's old run.json


def test_runs_saved_under_the_hands_old_name_pool_with_its_new_name(sweep):
    # One job saved before hand=paper became hand=pinning (decision 0022), the others after:
    # one hand, so one condition, read under its new name.
    config = sweep / "0_proximity" / "config.yaml"
    config.write_text(config.read_text().replace("name: pinning", "name: paper", 1))
    results = load_results([sweep])
    assert {t.group for t in results.trials} == {"proximity", "tactile", "fiducial"}
    assert all(run.config.hand.name == "pinning" for run in results.runs)
