"""Checks on a composed config that its types cannot express (SPEC §9).

Hydra and OmegaConf reject wrong types, unknown keys and unknown group options; these checks
reject values that are well-typed but impossible (a negative trial count, an object that does
not fit the hand), before any trial starts and with the key named.
"""

from __future__ import annotations

import numpy as np
from omegaconf import DictConfig

from proxexp.config import HandConfig, TaskConfig
from proxexp.hand import HandDescription
from proxexp.hand.poses import contact_pose

MM = 1e-3


class ConfigError(ValueError):
    """A config value that cannot run; names the key and what is allowed."""

    def __init__(self, key: str, message: str):
        super().__init__(f"{key}: {message}")
        self.key = key


def _require(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise ConfigError(key, message)


def validate(cfg: DictConfig) -> None:
    """Raise :class:`ConfigError` for the first value that cannot run."""
    from proxexp.config import goal_of
    from proxexp.trial.build import to_dataclass

    _require(cfg.trials >= 1, "trials", f"must be a whole number >= 1, got {cfg.trials}")
    _require(cfg.seed >= 0, "seed", f"must be a whole number >= 0, got {cfg.seed}")
    _require(
        cfg.first_trial >= 0,
        "first_trial",
        f"must be a whole number >= 0, got {cfg.first_trial}",
    )

    hand_cfg = to_dataclass(cfg.hand, HandConfig)
    _require(
        len(hand_cfg.link_lengths_mm) == 3 and min(hand_cfg.link_lengths_mm) > 0,
        "hand.link_lengths_mm",
        "must be three positive lengths (one per link)",
    )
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
    hand = HandDescription.from_config(hand_cfg)
    task = to_dataclass(cfg.task, TaskConfig)
    _require(
        task.object_radius_mm > 0,
        "task.object_radius_mm",
        f"must be > 0, got {task.object_radius_mm}",
    )
    _require(task.object_height_mm > 0, "task.object_height_mm", "must be > 0")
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
    radius = task.object_radius_mm * MM
    poses = {"task.start_mm": np.asarray(task.start_mm) * MM, "task.goal_mm": goal_of(task)}
    failures = {}
    for key, xy in poses.items():
        try:
            contact_pose(hand, xy, radius)
        except ValueError as err:
            failures[key] = err
    if failures:
        # No grasp at either end: the object's size is what does not fit; at one end only,
        # that end's position is.
        key = "task.object_radius_mm" if len(failures) == len(poses) else next(iter(failures))
        where, err = next(iter(failures.items()))
        raise ConfigError(key, f"the object does not fit the hand at {where}: {err}")
    # MPPI needs both fingertips on the object all the way across: a path through a place
    # the hand cannot grasp would fail at run time, so refuse it now. One more grasp search
    # (~0.7 s), at the path's middle: between two ends it can grasp, that is where a hand's
    # workspace is most likely to be left.
    middle = (poses["task.start_mm"] + poses["task.goal_mm"]) / 2
    try:
        contact_pose(hand, middle, radius)
    except ValueError as err:
        raise ConfigError(
            "task.goal_mm",
            f"the hand cannot hold the object half-way from task.start_mm to task.goal_mm, "
            f"at ({middle[0] / MM:.1f}, {middle[1] / MM:.1f}) mm: {err}",
        ) from None

    modality = cfg.modality
    _require(
        modality.truncate_mm is None or modality.truncate_mm > 0,
        "modality.truncate_mm",
        "must be > 0 mm, or null for no truncation",
    )
    flt = cfg.filter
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

    ctrl = cfg.controller
    _require(ctrl.rate_hz > 0, "controller.rate_hz", "must be > 0")
    if ctrl.name == "mppi":
        _require(
            ctrl.rollouts >= 9 and ctrl.rollouts % 9 == 0,
            "controller.rollouts",
            f"must be a positive multiple of 9 (rollouts per braking configuration x 9), "
            f"got {ctrl.rollouts}",
        )
        _require(ctrl.horizon >= 1, "controller.horizon", "must be >= 1")
        _require(ctrl.lambda_ > 0, "controller.lambda_", "must be > 0")
        _require(
            0 <= ctrl.switch_threshold < 1,
            "controller.switch_threshold",
            "must be in [0, 1)",
        )

    backend = cfg.backend
    if backend.name == "sim":
        _require(backend.timestep_s > 0, "backend.timestep_s", "must be > 0")
        _require(backend.tof.cone_rays >= 1, "backend.tof.cone_rays", "must be >= 1")
        for key in ("sigma_mm",):
            _require(backend.tof[key] >= 0, f"backend.tof.{key}", "must be >= 0")
        for key in ("outlier_prob", "dropout_prob"):
            _require(0 <= backend.tof[key] <= 1, f"backend.tof.{key}", "must be in [0, 1]")
