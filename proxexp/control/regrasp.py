"""Grasping the object again where it is estimated, when the controller has stopped moving it.

MPPI plans two seconds ahead, so it cannot see an object it is about to strand: pushed down
onto the palm, or past the reach of the finger that must push it next, the object stays
where it is while MPPI's best plan is to wait. A re-grasp starts over from the estimate, as
the trial's approach started from the nominal start: the hand opens (every brake released,
the motors to their minimum, until the springs have brought the joints back to zero), then
:class:`~proxexp.control.approach.JointPositionApproach` brings it, one joint per finger at a
time, to the preset grasp of the object at its estimated pose
(:func:`~proxexp.hand.poses.contact_pose`), and the controller starts again from there.

Progress is the estimate's distance to the goal across the hand, what success measures: a
re-grasp is due when it has not come ``progress_mm`` closer than its best for ``after_s``.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from proxexp.config import RegraspConfig
from proxexp.control.approach import JointPositionApproach
from proxexp.hand import N_FINGERS, N_JOINTS, HandDescription
from proxexp.hand.poses import contact_pose
from proxexp.objects import ALIGNED, ObjectShape
from proxexp.world.base import Action, Observation

MM = 1e-3


class Stage(enum.Enum):
    """Where a re-grasp is: not under way, opening the hand, approaching the new grasp."""

    idle = "idle"
    opening = "opening"
    approaching = "approaching"


class Regrasp:
    """Decides when to grasp the object again and drives the hand while it does.

    Args:
        hand: the hand description.
        shape: the object's shape.
        goal_x: the goal across the hand [m].
        cfg: when (``after_s``, ``progress_mm``), how far the hand opens and how many times.
        approach_timeout_s: the longest an approach to the new grasp may take [s].

    Attributes:
        count: the re-grasps started in this trial.
        stage: where the present one is.
    """

    def __init__(
        self,
        hand: HandDescription,
        shape: ObjectShape,
        goal_x: float,
        cfg: RegraspConfig,
        approach_timeout_s: float,
    ) -> None:
        if cfg.after_s is None:
            raise ValueError("a Regrasp needs cfg.after_s (null: no re-grasps, build none)")
        self.hand = hand
        self.shape = shape
        self.goal_x = float(goal_x)
        self.cfg = cfg
        self.approach_timeout = float(approach_timeout_s)
        self.count = 0
        self.stage = Stage.idle
        self._best = math.inf
        self._best_t = 0.0
        self._since = 0.0
        self._target: np.ndarray | None = None
        self._approach: JointPositionApproach | None = None
        self._open_motors = np.full(N_FINGERS, hand.actuation.motor_min)

    @property
    def active(self) -> bool:
        """Is a re-grasp under way (its actions drive the hand)?"""
        return self.stage is not Stage.idle

    def watch(self, t: float, estimate: np.ndarray) -> None:
        """Start watching the progress afresh at ``t`` [s] (at hand-over and after a
        re-grasp): the estimate ``(2,)`` [m] there is the best so far."""
        self._best = abs(float(estimate[0]) - self.goal_x)
        self._best_t = float(t)

    def due(self, t: float, estimate: np.ndarray) -> bool:
        """Has the estimate ``(2,)`` [m] come no ``progress_mm`` closer to the goal across the
        hand than its best for ``after_s`` by ``t`` [s]? (Once per control tick.)"""
        distance = abs(float(estimate[0]) - self.goal_x)
        if distance <= self._best - self.cfg.progress_mm * MM:
            self._best, self._best_t = distance, float(t)
            return False
        return self.count < self.cfg.max_count and t - self._best_t >= self.cfg.after_s

    def start(self, t: float, estimate: np.ndarray, theta: float | None) -> bool:
        """Begin a re-grasp of the object estimated at ``estimate`` ``(2,)`` [m], turned by
        ``theta`` [rad] (None: a shape whose orientation does not matter), at ``t`` [s].

        Returns False, and waits ``after_s`` again, where no grasp of that pose exists.
        """
        turn = ALIGNED if theta is None or not self.shape.oriented else float(theta)
        try:
            self._target = contact_pose(
                self.hand, np.asarray(estimate, dtype=float), self.shape, theta=turn
            )
        except ValueError:
            self.watch(t, estimate)
            return False
        self.count += 1
        self.stage = Stage.opening
        self._since = float(t)
        self._approach = None
        return True

    def action(self, t: float, obs: Observation) -> Action:
        """The command for the next tick at ``t`` [s], from the newest observation."""
        if self.stage is Stage.opening:
            open_tol = math.radians(self.cfg.open_tol_deg)
            opened = bool(np.all(np.abs(obs.joint_angles) <= open_tol))
            if not opened and t - self._since < self.cfg.open_max_s:
                return Action(self._open_motors.copy(), np.zeros(N_JOINTS, dtype=bool))
            self.stage = Stage.approaching
            self._since = float(t)
            self._approach = JointPositionApproach(self.hand, self._target)
        return self._approach.command(t, obs.joint_angles, obs.contacts)

    def finished(self, t: float, obs: Observation) -> bool:
        """Has the approach reached the new grasp (both fingertips touch, or it is done), or
        run out of time? The re-grasp then ends and the controller takes over."""
        if self.stage is not Stage.approaching:
            return False
        ended = self._approach.holds(obs) or t - self._since >= self.approach_timeout
        if ended:
            self.stage = Stage.idle
        return ended
