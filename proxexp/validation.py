"""Checks on a composed config that its types cannot express (design §9).

Hydra and OmegaConf reject wrong types, unknown keys and unknown group options; these checks
reject values that are well-typed but impossible (a negative trial count, an object that does
not fit the hand), before any trial starts and with the key named.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cached_property

import numpy as np
from omegaconf import DictConfig, OmegaConf

from proxexp.config import (
    ESTIMATOR_NEEDS,
    BackendConfig,
    DrawsConfig,
    Estimator,
    GaitConfig,
    HandConfig,
    RealBackendConfig,
    SimBackendConfig,
    TaskConfig,
    goal_of,
    object_config_of,
    to_dataclass,
)
from proxexp.control.brakes import searched_configs
from proxexp.control.gait import gait_problem
from proxexp.hand import N_FINGERS, HandDescription
from proxexp.hand.poses import contact_pose
from proxexp.objects import shape_from_config
from proxexp.world.sim import MAX_RAYS_PER_BATCH

MM = 1e-3
_BRAKES_HELP = "index 3 * left free joint + right free joint, or null for all nine"


class ConfigError(ValueError):
    """A config value that cannot run; names the key and what is allowed."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key = key


def _require(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise ConfigError(key, message)


class _Parts:
    """What the checks share of one config, each part built on first use.

    The checks run in :data:`GROUP_CHECKS`' order, so a part is built only after the checks of
    the values it is built from have passed (the hand's description after the hand's lengths).
    """

    def __init__(self, cfg: DictConfig):
        self.cfg = cfg

    @cached_property
    def hand_cfg(self) -> HandConfig:
        return to_dataclass(self.cfg.hand, HandConfig)

    @cached_property
    def hand(self) -> HandDescription:
        return HandDescription.from_config(self.hand_cfg)

    @cached_property
    def task(self) -> TaskConfig:
        return to_dataclass(self.cfg.task, TaskConfig)

    @cached_property
    def obj(self):
        return object_config_of(self.cfg)

    @cached_property
    def shape(self):
        return shape_from_config(self.obj)

    @cached_property
    def poses(self) -> dict[str, np.ndarray]:
        """The task's start and goal [m], by the key that sets each."""
        return {
            "task.start_mm": np.asarray(self.task.start_mm) * MM,
            "task.goal_mm": goal_of(self.task),
        }


def validate(cfg: DictConfig) -> None:
    """Raise :class:`ConfigError` for the first value that cannot run."""
    parts = _Parts(cfg)
    for check in GROUP_CHECKS:
        check(parts)


def _check_run(parts: _Parts) -> None:
    cfg = parts.cfg
    _require(cfg.trials >= 1, "trials", f"must be a whole number >= 1, got {cfg.trials}")
    _require(cfg.seed >= 0, "seed", f"must be a whole number >= 0, got {cfg.seed}")
    _require(
        cfg.first_trial >= 0,
        "first_trial",
        f"must be a whole number >= 0, got {cfg.first_trial}",
    )


def _check_hand(parts: _Parts) -> None:
    hand_cfg = parts.hand_cfg
    _require(
        len(hand_cfg.link_lengths_mm) == 3 and min(hand_cfg.link_lengths_mm) > 0,
        "hand.link_lengths_mm",
        "must be three positive lengths (one per link)",
    )
    _require(hand_cfg.tof.cone_rays >= 1, "hand.tof.cone_rays", "must be >= 1")
    _require(hand_cfg.tof.cone_half_angle_deg >= 0, "hand.tof.cone_half_angle_deg", "must be >= 0")
    _require(
        len(hand_cfg.finger_mount_deg) == 2,
        "hand.finger_mount_deg",
        "must be two angles in degrees, [left, right]",
    )
    _require(
        len(hand_cfg.joint_zero_offsets_deg) == 3,
        "hand.joint_zero_offsets_deg",
        "must be three angles in degrees, one per joint [j0, j1, j2]",
    )


def _check_object(parts: _Parts) -> None:
    obj = parts.obj
    for key in (*obj.size_keys, "height_mm"):
        value = getattr(obj, key)
        _require(value > 0, f"object.{key}", f"must be > 0, got {value}")


def _check_task(parts: _Parts) -> None:
    task = parts.task
    _require(task.object_mass_kg > 0, "task.object_mass_kg", "must be > 0")
    _require(len(task.start_mm) == 2, "task.start_mm", "must be [x, y] in mm")
    _require(
        task.goal_mm is None or len(task.goal_mm) == 2,
        "task.goal_mm",
        "must be [x, y] in mm, or null for the start mirrored across the hand",
    )
    _require(task.timeout_s > 0, "task.timeout_s", "must be > 0")
    _require(task.success_tol_mm > 0, "task.success_tol_mm", "must be > 0")
    _require(task.support_friction >= 0, "task.support_friction", "must be >= 0")
    _require(task.placement_sigma_mm >= 0, "task.placement_sigma_mm", "must be >= 0")


def _check_draws(parts: _Parts) -> None:
    """Each drawn range is ``[low, high]`` (a region one per axis), and only a simulated
    object can take drawn sizes and frictions: a real bench has the object it has."""
    node = parts.cfg.get("draws")
    if node is None:
        return
    draws = to_dataclass(node, DrawsConfig)
    ranges = {
        "draws.object_scale": draws.object_scale,
        "draws.placement_sigma_scale": draws.placement_sigma_scale,
        "draws.support_friction_scale": draws.support_friction_scale,
    }
    for key, bounds in ranges.items():
        if bounds is None:
            continue
        _require(
            len(bounds) == 2 and 0 <= bounds[0] <= bounds[1],
            key,
            f"must be [low, high] with 0 <= low <= high, got {list(bounds)}",
        )
    for key, region in (
        ("draws.start_region_mm", draws.start_region_mm),
        ("draws.goal_region_mm", draws.goal_region_mm),
    ):
        if region is None:
            continue
        _require(
            len(region) == 2 and all(len(axis) == 2 and axis[0] <= axis[1] for axis in region),
            key,
            f"must be [[x_low, x_high], [y_low, y_high]] in mm, got {[list(a) for a in region]}",
        )
    _require(draws.max_draws >= 1, "draws.max_draws", f"must be >= 1, got {draws.max_draws}")
    _require(
        not draws.draws_anything() or parts.cfg.backend.name == "sim",
        "draws",
        f"backend={parts.cfg.backend.name} runs the object on the bench: only the simulation "
        "can draw a trial's object, friction and placement; leave draws null",
    )


def _check_grasps(parts: _Parts) -> None:
    """The hand can grasp the object at the start, at the goal and half-way between."""
    hand, shape, poses = parts.hand, parts.shape, parts.poses
    failures = {}
    for key, xy in poses.items():
        try:
            contact_pose(hand, xy, shape)
        except ValueError as err:
            failures[key] = err
    if failures:
        # No grasp at either end: the object's size is what does not fit; at one end only,
        # that end's position is.
        size = ", ".join(f"object.{k}" for k in parts.obj.size_keys)
        key = size if len(failures) == len(poses) else next(iter(failures))
        where, err = next(iter(failures.items()))
        raise ConfigError(key, f"the object does not fit the hand at {where}: {err}")
    # MPPI needs both fingertips on the object all the way across: a path through a place
    # the hand cannot grasp would fail at run time, so refuse it now. One more grasp search
    # (~0.7 s), at the path's middle: between two ends it can grasp, that is where a hand's
    # workspace is most likely to be left.
    middle = (poses["task.start_mm"] + poses["task.goal_mm"]) / 2
    try:
        contact_pose(hand, middle, shape)
    except ValueError as err:
        raise ConfigError(
            "task.goal_mm",
            f"the hand cannot hold the object half-way from task.start_mm to task.goal_mm, "
            f"at ({middle[0] / MM:.1f}, {middle[1] / MM:.1f}) mm: {err}",
        ) from None


def _check_modality(parts: _Parts) -> None:
    modality = parts.cfg.modality
    _require(
        modality.truncate_mm is None or modality.truncate_mm > 0,
        "modality.truncate_mm",
        "must be > 0 mm, or null for no truncation",
    )


def _check_filter(parts: _Parts) -> None:
    flt = parts.cfg.filter
    _require(flt.particles >= 1, "filter.particles", f"must be >= 1, got {flt.particles}")
    _require(flt.sigma_mm > 0, "filter.sigma_mm", "must be > 0")
    _require(
        flt.w_hit >= 0 and flt.w_rand >= 0 and flt.w_hit + flt.w_rand > 0,
        "filter.w_hit",
        "w_hit and w_rand must be >= 0 and not both 0",
    )
    _require(
        0 < flt.resample_ess_fraction <= 1,
        "filter.resample_ess_fraction",
        "must be in (0, 1]",
    )


def _check_controller(parts: _Parts) -> None:
    ctrl = parts.cfg.controller
    _require(ctrl.rate_hz > 0, "controller.rate_hz", "must be > 0")
    check = CONTROLLER_CHECKS.get(ctrl.name)
    _require(check is not None, "controller", f"controller={ctrl.name} has no feasibility checks")
    check(parts)


def _check_mppi(parts: _Parts) -> None:
    ctrl = parts.cfg.controller
    try:
        n_configs = len(searched_configs(ctrl.brake_configs))
    except ValueError as err:
        raise ConfigError("controller.brake_configs", f"{err} ({_BRAKES_HELP})") from None
    _require(
        ctrl.rollouts >= n_configs and ctrl.rollouts % n_configs == 0,
        "controller.rollouts",
        f"must be a positive multiple of {n_configs} (rollouts per braking configuration "
        f"x the {n_configs} configurations searched), got {ctrl.rollouts}",
    )
    _require(ctrl.horizon >= 1, "controller.horizon", "must be >= 1")
    _require(ctrl.lambda_ > 0, "controller.lambda_", "must be > 0")
    _require(
        ctrl.goal_height_weight >= 0,
        "controller.goal_height_weight",
        f"must be >= 0 (1: the paper's Euclidean goal distance), got {ctrl.goal_height_weight}",
    )
    _require(
        0 <= ctrl.switch_threshold < 1,
        "controller.switch_threshold",
        "must be in [0, 1)",
    )
    regrasp = ctrl.regrasp
    _require(
        regrasp.after_s is None or regrasp.after_s > 0,
        "controller.regrasp.after_s",
        f"must be > 0 s, or null for no re-grasps, got {regrasp.after_s}",
    )
    _require(regrasp.progress_mm > 0, "controller.regrasp.progress_mm", "must be > 0 mm")
    _require(regrasp.open_tol_deg > 0, "controller.regrasp.open_tol_deg", "must be > 0 deg")
    _require(regrasp.open_max_s >= 0, "controller.regrasp.open_max_s", "must be >= 0 s")
    _require(regrasp.max_count >= 0, "controller.regrasp.max_count", "must be >= 0")


def _check_gait(parts: _Parts) -> None:
    cfg, poses = parts.cfg, parts.poses
    gait = to_dataclass(cfg.controller, GaitConfig)
    hand_name = parts.hand_cfg.name
    _require(
        hand_name in gait.hands,
        "controller",
        f"controller=gait's modes are written for hand={' or hand='.join(gait.hands)}; on "
        f"hand={hand_name} pass controller=mppi",
    )
    problem = gait_problem(gait)
    if problem is not None:
        raise ConfigError(*problem)
    _require(
        poses["task.goal_mm"][0] > poses["task.start_mm"][0],
        "task.goal_mm",
        "controller=gait pushes the object toward +x, but the goal "
        f"({poses['task.goal_mm'][0] / MM:.0f} mm) is not to the right of the start "
        f"({poses['task.start_mm'][0] / MM:.0f} mm)",
    )
    _require(
        cfg.backend.name != "sim" or cfg.backend.solid_palm,
        "backend.solid_palm",
        "controller=gait needs a palm the fingers cannot pass through (without it its "
        "gait was found pushing from inside the palm): drop backend.solid_palm=false",
    )


def _check_scripted(parts: _Parts) -> None:
    """The scripted pushes take their numbers as given: nothing beyond the rate to check."""


def _check_backend(parts: _Parts) -> None:
    backend = _backend_schema(parts.cfg.backend)
    # What the modality reads must come from the chosen backend: asked of the backend, so a
    # new backend says what it delivers and every modality is checked against it.
    modality = parts.cfg.modality
    estimator = Estimator(modality.estimator)
    missing = ESTIMATOR_NEEDS[estimator] - backend.readings()
    _require(
        not missing,
        "modality",
        f"modality={modality.name} needs {_names(ESTIMATOR_NEEDS[estimator])} readings; "
        f"backend={backend.name} delivers {_names(backend.readings()) or 'none'} "
        f"(missing: {_names(missing)})",
    )
    check = BACKEND_CHECKS.get(type(backend))
    _require(
        check is not None,
        "backend",
        f"backend={backend.name} ({type(backend).__name__}) has no feasibility checks",
    )
    check(backend, parts.hand)


def _names(readings) -> str:
    return ", ".join(sorted(r.value for r in readings))


def _backend_schema(node: DictConfig) -> BackendConfig:
    """The backend group as its schema's dataclass, which says what the backend delivers."""
    schema = OmegaConf.get_type(node)
    _require(
        isinstance(schema, type) and issubclass(schema, BackendConfig),
        "backend",
        f"must be a backend config built on a backend schema (BackendConfig), got {schema}",
    )
    return OmegaConf.to_object(node)


def _validate_sim_backend(sim: SimBackendConfig, hand: HandDescription) -> None:
    """The PyBullet world's step, its ray casts of the hand's beams and the sensors' noise."""
    _require(sim.timestep_s > 0, "backend.timestep_s", "must be > 0")
    # The world casts one finger's fans per rayTestBatch call (the filter's numpy caster and
    # the real hand have no such limit, so this is the sim backend's own check).
    rays = (hand.n_sensors // N_FINGERS) * hand.cone_rays
    _require(
        rays <= MAX_RAYS_PER_BATCH,
        "hand.tof.cone_rays",
        f"{hand.cone_rays} rays per beam make {rays} rays per PyBullet rayTestBatch call on "
        f"backend={sim.name}, which returns nothing above {MAX_RAYS_PER_BATCH}",
    )
    for key in ("sigma_mm", "offset_sigma_mm"):
        _require(getattr(sim.tof, key) >= 0, f"backend.tof.{key}", "must be >= 0")
    for key in ("outlier_prob", "dropout_prob"):
        _require(0 <= getattr(sim.tof, key) <= 1, f"backend.tof.{key}", "must be in [0, 1]")
    _require(sim.fiducial.sigma_mm >= 0, "backend.fiducial.sigma_mm", "must be >= 0")
    _require(sim.fiducial.latency_s >= 0, "backend.fiducial.latency_s", "must be >= 0")


# The rates pyserial and the SDK's PortHandler accept.
SDK_BAUD_RATES = (
    9600,
    19200,
    38400,
    57600,
    115200,
    230400,
    460800,
    500000,
    576000,
    921600,
    1000000,
    1152000,
    2000000,
    2500000,
    3000000,
    3500000,
    4000000,
)


def _validate_real_backend(real: RealBackendConfig, hand: HandDescription) -> None:
    """The bus settings of ``backend=real``, and whether one tick fits its budget."""
    from proxexp.bus.budget import tick_budget
    from proxexp.bus.tables import TICKS_PER_REV

    _require(
        not hand.config.simulated_only,
        "hand",
        f"hand={hand.config.name} exists in simulation only; backend=real drives the physical "
        "hand: pass hand=lab (its measured geometry, docs/hardware.md)",
    )
    _require(bool(real.port), "backend.port", "must name the serial port, e.g. /dev/ttyUSB0")
    _require(
        real.baud_rate in SDK_BAUD_RATES,
        "backend.baud_rate",
        f"must be one of {', '.join(map(str, SDK_BAUD_RATES))}; got {real.baud_rate}",
    )
    _require(
        0 <= real.return_delay_us <= 508 and real.return_delay_us % 2 == 0,
        "backend.return_delay_us",
        f"must be an even number of us in [0, 508] (2 us steps), got {real.return_delay_us}",
    )
    ids = real.ids
    _require(len(ids.motors) == 2, "backend.ids.motors", "must be two IDs, left finger first")
    _require(
        len(ids.fingertips) == 2, "backend.ids.fingertips", "must be two IDs, left fingertip first"
    )
    every = [*ids.motors, *ids.fingertips, ids.encoders, ids.brakes]
    _require(
        len(set(every)) == len(every) and all(0 <= i <= 252 for i in every),
        "backend.ids",
        f"must be distinct IDs in [0, 252], got {every}",
    )
    cal = real.calibration
    for key, values, n in (
        ("motor_zero_ticks", cal.motor_zero_ticks, 2),
        ("motor_directions", cal.motor_directions, 2),
        ("encoder_zero_ticks", cal.encoder_zero_ticks, 6),
        ("encoder_directions", cal.encoder_directions, 6),
    ):
        _require(len(values) == n, f"backend.calibration.{key}", f"must have {n} values")
    for key in ("motor_directions", "encoder_directions"):
        _require(
            all(d in (-1, 1) for d in getattr(cal, key)),
            f"backend.calibration.{key}",
            "must be 1 or -1 each",
        )
    # Position control (Operating Mode 3) spans one turn: the motor's range must fit in it.
    per_rad = TICKS_PER_REV / (2 * np.pi)
    lo, hi = hand.config.motor_min_rad, hand.config.motor_max_rad
    for m, (zero, sign) in enumerate(zip(cal.motor_zero_ticks, cal.motor_directions, strict=True)):
        ends = [zero + sign * lo * per_rad, zero + sign * hi * per_rad]
        _require(
            0 <= min(ends) and max(ends) <= TICKS_PER_REV - 1,
            "backend.calibration.motor_zero_ticks",
            f"motor {m}: its range [{lo}, {hi}] rad spans ticks {min(ends):.0f}..{max(ends):.0f}, "
            f"outside one turn (0..{TICKS_PER_REV - 1}) of position control",
        )
    _require(real.attempts >= 1, "backend.attempts", f"must be >= 1, got {real.attempts}")
    _require(real.stale_ticks >= 1, "backend.stale_ticks", "must be >= 1")
    _require(real.fiducial.sigma_mm > 0, "backend.fiducial.sigma_mm", "must be > 0")
    _require(real.fiducial.timeout_s > 0, "backend.fiducial.timeout_s", "must be > 0")
    _require(real.fiducial.latency_s >= 0, "backend.fiducial.latency_s", "must be >= 0")
    _require(
        1 <= real.fiducial.udp_port <= 65535, "backend.fiducial.udp_port", "must be in 1..65535"
    )
    _require(real.placement_tol_mm > 0, "backend.placement_tol_mm", "must be > 0")
    _require(real.placement_hold_s >= 0, "backend.placement_hold_s", "must be >= 0")
    _require(real.placement_timeout_s > 0, "backend.placement_timeout_s", "must be > 0")
    _require(0 < real.bus_budget_fraction <= 1, "backend.bus_budget_fraction", "must be in (0, 1]")
    budget = tick_budget(real)
    period = 1.0 / hand.config.tof_rate_hz
    allowed = real.bus_budget_fraction * period
    _require(
        budget.total_s <= allowed,
        "backend.baud_rate",
        f"one tick needs {budget.total_s * 1e3:.1f} ms of bus time at {real.baud_rate} baud "
        f"({budget.bytes} bytes, {budget.replies} return delays of {real.return_delay_us} us, "
        f"{real.usb_latency_ms} ms USB latency per reply), more than "
        f"{real.bus_budget_fraction:.0%} of the {period * 1e3:.1f} ms sensor period: "
        "raise the baud rate (docs/hardware.md, bus budget)",
    )


# Each controller's own checks, by its name (``controller.name``); a controller added to
# conf/controller/ adds its entry here.
CONTROLLER_CHECKS: dict[str, Callable[[_Parts], None]] = {
    "mppi": _check_mppi,
    "gait": _check_gait,
    "scripted": _check_scripted,
}

# Each group's checks, in the order they run: the first value that cannot run is named, and a
# part a later check builds (the hand, the shape) is built from values already checked.
GROUP_CHECKS: tuple[Callable[[_Parts], None], ...] = (
    _check_run,
    _check_hand,
    _check_object,
    _check_task,
    _check_draws,
    _check_grasps,
    _check_modality,
    _check_filter,
    _check_controller,
    _check_backend,
)

# Each backend schema's own checks (bus settings, noise levels), by the schema's type.
BACKEND_CHECKS: dict[type[BackendConfig], Callable[[BackendConfig, HandDescription], None]] = {
    SimBackendConfig: _validate_sim_backend,
    RealBackendConfig: _validate_real_backend,
}
