"""One trial of the paper's protocol (design §5).

All joints at zero -> joint-position control to the preset pose that touches the object at
its nominal start -> first contact -> the controller until the object is within
``success_tol_mm`` of the goal across the hand (success) or ``timeout_s`` has passed. Where
the controller re-grasps (``controller.regrasp``), a stalled object is grasped again where it
is estimated (:mod:`proxexp.control.regrasp`) within that time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from proxexp import portable
from proxexp.control.state import ControlState
from proxexp.estimation.cloud import CloudShape, cloud_shape
from proxexp.trial.build import Components
from proxexp.trial.log import StepLog, brake_config_of
from proxexp.trial.results import TrialRecord
from proxexp.world import Action, Observation, WorldFault

M_TO_MM = 1e3
PARTICLE_SNAPSHOT_PERIOD_S = 0.5


@dataclass
class _Progress:
    """What a trial has reached so far: kept when a backend fault ends it early.

    Attributes:
        obs: the latest observation (None before the world's reset).
        t_contact: when the approach ended [s] (NaN before).
        success_t: when the object came within the tolerance of the goal [s], or None.
        particles: the filter's snapshots, every :data:`PARTICLE_SNAPSHOT_PERIOD_S`.
    """

    obs: Observation | None = None
    t_contact: float = math.nan
    success_t: float | None = None
    particles: dict[str, list[np.ndarray]] = field(default_factory=dict)


def run_trial(
    components: Components,
    trial: int,
    seed: int,
    on_tick: Callable[[Observation], None] | None = None,
) -> TrialRecord:
    """Run one trial and return what it writes.

    Args:
        components: the built world, estimator and controller factories of this run.
        trial: the trial's index in the run.
        seed: the trial's seed; every random draw of the trial comes from
            ``SeedSequence(seed)``'s children.
        on_tick: called with every observation (progress display).
    """
    components.compile_ahead()  # a first-ever compile is not the trial's time (nor the bus's)
    wall_start = time.perf_counter()
    world_rng, estimator_rng, controller_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)
    )
    world = components.make_world(world_rng)
    log = StepLog(components.shape)
    progress = _Progress(particles={"t_s": [], "particles_mm": [], "weights": []})
    if components.shape.oriented:
        progress.particles["theta_deg"] = []
    # A backend fault ends the trial as aborted; what was recorded before it is kept.
    fault: WorldFault | None = None
    try:
        # Built before the approach, not at contact: on the real hand time runs on while they
        # are built (the first trial's imports took 2.4 s), and nothing in them draws yet.
        estimator = components.make_estimator(estimator_rng)
        controller = components.make_controller(controller_rng)
        handover = _approach(components, world, log, progress, on_tick)
        _control(components, world, estimator, controller, handover, log, progress, on_tick)
    except WorldFault as err:
        fault = err
    finally:
        world.close()
    steps = log.frame()
    if fault is not None:
        obs, t_contact = progress.obs, progress.t_contact
        return _aborted_record(components, trial, seed, steps, obs, t_contact, fault, wall_start)
    summary = _summary(components, trial, seed, steps, progress, wall_start)
    particles = progress.particles
    snapshots = (
        {key: np.stack(values) for key, values in particles.items()} if particles["t_s"] else None
    )
    return TrialRecord(summary=summary, steps=steps, particles=snapshots)


def _approach(components: Components, world, log: StepLog, progress: _Progress, on_tick) -> Action:
    """All joints at zero, then joint-position control to the preset pose until first contact
    (or the approach's own end or timeout); returns the last action, the controller's
    hand-over."""
    obs = progress.obs = world.reset()
    approach = components.make_approach()
    action = Action(np.zeros(2), np.ones(6, dtype=bool))
    log.add(obs, action, "approach", None, -1)
    while True:
        action = approach.action(obs)
        obs = progress.obs = world.step(action)
        log.add(obs, action, "approach", None, -1)
        if on_tick:
            on_tick(obs)
        if approach.holds(obs) or obs.t >= components.task.approach_timeout_s:
            break
    progress.t_contact = obs.t
    return action


def _control(
    components: Components,
    world,
    estimator,
    controller,
    handover: Action,
    log: StepLog,
    progress: _Progress,
    on_tick,
) -> None:
    """The estimator every tick and the controller at its rate, from first contact until the
    object is within the tolerance of the goal across the hand or the timeout."""
    task = components.task
    shape = components.shape
    obs = progress.obs
    t_contact = progress.t_contact
    particles = progress.particles
    estimator.initialize(obs)
    controller.reset(handover)
    action = handover
    ticks_per_control = max(1, round(1.0 / (world.sensor_period * controller.rate_hz)))
    tick = 0
    dt = world.sensor_period
    prev = obs
    estimate = est_prev = estimator.estimate()
    orientation = estimator.orientation()  # None where the shape has none that matters
    next_snapshot = 0.0
    regrasp = components.make_regrasp()
    if regrasp is not None:
        regrasp.watch(0.0, estimate)
    while True:
        t = obs.t - t_contact
        control_tick = tick % ticks_per_control == 0
        if control_tick and regrasp is not None and not regrasp.active:
            if regrasp.due(t, estimate):
                regrasp.start(t, estimate, orientation)
        regrasping = regrasp is not None and regrasp.active
        if regrasping:
            # A re-grasp drives the hand every tick, as the approach does, until it holds the
            # object again; the controller then starts afresh on the next tick.
            action = regrasp.action(t, obs)
        elif control_tick:
            state = ControlState(
                t=t,
                q=obs.joint_angles,
                qdot=(obs.joint_angles - prev.joint_angles) / dt,
                motors=obs.motor_positions,
                object_xy=estimate,
                object_vel=(estimate - est_prev) / dt,
                object_theta=_or_aligned(orientation),
            )
            action = controller.command(state)
        phase = "regrasp" if regrasping else "control"
        prev, est_prev = obs, estimate
        obs = progress.obs = world.step(action)
        estimator.step(prev, obs, action)
        estimate = estimator.estimate()
        orientation = estimator.orientation()
        tick += 1
        if regrasp is not None and regrasp.finished(obs.t - t_contact, obs):
            controller.reset(action)
            regrasp.watch(obs.t - t_contact, estimate)
            tick = 0  # the next tick is a control tick
        if on_tick:
            on_tick(obs)
        cloud = _cloud_on_control_tick(components, estimator, obs, tick % ticks_per_control)
        logged = estimator.reports_pose_error
        log.add(
            obs,
            action,
            phase,
            t_contact,
            brake_config_of(action.brakes) if phase == "control" else -1,
            estimate=estimate if logged else None,
            orientation=orientation if logged else None,
            covariance=estimator.covariance() if logged else None,
            ess=estimator.ess(),
            # An estimator without a pose error to report is the tracker's Kalman filter.
            fiducial_estimate=None if logged else estimate,
            cloud=cloud,
        )
        if obs.t - t_contact >= next_snapshot:  # copy the cloud only when it is kept
            snapshot = estimator.particles()
            if snapshot is not None:
                particles["t_s"].append(np.float64(obs.t))
                particles["particles_mm"].append(snapshot[0][:, :2] * M_TO_MM)
                particles["weights"].append(snapshot[1])
                if shape.oriented:
                    particles["theta_deg"].append(np.degrees(snapshot[0][:, 2]))
            next_snapshot += PARTICLE_SNAPSHOT_PERIOD_S
        if abs(obs.true_xy[0] - components.goal_xy[0]) < task.success_tol_mm * 1e-3:
            progress.success_t = obs.t
            return
        if obs.t - t_contact >= task.timeout_s:
            return


def _summary(
    components: Components, trial: int, seed: int, steps, progress: _Progress, wall_start: float
) -> dict:
    """The trial's row of ``trials.csv``, from its per-step log and where it ended."""
    obs, t_contact, success_t = progress.obs, progress.t_contact, progress.success_t
    # After first contact: the controller's steps and any re-grasp's.
    control = steps[steps["phase"] != "approach"]
    goal_dist = float(portable.norm(obs.true_xy - components.goal_xy)) * M_TO_MM
    summary = {
        **_summary_head(components.cfg, trial, seed),
        "success": int(success_t is not None),
        "goal_dist_mm": goal_dist,
        "exec_time_s": (success_t - t_contact) if success_t is not None else math.nan,
        "avg_pose_err_mm": _mean_or_nan(control["pose_err_mm"]),
        "avg_pose_err_fid_mm": _mean_or_nan(control["pose_err_fid_mm"]),
        "split_share": _mean_or_nan(control["cloud_split"]),
        "final_x_mm": obs.true_xy[0] * M_TO_MM,
        "final_y_mm": obs.true_xy[1] * M_TO_MM,
        "control_time_s": obs.t - t_contact,
        "wall_time_s": time.perf_counter() - wall_start,
        "status": "ok"
        if bool(steps["contact_left"].any() and steps["contact_right"].any())
        else "no_contact",
    }
    if components.shape.oriented:
        summary |= _theta_columns(_mean_or_nan(control["theta_err_deg"].abs()), obs)
    return summary


def _aborted_record(
    components: Components,
    trial: int,
    seed: int,
    steps,
    obs: Observation | None,
    t_contact: float,
    fault: WorldFault,
    wall_start: float,
) -> TrialRecord:
    """The record of a trial a backend fault ended: its steps so far, no outcome."""
    cfg = components.cfg
    final = obs.true_xy if obs is not None else np.full(2, np.nan)
    summary = {
        **_summary_head(cfg, trial, seed),
        "success": 0,
        # Where it was when the fault struck: data, though not an outcome the analysis uses.
        "goal_dist_mm": float(portable.norm(final - components.goal_xy)) * M_TO_MM,
        "exec_time_s": math.nan,
        "avg_pose_err_mm": math.nan,
        "avg_pose_err_fid_mm": math.nan,
        "split_share": math.nan,
        "final_x_mm": final[0] * M_TO_MM,
        "final_y_mm": final[1] * M_TO_MM,
        "control_time_s": (obs.t - t_contact) if obs is not None else math.nan,
        "wall_time_s": time.perf_counter() - wall_start,
        "status": "aborted",
    }
    if components.shape.oriented:
        summary |= _theta_columns(math.nan, obs)
    return TrialRecord(summary=summary, steps=steps, fault=str(fault), ends_run=fault.ends_run)


def _theta_columns(avg_err_deg: float, obs: Observation | None) -> dict:
    """The orientation columns of ``trials.csv``, for a shape whose orientation matters."""
    final = math.degrees(obs.true_theta) if obs is not None else math.nan
    return {"avg_theta_err_deg": avg_err_deg, "final_theta_deg": final}


def _summary_head(cfg, trial: int, seed: int) -> dict:
    """The columns that say which trial a row of ``trials.csv`` is, finished or aborted."""
    return {
        "trial": trial,
        "seed": seed,
        "modality": cfg.modality.name,
        "backend": cfg.backend.name,
        "controller": cfg.controller.name,
    }


def _cloud_on_control_tick(components, estimator, obs, phase: int) -> CloudShape | None:
    """The cloud's shape when the next tick is a control tick (the cloud the controller acts
    on), for a particle filter; None otherwise, so the 30 Hz loop pays only at 5 Hz."""
    if phase != 0:
        return None
    cloud = estimator.particles()
    if cloud is None:
        return None
    # Its spread is of the positions (an orientation, where estimated, is a column beyond).
    return cloud_shape(components.hand, obs.joint_angles, cloud[0][:, :2], cloud[1])


def _or_aligned(theta: float | None) -> float:
    """An estimator's orientation, 0 where its shape has none that matters."""
    return 0.0 if theta is None else float(theta)


def _mean_or_nan(values) -> float:
    values = values.dropna()
    return float(values.mean()) if len(values) else math.nan
