"""``proxexp show --run DIR --trial N --animate FILE.gif``: a replay of a logged trial."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pandas as pd
import pytest
from cli_fixtures import invoke_show, unframed
from matplotlib.colors import to_rgb
from omegaconf import OmegaConf
from PIL import Image

from proxexp.config import HandConfig, TaskConfig
from proxexp.trial.log import ParticleSnapshots
from proxexp.viz.show import (
    _cloud_note,
    _row_scene,
    frame_rows,
    gif_palette,
    logged_scene,
)
from proxexp.viz.topdown import PARTICLE_COLOR

TICK = 1 / 30


def _write_run(tmp_path, duration_s: float = 2.0):
    """A run folder with one trial: 30 Hz rows, the object sliding right, cloud columns on
    5 Hz control ticks, and particle snapshots at 0.5 s and 1.0 s (above the hand, on the
    white background, so a frame shows whether they are drawn)."""
    run = tmp_path / "run"
    tdir = run / "trials" / "trial_0000"
    tdir.mkdir(parents=True)
    cfg = {
        "hand": OmegaConf.to_container(OmegaConf.structured(HandConfig()), enum_to_str=True),
        "task": asdict(TaskConfig()),
        "modality": {"name": "tactile"},
    }
    (run / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(cfg)))
    rows = []
    n = round(duration_s / TICK) + 1
    for k in range(n):
        t = k * TICK
        control = t >= 0.3
        row = {
            "t_s": t,
            "t_contact_s": t - 0.3 if control else None,
            "phase": "control" if control else "approach",
            "true_x_mm": -45.0 + 20.0 * t,
            "true_y_mm": 45.0,
            "est_x_mm": -44.0 + 20.0 * t if control else None,
            "est_y_mm": 46.0 if control else None,
            "cloud_along_mm": 3.0 if control and k % 6 == 0 else None,
            "cloud_across_mm": 9.0 if control and k % 6 == 0 else None,
            "cloud_split": float(t > 1.0) if control and k % 6 == 0 else None,
        }
        for i in range(6):
            row[f"q{i}_deg"] = row[f"qtrue{i}_deg"] = min(10.0 * t * (i % 3 + 1), 60.0)
        for j in range(8):
            row[f"tof{j}_mm"] = 40 + j
        rows.append(row)
    pd.DataFrame(rows).to_csv(tdir / "steps.csv", index=False)
    np.savez(
        tdir / "particles.npz",
        t_s=np.array([0.5, 1.0]),
        particles_mm=np.stack([np.full((50, 2), [0.0, 140.0]), np.full((50, 2), [20.0, 140.0])]),
        weights=np.full((2, 50), 1 / 50),
    )
    return run


def test_frames_are_one_control_period_apart_with_the_last_row():
    steps = pd.DataFrame({"t_s": np.arange(61) * TICK})
    rows = frame_rows(steps)
    assert rows == list(range(0, 61, 6))
    assert frame_rows(pd.DataFrame({"t_s": np.arange(64) * TICK}))[-1] == 63


def test_each_frame_shows_the_latest_snapshot_never_a_later_one(tmp_path):
    run = _write_run(tmp_path)
    first, _ = logged_scene(run, 0, 0)
    steps = pd.read_csv(run / "trials" / "trial_0000" / "steps.csv")
    snaps = ParticleSnapshots(
        np.array([0.5, 1.0]),
        np.array([np.full((50, 2), -0.06), np.full((50, 2), -0.01)]),
        None,
    )
    tdir = run / "trials" / "trial_0000"
    at = {round(t, 2): k for k, t in enumerate(steps["t_s"])}
    assert _row_scene(steps, at[0.4], first, snaps, tdir, 8).particles is None
    np.testing.assert_allclose(_row_scene(steps, at[0.9], first, snaps, tdir, 8).particles, -0.06)
    np.testing.assert_allclose(_row_scene(steps, at[1.0], first, snaps, tdir, 8).particles, -0.01)
    late = _row_scene(steps, at[1.5], first, snaps, tdir, 8)
    np.testing.assert_allclose(late.object_xy, [(-45.0 + 30.0) * 1e-3, 0.045])
    np.testing.assert_allclose(late.ranges, (40 + np.arange(8)) * 1e-3)


def test_title_names_the_clouds_latest_logged_shape(tmp_path):
    steps = pd.read_csv(_write_run(tmp_path) / "trials" / "trial_0000" / "steps.csv")
    assert _cloud_note(steps, 3) == ""  # before contact: nothing logged yet
    assert "across 9.0 mm, along 3.0 mm, one cluster" in _cloud_note(steps, 20)
    assert "SPLIT" in _cloud_note(steps, 40)


def test_animate_writes_a_gif_replaying_the_trial(tmp_path):
    run = _write_run(tmp_path)
    out = tmp_path / "replay.gif"
    res = invoke_show("--run", str(run), "--trial", "0", "--animate", str(out))
    assert res.exit_code == 0, res.output
    assert "11 frames" in res.output
    gif = Image.open(out)
    assert gif.n_frames == 11  # 2 s at one frame per 0.2 s, both ends included
    frames = []
    for k in range(gif.n_frames):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB"), dtype=float) / 255)
    assert {f.shape for f in frames} == {frames[0].shape}
    # The GIF's fixed palette holds the particles' orange in shades of its own (toward white
    # and toward black); a frame shows particles where its pixels take one of those shades.
    table = np.array(gif_palette().getpalette()[:768], dtype=float).reshape(-1, 3) / 255
    base = np.array(to_rgb(PARTICLE_COLOR))  # #ff8c00: full red, no blue
    lighter = base + (1.0 - base) * table[:, 2:3]  # the shade toward white with that blue
    darker = base * table[:, 0:1]  # the shade toward black with that red
    is_shade = np.all(np.abs(table - lighter) < 0.01, axis=1) & (table[:, 2] < 0.95)
    is_shade |= np.all(np.abs(table - darker) < 0.01, axis=1) & (table[:, 0] > 0.3)
    shades = table[is_shade]
    assert len(shades) >= 12

    def particle_pixels(img):
        return int(np.sum(np.any(np.all(np.abs(img[:, :, None] - shades) < 1e-3, axis=-1), -1)))

    counts = [particle_pixels(f) for f in frames]
    assert counts[:3] == [0, 0, 0]  # frames at 0, 0.2, 0.4 s: before the first snapshot
    assert min(counts[3:]) > 0  # every later frame shows the cloud, in the same colour
    assert np.abs(frames[0] - frames[-1]).mean() > 0.001  # the hand and object moved


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--animate", "x.gif"], "needs --run"),
        (["--run", "RUN", "--animate", "x.png"], "must end in .gif"),
        (["--run", "RUN", "--trial", "4", "--animate", "x.gif"], "no trials/trial_0004/steps.csv"),
    ],
)
def test_bad_animate_input_exits_2_naming_the_problem(args, message, tmp_path):
    run = _write_run(tmp_path)
    args = [
        str(run) if a == "RUN" else str(tmp_path / a) if a.startswith("x.") else a for a in args
    ]
    res = invoke_show(*args)
    assert res.exit_code == 2
    assert message in unframed(res.output)
