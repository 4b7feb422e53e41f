"""Builds a run's parts from its config, in one place: world, approach, estimator, controller.

Each config group names what it builds (``backend.name``, ``modality.estimator``,
``controller.name``); the registries below map those names to factories, so adding the
real-hand backend is one entry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
from omegaconf import DictConfig, OmegaConf

from proxexp.config import (
    DynamicsConfig,
    Estimator,
    FilterConfig,
    GaitConfig,
    HandConfig,
    ModalityConfig,
    MPPIConfig,
    RealBackendConfig,
    RegraspConfig,
    ScriptedConfig,
    SimBackendConfig,
    TaskConfig,
    TrackerConfig,
    goal_of,
    object_config_of,
    to_dataclass,
)
from proxexp.control.state import ControlState
from proxexp.hand import HandDescription
from proxexp.hand.poses import contact_pose
from proxexp.objects import ObjectShape, shape_from_config
from proxexp.world import Action, Observation, World

MM = 1e-3


class TrialEstimator(Protocol):
    """What the trial loop asks of a modality's estimator."""

    reports_pose_error: bool

    def initialize(self, obs: Observation) -> None: ...

    def step(self, prev: Observation, obs: Observation, action: Action) -> None: ...

    def estimate(self) -> np.ndarray: ...

    def covariance(self) -> np.ndarray | None: ...

    def ess(self) -> float | None: ...

    def particles(self) -> tuple[np.ndarray, np.ndarray] | None: ...

    def orientation(self) -> float | None: ...


class TrialController(Protocol):
    """What the trial loop asks of a controller."""

    rate_hz: float

    def reset(self, handover: Action) -> None: ...

    def command(self, state: ControlState) -> Action: ...


@dataclass
class Components:
    """The parts of one run, built once and shared by its trials.

    Attributes:
        cfg: the run's composed config.
        hand: the hand description.
        task: the task config as a dataclass.
        shape: the object's shape.
        nominal_start: ``(2,)`` [m]; goal_xy: ``(2,)`` [m].
        contact_q: ``(6,)`` the preset pose of the approach [rad].
        dynamics: the model config shared by MPPI and the filter's motion model.
    """

    cfg: DictConfig
    hand: HandDescription
    task: TaskConfig
    shape: ObjectShape
    nominal_start: np.ndarray
    goal_xy: np.ndarray
    contact_q: np.ndarray
    dynamics: DynamicsConfig
    _motion_model: Any = None
    _compiled_ahead: bool = False

    @classmethod
    def from_config(cls, cfg: DictConfig) -> Components:
        hand = HandDescription.from_config(to_dataclass(cfg.hand, HandConfig))
        task = to_dataclass(cfg.task, TaskConfig)
        shape = shape_from_config(object_config_of(cfg))
        start = np.asarray(task.start_mm, dtype=float) * MM
        goal = goal_of(task)
        q = contact_pose(hand, start, shape)
        dynamics = to_dataclass(cfg.dynamics, DynamicsConfig)
        return cls(cfg, hand, task, shape, start, goal, q, dynamics)

    def make_world(self, rng: np.random.Generator) -> World:
        return WORLDS[self.cfg.backend.name](self, rng)

    def make_approach(self):
        from proxexp.control.approach import JointPositionApproach

        return JointPositionApproach(self.hand, self.contact_q)

    def make_regrasp(self):
        """The trial's :class:`~proxexp.control.regrasp.Regrasp`, or None where its controller
        does not re-grasp (MPPI with ``controller.regrasp.after_s`` set does)."""
        settings = self.cfg.controller.get("regrasp")
        if settings is None or settings.after_s is None:
            return None
        from proxexp.control.regrasp import Regrasp

        cfg = to_dataclass(settings, RegraspConfig)
        goal_x = float(self.goal_xy[0])
        return Regrasp(self.hand, self.shape, goal_x, cfg, self.task.approach_timeout_s)

    def make_estimator(self, rng: np.random.Generator) -> TrialEstimator:
        return ESTIMATORS[Estimator(self.cfg.modality.estimator)](self, rng)

    def make_controller(self, rng: np.random.Generator) -> TrialController:
        return CONTROLLERS[self.cfg.controller.name](self, rng)

    def compile_ahead(self) -> None:
        """Run the trial's compiled paths once, on made-up ticks, before any trial's clock.

        numba compiles a kernel on its first call (later processes load it from its cache): a
        first control tick of a fresh install that compiled would stall a real-hand trial for
        seconds while the bus runs on. This builds a throwaway controller and estimator on
        generators of their own (the trials' draws are untouched: each trial's come from its
        seed), shows them two ticks with the hand at the approach's pose and the object at its
        nominal start, and lets them go. Once per run; the trials are the same bytes with or
        without it. The controller comes first: a second process may compile the estimator's
        and the world's kernels meanwhile (:mod:`proxexp.trial.warmup`).
        """
        if self._compiled_ahead:
            return
        self.compile_controller_ahead()
        self.compile_estimator_ahead()
        self.compile_world_ahead()
        self._compiled_ahead = True

    def _ahead_observations(self) -> tuple[Observation, Observation]:
        """The two made-up ticks' observations: the hand at the approach's pose, the object
        at its nominal start; half the beams see it and half nothing (both kinds of reading
        are weighed), then every beam reads its minimum range."""
        n_ranges = 2 * self.hand.config.sensors_per_finger
        ranges = np.where(np.arange(n_ranges) % 2 == 0, 0.03, self.hand.tof_max_range)
        obs = Observation(
            t=0.0,
            joint_angles=self.contact_q.copy(),
            motor_positions=np.zeros(2),
            ranges=ranges,
            fiducial_xy=self.nominal_start.copy(),
            true_xy=self.nominal_start.copy(),
            true_joint_angles=self.contact_q.copy(),
            contacts=np.ones(2, dtype=bool),
            fiducial_theta=0.0 if self.shape.oriented else None,
        )
        # The cloud explains the second tick's readings worse than the first's: a particle
        # filter then redraws part of it and resamples, so those kernels are compiled too.
        return obs, replace(obs, ranges=np.full(n_ranges, self.hand.tof_min_range))

    def compile_controller_ahead(self) -> None:
        """:meth:`compile_ahead`'s part for the controller: two commands, the object at its
        nominal start."""
        controller = self.make_controller(np.random.default_rng(0))
        obs, _ = self._ahead_observations()
        controller.reset(Action(np.zeros(2), np.ones(6, dtype=bool)))
        for t in (0.0, 0.2):
            controller.command(
                ControlState(
                    t=t,
                    q=obs.joint_angles,
                    qdot=np.zeros_like(obs.joint_angles),
                    motors=obs.motor_positions,
                    object_xy=self.nominal_start.copy(),
                    object_vel=np.zeros(2),
                    object_theta=0.0,
                )
            )

    def compile_estimator_ahead(self) -> None:
        """:meth:`compile_ahead`'s part for the estimator: two ticks and what a logged step
        reads of it."""
        from proxexp.estimation.cloud import cloud_shape

        estimator = self.make_estimator(np.random.default_rng(0))
        obs, touching = self._ahead_observations()
        action = Action(np.zeros(2), np.ones(6, dtype=bool))
        estimator.initialize(obs)
        for seen in (obs, touching):
            estimator.estimate()
            estimator.orientation()
            estimator.step(obs, seen, action)
        estimator.estimate()
        estimator.covariance()
        estimator.ess()
        cloud = estimator.particles()
        if cloud is not None:
            cloud_shape(self.hand, obs.joint_angles, cloud[0][:, :2], cloud[1])

    def compile_world_ahead(self) -> None:
        """:meth:`compile_ahead`'s part for the world: the simulated one's own kernel."""
        if self.cfg.backend.name == "sim":
            from proxexp.world.sim import compile_physics_step

            compile_physics_step(self.hand)

    def motion_model(self):
        """The dynamics model the filter's motion model uses (one per run, stateless)."""
        if self._motion_model is None:
            from proxexp.dynamics.model import HandDynamics

            self._motion_model = HandDynamics(
                self.hand,
                self.shape,
                self.task,
                self.dynamics,
                dt=1.0 / self.hand.config.tof_rate_hz,
            )
        return self._motion_model


def _sim_world(parts: Components, rng: np.random.Generator) -> World:
    from proxexp.world.sim import SimWorld

    backend = to_dataclass(parts.cfg.backend, SimBackendConfig)
    return SimWorld(parts.hand, parts.shape, parts.task, backend, rng)


class FiducialTracking:
    """The fiducial modality: the tracker's readings through a Kalman filter."""

    reports_pose_error = False

    def __init__(self, parts: Components, rng: np.random.Generator):
        from proxexp.estimation.fiducial import FiducialEstimator

        # Every backend with a tracker describes it by a TrackerConfig under backend.fiducial
        # (sim: its simulated noise; real: the stream's), so the filter reads no sim-only key.
        tracker = OmegaConf.to_object(parts.cfg.backend.fiducial)
        if not isinstance(tracker, TrackerConfig):
            raise TypeError(f"backend.fiducial must be a TrackerConfig, got {type(tracker)}")
        self._kf = FiducialEstimator(
            dt=1.0 / parts.hand.config.tof_rate_hz,
            measurement_sigma=tracker.sigma_mm * MM,
            accel_sigma=float(parts.cfg.modality.kf_accel_sigma_mps2),
            lead_s=tracker.latency_s if parts.cfg.modality.kf_compensate_latency else 0.0,
        )
        self._nominal = parts.nominal_start
        self._theta: float | None = None

    def initialize(self, obs: Observation) -> None:
        first = obs.fiducial_xy if obs.fiducial_xy is not None else self._nominal
        self._kf.initialize(first)
        self._theta = obs.fiducial_theta

    def step(self, prev: Observation, obs: Observation, action: Action) -> None:
        self._kf.update(obs.fiducial_xy)
        # The tag's orientation as read (its noise is a degree; no filter smooths it).
        self._theta = obs.fiducial_theta if obs.fiducial_theta is not None else self._theta

    def estimate(self) -> np.ndarray:
        return self._kf.estimate()

    def covariance(self) -> np.ndarray:
        return self._kf.covariance()

    def ess(self) -> None:
        return None

    def particles(self) -> None:
        return None

    def orientation(self) -> float | None:
        return self._theta


class FilterTracking:
    """The proximity and tactile modalities: the particle filter on the ToF readings.

    Each tick the particles move by the dynamics model's prediction for the executed action
    (motion model), then are weighed by the readings at the encoder angles.
    """

    reports_pose_error = True

    def __init__(self, parts: Components, rng: np.random.Generator):
        from proxexp.estimation.particle_filter import ParticleFilter

        cfg = parts.cfg
        self._pf = ParticleFilter.from_config(
            parts.hand,
            to_dataclass(cfg.filter, FilterConfig),
            to_dataclass(cfg.modality, ModalityConfig),
            parts.shape,
            rng,
        )
        self._model = parts.motion_model()
        self._dt = 1.0 / parts.hand.config.tof_rate_hz
        self._nominal = parts.nominal_start

    def initialize(self, obs: Observation) -> None:
        self._pf.initialize(self._nominal)

    def step(self, prev: Observation, obs: Observation, action: Action) -> None:
        predicted = self._model.predict_object(
            self._pf.particles, prev.joint_angles, prev.motor_positions, action, self._dt
        )
        self._pf.predict(predicted)
        self._pf.update(obs.ranges, obs.joint_angles)

    def estimate(self) -> np.ndarray:
        return self._pf.estimate()

    def covariance(self) -> np.ndarray:
        return self._pf.covariance()

    def ess(self) -> float:
        return float(self._pf.ess)

    def particles(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self._pf.particles), np.array(self._pf.weights)

    def orientation(self) -> float | None:
        return self._pf.orientation()


class MPPIControl:
    """Adapts the hybrid MPPI controller to the trial loop.

    The controller's state takes the joints and motors from the encoders and the object from
    the modality's estimate; the fingertip contact flags come from the model at that
    estimate, not from the world, so the controller knows only what the robot could know.
    """

    def __init__(self, parts: Components, rng: np.random.Generator):
        from proxexp.control.mppi import HandMPPI

        cfg = to_dataclass(parts.cfg.controller, MPPIConfig)
        self._mppi = HandMPPI(
            parts.hand,
            parts.shape,
            parts.task,
            cfg,
            rng,
            goal_xy=parts.goal_xy,
            dynamics=parts.dynamics,
        )
        self.rate_hz = cfg.rate_hz

    def reset(self, handover: Action) -> None:
        self._mppi.reset()

    def command(self, state: ControlState) -> Action:
        from proxexp.dynamics.model import CONTACT, make_state

        x = make_state(
            state.q,
            state.motors,
            state.object_xy,
            joint_velocities=state.qdot,
            object_velocity=state.object_vel,
            object_theta=state.object_theta,
        )
        x[CONTACT] = self._mppi.model.contacts(x)[0]
        return self._mppi.command(x).action


class ScriptedControl:
    """Adapts :class:`ScriptedController` to the trial loop."""

    def __init__(self, parts: Components, rng: np.random.Generator):
        from proxexp.control.scripted import ScriptedController

        self._script = ScriptedController(to_dataclass(parts.cfg.controller, ScriptedConfig))
        self.rate_hz = self._script.rate_hz

    def reset(self, handover: Action) -> None:
        self._script.reset(handover)

    def command(self, state: ControlState) -> Action:
        return self._script.command(state.t)


class GaitControl:
    """Adapts :class:`GaitController` to the trial loop."""

    def __init__(self, parts: Components, rng: np.random.Generator):
        from proxexp.control.gait import GaitController

        self._gait = GaitController(
            to_dataclass(parts.cfg.controller, GaitConfig),
            goal_x=float(parts.goal_xy[0]),
            hand=parts.hand,
            shape=parts.shape,
        )
        self.rate_hz = self._gait.rate_hz

    def reset(self, handover: Action) -> None:
        self._gait.reset(handover)

    def command(self, state: ControlState) -> Action:
        return self._gait.command(state)


def _real_world(parts: Components, rng: np.random.Generator) -> World:
    # The real hand draws nothing: its noise is the hardware's own.
    from proxexp.world.real import RealWorld

    backend = to_dataclass(parts.cfg.backend, RealBackendConfig)
    return RealWorld(parts.hand, parts.task, backend)


WORLDS: dict[str, Callable[[Components, np.random.Generator], World]] = {
    "sim": _sim_world,
    "real": _real_world,
}
ESTIMATORS: dict[Estimator, Callable[[Components, np.random.Generator], TrialEstimator]] = {
    Estimator.fiducial: FiducialTracking,
    Estimator.particle_filter: FilterTracking,
}
CONTROLLERS: dict[str, Callable[[Components, np.random.Generator], TrialController]] = {
    "mppi": MPPIControl,
    "scripted": ScriptedControl,
    "gait": GaitControl,
}
