"""Figures drawn from fixture results: the right panels, bars, brackets and lines."""

from __future__ import annotations

import io
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from analysis_fixtures import turn_into_box, write_run, write_sweep

from proxexp.analysis.dataset import Problem, Results, Run, Trial
from proxexp.analysis.figures import (
    STRIP_PANEL_IN,
    figure4_strip,
    figure5,
    figure6,
    representative_trial,
    resample_tracks,
)
from proxexp.analysis.loading import load_results
from proxexp.analysis.stats import pairwise_tests
from proxexp.objects import CylinderConfig, shape_from_config

N = 5


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    sweep = write_sweep(tmp_path_factory.mktemp("figs") / "sweep", n_trials=N, seed=7)
    return load_results([sweep])


def test_fig5_has_three_panels_with_one_bar_per_modality_with_values(results):
    stats = pairwise_tests(results)
    fig, panels = figure5(results, stats)
    assert len(fig.axes) == 3
    assert [p.metric.label for p in panels] == ["Avg. pose error", "Goal dist", "Exec. time"]
    pose, goal, exec_time = panels
    assert pose.groups == ["proximity", "tactile"]  # fiducial has no estimate
    assert len(pose.bars.patches) == 2
    assert len(goal.bars.patches) == 3
    frame = results.frame()
    tactile_goal = frame[frame.modality == "tactile"].goal_dist_m.to_numpy() * 1e3
    assert goal.bars.patches[2].get_height() == pytest.approx(tactile_goal.mean())
    # Error bars are ±1 sample std.
    bar_lines = goal.bars.errorbar.lines[2][0].get_segments()
    low, high = bar_lines[2][:, 1]
    assert high - low == pytest.approx(2 * tactile_goal.std(ddof=1))
    # One bracket per pair (3 pairs: all drawn), labelled with the test's stars.
    expected = stats[stats.metric == "Goal dist"]
    assert sorted(goal.brackets) == sorted(
        zip(expected.group_1, expected.group_2, expected.stars, strict=True)
    )
    assert len(pose.brackets) == 1
    texts = {t.get_text() for t in goal.ax.texts}
    assert set(expected.stars) <= texts
    assert "[mm]" in goal.ax.get_ylabel() and "[s]" in exec_time.ax.get_ylabel()


@pytest.fixture(scope="module")
def box_results(tmp_path_factory):
    """A box's sweep: every modality's run with the orientation columns a box logs."""
    sweep = write_sweep(tmp_path_factory.mktemp("box") / "sweep", n_trials=N, seed=11)
    rng = np.random.default_rng(12)
    for run in sorted(p for p in sweep.iterdir() if p.is_dir()):
        turn_into_box(run, rng)
    return load_results([sweep])


def logged_theta_errors(results) -> dict[str, np.ndarray]:
    """avg_theta_err_deg of each modality's trials as trials.csv has them."""
    tables = pd.concat(pd.read_csv(run.path / "trials.csv") for run in results.runs)
    return {
        m: rows["avg_theta_err_deg"].dropna().to_numpy() for m, rows in tables.groupby("modality")
    }


def test_fig5_of_a_box_keeps_the_papers_three_panels_and_adds_orientation_as_the_fourth(
    box_results,
):
    stats = pairwise_tests(box_results)
    fig, panels = figure5(box_results, stats)
    assert len(fig.axes) == 4
    assert [p.metric.label for p in panels] == [
        "Avg. pose error",
        "Goal dist",
        "Exec. time",
        "Avg. orientation error",
    ]
    theta = panels[3]
    assert theta.ax.get_title() == "d) Avg. orientation error"
    assert theta.ax.get_ylabel() == "Avg. orientation error [deg]"
    assert theta.groups == ["proximity", "tactile"]  # fiducial has no estimate
    logged = logged_theta_errors(box_results)
    assert len(logged["fiducial"]) == 0
    heights = [bar.get_height() for bar in theta.bars.patches]
    assert heights == pytest.approx([logged["proximity"].mean(), logged["tactile"].mean()])
    low, high = theta.bars.errorbar.lines[2][0].get_segments()[1][:, 1]
    assert high - low == pytest.approx(2 * logged["tactile"].std(ddof=1))
    expected = stats[stats.metric == "Avg. orientation error"]
    (row,) = expected.itertuples()  # proximity against tactile
    assert theta.brackets == [(row.group_1, row.group_2, row.stars)]
    assert row.stars in {t.get_text() for t in theta.ax.texts}
    assert [p.ax.get_title()[:2] for p in panels] == ["a)", "b)", "c)", "d)"]


def test_fig5_of_a_cylinder_has_no_orientation_panel(results):
    fig, panels = figure5(results, pairwise_tests(results))
    assert len(fig.axes) == 3
    assert all("orientation" not in ax.get_title() + ax.get_ylabel() for ax in fig.axes)


def test_fig5_drops_non_significant_brackets_when_crowded(results):
    stats = pairwise_tests(results)
    _, panels = figure5(results, stats, all_brackets_up_to=0)
    for panel in panels:
        assert all(stars not in ("n.s.", "n/a") for _, _, stars in panel.brackets)
    goal_rows = stats[stats.metric == "Goal dist"]
    assert len(panels[1].brackets) == int((goal_rows.p < 0.05).sum())


def trial_with_track(t: np.ndarray, err: np.ndarray) -> Trial:
    nan = math.nan
    trial = Trial(Path("r"), 0, 0, "proximity", "ok", True, 0.0, 1.0, nan, nan)
    trial.pose_err_t, trial.pose_err = t, err
    return trial


def test_resampling_handles_trials_of_different_lengths():
    short = trial_with_track(np.array([0.0, 1.0]), np.array([0.002, 0.004]))
    long = trial_with_track(np.array([0.0, 2.0]), np.array([0.004, 0.004]))
    track = resample_tracks([short, long], dt=0.5)
    np.testing.assert_allclose(track.t, [0.0, 0.5, 1.0, 1.5, 2.0])
    np.testing.assert_array_equal(track.count, [2, 2, 2, 1, 1])
    # At 0.5 s: short is at 0.003 (interpolated), long at 0.004.
    np.testing.assert_allclose(track.mean, [0.003, 0.0035, 0.004, 0.004, 0.004])
    assert track.std[1] == pytest.approx(np.std([0.003, 0.004], ddof=1))
    assert np.isnan(track.std[3:]).all()  # one trial left: no spread to show
    assert resample_tracks([trial_with_track(np.array([]), np.array([]))], 0.1) is None
    # The grid starts at the earliest logged error (the first estimate follows contact).
    late = trial_with_track(np.array([0.1, 0.3]), np.array([0.001, 0.003]))
    later = trial_with_track(np.array([0.2, 0.3]), np.array([0.002, 0.002]))
    track = resample_tracks([late, later], dt=0.1)
    np.testing.assert_allclose(track.t, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(track.count, [1, 2, 2])


def test_fig6_has_one_line_per_filter_modality(results):
    fig, art = figure6(results)
    assert sorted(art.lines) == ["proximity", "tactile"]
    assert len(art.ax.get_lines()) == 2
    assert len(art.bands) == 2 and len(art.counts) == 2
    assert art.ax.get_legend() is not None
    assert "first contact" in art.count_ax.get_xlabel() and "[mm]" in art.ax.get_ylabel()
    # The plotted mean is the track in mm, and every trial starts at first contact.
    track = art.tracks["tactile"]
    np.testing.assert_allclose(art.lines["tactile"].get_ydata(), track.mean * 1e3)
    assert track.count[0] == N


def test_fig6_of_a_cylinder_has_no_orientation_panel(results):
    fig, art = figure6(results)
    assert len(fig.axes) == 2 and art.theta_ax is None and art.theta_lines == {}


def test_fig6_of_a_box_draws_its_orientation_error_between_pose_error_and_count(box_results):
    fig, art = figure6(box_results)
    assert fig.axes == [art.ax, art.theta_ax, art.count_ax]  # top to bottom
    assert "[deg]" in art.theta_ax.get_ylabel()
    assert "Orientation error over time" in art.theta_ax.get_title()
    assert sorted(art.theta_lines) == ["proximity", "tactile"]  # fiducial has no estimate
    assert len(art.theta_ax.get_lines()) == 2 and len(art.theta_bands) == 2
    for group, line in art.theta_lines.items():
        assert line.get_color() == art.lines[group].get_color()
        track = art.theta_tracks[group]
        np.testing.assert_allclose(line.get_ydata(), np.degrees(track.mean))
    # At first contact every trial runs: the line is the mean |theta_err_deg| of their
    # first control rows, as steps.csv has them (degrees, not radians).
    first = [
        abs(pd.read_csv(t.steps_path).query("phase == 'control'").theta_err_deg.iloc[0])
        for t in box_results.trials
        if t.modality == "tactile"
    ]
    line = art.theta_lines["tactile"]
    assert line.get_xdata()[0] == pytest.approx(0.0)
    assert line.get_ydata()[0] == pytest.approx(np.mean(first), rel=1e-6)
    assert art.theta_tracks["tactile"].count[0] == N


def test_fig6_orientation_line_is_the_mean_of_the_trials_series():
    def trial(theta_deg: list[float]) -> Trial:
        t = trial_with_track(np.array([0.0, 1.0]), np.array([0.002, 0.002]))
        t.theta_err_t, t.theta_err = np.array([0.0, 1.0]), np.radians(theta_deg)
        return t

    run = Run(Path("r"), None, [trial([2.0, 4.0]), trial([4.0, 8.0])])
    _, art = figure6(Results([run], [], [Path("r")]), dt=0.5)
    line = art.theta_lines["proximity"]
    np.testing.assert_allclose(line.get_xdata(), [0.0, 0.5, 1.0])
    np.testing.assert_allclose(line.get_ydata(), [3.0, 4.5, 6.0])
    np.testing.assert_allclose(np.degrees(art.theta_tracks["proximity"].std[0]), np.sqrt(2))


def test_fig4_strip_shows_start_contact_and_later_snapshots(results):
    problems: list[Problem] = []
    trials = [t for t in results.trials if t.modality == "tactile"]
    trial = representative_trial(trials)
    errors = sorted(t.avg_pose_err for t in trials)
    assert trial.avg_pose_err == errors[len(errors) // 2]  # the median trial of five
    cfg = next(r.config for r in results.runs if r.path == trial.run_dir)
    fig, strip = figure4_strip(trial, cfg, problems, later=3)
    assert problems == []
    assert len(strip.axes) == 5 and len(strip.scenes) == 5
    assert "start" in strip.axes[0].get_title()
    assert "first contact" in strip.axes[1].get_title()
    assert "end:" in strip.axes[-1].get_title()
    assert strip.times == sorted(strip.times)
    assert strip.scenes[0].particles is None  # before contact the filter has not started
    assert all(s.particles is not None for s in strip.scenes[1:])
    assert all(len(s.beams) == 8 and s.goal is not None for s in strip.scenes)
    assert strip.scenes[-1].legend is not None and strip.scenes[0].legend is None
    # One view for all panels, and the figure only as tall as that view needs (the start's
    # open hand makes it wide and low): no band of blank space above and below.
    (x0, x1), (y0, y1) = strip.axes[0].get_xlim(), strip.axes[0].get_ylim()
    assert all(ax.get_xlim() == (x0, x1) and ax.get_ylim() == (y0, y1) for ax in strip.axes)
    assert (y1 - y0) < 0.7 * (x1 - x0)
    # A panel's height is its width times the view's aspect, plus the titles' and labels'.
    panel_height = STRIP_PANEL_IN * (y1 - y0) / (x1 - x0)
    assert panel_height < fig.get_size_inches()[1] < panel_height + 1.4


def test_fig4_strip_without_particles_file_is_drawn_and_reported(results, tmp_path):
    fiducial = representative_trial([t for t in results.trials if t.modality == "fiducial"])
    cfg = next(r.config for r in results.runs if r.path == fiducial.run_dir)
    problems: list[Problem] = []
    _, strip = figure4_strip(fiducial, cfg, problems)
    assert problems == []  # fiducial trials have no estimate, so no particles are expected
    assert all(s.particles is None for s in strip.scenes)

    proximity = next(t for t in results.trials if t.modality == "proximity")
    cfg = next(r.config for r in results.runs if r.path == proximity.run_dir)
    moved = proximity.trial_dir / "particles.npz"
    backup = tmp_path / "particles.npz"
    moved.rename(backup)
    try:
        _, strip = figure4_strip(proximity, cfg, problems)
    finally:
        backup.rename(moved)
    assert [p.path for p in problems] == [moved]
    assert all(s.particles is None for s in strip.scenes)


def test_a_figure_that_fails_is_a_problem_and_the_rest_is_written(tmp_path, monkeypatch):
    from rich.console import Console

    import proxexp.analysis.figures as figs
    from proxexp.analysis import analyze

    def broken(results, dt=0.1):
        raise RuntimeError("boom")

    monkeypatch.setattr(figs, "figure6", broken)
    sweep = write_sweep(tmp_path / "sweep", n_trials=2, seed=1, modalities=("proximity",))
    result = analyze([sweep], console=Console(file=io.StringIO()))
    assert "fig6" not in result.figures and "fig5" in result.figures
    (problem,) = [p for p in result.problems if p.path.name == "fig6.png"]
    assert "RuntimeError: boom" in problem.reason
    assert (result.out_dir / "table1.md").is_file()
    assert "RuntimeError: boom" in (result.out_dir / "report.md").read_text()


def test_strips_of_an_earlier_analysis_are_replaced_not_left_behind(tmp_path):
    from rich.console import Console

    from proxexp.analysis import analyze

    sweep = write_sweep(tmp_path / "sweep", n_trials=1, seed=1, modalities=("proximity",))
    out = sweep / "analysis"
    out.mkdir()
    (out / "fig4_gone.png").write_text("stale")
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "fig4_keep.png").write_text("not ours")
    analyze([sweep], console=Console(file=io.StringIO()))  # first run: no report.md yet
    assert (out / "fig4_gone.png").exists()
    analyze([sweep], console=Console(file=io.StringIO()))  # a rerun over our own analysis
    assert not (out / "fig4_gone.png").exists()
    assert (out / "fig4_proximity.png").is_file()
    analyze([sweep], out_dir=foreign, console=Console(file=io.StringIO()))
    assert (foreign / "fig4_keep.png").read_text() == "not ours"


def assert_truetype_fonts(pdf: Path) -> None:
    """The PDF embeds its fonts as TrueType (FontFile2) and has no Type 3 font."""
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF")
    assert re.search(rb"/Subtype\s*/Type3", data) is None, f"{pdf.name} has a Type 3 font"
    assert b"/FontFile2" in data, f"{pdf.name} embeds no TrueType font"


def test_every_pdf_of_an_analysis_embeds_truetype_fonts(tmp_path):
    from rich.console import Console

    from proxexp.analysis import analyze

    sweep = write_sweep(tmp_path / "sweep", n_trials=2, seed=3)
    result = analyze([sweep], console=Console(file=io.StringIO()))
    pdfs = sorted(result.out_dir.glob("*.pdf"))
    assert {p.name for p in pdfs} >= {"fig5.pdf", "fig6.pdf", "fig4_proximity.pdf"}
    for pdf in pdfs:
        assert_truetype_fonts(pdf)


def test_proxexp_show_writes_pdfs_with_truetype_fonts(tmp_path):
    # `proxexp show` is the other writer of figures; its PDFs go into papers too.
    from proxexp.config import HandConfig
    from proxexp.hand import HandDescription
    from proxexp.viz.show import Scene, render

    hand = HandDescription.from_config(HandConfig())
    cylinder = shape_from_config(CylinderConfig())
    scene = Scene(np.zeros(6), np.array([-0.045, 0.045]), cylinder, None, None, title="a pose")
    assert_truetype_fonts(render(scene, hand, tmp_path / "show.pdf"))


def test_analysis_leaves_matplotlibs_backend_and_pyplot_alone(tmp_path):
    # In a notebook the user's backend is set before proxexp is imported; analysis must
    # neither switch it nor leave figures in pyplot's list (a notebook would show them).
    sweep = write_sweep(tmp_path / "sweep", n_trials=1, seed=2, modalities=("proximity",))
    code = f"""
import io, sys
import matplotlib
matplotlib.use("svg")
import proxexp.analysis.figures
from proxexp.analysis import analyze
from rich.console import Console
print(matplotlib.get_backend())
analyze([{str(sweep)!r}], console=Console(file=io.StringIO()))
print(matplotlib.get_backend())
pyplot = sys.modules.get("matplotlib.pyplot")
print(pyplot.get_fignums() if pyplot else [])
"""
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split("\n")[:3] == ["svg", "svg", "[]"]


def _drawn(art) -> dict:
    """What a top-down scene put on the page, as numbers (mm)."""
    return {
        "links": [p.get_xy() for p in art.links],
        "fingertips": [c.center for c in art.fingertips],
        "beams": [b.get_xydata() for b in art.beams],
        "objects": [c.center for c in art.objects],
        "goal": None if art.goal is None else art.goal.center,
        "particles": None if art.particles is None else art.particles.get_offsets(),
    }


def test_fig4_and_show_run_draw_the_same_frame_from_one_log(results):
    """One reader of a logged row (proxexp.trial.log.logged_step) for both pictures: the hand
    at its exact joint angles, the true object and the latest particle snapshot."""
    import pandas as pd
    from matplotlib.figure import Figure

    from proxexp.viz.show import draw_scene_of, logged_scene

    trial = representative_trial([t for t in results.trials if t.modality == "proximity"])
    cfg = next(r.config for r in results.runs if r.path == trial.run_dir)
    problems: list[Problem] = []
    _, strip = figure4_strip(trial, cfg, problems)
    assert problems == []
    steps = pd.read_csv(trial.steps_path)
    q_cols = [f"q{j}_deg" for j in range(6)]
    true_cols = [f"qtrue{j}_deg" for j in range(6)]
    for row, fig4 in zip(strip.rows, strip.scenes, strict=True):
        scene, hand = logged_scene(trial.run_dir, trial.trial, row)
        # The fixture's encoders read other angles than the exact ones: the test can tell.
        if row:
            assert not np.array_equal(steps.loc[row, q_cols], steps.loc[row, true_cols])
        np.testing.assert_allclose(scene.q, np.radians(steps.loc[row, true_cols].to_numpy(float)))
        shown = _drawn(draw_scene_of(Figure().add_subplot(), hand, scene, ""))
        drawn = _drawn(fig4)
        assert (shown["particles"] is None) == (drawn["particles"] is None)
        for key, value in shown.items():
            if value is not None:
                np.testing.assert_allclose(np.asarray(drawn[key]), np.asarray(value), err_msg=key)
    assert sum(s.particles is not None for s in strip.scenes) >= 2


def test_fig4_of_a_box_draws_it_and_its_estimate_at_their_logged_orientations(tmp_path):
    import pandas as pd

    from proxexp.objects import Box

    run = write_run(tmp_path / "box", "proximity", 3, np.random.default_rng(2))
    turn_into_box(run, np.random.default_rng(3))
    results = load_results([run])
    trial = representative_trial(results.trials)
    problems: list[Problem] = []
    fig, strip = figure4_strip(trial, results.runs[0].config, problems)
    assert problems == []
    box = Box(width=0.08, depth=0.06, height=0.14)
    steps = pd.read_csv(trial.steps_path)
    for row, art in zip(strip.rows, strip.scenes, strict=True):
        r = steps.loc[row]
        truth = art.objects[0]
        xy = np.array([r.true_x_mm, r.true_y_mm]) * 1e-3
        expected = box.outline(xy, math.radians(r.true_theta_deg)) * 1e3
        np.testing.assert_allclose(truth.get_xy()[:4], expected, atol=1e-9)
        if math.isfinite(r.est_theta_deg):
            est_xy = np.array([r.est_x_mm, r.est_y_mm]) * 1e-3
            expected = box.outline(est_xy, math.radians(r.est_theta_deg)) * 1e3
            np.testing.assert_allclose(art.objects[1].get_xy()[:4], expected, atol=1e-9)
        assert (len(art.hypotheses) > 0) == (art.particles is not None)
    assert sum(len(art.hypotheses) > 0 for art in strip.scenes) >= 2
    degrees = math.degrees(trial.avg_theta_err)
    assert f"avg orientation error {degrees:.1f} deg" in fig._suptitle.get_text()


def test_the_report_captions_fig6_with_the_orientation_only_for_a_box(tmp_path):
    from rich.console import Console

    from proxexp.analysis import analyze

    captions = {}
    for name in ("cylinder", "box"):
        sweep = write_sweep(tmp_path / name, n_trials=2, seed=3, modalities=("proximity",))
        if name == "box":
            for run in (p for p in sweep.iterdir() if p.is_dir()):
                turn_into_box(run, np.random.default_rng(4))
        result = analyze([sweep], console=Console(file=io.StringIO()))
        report = (result.out_dir / "report.md").read_text()
        (captions[name],) = re.findall(r"\*\*(Fig\. 6:[^*]*)\*\*", report)
    assert "orientation" in captions["box"]
    assert "orientation" not in captions["cylinder"]
    assert captions["cylinder"].startswith("Fig. 6: pose error over time")
