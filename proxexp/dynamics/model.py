"""A fast, batched, quasi-static planar model of the hand pushing the object (design §4, §10).

It serves the MPPI rollouts (batch 297) and the particle filter's motion model (batch 1000),
so its arithmetic is the compiled sub-step of :mod:`.substep`, one rollout at a time looped
over a leading batch axis, and it reads its numbers from the one hand
description and the task config. The physics is the shared one of the PyBullet world (the
tendon, springs, brakes and motors computed by the hand's :class:`~proxexp.hand.Actuation`),
reduced to what matters at 5 Hz:

- each motor moves toward its target at most ``motor_max_speed_rad_s``;
- tendon tension ``T = k_t * max(r_p * theta - sum_j r_j q_j, 0)``, joint torque
  ``tau_j = r_j T - k_j q_j - preload + tau_contact``;
- joints have no inertia: a free joint's velocity is its torque over the joint damping,
  integrated semi-implicitly in the joint's own stiffness (tendon, spring and contact) so a
  sub-step of tens of milliseconds stays stable; a braked joint stays put unless its torque
  exceeds the holding torque, and then slips with the excess;
- the fingertips are compliant discs (penalty force ``k_c * penetration`` along the normal);
  the object is pushed out of penetration each sub-step, but only by the part of the net
  contact force that exceeds its resistance: Coulomb friction with the support
  (``mu * m * g``) plus the fingertips' friction (``mu_tip * N``) against the object sliding
  across them, so a finger pressing on an object it cannot move (squeezed against the other
  fingertip) stops;
- links and palm are rigid: the object is pushed out of them; an object resting on the
  palm and pushed into it slides along it only with the part of the push that beats the
  palm's Coulomb friction on the pressing force (hand=pinning's fingertips reach only the
  object's upper half, so every push across the hand presses it onto the palm; an object
  held off the palm, as hand=opposed holds it, meets only the support's friction).

- an object whose orientation matters (a box) also turns: the fingertips' forces act at
  their contact points, and the object slides and turns together on an ellipsoidal limit
  surface (the force limit above; the torque limit the support's friction times the
  footprint's mean radius, plus, pressed onto the palm, that press times its half-width, as
  it would have to pivot on a corner). A cylinder's contact normals pass through its centre:
  it never turns, and the model leaves its orientation out.

With ``dynamics.tip_stick`` (off by default) the fingertips also have static friction,
Coulomb at the hand's ``fingertip_friction``. A cylinder does not move where the two touching
fingertips' tangential friction can balance the net push (force balance only: the torque the
two tangential forces leave is not checked, as the model does not track a cylinder's turn).
Each touching fingertip's friction resists its finger's joints. Beyond the hold the object
slides against ``tip_friction`` as without it (no kinetic friction at 0.8: the prediction
jumps at the limit).

With ``dynamics.contact=joint`` the fingertips' contacts are solved with the fingers and the
object together instead (:func:`.substep.joint_substep` says how): Coulomb friction at the
hand's ``fingertip_friction`` at each fingertip, which sticks or slides, so a fingertip drags
what it sticks to, two hold what their friction cones can balance, and a finger pushing an
object that yields is not slowed as if it met a wall. ``tip_friction`` and ``tip_stick`` are
the sequential solve's and are not used there.

Every contact's depth and direction comes from the object's shape (:mod:`proxexp.objects`).
In the sequential solve, not modelled: fingertip friction dragging the object along with a
fingertip's tangential motion (``tip_stick`` slows the finger but puts no tangential force
back on the object), finger-finger contact, the links resisting a turn (they only push the
object out).
"""

from __future__ import annotations

import itertools
from functools import partial

import numpy as np

import proxexp.dynamics.substep as substep
from proxexp import parallel
from proxexp.config import ContactSolve, DynamicsConfig, TaskConfig
from proxexp.dynamics.layout import (
    A_BRAKES,
    A_MOTOR,
    CONTACT,
    MOTOR,
    NU,
    NX,
    OBJ_THETA,
    OBJ_VEL,
    OBJ_XY,
    QDOT,
    Q,
)
from proxexp.hand import (
    JOINTS_PER_FINGER,
    N_FINGERS,
    N_JOINTS,
    HandDescription,
)
from proxexp.objects import ALIGNED, ObjectShape

MM = 1e-3
GRAVITY = 9.81
# The joint contact solve's stuck fingertip: its tangential stiffness over the normal's. A
# soft elastomer's is of order one (Mindlin's ratio, 2(1 - nu) / (2 - nu), is about 0.7 for
# PDMS); 1, as 0.3, 3 and 10 were no better on tuning seeds' logs (decision 0023).
TANGENT_STIFFNESS_RATIO = 1.0
# ...and the farthest a fingertip that can reach the object travels in one piece of a
# sub-step [m]: the contact is linearised at each piece's start.
JOINT_TRAVEL = 2e-3


def make_state(
    joint_angles: np.ndarray,
    motor_positions: np.ndarray,
    object_xy: np.ndarray,
    contacts: np.ndarray | None = None,
    joint_velocities: np.ndarray | None = None,
    object_velocity: np.ndarray | None = None,
    object_theta: np.ndarray | float | None = None,
) -> np.ndarray:
    """Assemble a state vector (or batch) in the layout above.

    Args:
        joint_angles: ``(..., 6)`` [rad].
        motor_positions: ``(..., 2)`` [rad].
        object_xy: ``(..., 2)`` [m].
        contacts: ``(..., 2)`` bool; zeros if not given.
        joint_velocities: ``(..., 6)`` [rad/s]; zeros if not given.
        object_velocity: ``(..., 2)`` [m/s]; zeros if not given.
        object_theta: ``(...)`` the object's orientation [rad]; zero if not given.

    Returns:
        ``(..., 21)`` state.
    """
    q = np.asarray(joint_angles, dtype=float)
    batch = np.broadcast_shapes(
        q.shape[:-1], np.shape(motor_positions)[:-1], np.shape(object_xy)[:-1]
    )
    state = np.zeros((*batch, NX))
    state[..., Q] = q
    state[..., MOTOR] = motor_positions
    state[..., OBJ_XY] = object_xy
    if contacts is not None:
        state[..., CONTACT] = np.asarray(contacts, dtype=float)
    if joint_velocities is not None:
        state[..., QDOT] = joint_velocities
    if object_velocity is not None:
        state[..., OBJ_VEL] = object_velocity
    if object_theta is not None:
        state[..., OBJ_THETA] = object_theta
    return state


def make_action(motor_targets: np.ndarray, brakes: np.ndarray) -> np.ndarray:
    """``(..., 8)`` action from motor targets ``(..., 2)`` [rad] and brakes ``(..., 6)`` bool."""
    targets = np.asarray(motor_targets, dtype=float)
    b = np.asarray(brakes, dtype=float)
    batch = np.broadcast_shapes(targets.shape[:-1], b.shape[:-1])
    action = np.empty((*batch, NU))
    action[..., A_MOTOR] = targets
    action[..., A_BRAKES] = b
    return action


def _belief(believed: float | None, given: float) -> float:
    """The model's belief of a quantity: the fitted value where there is one, else what the
    hand or the task gives."""
    return float(given if believed is None else believed)


class HandDynamics:
    """Batched quasi-static model: ``step(state (B, 21), action (B, 8)) -> (B, 21)``.

    Built from the run's configs only, so tests exercise the model the runs use; a test that
    needs other physics says so with a changed config (``dataclasses.replace``).

    Args:
        hand: the hand description (geometry, tendon, springs, brakes, fingertip contact:
            the model's penalty stiffness is the PDMS's
            ``fingertip_contact_stiffness_n_per_m``; a finger pushing a sliding object
            advances each sub-step by about its torque over this stiffness times the squared
            lever).
        shape: the object's shape.
        task: the object's mass, the support's nominal Coulomb coefficient.
        cfg: the ``dynamics`` group: the longest internal sub-step (a step is split into
            equal sub-steps no longer than it), the contact tolerance (a fingertip within it
            of the object counts as touching), and the model's beliefs of the palm's
            friction (an object pressed onto the palm slides along it only with the part of
            the push that beats it) and of the fingertips' against the object sliding across
            them (null: the hand's ``fingertip_friction``).
        dt: duration of one :meth:`step` [s]: the control period for MPPI, the sensor period
            for the filter's motion model.
    """

    def __init__(
        self,
        hand: HandDescription,
        shape: ObjectShape,
        task: TaskConfig,
        cfg: DynamicsConfig,
        dt: float,
    ) -> None:
        hand_cfg = hand.config
        self.hand = hand
        self.dt = float(dt)
        self.substep = float(cfg.substep_s)
        self.shape = shape
        self.turns = shape.oriented
        support_friction = _belief(cfg.support_friction, task.support_friction)
        # [N], what a push must beat
        self.support_force = support_friction * task.object_mass_kg * GRAVITY
        # [N m], what a turn must beat
        self.support_torque = self.support_force * shape.friction_radius() if self.turns else 0.0
        self.contact_tolerance = cfg.contact_tolerance_mm * MM
        self.actuation = hand.actuation
        self.k_contact = _belief(
            cfg.contact_stiffness_n_per_m, hand_cfg.fingertip_contact_stiffness_n_per_m
        )
        self.joint_damping = _belief(cfg.joint_damping_nms_per_rad, self.actuation.joint_damping)
        self.tip_friction = (
            hand_cfg.fingertip_friction if cfg.tip_friction is None else cfg.tip_friction
        )
        self.q_lo = hand.joint_min
        self.q_hi = hand.joint_max
        # (3,) the stretch that holds each joint's spring at its upper limit (motor_limits).
        self.limit_stretch = self.actuation.balancing_stretch(np.full(JOINTS_PER_FINGER, self.q_hi))
        self.tip_radius = hand.fingertip_radius
        caps = hand.capsules(np.zeros(N_JOINTS))
        palm = np.flatnonzero(caps.finger == -1)[0]
        self.palm_a = caps.start[palm]
        self.palm_e = caps.end[palm] - caps.start[palm]
        self.palm_radius = float(caps.radius[palm])
        self.link_radius = hand.link_radius
        self.palm_surface = hand.palm_surface_y
        self.palm_friction = float(cfg.palm_friction)
        self.tip_stick = bool(cfg.tip_stick)
        self.stick_friction = _belief(cfg.fingertip_friction, hand_cfg.fingertip_friction)
        self.palm_tolerance = self.contact_tolerance
        self._below = shape.support(0.0, -1.0, ALIGNED)
        # The numbers the compiled sub-step reads (proxexp.dynamics.substep), in its slots.
        actuation = self.actuation
        self.constants = substep.pack(
            motor_speed=actuation.motor_max_speed,
            motor_min=actuation.motor_min,
            motor_max=actuation.motor_max,
            pulley=actuation.pulley_radius,
            k_tendon=actuation.tendon_stiffness,
            preload=actuation.spring_preload,
            damping=self.joint_damping,
            brake_hold=actuation.brake_holding_torque,
            q_lo=self.q_lo,
            q_hi=self.q_hi,
            tip_radius=self.tip_radius,
            k_contact=self.k_contact,
            support_force=self.support_force,
            support_torque=self.support_torque,
            tip_friction=self.tip_friction,
            palm_friction=self.palm_friction,
            stick_friction=self.stick_friction,
            palm_tolerance=self.palm_tolerance,
            palm_surface=self.palm_surface,
            below=self._below,
            link_radius=self.link_radius,
            palm_ax=self.palm_a[0],
            palm_ay=self.palm_a[1],
            palm_ex=self.palm_e[0],
            palm_radius=self.palm_radius,
            contact_tolerance=self.contact_tolerance,
            shape_code=shape.code,
            size_a=shape.size[0],
            size_b=shape.size[1],
            turns=self.turns,
            tip_stick=self.tip_stick,
            # The joint solve's: a shape's turn on its support meets its friction at the
            # footprint's outline, where the world's support touches it (a cylinder's rim, a
            # box's corners); a sticking contact's tangent is a spring this stiff.
            spin_torque=self.support_force * shape.reach(),
            k_tangent=TANGENT_STIFFNESS_RATIO * self.k_contact,
            joint_solve=cfg.contact == ContactSolve.joint,
            joint_travel=JOINT_TRAVEL,
            # A link farther than this from an object's centre cannot touch it (1 mm to spare).
            link_reach=hand.link_radius + shape.reach() + 1e-3,
            palm_reach=self.palm_radius + shape.reach() + 1e-3,  # the same, from its axis
            arms=actuation.moment_arms,
            springs=actuation.spring_stiffness,
            tendon=actuation.tendon_stiffness * actuation.moment_arms**2,  # k_t r_j^2
            lengths=hand.link_lengths,
            base_x=hand.base_xy[:, 0],
            base_y=hand.base_xy[:, 1],
            flex=hand.flex_sign,
            headings=hand.zero_headings.T,
        )

    def sub_steps(self, dt: float) -> tuple[int, float]:
        """How many equal sub-steps a ``dt`` takes, none longer than :attr:`substep`, and
        their length [s]."""
        n_sub = max(1, int(np.ceil(dt / self.substep - 1e-9)))
        return n_sub, dt / n_sub

    def step(self, state: np.ndarray, action: np.ndarray, dt: float | None = None) -> np.ndarray:
        """Predict the state ``dt`` seconds after applying ``action``.

        Args:
            state: ``(B, 21)`` states (layout in :mod:`.layout`).
            action: ``(B, 8)`` or ``(8,)`` actions: motor targets and brakes.
            dt: duration [s]; :attr:`dt` if None.

        Returns:
            ``(B, 21)`` next states; velocities are the mean over the step, contacts the
            fingertip contact flags at its end.
        """
        dt = self.dt if dt is None else float(dt)
        state = np.ascontiguousarray(np.atleast_2d(np.asarray(state, dtype=float)))
        action = np.ascontiguousarray(np.atleast_2d(np.asarray(action, dtype=float)))
        if len(action) != 1 and len(action) != len(state):
            raise ValueError(f"{len(action)} actions for {len(state)} states")
        out = np.empty_like(state)
        n_sub, h = self.sub_steps(dt)
        c = self.constants
        substep.STEP[substep.joint_solve(c)](c, state, action, n_sub, h, dt, out)
        return out

    __call__ = step

    def joint_points(self, joint_angles: np.ndarray) -> np.ndarray:
        """``(B, 2, 4, 2)`` the joint points the model computes for ``joint_angles`` ``(B, 6)``
        (as :meth:`HandDescription.joint_points`, by the sub-step's own arithmetic)."""
        q = np.ascontiguousarray(np.atleast_2d(np.asarray(joint_angles, dtype=float)))
        out = np.empty((len(q), N_FINGERS, 4, 2))
        substep.joint_points(self.constants, q, out)
        return out

    def contacts(self, state: np.ndarray) -> np.ndarray:
        """``(B, 2)`` bool: does each fingertip touch the object in ``state`` (B, 21)?"""
        state = np.ascontiguousarray(np.atleast_2d(np.asarray(state, dtype=float)))
        out = np.empty((len(state), N_FINGERS), dtype=bool)
        substep.contacts(self.constants, state, out)
        return out

    def predict_object(
        self,
        object_xy: np.ndarray,
        joint_angles: np.ndarray,
        motor_positions: np.ndarray,
        action: np.ndarray,
        dt: float,
    ) -> np.ndarray:
        """The filter's motion model: each hypothesis's object pose after ``dt``.

        The hand's state (from the encoders) is the same for every particle; only the object
        hypothesis differs.

        Args:
            object_xy: ``(N, 2)`` object position hypotheses [m], or ``(N, 3)`` poses with
                the orientation [rad] last, for a shape that turns.
            joint_angles: ``(6,)`` encoder joint angles [rad].
            motor_positions: ``(2,)`` present motor positions [rad].
            action: ``(8,)`` executed action (see :func:`make_action`), or a
                :class:`proxexp.world.Action`.
            dt: how long the action acts [s] (one sensor period, 1/30 s).

        Returns:
            ``(N, 2)`` predicted object positions [m] (``(N, 3)`` poses for ``(N, 3)``).
        """
        if hasattr(action, "motor_targets"):
            action = make_action(action.motor_targets, action.brakes)
        object_xy = np.asarray(object_xy, dtype=float)
        posed = object_xy.shape[-1] == 3
        poses = np.zeros((len(object_xy), 3))
        poses[:, :2] = object_xy[:, :2]
        if posed and self.turns:
            poses[:, 2] = object_xy[:, 2]
        out = np.empty_like(poses)
        n_sub, h = self.sub_steps(float(dt))
        c = self.constants
        joint = substep.joint_solve(c)
        start = substep.PREDICT_START[joint](
            c,
            np.asarray(joint_angles, dtype=float).reshape(N_JOINTS).copy(),
            np.asarray(motor_positions, dtype=float).reshape(N_FINGERS).copy(),
            np.asarray(action, dtype=float).reshape(1, NU).copy(),
            h,
        )
        # The hypotheses shared among the run's threads (each is computed alone).
        bounds = np.linspace(0, len(poses), parallel.pieces() + 1).astype(int)
        parallel.run_parts(
            [
                partial(substep.PREDICT_PART[joint], c, start, poses, lo, hi, n_sub, h, out)
                for lo, hi in itertools.pairwise(bounds)
            ]
        )
        return out if posed else out[:, :2].copy()

    def motor_limits(self, joint_angles: np.ndarray, brakes: np.ndarray) -> np.ndarray:
        """Motor targets that keep every free joint's tendon equilibrium within its limits.

        With a finger's braked joints where they are, the free joint ``j`` settles where
        ``r_j k_t (r_p theta - sum_i r_i q_i) = k_j q_j + preload``; the upper bound is the
        ``theta`` that puts that equilibrium at ``joint_max`` (for the most limiting free joint
        of the finger), the lower bound the motor's own minimum (a slack tendon leaves the
        spring holding the joint at 0).

        Args:
            joint_angles: ``(..., 6)`` present joint angles [rad].
            brakes: ``(..., 6)`` bool, True where engaged.

        Returns:
            ``(..., 2, 2)``: per finger ``[lo, hi]`` motor target bounds [rad].
        """
        joint_angles, brakes = np.broadcast_arrays(
            np.asarray(joint_angles, dtype=float), np.asarray(brakes, dtype=float)
        )
        batch = joint_angles.shape[:-1]
        out = np.empty((*batch, N_FINGERS, 2))
        substep.motor_bounds(
            self.constants,
            self.limit_stretch,
            np.ascontiguousarray(joint_angles.reshape(-1, N_JOINTS)),
            np.ascontiguousarray(brakes.reshape(-1, N_JOINTS)),
            out.reshape(-1, N_FINGERS, 2),
        )
        return out
