"""The hand description: geometry, sensor poses and actuation constants in SI units."""

from proxexp.hand.description import (
    JOINTS_PER_FINGER,
    N_FINGERS,
    N_JOINTS,
    Capsules,
    HandDescription,
    segment_point_distance,
    segment_segment_distance,
)

__all__ = [
    "JOINTS_PER_FINGER",
    "N_FINGERS",
    "N_JOINTS",
    "Capsules",
    "HandDescription",
    "segment_point_distance",
    "segment_segment_distance",
]
