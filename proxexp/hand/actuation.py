"""The hand's actuation, in one place: motors, tendons, joint springs and brakes (design §1).

Each finger's motor winds its tendon on a pulley of radius ``r_p``; the tendon runs over the
finger's three joints with moment arms ``r_j``, so flexing them takes up ``sum_j r_j q_j`` of
it. What the pulley winds beyond that stretches the tendon, which pulls but cannot push::

    stretch   s     = r_p theta - sum_j r_j q_j
    tension   T     = k_t max(s, 0)
    torque    tau_j = r_j T - k_j q_j - preload        (flexion positive)

A spring in every joint extends it against the tendon; an engaged brake locks its joint until
the torque on it exceeds the holding torque, and then lets it slip with the excess. The
PyBullet world, the batched dynamics model and the approach controller all compute these
quantities here, from constants read from the hand config once.

Layout: joint-first. A per-joint array is ``(3, ...)`` (joint, then anything: finger, batch);
a per-finger array (motor position, stretch, tension) is the same without the joint axis,
``(...)``. The world passes ``(3, 2)`` views of its hand-order joint angles
(:func:`~proxexp.hand.joint_first`), the approach one finger's ``(3,)``, the dynamics model
contiguous ``(3, 2, B)`` blocks (each elementwise operation then runs over one contiguous
block, which keeps its sub-step fast).

Rounding: the operations keep the order the world, model and approach each used, so logged runs
stay bit-identical (``r_j T - k_j q_j - preload`` is not regrouped as ``r_j T - (k_j q_j +
preload)``). The tendon excursion sums the joints in order, ``(r_0 q_0 + r_1 q_1) + r_2 q_2``,
in numpy's sums over three values and in the compiled :func:`physics_step` the world steps with.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from proxexp.config import HandConfig
from proxexp.portable import compiled, np_clip, np_maximum

MM = 1e-3


@dataclass(frozen=True, eq=False)  # arrays inside: == would be ambiguous, not a comparison
class Actuation:
    """The hand's motors, tendons, springs and brakes in SI units, from a :class:`HandConfig`.

    Attributes:
        pulley_radius: motor pulley radius ``r_p`` [m].
        moment_arms: ``(3,)`` the tendon's moment arm ``r_j`` at each joint [m].
        tendon_stiffness: ``k_t`` [N/m].
        spring_stiffness: ``(3,)`` each joint's spring ``k_j`` [Nm/rad].
        spring_preload: the springs' torque at zero angle [Nm].
        joint_damping: viscous damping of every joint [Nm s/rad].
        brake_holding_torque: the torque an engaged brake holds before it slips [Nm].
        motor_min, motor_max: the motors' range [rad] (motor zero: the tendon just taut
            with the finger extended).
        motor_max_speed: the motors' profile velocity [rad/s].
    """

    pulley_radius: float
    moment_arms: np.ndarray
    tendon_stiffness: float
    spring_stiffness: np.ndarray
    spring_preload: float
    joint_damping: float
    brake_holding_torque: float
    motor_min: float
    motor_max: float
    motor_max_speed: float
    # The constants one physics step reads (:func:`physics_step`), packed once.
    packed: np.ndarray = field(init=False, repr=False, compare=False)
    # Per number of dimensions of a joint-first array: the constants shaped (3, 1, ...) to
    # broadcast against it and the axes that put its joint axis last, made once (the model
    # asks every sub-step).
    _columns: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    @classmethod
    def from_config(cls, cfg: HandConfig) -> Actuation:
        """Read the actuation keys of the hand config, converting mm to m once."""
        return cls(
            pulley_radius=cfg.motor_pulley_radius_mm * MM,
            moment_arms=np.asarray(cfg.tendon_moment_arms_mm, dtype=float) * MM,
            tendon_stiffness=float(cfg.tendon_stiffness_n_per_m),
            spring_stiffness=np.asarray(cfg.spring_stiffness_nm_per_rad, dtype=float),
            spring_preload=float(cfg.spring_preload_nm),
            joint_damping=float(cfg.joint_damping_nms_per_rad),
            brake_holding_torque=float(cfg.brake_holding_torque_nm),
            motor_min=float(cfg.motor_min_rad),
            motor_max=float(cfg.motor_max_rad),
            motor_max_speed=float(cfg.motor_max_speed_rad_s),
        )

    def __post_init__(self) -> None:
        packed = np.empty(_N_PACKED)
        packed[_PULLEY], packed[_K_TENDON] = self.pulley_radius, self.tendon_stiffness
        packed[_PRELOAD], packed[_DAMPING] = self.spring_preload, self.joint_damping
        packed[_SPEED] = self.motor_max_speed
        packed[_ARMS : _ARMS + 3] = self.moment_arms
        packed[_SPRINGS : _SPRINGS + 3] = self.spring_stiffness
        packed.flags.writeable = False
        object.__setattr__(self, "packed", packed)

    def _column(self, ndim: int) -> tuple:
        """``r_j``, ``k_j`` and ``k_t r_j^2`` shaped ``(3, 1, ...)`` for ``ndim``-D arrays, and
        the axes that move the joint axis of such an array last."""
        columns = self._columns.get(ndim)
        if columns is None:
            shape = (len(self.moment_arms),) + (1,) * (ndim - 1)
            arms = self.moment_arms.reshape(shape)
            tendon = self.tendon_stiffness * arms**2
            joint_last = (*range(1, ndim), 0)
            columns = (arms, self.spring_stiffness.reshape(shape), tendon, joint_last)
            self._columns[ndim] = columns
        return columns

    # ------------------------------------------------------------------ tendon
    def tendon_excursion(self, q: np.ndarray) -> np.ndarray:
        """``sum_j r_j q_j`` [m]: the tendon the joints ``q`` ``(3, ...)`` [rad] take up."""
        # A sum in a fixed order, not a BLAS product (whose kernels round by the CPU).
        arms = self._column(np.ndim(q))[0]
        return (q * arms).sum(axis=0)

    def stretch(self, motor: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The tendon's stretch ``(...)`` [m] (negative: slack) at motor positions ``motor``
        ``(...)`` [rad] and joint angles ``q`` ``(3, ...)`` [rad]."""
        return self.pulley_radius * motor - self.tendon_excursion(q)

    def tension(self, stretch: np.ndarray) -> np.ndarray:
        """The tendon's tension [N] at ``stretch`` [m]: zero when slack."""
        return self.tendon_stiffness * np.maximum(stretch, 0.0)

    def motor_for_stretch(self, q: np.ndarray, stretch: np.ndarray) -> np.ndarray:
        """The motor position ``(...)`` [rad] that stretches the tendon by ``stretch`` [m] with
        the joints at ``q`` ``(3, ...)`` [rad]."""
        return (self.tendon_excursion(q) + stretch) / self.pulley_radius

    def slack_motor(self, q: np.ndarray) -> np.ndarray:
        """The motor position ``(...)`` [rad] at which the tendon just goes taut (zero stretch)
        with the joints at ``q`` ``(3, ...)`` [rad]."""
        return self.tendon_excursion(q) / self.pulley_radius

    # ------------------------------------------------------------------ joints
    def joint_torque(self, tension: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``(3, ...)`` torque [Nm] of tendon and springs on each joint: ``r_j T - k_j q_j -
        preload``, for tension ``(...)`` [N] and joint angles ``q`` ``(3, ...)`` [rad]."""
        arms, springs, _, _ = self._column(np.ndim(q))
        return arms * tension - springs * q - self.spring_preload

    def spring_torque(self, q: np.ndarray) -> np.ndarray:
        """``(3, ...)`` the springs' extending torque ``k_j q_j + preload`` [Nm] at ``q``."""
        return self._column(np.ndim(q))[1] * q + self.spring_preload

    def balancing_stretch(self, q: np.ndarray) -> np.ndarray:
        """``(3, ...)`` the stretch [m] whose tension holds each joint's spring at ``q_j``:
        ``(k_j q_j + preload) / (r_j k_t)``."""
        arms = self._column(np.ndim(q))[0]
        return self.spring_torque(q) / (arms * self.tendon_stiffness)

    def joint_stiffness(self, stretch: np.ndarray) -> np.ndarray:
        """``(3, ...)`` each joint's stiffness [Nm/rad] from its spring and, where the tendon
        is taut, the tendon (``k_j + k_t r_j^2``), for the tendon's ``stretch`` ``(...)``."""
        _, springs, tendon, _ = self._column(np.ndim(stretch) + 1)
        return springs + tendon * (stretch > 0.0)

    def equilibrium_gain(self) -> np.ndarray:
        """``(3,)`` motor radians per joint radian of a lone free joint at equilibrium:
        ``(k_j + k_t r_j^2) / (r_j k_t r_p)``."""
        stiffness = self.spring_stiffness + self.tendon_stiffness * self.moment_arms**2
        return stiffness / (self.moment_arms * self.tendon_stiffness * self.pulley_radius)

    # ------------------------------------------------------------------ brakes
    def brake_limits(self, brakes: np.ndarray) -> np.ndarray:
        """The torque [Nm] each brake holds: its holding torque where engaged, else 0."""
        return np.where(brakes, self.brake_holding_torque, 0.0)

    def braked_torque(self, tau: np.ndarray, braked: np.ndarray) -> np.ndarray:
        """The torque that moves each joint: ``tau`` where free; where braked, only its excess
        over the holding torque (zero below it: the brake holds)."""
        slip = np.sign(tau) * np.maximum(np.abs(tau) - self.brake_holding_torque, 0.0)
        return np.where(braked, slip, tau)

    # ------------------------------------------------------------------ motors
    def clip_motor(self, theta: np.ndarray) -> np.ndarray:
        """Motor positions or targets [rad] clamped to the motors' range."""
        return np.clip(theta, self.motor_min, self.motor_max)

    def motor_step(self, motor: np.ndarray, target: np.ndarray, h: float) -> np.ndarray:
        """Motor positions after ``h`` seconds moving toward ``target`` at most at full speed."""
        step = self.motor_max_speed * h
        return motor + np.clip(target - motor, -step, step)


# Slots of :attr:`Actuation.packed`.
_PULLEY, _K_TENDON, _PRELOAD, _DAMPING, _SPEED, _ARMS, _SPRINGS = 0, 1, 2, 3, 4, 5, 8
_N_PACKED = 11


@compiled
def motor_step(motor, target, step):
    """One motor at ``motor`` after moving toward ``target`` at most ``step`` [rad]: what
    :meth:`Actuation.motor_step` does, for one number (the model's sub-step and the world's
    physics step)."""
    return motor + np_clip(target - motor, -step, step)


@compiled
def physics_step(a, motor, target, h, q, qd, extra, moved, tau):
    """The world's motors after ``h`` s and the torques on its joints, in one call.

    The motors ``(2,)`` step toward ``target`` (:meth:`Actuation.motor_step`) into
    ``moved``; ``tau`` ``(6,)`` gets each joint's tendon, spring and preload torque at
    those motors and the joint angles ``q`` ``(6,)`` (hand order, :meth:`Actuation.stretch`,
    :meth:`~Actuation.tension`, :meth:`~Actuation.joint_torque`), less the damping of the
    velocities ``qd``, plus ``extra``. The operations and their order are those methods',
    so the bits are theirs (the tendon's excursion sums the joints in order, as numpy's sum
    over three does). ``a`` is :attr:`Actuation.packed`.
    """
    step = a[_SPEED] * h
    for f in range(2):
        m = motor_step(motor[f], target[f], step)
        moved[f] = m
        excursion = q[3 * f] * a[_ARMS] + q[3 * f + 1] * a[_ARMS + 1] + q[3 * f + 2] * a[_ARMS + 2]
        tension = a[_K_TENDON] * np_maximum(a[_PULLEY] * m - excursion, 0.0)
        for j in range(3):
            k = 3 * f + j
            torque = a[_ARMS + j] * tension - a[_SPRINGS + j] * q[k] - a[_PRELOAD]
            tau[k] = torque - a[_DAMPING] * qd[k] + extra[k]
