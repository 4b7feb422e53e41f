"""The per-step log of a trial: the fiducial modality's Kalman estimate has its own columns;
a box's orientation, its estimate and their wrapped error are logged, a cylinder's are not."""

import math

import numpy as np
import pandas as pd
import pytest
from cli_fixtures import compose_config

from proxexp.objects import ALIGNED, Box, Cylinder
from proxexp.trial.build import Components
from proxexp.trial.log import StepLog, logged_step, read_particles
from proxexp.trial.trial import run_trial
from proxexp.world import Action, Observation, WorldFault

FID_EST = ["fid_est_x_mm", "fid_est_y_mm", "fid_est_err_mm"]


def _steps(*overrides: str) -> pd.DataFrame:
    cfg = compose_config("controller=scripted", *overrides)
    return run_trial(Components.from_config(cfg), trial=0, seed=0).steps


@pytest.fixture(scope="module")
def fiducial_steps() -> pd.DataFrame:
    return _steps("modality=fiducial", "task.timeout_s=3")


def test_fiducial_trial_logs_the_kalman_estimate_and_its_error_against_truth(fiducial_steps):
    steps = fiducial_steps
    approach = steps[steps["phase"] == "approach"]
    control = steps[steps["phase"] == "control"]
    assert len(control) >= 80
    assert approach[FID_EST].isna().all().all()  # no filter before first contact
    assert control[FID_EST].notna().all().all()
    est = control[["fid_est_x_mm", "fid_est_y_mm"]].to_numpy()
    true = control[["true_x_mm", "true_y_mm"]].to_numpy()
    np.testing.assert_allclose(
        control["fid_est_err_mm"], np.linalg.norm(est - true, axis=1), rtol=0, atol=1e-9
    )
    # The tracker is the reference, not an estimate Table I scores: the filter's columns stay
    # empty, so the pose-error statistics still skip this modality.
    assert control[["est_x_mm", "pose_err_mm", "pose_err_fid_mm"]].isna().all().all()


def test_fiducial_kalman_estimate_is_closer_to_the_truth_than_the_raw_readings(fiducial_steps):
    # Smoothing the 0.5 mm tracker noise is what the filter is for. On the scripted slow push
    # both share the tracker's latency, so the difference is the noise the filter removes (a
    # fast, accelerating push can make the filter lag more than the latency alone).
    control = fiducial_steps[fiducial_steps["phase"] == "control"]
    true = control[["true_x_mm", "true_y_mm"]].to_numpy()
    raw = control[["fid_x_mm", "fid_y_mm"]].to_numpy()
    raw_err = np.linalg.norm(raw - true, axis=1).mean()
    assert control["fid_est_err_mm"].mean() < raw_err


def test_filter_trial_leaves_the_fiducial_estimate_columns_empty():
    steps = _steps("modality=proximity", "task.timeout_s=0.5")
    control = steps[steps["phase"] == "control"]
    assert len(control) > 0
    assert control["est_x_mm"].notna().all()
    assert steps[FID_EST].isna().all().all()


# ------------------------------------------------------------------ orientation (a box)

THETA_COLUMNS = ["true_theta_deg", "fid_theta_deg", "est_theta_deg", "theta_err_deg"]
BOX = Box(width=0.06, depth=0.04, height=0.14)  # a rectangle: theta has a half-turn period


def _observation(true_theta: float, fiducial_theta: float | None) -> Observation:
    return Observation(
        t=1.0,
        joint_angles=np.zeros(6),
        motor_positions=np.zeros(2),
        ranges=np.full(8, 0.255),
        fiducial_xy=np.array([0.0, 0.045]),
        true_xy=np.array([0.0, 0.045]),
        true_joint_angles=np.zeros(6),
        contacts=np.ones(2, dtype=bool),
        true_theta=true_theta,
        fiducial_theta=fiducial_theta,
    )


def _row(shape, obs: Observation, orientation: float | None) -> dict:
    action = Action(np.zeros(2), np.ones(6, dtype=bool))
    estimate = None if orientation is None else obs.true_xy
    return StepLog(shape).add(obs, action, "control", 0.0, 0, estimate, orientation)


def test_box_row_logs_theta_in_degrees_and_the_error_wrapped_to_its_symmetry():
    # 89 deg against -89 deg is 178 deg apart as numbers, but a rectangle half a turn on is the
    # same rectangle: the estimate is 2 deg short of the truth, signed estimate - truth.
    row = _row(BOX, _observation(np.radians(-89.0), np.radians(-88.0)), np.radians(89.0))
    assert row["true_theta_deg"] == pytest.approx(-89.0)
    assert row["fid_theta_deg"] == pytest.approx(-88.0)
    assert row["est_theta_deg"] == pytest.approx(89.0)
    assert row["theta_err_deg"] == pytest.approx(-2.0)
    assert _row(BOX, _observation(0.1, None), 0.1 + np.radians(3.0))["theta_err_deg"] == (
        pytest.approx(3.0)
    )


def test_box_row_without_an_estimate_or_tag_reading_leaves_those_columns_empty():
    row = _row(BOX, _observation(np.radians(5.0), None), None)
    assert row["true_theta_deg"] == pytest.approx(5.0)
    assert all(np.isnan(row[c]) for c in ("fid_theta_deg", "est_theta_deg", "theta_err_deg"))


def test_cylinder_row_has_no_theta_columns():
    row = _row(Cylinder(radius=0.04, height=0.14), _observation(0.0, None), None)
    assert not [c for c in row if "theta" in c]


@pytest.fixture(scope="module")
def box_record():
    cfg = compose_config(
        "controller=scripted", "object=box", "modality=proximity", "task.timeout_s=1"
    )
    components = Components.from_config(cfg)
    return components.shape, run_trial(components, trial=0, seed=0)


def test_box_trial_logs_theta_its_error_and_the_particles_orientations(box_record):
    shape, record = box_record
    steps = record.steps
    approach = steps[steps["phase"] == "approach"]
    control = steps[steps["phase"] == "control"]
    assert approach[["est_theta_deg", "theta_err_deg"]].isna().all().all()
    assert control[["true_theta_deg", "est_theta_deg", "theta_err_deg"]].notna().all().all()
    wrapped = np.degrees(
        shape.orientation_error(
            np.radians(control["est_theta_deg"]), np.radians(control["true_theta_deg"])
        )
    )
    np.testing.assert_allclose(control["theta_err_deg"], wrapped, atol=1e-9)
    summary = record.summary
    assert summary["avg_theta_err_deg"] == pytest.approx(control["theta_err_deg"].abs().mean())
    assert summary["final_theta_deg"] == pytest.approx(steps["true_theta_deg"].iloc[-1])
    theta = record.particles["theta_deg"]
    assert theta.shape == record.particles["particles_mm"].shape[:2]
    # The snapshot at contact holds the filter's spread about the nominal orientation (0).
    assert 0.0 < np.std(theta[0]) < 20.0


def test_cylinder_trial_keeps_no_theta_in_its_log_summary_or_particles():
    cfg = compose_config("controller=scripted", "modality=proximity", "task.timeout_s=0.5")
    record = run_trial(Components.from_config(cfg), trial=0, seed=0)
    assert not [c for c in record.steps.columns if "theta" in c]
    assert not [k for k in record.summary if "theta" in k]
    assert set(record.particles) == {"t_s", "particles_mm", "weights"}


# ------------------------------------------------------------------ reading a box's log back


def _write_particles(path, **extra) -> None:
    t = np.array([1.0, 1.5])
    np.savez(path, t_s=t, particles_mm=np.zeros((2, 3, 2)), weights=np.ones((2, 3)), **extra)


def test_particle_orientations_are_read_back_in_radians(tmp_path):
    _write_particles(tmp_path / "p.npz", theta_deg=np.array([[0.0, 90.0, -45.0]] * 2))
    snapshots = read_particles(tmp_path / "p.npz")
    np.testing.assert_allclose(snapshots.theta[1], np.radians([0.0, 90.0, -45.0]))


def test_particles_without_orientations_still_load(tmp_path):
    _write_particles(tmp_path / "p.npz")  # a cylinder's, or a box's from before theta
    snapshots = read_particles(tmp_path / "p.npz")
    assert snapshots.theta is None and snapshots.particles.shape == (2, 3, 2)


def test_particle_orientations_of_the_wrong_shape_are_refused(tmp_path):
    _write_particles(tmp_path / "p.npz", theta_deg=np.zeros((2, 4)))
    with pytest.raises(ValueError, match=r"theta_deg has shape \(2, 4\), not \(K, N\)"):
        read_particles(tmp_path / "p.npz")


def _logged_row(**theta_columns) -> pd.DataFrame:
    row = {"t_s": 1.5, "t_contact_s": 1.0, "phase": "control", "true_x_mm": 1.0}
    row.update(true_y_mm=45.0, est_x_mm=2.0, est_y_mm=44.0)
    row.update({f"qtrue{j}_deg": 10.0 for j in range(6)})
    row.update({f"tof{j}_mm": 255 for j in range(8)})
    row.update(theta_columns)
    return pd.DataFrame([row])


def test_a_box_step_is_read_with_its_orientations(tmp_path):
    _write_particles(tmp_path / "p.npz", theta_deg=np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]))
    steps = _logged_row(true_theta_deg=30.0, fid_theta_deg=31.0, est_theta_deg=25.0)
    logged = logged_step(steps, 0, 8, read_particles(tmp_path / "p.npz"))
    assert logged.object_theta == pytest.approx(np.radians(30.0))
    assert logged.estimate_theta == pytest.approx(np.radians(25.0))
    np.testing.assert_allclose(logged.particles_theta, np.radians([4.0, 5.0, 6.0]))


def test_a_step_without_truth_takes_the_tags_orientation():
    # The real hand logs no true orientation (NaN): the tracker's reading stands in, as its
    # position does for the truth's.
    logged = logged_step(_logged_row(true_theta_deg=np.nan, fid_theta_deg=12.0), 0, 8)
    assert logged.object_theta == pytest.approx(np.radians(12.0))
    assert logged.estimate_theta is None


def test_a_step_of_an_old_or_cylinder_log_is_drawn_aligned(tmp_path):
    _write_particles(tmp_path / "p.npz")
    logged = logged_step(_logged_row(), 0, 8, read_particles(tmp_path / "p.npz"))
    assert logged.object_theta == ALIGNED
    assert logged.estimate_theta is None and logged.particles_theta is None
    assert logged.particles is not None


def test_a_box_trial_a_fault_ends_reports_where_the_box_was_turned_and_no_theta_error():
    cfg = compose_config("controller=scripted", "object=box", "modality=proximity")
    components = Components.from_config(cfg)
    seen = []

    def fault_a_second_in_once_a_fingertip_touches(obs):
        seen.append(obs)
        if obs.t >= seen[0].t + 1.0 and obs.contacts.any():
            raise WorldFault("the tracker", "no pose for 0.5 s")

    record = run_trial(
        components, trial=0, seed=0, on_tick=fault_a_second_in_once_a_fingertip_touches
    )
    summary = record.summary
    assert summary["status"] == "aborted"
    assert record.fault == "the tracker: no pose for 0.5 s"
    assert np.isnan(summary["avg_theta_err_deg"])
    assert summary["final_theta_deg"] == pytest.approx(math.degrees(seen[-1].true_theta))
