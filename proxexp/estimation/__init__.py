"""Pose estimation: expected ToF readings and the particle filter over the object's (x, y)."""

from proxexp.estimation.expected_ranges import (
    ExpectedRanges,
    expected_ranges,
    fan_offsets,
    robot_ranges,
)
from proxexp.estimation.particle_filter import ParticleFilter
from proxexp.estimation.resampling import effective_sample_size, systematic_resample

__all__ = [
    "ExpectedRanges",
    "ParticleFilter",
    "effective_sample_size",
    "expected_ranges",
    "fan_offsets",
    "robot_ranges",
    "systematic_resample",
]
