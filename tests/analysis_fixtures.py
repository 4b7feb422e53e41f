"""Synthetic run and sweep folders in the exact layout of docs/results.md, for analysis tests.

The numbers are plausible (near the paper's Table I) but made up; each trial's row in
``trials.csv`` agrees with its ``steps.csv`` (the average pose error is the mean of the logged
errors from first contact on), so tests can check one against the other.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from proxexp.analysis.dataset import Trial
from proxexp.config import FilterConfig, HandConfig, MPPIConfig, SimBackendConfig, TaskConfig


def finished_trial(
    run_dir: Path,
    i: int,
    modality: str,
    success: bool,
    goal_mm: float,
    exec_s: float,
    pose_mm: float,
) -> Trial:
    """Trial ``i`` (seed ``i``) of ``run_dir`` as loading returns it, built without files;
    ``exec_s`` counts only when it succeeded, as for a loaded trial."""
    return Trial(
        run_dir=run_dir,
        trial=i,
        seed=i,
        modality=modality,
        status="ok",
        success=success,
        goal_dist=goal_mm * 1e-3,
        exec_time=exec_s if success else math.nan,
        avg_pose_err=pose_mm * 1e-3,
        avg_pose_err_fid=math.nan,
    )


TRIALS_COLUMNS = [
    "trial", "seed", "modality", "backend", "controller", "success", "goal_dist_mm",
    "exec_time_s", "avg_pose_err_mm", "avg_pose_err_fid_mm", "final_x_mm", "final_y_mm",
    "control_time_s", "wall_time_s", "status",
]  # fmt: skip
STEPS_COLUMNS = (
    ["t_s", "t_contact_s", "phase", "true_x_mm", "true_y_mm", "fid_x_mm", "fid_y_mm",
     "est_x_mm", "est_y_mm", "est_cov_xx_mm2", "est_cov_xy_mm2", "est_cov_yy_mm2", "ess",
     "pose_err_mm", "pose_err_fid_mm"]
    + [f"q{i}_deg" for i in range(6)]
    + [f"qtrue{i}_deg" for i in range(6)]
    + ["motor0_rad", "motor1_rad", "cmd0_rad", "cmd1_rad", "brake_config"]
    + [f"brake{i}" for i in range(6)]
    + [f"tof{i}_mm" for i in range(8)]
    + ["contact_left", "contact_right"]
)  # fmt: skip

# Per modality: pose error mean/std (mm, None: no filter), success probability, goal distance
# mean/std (mm), exec time mean/std (s) -- roughly the paper's Table I.
PLAUSIBLE = {
    "fiducial": (None, 1.0, (7.3, 3.6), (36.9, 9.1)),
    "proximity": ((2.7, 0.4), 1.0, (7.8, 1.3), (40.0, 10.0)),
    "tactile": ((5.5, 1.6), 0.5, (11.2, 3.6), (48.6, 10.0)),
}
TICK_S = 1.0 / 30.0
ENCODER_COUNT_DEG = 360.0 / 4096
APPROACH_S = 0.5


def write_config(run_dir: Path, modality: str, config: dict | None = None) -> None:
    """A resolved config.yaml as the runner writes it (every default filled in).

    Args:
        run_dir: the run folder.
        modality: the run's modality (ignored when ``config`` is given).
        config: a resolved config to write as it is (for instance one composed from an
            experiment's overrides); None: the schemas' defaults.
    """
    if config is not None:
        OmegaConf.save(OmegaConf.create(config), run_dir / "config.yaml")
        return
    cfg = {
        "hand": asdict(HandConfig()),
        "backend": asdict(SimBackendConfig()),
        "task": asdict(TaskConfig()),
        "modality": {
            "name": modality,
            "estimator": "fiducial" if modality == "fiducial" else "particle_filter",
            "truncate_mm": 18.0 if modality == "tactile" else None,
        },
        "filter": asdict(FilterConfig()),
        "controller": asdict(MPPIConfig()),
        "trials": 0,
        "seed": 0,
    }
    OmegaConf.save(OmegaConf.create(cfg), run_dir / "config.yaml")


def write_trial(
    run_dir: Path,
    trial: int,
    modality: str,
    rng: np.random.Generator,
    control_s: float = 3.0,
    mean_err_mm: float | None = 3.0,
) -> dict:
    """Write ``trials/trial_NNNN/`` (steps.csv, summary.json, particles.npz for filters).

    Args:
        run_dir: the run folder.
        trial: trial number.
        modality: its modality.
        rng: source of every made-up number.
        control_s: simulated seconds of control after first contact.
        mean_err_mm: typical pose error (None: fiducial, no estimate).

    Returns:
        The trial's row of trials.csv (strings as the runner writes them, mm and s).
    """
    folder = run_dir / "trials" / f"trial_{trial:04d}"
    folder.mkdir(parents=True)
    n_approach = int(round(APPROACH_S / TICK_S))
    n_control = int(round(control_s / TICK_S))
    t = np.arange(n_approach + n_control) * TICK_S
    start = np.array([-45.0, 45.0]) + rng.normal(0.0, 2.0, 2)
    goal = np.array([45.0, 45.0])
    frac = np.clip((t - APPROACH_S) / control_s, 0.0, 1.0)[:, None]
    end = goal + rng.normal(0.0, 5.0, 2)
    true = start + frac * (end - start)
    has_filter = mean_err_mm is not None
    rows = []
    errs = []
    for k, tk in enumerate(t):
        in_control = k >= n_approach
        row = {c: "" for c in STEPS_COLUMNS}
        row.update(t_s=f"{tk:.4f}", phase="control" if in_control else "approach")
        row.update(true_x_mm=f"{true[k, 0]:.3f}", true_y_mm=f"{true[k, 1]:.3f}")
        fid = true[k] + rng.normal(0.0, 0.5, 2)
        row.update(fid_x_mm=f"{fid[0]:.3f}", fid_y_mm=f"{fid[1]:.3f}")
        if in_control:
            row["t_contact_s"] = f"{tk - APPROACH_S:.4f}"
        if has_filter:
            # The error shrinks after contact, as a filter converging would.
            scale = mean_err_mm * (1.5 - 0.8 * frac[k, 0])
            est = true[k] + rng.normal(0.0, scale / np.sqrt(2), 2)
            err = float(np.linalg.norm(est - true[k]))
            row.update(est_x_mm=f"{est[0]:.3f}", est_y_mm=f"{est[1]:.3f}")
            row.update(est_cov_xx_mm2="4.0", est_cov_xy_mm2="0.1", est_cov_yy_mm2="4.0")
            row.update(ess="600.0", pose_err_mm=f"{err:.4f}")
            row["pose_err_fid_mm"] = f"{float(np.linalg.norm(est - fid)):.4f}"
            if in_control:
                errs.append(float(f"{err:.4f}"))
        q = np.full(6, 20.0 * min(1.0, tk / APPROACH_S)) + frac[k, 0] * np.array(
            [10, 5, 0, -10, -5, 0]
        )
        encoders = np.round(q / ENCODER_COUNT_DEG) * ENCODER_COUNT_DEG  # 12-bit, as logged
        for i in range(6):
            row[f"q{i}_deg"] = f"{encoders[i]:.3f}"
            row[f"qtrue{i}_deg"] = f"{q[i]:.3f}"
        row.update(motor0_rad="1.0", motor1_rad="1.0", cmd0_rad="1.0", cmd1_rad="1.0")
        row["brake_config"] = str(int(rng.integers(0, 9)) if in_control else -1)
        for i in range(6):
            row[f"brake{i}"] = "1"
        for i in range(8):
            row[f"tof{i}_mm"] = str(int(rng.choice([255, rng.integers(15, 80)])))
        touching = "1" if in_control else "0"
        row.update(contact_left=touching, contact_right=touching)
        rows.append(row)
    with (folder / "steps.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=STEPS_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    if has_filter:
        snaps = np.arange(0.0, control_s, 0.5)
        k_snap = len(snaps)
        idx = np.minimum(n_approach + np.round(snaps / TICK_S).astype(int), len(t) - 1)
        particles = true[idx][:, None, :] + rng.normal(0.0, mean_err_mm, (k_snap, 50, 2))
        weights = np.full((k_snap, 50), 1.0 / 50)
        np.savez(folder / "particles.npz", t_s=t[idx], particles_mm=particles, weights=weights)

    _, p_success, (gd_mean, gd_std), (et_mean, et_std) = PLAUSIBLE.get(
        modality, PLAUSIBLE["proximity"]
    )
    success = bool(rng.random() < p_success)
    summary = {
        "trial": trial,
        "seed": 1000 + trial,
        "modality": modality,
        "backend": "sim",
        "controller": "mppi",
        "success": int(success),
        "goal_dist_mm": round(abs(rng.normal(gd_mean, gd_std)), 3),
        "exec_time_s": round(max(1.0, rng.normal(et_mean, et_std)), 3) if success else None,
        "avg_pose_err_mm": round(float(np.mean(errs)), 4) if has_filter else None,
        "avg_pose_err_fid_mm": round(float(np.mean(errs)) + 0.1, 4) if has_filter else None,
        "final_x_mm": round(float(true[-1, 0]), 3),
        "final_y_mm": round(float(true[-1, 1]), 3),
        # As the runner logs it: the last row is the trial's end.
        "control_time_s": round(float(t[-1] - APPROACH_S), 4),
        "wall_time_s": 1.0,
        "status": "ok",
    }
    (folder / "summary.json").write_text(json.dumps(summary))
    return {k: "" if v is None else str(v) for k, v in summary.items()}


def write_trials_csv(run_dir: Path, rows: list[dict]) -> None:
    with (run_dir / "trials.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=TRIALS_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)


def write_run(
    run_dir: Path,
    modality: str,
    n_trials: int,
    rng: np.random.Generator,
    control_s: tuple[float, float] = (2.0, 4.0),
    config: dict | None = None,
) -> Path:
    """A complete run folder of ``n_trials`` trials of one modality.

    Trials last a random time in ``control_s`` after first contact, so their logs differ in
    length as real ones do. ``config``: as in :func:`write_config`.
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    write_config(run_dir, modality, config)
    (run_dir / "run.json").write_text(
        json.dumps(
            {
                "git_commit": "0" * 40,
                "proxexp_version": "0.1.0",
                "started_utc": "2026-01-01T00:00:00Z",
                "overrides": [f"modality={modality}"],
            }
        )
    )
    pose = PLAUSIBLE.get(modality, PLAUSIBLE["proximity"])[0]
    rows = []
    for trial in range(n_trials):
        err = None if pose is None else float(abs(rng.normal(*pose)))
        rows.append(write_trial(run_dir, trial, modality, rng, float(rng.uniform(*control_s)), err))
    write_trials_csv(run_dir, rows)
    return run_dir


def write_sweep(
    sweep_dir: Path,
    n_trials: int = 4,
    seed: int = 0,
    modalities=("proximity", "tactile", "fiducial"),
) -> Path:
    """A sweep folder: one run folder ``<job>_<modality>`` per modality, plus multirun.yaml."""
    rng = np.random.default_rng(seed)
    sweep_dir.mkdir(parents=True, exist_ok=True)
    (sweep_dir / "multirun.yaml").write_text("hydra:\n  mode: MULTIRUN\n")
    for job, modality in enumerate(modalities):
        run_dir = write_run(sweep_dir / f"{job}_{modality}", modality, n_trials, rng)
        hydra_dir = run_dir / ".hydra"
        hydra_dir.mkdir()
        OmegaConf.save(OmegaConf.create([f"modality={modality}"]), hydra_dir / "overrides.yaml")
    return sweep_dir


def turn_into_box(run_dir: Path, rng: np.random.Generator) -> None:
    """Make a written run a box's: its config's object, and the orientations a box's logs
    carry (steps.csv's theta columns, particles.npz's ``theta_deg``, trials.csv's mean error).

    The box turns steadily from 0 to 20 deg over each trial, the estimate a few degrees off;
    ``avg_theta_err_deg`` is the mean of the logged |error| over the control rows.
    """
    cfg = OmegaConf.load(run_dir / "config.yaml")
    cfg.object = {"name": "box", "width_mm": 80.0, "depth_mm": 60.0, "height_mm": 140.0}
    OmegaConf.save(cfg, run_dir / "config.yaml")
    errors = []
    for folder in sorted((run_dir / "trials").glob("trial_*")):
        steps = pd.read_csv(folder / "steps.csv")
        true = np.linspace(0.0, 20.0, len(steps))
        est = np.where(steps["est_x_mm"].notna(), true + rng.normal(0.0, 3.0, len(steps)), np.nan)
        steps["true_theta_deg"] = true
        steps["fid_theta_deg"] = true + rng.normal(0.0, 1.0, len(steps))
        steps["est_theta_deg"] = est
        steps["theta_err_deg"] = est - true
        steps.to_csv(folder / "steps.csv", index=False)
        control = steps[steps["phase"] == "control"]
        errors.append(control["theta_err_deg"].abs().mean())
        particles = folder / "particles.npz"
        if particles.is_file():
            with np.load(particles) as data:
                arrays = dict(data)
            k, n = arrays["weights"].shape
            arrays["theta_deg"] = rng.normal(10.0, 4.0, (k, n))
            np.savez(particles, **arrays)
    trials = pd.read_csv(run_dir / "trials.csv")
    trials.insert(10, "avg_theta_err_deg", errors)
    trials.to_csv(run_dir / "trials.csv", index=False)
