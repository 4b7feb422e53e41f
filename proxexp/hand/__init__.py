"""The hand description: geometry, sensor poses and actuation in SI units."""

from proxexp.hand.actuation import Actuation
from proxexp.hand.description import (
    JOINTS_PER_FINGER,
    N_FINGERS,
    N_JOINTS,
    Capsules,
    HandDescription,
    joint_first,
    joint_order,
    segment_point_distance,
    segment_segment_distance,
)

__all__ = [
    "Actuation",
    "JOINTS_PER_FINGER",
    "N_FINGERS",
    "N_JOINTS",
    "Capsules",
    "HandDescription",
    "joint_first",
    "joint_order",
    "segment_point_distance",
    "segment_segment_distance",
]
