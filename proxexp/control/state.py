"""What a controller is told at a control tick: the trial loop builds it, every controller's
``command()`` reads it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ControlState:
    """What a controller is told at a control tick. SI units.

    Only what the robot could know: the encoders, the motors and the modality's estimate of
    the object, never the world's true pose.

    Attributes:
        t: time since hand-over (first contact) [s].
        q: ``(6,)`` encoder joint angles [rad].
        qdot: ``(6,)`` joint velocities from successive encoder readings [rad/s].
        motors: ``(2,)`` present motor positions [rad].
        object_xy: ``(2,)`` the modality's estimate of the object's position [m].
        object_vel: ``(2,)`` its velocity [m/s].
        object_theta: the estimate of its orientation [rad] (0 for a shape whose orientation
            does not matter).
    """

    t: float
    q: np.ndarray
    qdot: np.ndarray
    motors: np.ndarray
    object_xy: np.ndarray
    object_vel: np.ndarray
    object_theta: float = 0.0
