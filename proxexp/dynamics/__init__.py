"""The batched dynamics model shared by the MPPI rollouts and the filter's motion model."""

from proxexp.dynamics.model import (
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
    HandDynamics,
    Q,
    make_action,
    make_state,
)

__all__ = [
    "A_BRAKES",
    "A_MOTOR",
    "CONTACT",
    "MOTOR",
    "NU",
    "NX",
    "OBJ_THETA",
    "OBJ_VEL",
    "OBJ_XY",
    "Q",
    "QDOT",
    "HandDynamics",
    "make_action",
    "make_state",
]
