"""The PyBullet world (``backend=sim``): the tendon-driven hand, its sensors and the object.

The hand is built from the one :class:`~proxexp.hand.HandDescription` as a URDF written to a
temporary file: a fixed palm, two chains of three revolute joints about z in the horizontal
plane at ``hand.hand_height``, and a fingertip disc fixed to each distal link. The object is an
upright cylinder standing on a support plane.

Actuation is the hand's own (:class:`~proxexp.hand.Actuation`, which the batched dynamics
model and the approach controller compute with too):

* each finger's motor moves toward its target at most ``motor_max_speed_rad_s``;
* tendon tension ``T = k_t * max(r_p*theta - sum_j r_j*q_j, 0)``;
* joint torque ``tau_j = r_j*T - k_j*q_j - preload - damping*qdot_j``, applied every physics
  step with ``TORQUE_CONTROL``;
* brakes are PyBullet velocity motors with target velocity 0 whose maximum force is the
  holding torque (engaged) or 0 (released): a lock that slips when the torque on the joint
  exceeds the holding torque.

PyBullet keeps a joint's velocity motor alive across steps while ``TORQUE_CONTROL`` only adds
a torque for the next step, so both act on the same joint (tests/test_world_sim.py checks
that the brake holds below and slips above its holding torque).
"""

from __future__ import annotations

import os
import tempfile

import numpy as np
import pybullet as p

from proxexp import portable
from proxexp.config import SimBackendConfig, TaskConfig, ToFModel
from proxexp.hand import (
    JOINTS_PER_FINGER,
    N_FINGERS,
    N_JOINTS,
    HandDescription,
    joint_first,
    joint_order,
)
from proxexp.hand.actuation import physics_step
from proxexp.objects import ALIGNED, ObjectShape
from proxexp.sensing import Encoders, FiducialTracker, ToFNoise, cone_angles, turn_beams
from proxexp.world.base import Action, Observation

MM = 1e-3

# Collision filter groups: each fingertip its own bit so a module's rays can skip its own
# PDMS disc (the module sits inside it); everything else shares the third bit.
GROUP_TIP = (1, 2)
GROUP_OTHER = 4
GROUP_ALL = 0xFFFF
# PyBullet applies a link's contact stiffness and damping at every point of a contact
# manifold. A fingertip disc meets the upright cylinder along a vertical line, for which the
# manifold fills to its 4 points; each point gets a quarter so the contact as a whole has the
# configured stiffness (tests/test_world_sim.py measures it).
FINGERTIP_MANIFOLD_POINTS = 4
# rayTestBatch silently returns nothing for more rays than this in one call.
MAX_RAYS_PER_BATCH = 16383


def _origin(xyz, rpy=(0.0, 0.0, 0.0)) -> str:
    return '<origin xyz="{} {} {}" rpy="{} {} {}"/>'.format(*xyz, *rpy)


def _inertial(mass: float, inertia: float) -> str:
    return (
        f'<inertial><mass value="{mass}"/>'
        f'<inertia ixx="{inertia}" iyy="{inertia}" izz="{inertia}" ixy="0" ixz="0" iyz="0"/>'
        "</inertial>"
    )


def _capsule_collision(start: np.ndarray, end: np.ndarray, radius: float) -> str:
    """A URDF collision capsule swept along the planar segment ``start``-``end``.

    Args:
        start, end: ``(2,)`` segment end points in the link's frame [m].
        radius: [m].

    URDF capsules lie along their local z axis with ``length`` between the two cap centres:
    pitch by pi/2 turns z onto x, yaw then turns x onto the segment's heading.
    """
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    axis = end - start
    mid = (start + end) / 2
    yaw = float(portable.arctan2(axis[1], axis[0]))
    return (
        "<collision>"
        + _origin((float(mid[0]), float(mid[1]), 0.0), (0.0, np.pi / 2, yaw))
        + f'<geometry><capsule radius="{float(radius)}" '
        f'length="{float(portable.norm(axis))}"/></geometry>'
        "</collision>"
    )


def hand_urdf(hand: HandDescription, backend: SimBackendConfig) -> str:
    """The hand as a URDF document, in the hand's planar frame (the base sits at the plane).

    Link order (PyBullet link indices): for each finger, its three links then its fingertip:
    ``[L0, L1, L2, Ltip, R0, R1, R2, Rtip]``; joint ``j`` of finger ``f`` is link ``4*f + j``.
    Every link frame starts at its joint and is aligned with the world at zero angles, when
    each finger points along +y.

    Every shape is the hand description's own capsule (:meth:`HandDescription.capsules`) at
    zero angles, expressed in its link's frame, so the world's palm, links and fingertips are
    exactly what the filter's expected readings and the drawings use.
    """
    q0 = np.zeros(N_JOINTS)
    caps = hand.capsules(q0)
    joints = hand.joint_points(q0)  # (2, 4, 2): link frame origins at zero angles
    palm = int(np.flatnonzero(caps.finger == -1)[0])
    parts = [
        '<?xml version="1.0"?><robot name="proxexp_hand">',
        '<link name="palm">',
        _inertial(1.0, 1e-2),
        _capsule_collision(caps.start[palm], caps.end[palm], caps.radius[palm]),
        "</link>",
    ]
    for f, side in enumerate(("left", "right")):
        links = np.flatnonzero((caps.finger == f) & ~caps.is_fingertip)
        tip = int(np.flatnonzero((caps.finger == f) & caps.is_fingertip)[0])
        parent, parent_origin = "palm", np.zeros(2)
        for k in range(JOINTS_PER_FINGER):
            name = f"{side}_link{k}"
            frame = joints[f, k]
            c = links[k]
            origin = frame - parent_origin
            parts += [
                f'<link name="{name}">',
                _inertial(backend.link_mass_kg, backend.link_inertia_kg_m2),
                _capsule_collision(caps.start[c] - frame, caps.end[c] - frame, caps.radius[c]),
                "</link>",
                f'<joint name="{side}_j{k}" type="revolute">',
                f'<parent link="{parent}"/><child link="{name}"/>',
                _origin((float(origin[0]), float(origin[1]), 0.0)),
                f'<axis xyz="0 0 {hand.flex_sign[f]:.0f}"/>',
                f'<limit lower="{hand.joint_min}" upper="{hand.joint_max}" '
                'effort="100" velocity="100"/>',
                "</joint>",
            ]
            parent, parent_origin = name, frame
        # The fingertip is a disc (a capsule of zero length): an upright cylinder in 3-D.
        tip_frame = joints[f, JOINTS_PER_FINGER]
        centre = caps.start[tip] - tip_frame
        origin = tip_frame - parent_origin
        parts += [
            f'<link name="{side}_tip">',
            _inertial(backend.fingertip_mass_kg, backend.link_inertia_kg_m2),
            "<collision>",
            _origin((float(centre[0]), float(centre[1]), 0.0)),
            f'<geometry><cylinder radius="{float(caps.radius[tip])}" '
            f'length="{backend.fingertip_height_mm * MM}"/></geometry>',
            "</collision></link>",
            f'<joint name="{side}_tip_mount" type="fixed">',
            f'<parent link="{parent}"/><child link="{side}_tip"/>',
            _origin((float(origin[0]), float(origin[1]), 0.0)),
            "</joint>",
        ]
    parts.append("</robot>")
    return "".join(parts)


def compile_physics_step(hand: HandDescription) -> None:
    """Compile (or load from numba's cache) the physics step's kernel, on the argument types
    :meth:`SimWorld._physics_step` passes, before a trial's clock starts."""
    zeros = np.zeros(N_JOINTS)
    motors = np.zeros(N_FINGERS)
    physics_step(
        hand.actuation.packed, motors, motors, 0.0, zeros, zeros, zeros, motors.copy(), zeros.copy()
    )


class _RayFan:
    """What the rays of one zone model share from tick to tick: the cosines and sines of their
    offsets from a module's normal ``(R,)``, and the rows of each finger's modules' rays
    (module-major, ``R`` per module)."""

    def __init__(self, hand: HandDescription, model: ToFModel):
        offsets = cone_angles(hand, model)
        self.cos, self.sin = portable.cos(offsets), portable.sin(offsets)
        finger = np.repeat(hand.sensor_finger(), len(offsets))
        self.rows = [np.flatnonzero(finger == f) for f in range(N_FINGERS)]


class SimWorld:
    """The hand and the object in a headless PyBullet world of its own.

    Args:
        hand: the hand description (geometry, actuation, sensors).
        shape: the object's shape (its collision shape here).
        task: the object's mass, its nominal start and the per-trial variation.
        backend: time step, solver and sensor noise.
        rng: the trial's generator; the placement error, the friction and every sensor's noise
            come from child generators spawned from it at construction, so a seed fixes the
            whole trial.

    Attributes:
        actual_start: ``(2,)`` the object's start in the current trial [m].
        support_friction: the support's friction coefficient drawn for the current trial.
        t: simulated time since reset [s].
    """

    def __init__(
        self,
        hand: HandDescription,
        shape: ObjectShape,
        task: TaskConfig,
        backend: SimBackendConfig,
        rng: np.random.Generator,
    ) -> None:
        self.hand = hand
        self.shape = shape
        self.task = task
        self.backend = backend
        # Independent streams, so adding a draw to one sensor does not shift the others.
        (
            self._rng_trial,
            self._rng_tof,
            self._rng_encoders,
            self._rng_fiducial,
        ) = rng.spawn(4)
        self.tof_noise = ToFNoise(
            backend.tof, hand.tof_min_range, hand.tof_max_range, self._rng_tof
        )
        self.encoders = Encoders(
            hand.config.encoder_bits,
            np.radians(backend.encoder_noise_deg),
            hand.config.encoder_rate_hz,
            self._rng_encoders,
        )
        self.fiducial = FiducialTracker(backend.fiducial, self._rng_fiducial)
        rays_per_call = (hand.n_sensors // N_FINGERS) * max(1, hand.cone_rays)
        if rays_per_call > MAX_RAYS_PER_BATCH:
            raise ValueError(
                f"hand.tof.cone_rays={hand.cone_rays} casts {rays_per_call} rays per "
                f"rayTestBatch call; PyBullet returns nothing above {MAX_RAYS_PER_BATCH}"
            )

        self._actuation = hand.actuation
        self._dt = float(backend.timestep_s)
        self._substeps = max(1, int(round(self.sensor_period / self._dt)))
        # PyBullet reports manifold points a little before the shapes meet.
        self._contact_distance = backend.contact_distance_mm * MM

        self._client = p.connect(p.DIRECT)
        self._build()

        self.t = 0.0
        self.actual_start = np.asarray(task.start_mm, dtype=float) * MM
        self.support_friction = float(task.support_friction)
        self._motor = np.zeros(N_FINGERS)
        self._motor_target = np.zeros(N_FINGERS)
        self._brakes = np.ones(N_JOINTS, dtype=bool)
        self._extra_torque = np.zeros(N_JOINTS)
        self._fans: dict[ToFModel, _RayFan] = {}  # the rays each zone model casts
        self._object_push = np.zeros(2)
        self._pushing = False

    # ------------------------------------------------------------------ construction
    def _build(self) -> None:
        c = self._client
        hand, task = self.hand, self.task
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=c)
        p.setPhysicsEngineParameter(
            fixedTimeStep=self._dt,
            numSolverIterations=self.backend.solver_iterations,
            physicsClientId=c,
        )
        plane = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=c)
        self._support = p.createMultiBody(0.0, plane, physicsClientId=c)

        fd, path = tempfile.mkstemp(suffix=".urdf", prefix="proxexp_hand_")
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(hand_urdf(hand, self.backend))
            self._hand_id = p.loadURDF(
                path,
                basePosition=[0.0, 0.0, hand.hand_height],
                useFixedBase=True,
                flags=(
                    p.URDF_USE_INERTIA_FROM_FILE
                    | p.URDF_USE_IMPLICIT_CYLINDER
                    | p.URDF_USE_SELF_COLLISION
                    | (
                        p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
                        if self.backend.solid_palm
                        else p.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS
                    )
                ),
                physicsClientId=c,
            )
        finally:
            os.unlink(path)
        per = JOINTS_PER_FINGER + 1
        self._joint_ids = [per * f + k for f in range(N_FINGERS) for k in range(JOINTS_PER_FINGER)]
        self._tip_ids = [per * f + JOINTS_PER_FINGER for f in range(N_FINGERS)]

        cfg = hand.config
        for link in [-1, *range(p.getNumJoints(self._hand_id, physicsClientId=c))]:
            p.setCollisionFilterPair(self._hand_id, self._support, link, -1, 0, physicsClientId=c)
            group = GROUP_OTHER
            if link in self._tip_ids:
                group = GROUP_TIP[self._tip_ids.index(link)]
            p.setCollisionFilterGroupMask(self._hand_id, link, group, GROUP_ALL, physicsClientId=c)
            p.changeDynamics(
                self._hand_id,
                link,
                lateralFriction=self.backend.link_friction,
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                physicsClientId=c,
            )
        if self.backend.solid_palm:
            # Only the immediate parent is left out now; of the pairs that adds, keep the palm's
            # (with the middle and distal links and the fingertip) and drop the rest: a
            # fingertip always overlaps its middle link, and a finger folding onto itself is
            # not what the option is about.
            for f in range(N_FINGERS):
                j0, j1, j2 = self._joint_ids[f * JOINTS_PER_FINGER : (f + 1) * JOINTS_PER_FINGER]
                tip = self._tip_ids[f]
                for a, b in ((j1, tip), (j0, j2), (j0, tip)):
                    p.setCollisionFilterPair(
                        self._hand_id, self._hand_id, a, b, 0, physicsClientId=c
                    )
        for tip in self._tip_ids:
            p.changeDynamics(
                self._hand_id,
                tip,
                lateralFriction=cfg.fingertip_friction,
                contactStiffness=cfg.fingertip_contact_stiffness_n_per_m
                / FINGERTIP_MANIFOLD_POINTS,
                contactDamping=cfg.fingertip_contact_damping_ns_per_m / FINGERTIP_MANIFOLD_POINTS,
                physicsClientId=c,
            )

        shape = self.shape.collision_shape(c)
        self._object_z = self.shape.height / 2
        self._object_id = p.createMultiBody(
            task.object_mass_kg,
            shape,
            basePosition=[*self.nominal_start(), self._object_z],
            physicsClientId=c,
        )
        p.setCollisionFilterGroupMask(
            self._object_id, -1, GROUP_OTHER, GROUP_ALL, physicsClientId=c
        )
        # PyBullet multiplies the two bodies' coefficients: with the object at 1 each pair's
        # friction is the other body's own coefficient (support, fingertip or link).
        p.changeDynamics(
            self._object_id,
            -1,
            lateralFriction=1.0,
            linearDamping=0.0,
            angularDamping=0.0,
            physicsClientId=c,
        )

    def nominal_start(self) -> np.ndarray:
        """The nominal start ``(2,)`` [m] (before the trial's placement error)."""
        return np.asarray(self.task.start_mm, dtype=float) * MM

    # ------------------------------------------------------------------ World protocol
    @property
    def sensor_period(self) -> float:
        """Seconds advanced by one :meth:`step` (one ToF period, 1/30 s)."""
        return 1.0 / self.hand.config.tof_rate_hz

    def reset(self) -> Observation:
        """Joints to zero, brakes engaged, motors at 0, the object at this trial's start.

        Draws the placement error (``N(0, placement_sigma_mm)`` per axis; an object placed
        into the palm rests on it instead) and the support friction (nominal times
        ``1 + N(0, friction_rel_sigma)``, kept positive).
        """
        task = self.task
        rng = self._rng_trial
        error = rng.normal(0.0, task.placement_sigma_mm, 2) * MM
        self.actual_start = self.nominal_start() + error
        # Nobody places the object inside the palm: an error toward it leaves it resting on it.
        floor = self.hand.palm_surface_y + self.shape.support(0.0, -1.0, ALIGNED)
        self.actual_start[1] = max(self.actual_start[1], floor)
        # Drawn after the position's, and only where it matters: the cylinder's draws as before.
        self.actual_theta = (
            float(rng.normal(0.0, np.deg2rad(task.placement_theta_sigma_deg)))
            if self.shape.oriented
            else ALIGNED
        )
        rel = rng.normal(0.0, task.friction_rel_sigma)
        self.support_friction = float(task.support_friction * max(1.0 + rel, 0.05))
        p.changeDynamics(
            self._support, -1, lateralFriction=self.support_friction, physicsClientId=self._client
        )
        self._motor = np.zeros(N_FINGERS)
        self._motor_target = np.zeros(N_FINGERS)
        self.t = 0.0
        self.set_state(np.zeros(N_JOINTS), self.actual_start, self.actual_theta)
        self._set_brakes(np.ones(N_JOINTS, dtype=bool))
        self.fiducial.reset(0.0)
        q, _ = self._joint_state()
        self.encoders.reset(0.0, q)
        self._sample_fiducial()
        return self._observe()

    def step(self, action: Action) -> Observation:
        """Apply ``action`` and advance one sensor period (several physics steps)."""
        targets = np.asarray(action.motor_targets, dtype=float).reshape(N_FINGERS)
        self._motor_target = self._actuation.clip_motor(targets)
        self._set_brakes(np.asarray(action.brakes, dtype=bool).reshape(N_JOINTS))
        for _ in range(self._substeps):
            self._physics_step()
        return self._observe()

    def close(self) -> None:
        """Disconnect this world's PyBullet client."""
        if self._client is not None and p.isConnected(self._client):
            p.disconnect(self._client)
        self._client = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ tools for tests, `show`
    def set_state(self, q: np.ndarray, object_xy: np.ndarray, theta: float = ALIGNED) -> None:
        """Teleport the joints to ``q`` ``(6,)`` [rad] and the object to ``object_xy`` ``(2,)``
        [m] turned by ``theta`` [rad], all at rest. Motors keep their positions."""
        c = self._client
        q = np.asarray(q, dtype=float).reshape(N_JOINTS)
        for jid, qj in zip(self._joint_ids, q, strict=True):
            p.resetJointState(self._hand_id, jid, float(qj), 0.0, physicsClientId=c)
        xy = np.asarray(object_xy, dtype=float).reshape(2)
        p.resetBasePositionAndOrientation(
            self._object_id,
            [xy[0], xy[1], self._object_z],
            p.getQuaternionFromEuler([0.0, 0.0, float(theta)]),
            physicsClientId=c,
        )
        p.resetBaseVelocity(self._object_id, [0.0] * 3, [0.0] * 3, physicsClientId=c)

    def set_motor_positions(self, theta: np.ndarray) -> None:
        """Teleport the motors ``(2,)`` [rad] (and their targets) without moving the joints."""
        theta = self._actuation.clip_motor(np.asarray(theta, dtype=float).reshape(N_FINGERS))
        self._motor = theta.copy()
        self._motor_target = theta.copy()

    def set_extra_joint_torques(self, tau: np.ndarray) -> None:
        """Add ``tau`` ``(6,)`` [Nm] (flexion positive) to every later physics step; for tests."""
        self._extra_torque = np.asarray(tau, dtype=float).reshape(N_JOINTS).copy()

    def set_object_push(self, force_xy: np.ndarray) -> None:
        """Push the object with ``force_xy`` ``(2,)`` [N] at the hand's height on every later
        physics step (zero to stop); for tests of friction and contact."""
        self._object_push = np.asarray(force_xy, dtype=float).reshape(2).copy()
        self._pushing = bool(np.any(self._object_push))

    def fingertip_normal_forces(self) -> np.ndarray:
        """``(2,)`` total normal force between each fingertip and the object [N], last step."""
        forces = np.zeros(N_FINGERS)
        for f, tip in enumerate(self._tip_ids):
            points = p.getContactPoints(
                self._hand_id, self._object_id, tip, -1, physicsClientId=self._client
            )
            forces[f] = sum(pt[9] for pt in points)
        return forces

    def joint_positions(self) -> np.ndarray:
        """``(6,)`` exact joint angles [rad]."""
        return self._joint_state()[0]

    def object_xy(self) -> np.ndarray:
        """``(2,)`` exact object position [m]."""
        pos, _ = p.getBasePositionAndOrientation(self._object_id, physicsClientId=self._client)
        return np.array(pos[:2])

    def object_pose(self) -> np.ndarray:
        """``(2,)`` exact position [m], with the orientation about the support's normal (its
        yaw) [rad] as a third entry where the shape's orientation matters."""
        pos, quat = p.getBasePositionAndOrientation(self._object_id, physicsClientId=self._client)
        if not self.shape.oriented:
            return np.array(pos[:2])
        return np.array([pos[0], pos[1], p.getEulerFromQuaternion(quat)[2]])

    def tendon_tensions(self, q: np.ndarray | None = None) -> np.ndarray:
        """``(2,)`` tendon tension of each finger [N] at the present motor positions."""
        q = self.joint_positions() if q is None else q
        return self._actuation.tension(self._actuation.stretch(self._motor, joint_first(q)))

    def noise_free_ranges(self, model: ToFModel | str = ToFModel.line) -> np.ndarray:
        """``(8,)`` true ranges [m] of the eight modules, no noise or quantisation.

        Nearest return over the model's rays, clipped to ``[tof_min_range, tof_max_range]``;
        ``tof_max_range`` means no return.
        """
        return self._raycast(ToFModel(model))

    # ------------------------------------------------------------------ internals
    def _joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        states = p.getJointStates(self._hand_id, self._joint_ids, physicsClientId=self._client)
        q = np.fromiter((s[0] for s in states), float, N_JOINTS)
        qd = np.fromiter((s[1] for s in states), float, N_JOINTS)
        return q, qd

    def _set_brakes(self, brakes: np.ndarray) -> None:
        self._brakes = brakes.copy()
        forces = self._actuation.brake_limits(brakes)
        p.setJointMotorControlArray(
            self._hand_id,
            self._joint_ids,
            p.VELOCITY_CONTROL,
            targetVelocities=[0.0] * N_JOINTS,
            forces=forces.tolist(),
            physicsClientId=self._client,
        )

    def joint_torques(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``(6,)`` tendon, spring, preload and damping torque on each joint [Nm]."""
        actuation = self._actuation
        tau = joint_order(actuation.joint_torque(self.tendon_tensions(q), joint_first(q)))
        return tau - actuation.joint_damping * qd

    def _physics_step(self) -> None:
        c = self._client
        q, qd = self._joint_state()
        # The motors' step and joint_torques(q, qd) + the extra torques, in one compiled call
        # (each numpy call on these six numbers cost more than the arithmetic).
        motor, tau = np.empty(N_FINGERS), np.empty(N_JOINTS)
        physics_step(
            self._actuation.packed,
            self._motor,
            self._motor_target,
            self._dt,
            q,
            qd,
            self._extra_torque,
            motor,
            tau,
        )
        self._motor = motor
        p.setJointMotorControlArray(
            self._hand_id, self._joint_ids, p.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=c
        )
        if self._pushing:
            x, y = self.object_xy()
            push = [*self._object_push, 0.0]
            at = [x, y, self.hand.hand_height]
            p.applyExternalForce(self._object_id, -1, push, at, p.WORLD_FRAME, physicsClientId=c)
        p.stepSimulation(physicsClientId=c)
        self.t += self._dt
        if self.fiducial.due(self.t):
            self._sample_fiducial()
        if self.encoders.due(self.t):
            self.encoders.update(self.t, self._joint_state()[0])

    def _sample_fiducial(self) -> None:
        self.fiducial.sample(self.t, self.object_pose())

    def _raycast(self, model: ToFModel, q: np.ndarray | None = None) -> np.ndarray:
        """The true ranges of the modules with the joints at ``q`` ``(6,)`` (where they are if
        None): see :meth:`noise_free_ranges`."""
        hand = self.hand
        q = self.joint_positions() if q is None else q
        origins, directions = hand.sensor_poses(q)  # (8, 2) each
        fan = self._fans.get(model)
        if fan is None:
            fan = self._fans[model] = _RayFan(hand, model)
        rays = turn_beams(directions, fan.cos, fan.sin)  # (8, R, 2)
        n_rays = rays.shape[1]
        ray_from = np.empty((*rays.shape[:2], 3))
        ray_from[..., :2] = origins[:, None, :]
        ray_from[..., 2] = hand.hand_height
        ray_to = ray_from.copy()
        ray_to[..., :2] += hand.tof_max_range * rays
        ray_from, ray_to = ray_from.reshape(-1, 3), ray_to.reshape(-1, 3)
        fractions = np.ones(len(ray_from))
        for f, rows in enumerate(fan.rows):
            # A module sits inside its own fingertip's PDMS: its rays skip that disc only
            # (Bullet also ignores a convex shape a ray starts in; the mask does not rely on it).
            hits = p.rayTestBatch(
                ray_from[rows].tolist(),
                ray_to[rows].tolist(),
                collisionFilterMask=GROUP_ALL & ~GROUP_TIP[f],
                physicsClientId=self._client,
            )
            fractions[rows] = [h[2] if h[0] >= 0 else 1.0 for h in hits]
        dist = fractions.reshape(-1, n_rays).min(axis=1) * hand.tof_max_range
        return np.clip(dist, hand.tof_min_range, hand.tof_max_range)

    def _contacts(self) -> np.ndarray:
        flags = np.zeros(N_FINGERS, dtype=bool)
        for f, tip in enumerate(self._tip_ids):
            points = p.getContactPoints(
                self._hand_id, self._object_id, tip, -1, physicsClientId=self._client
            )
            flags[f] = any(pt[8] <= self._contact_distance for pt in points)
        return flags

    def _observe(self) -> Observation:
        q, _ = self._joint_state()
        true_ranges = self._raycast(self.hand.tof_model, q)
        tag = self.fiducial.reading(self.t)
        pose = self.object_pose()
        return Observation(
            t=self.t,
            joint_angles=self.encoders.value.copy(),
            motor_positions=self._motor.copy(),
            ranges=self.tof_noise.apply(true_ranges),
            fiducial_xy=None if tag is None else tag[:2],
            true_xy=pose[:2],
            true_joint_angles=q,
            contacts=self._contacts(),
            true_theta=float(pose[2]) if len(pose) == 3 else ALIGNED,
            fiducial_theta=float(tag[2]) if tag is not None and len(tag) == 3 else None,
        )
