"""Sensor models shared by the simulated world and the real-hand emulator.

Each model turns a true quantity (ranges, joint angles, the object's pose) into what the
device reports, drawing every random number from a ``numpy.random.Generator`` it is given.
"""

from proxexp.sensing.encoders import Encoders
from proxexp.sensing.fiducial import FiducialTracker
from proxexp.sensing.tof import ToFNoise, beam_fan, cone_angles, quantise_mm, turn_beams

__all__ = [
    "Encoders",
    "FiducialTracker",
    "ToFNoise",
    "beam_fan",
    "cone_angles",
    "quantise_mm",
    "turn_beams",
]
