"""Joint-position control for the approach phase, with only motors and brakes.

Each finger has one motor and one tendon for three joints, so the joints cannot be servoed
together. As on the real hand, the controller works one joint at a time per finger, proximal
first: it releases that joint's brake (the other two stay engaged), drives the motor until
the joint sits at its target on the encoder, engages the brake and moves to the next joint.
Both fingers run at once, each with its own motor.

The motor command is a feedforward from the hand's actuation (the tendon stretch that balances
the joint's spring at the target, with the braked joints at their encoder readings) plus an
integral term on the encoder error, which absorbs what the model misses (friction, contact,
the brakes' creep).

The preset pose touches the object at its *nominal* start; the actual start differs by the
placement error, so a finger can arrive short of the object. A guarded close follows: a
finger not yet touching keeps flexing its last-moved joint slowly until it touches or has
closed ``close_max_rad`` further.
"""

from __future__ import annotations

import numpy as np

from proxexp.hand import JOINTS_PER_FINGER, N_FINGERS, N_JOINTS, HandDescription
from proxexp.world.base import Action, Observation

CLOSING = JOINTS_PER_FINGER  # stage of a finger in its guarded close
DONE = JOINTS_PER_FINGER + 1


class JointPositionApproach:
    """Bring the joints to ``target_q`` one joint per finger at a time, then close to contact.

    Args:
        hand: the hand description (tendon, spring and motor constants).
        target_q: ``(6,)`` target joint angles [rad]; clipped to the joint limits.
        tol_rad: a joint counts as there when its encoder reading is within this of target.
        settle_samples: ...for this many consecutive observations, so a joint still moving
            through the band is not braked early.
        integral_time_s: time constant of the integral correction on the encoder error.
        still_rad_s: the integral only accumulates while the active joint moves slower than
            this: while it is still travelling the error says nothing about the model's bias,
            and integrating it would overshoot (integrator wind-up).
        close_speed_rad_s: how fast the guarded close moves the joint's target.
        close_max_rad: how far past its target the guarded close may go; 0 disables it.

    Attributes:
        stage: ``(2,)`` per finger the joint (0-2) being moved, 3 while closing to contact,
            4 when the finger is done. The guarded close uses the most distal joint the
            preset pose moves that is not at its upper limit.
    """

    def __init__(
        self,
        hand: HandDescription,
        target_q: np.ndarray,
        tol_rad: float = np.radians(1.0),
        settle_samples: int = 3,
        integral_time_s: float = 0.5,
        still_rad_s: float = np.radians(5.0),
        close_speed_rad_s: float = np.radians(10.0),
        close_max_rad: float = np.radians(15.0),
    ) -> None:
        self.hand = hand
        self.target_q = hand.clip_joints(np.asarray(target_q, dtype=float).reshape(N_JOINTS))
        self.tol = float(tol_rad)
        self.settle_samples = int(settle_samples)
        self.integral_time = float(integral_time_s)
        self.still = float(still_rad_s)
        self.close_speed = float(close_speed_rad_s)
        self.close_max = float(close_max_rad)
        self._actuation = hand.actuation
        self.stage = np.zeros(N_FINGERS, dtype=int)
        self._close_joint = np.array(
            [
                self._pick_close_joint(
                    self.target_q[f * JOINTS_PER_FINGER : (f + 1) * JOINTS_PER_FINGER]
                )
                for f in range(N_FINGERS)
            ]
        )
        self._closed = np.zeros(N_FINGERS)
        self._settled = np.zeros(N_FINGERS, dtype=int)
        self._integral = np.zeros(N_FINGERS)
        self._last_t: float | None = None
        self._last_q: np.ndarray | None = None
        self._command = np.zeros(N_FINGERS)

    def _pick_close_joint(self, targets: np.ndarray) -> int:
        """The joint (0-2) a finger closes with: the most distal one its preset pose moves
        that still has room to flex (else the most distal with room); -1 if none has."""
        room = targets < self.hand.joint_max - np.radians(1.0)
        moving = room & (targets > self.hand.joint_min)
        for pick in (moving, room):
            if pick.any():
                return int(np.flatnonzero(pick)[-1])
        return -1

    def active_joint(self, finger: int) -> int | None:
        """Index (0-2) within ``finger`` of the joint being moved, None when it is done."""
        if self.stage[finger] < JOINTS_PER_FINGER:
            return int(self.stage[finger])
        if self.stage[finger] == CLOSING:
            return int(self._close_joint[finger])
        return None

    def active_target(self, finger: int) -> float:
        """Target [rad] of ``finger``'s active joint (grows during the guarded close)."""
        k = self.active_joint(finger)
        target = self.target_q[finger * JOINTS_PER_FINGER + k]
        if self.stage[finger] == CLOSING:
            target = min(target + self._closed[finger], self.hand.joint_max)
        return float(target)

    def brakes(self) -> np.ndarray:
        """``(6,)`` brake states for the current stages: only each finger's active joint free."""
        brakes = np.ones(N_JOINTS, dtype=bool)
        for f in range(N_FINGERS):
            k = self.active_joint(f)
            if k is not None:
                brakes[f * JOINTS_PER_FINGER + k] = False
        return brakes

    def feedforward(self, finger: int, q: np.ndarray) -> float:
        """Motor angle [rad] whose tendon balances the active joint's spring at its target.

        Args:
            finger: 0 (left) or 1 (right).
            q: ``(6,)`` encoder readings [rad]; the braked joints are taken as they read.
        """
        k = self.active_joint(finger)
        sl = slice(finger * JOINTS_PER_FINGER, (finger + 1) * JOINTS_PER_FINGER)
        q_f = np.array(q[sl], dtype=float)  # one finger, joint-first: (3,)
        q_t = self.active_target(finger)
        q_f[k] = q_t
        if q_t <= self.hand.joint_min:
            # Any tension below the preload's leaves the joint on its lower stop: aim for none.
            stretch = 0.0
        else:
            stretch = self._actuation.balancing_stretch(q_f)[k]
        return float(self._actuation.motor_for_stretch(q_f, stretch))

    def _gain(self, finger: int) -> float:
        """Motor radians per joint radian of the active joint at equilibrium."""
        return float(self._actuation.equilibrium_gain()[self.active_joint(finger)])

    def _advance(self, finger: int) -> None:
        self.stage[finger] += 1
        no_room = self._close_joint[finger] < 0
        if self.stage[finger] == CLOSING and (self.close_max <= 0.0 or no_room):
            self.stage[finger] = DONE
        self._settled[finger] = 0
        self._integral[finger] = 0.0

    def action(self, obs: Observation) -> Action:
        """The next command, from the newest observation's encoders and contact flags."""
        return self.command(obs.t, obs.joint_angles, obs.contacts)

    def command(self, t: float, joint_angles: np.ndarray, contacts: np.ndarray) -> Action:
        """The next command at time ``t`` [s], from the joint angles [rad] and each finger's
        contact flag (for a controller that drives the approach without an observation)."""
        q = np.asarray(joint_angles, dtype=float)
        dt = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        qdot = np.zeros(N_JOINTS) if dt == 0.0 else (q - self._last_q) / dt
        self._last_t, self._last_q = t, q.copy()
        for f in range(N_FINGERS):
            if self.stage[f] == CLOSING:
                touching = bool(np.asarray(contacts)[f])
                if touching or self._closed[f] >= self.close_max:
                    self._advance(f)
                else:
                    self._closed[f] = min(self._closed[f] + self.close_speed * dt, self.close_max)
            if self.stage[f] == DONE:
                continue  # hold the last command: the brakes now carry the pose
            j = f * JOINTS_PER_FINGER + self.active_joint(f)
            error = self.active_target(f) - q[j]
            if self.stage[f] < JOINTS_PER_FINGER:
                self._settled[f] = self._settled[f] + 1 if abs(error) <= self.tol else 0
                if self._settled[f] >= self.settle_samples:
                    self._advance(f)
                    if self.stage[f] == DONE:
                        continue
                    j = f * JOINTS_PER_FINGER + self.active_joint(f)
                    error = self.active_target(f) - q[j]
            if abs(qdot[j]) < self.still:
                self._integral[f] += self._gain(f) * error * dt / self.integral_time
            self._command[f] = self.feedforward(f, q) + self._integral[f]
        command = self._actuation.clip_motor(self._command)
        return Action(motor_targets=command.copy(), brakes=self.brakes())

    def holds(self, obs: Observation) -> bool:
        """Is the approach over at ``obs``: both fingertips touch the object, or it is
        :meth:`done`?"""
        return bool(np.all(obs.contacts)) or self.done(obs)

    def done(self, obs: Observation | None = None) -> bool:
        """True once both fingers have reached their targets and closed to contact (or given
        up closing after ``close_max_rad``)."""
        return bool(np.all(self.stage == DONE))
