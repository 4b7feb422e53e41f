"""Raw bus counts to the hand's angles and back, from the calibration in config.

The runner converts what it reads; the emulator converts the plant's angles into what a
device would report, with the same functions, so a calibration error shows up as a wrong
angle on both sides instead of cancelling silently.
"""

from __future__ import annotations

import numpy as np

from proxexp.bus.tables import TICKS_PER_REV
from proxexp.config import BusCalibrationConfig

RAD_PER_TICK = 2 * np.pi / TICKS_PER_REV


class Calibration:
    """Encoder and motor zero offsets and directions."""

    def __init__(self, cfg: BusCalibrationConfig) -> None:
        self.motor_zero = np.asarray(cfg.motor_zero_ticks, dtype=np.int64)
        self.motor_dir = np.asarray(cfg.motor_directions, dtype=np.int64)
        self.encoder_zero = np.asarray(cfg.encoder_zero_ticks, dtype=np.int64)
        self.encoder_dir = np.asarray(cfg.encoder_directions, dtype=np.int64)

    def motor_rad(self, ticks: np.ndarray) -> np.ndarray:
        """``(2,)`` Present Position ticks -> motor angles [rad]."""
        return self.motor_dir * (np.asarray(ticks, dtype=np.int64) - self.motor_zero) * RAD_PER_TICK

    def motor_ticks(self, rad: np.ndarray) -> np.ndarray:
        """``(2,)`` motor angles [rad] -> Goal Position ticks (nearest)."""
        counts = np.rint(np.asarray(rad, dtype=float) / RAD_PER_TICK).astype(np.int64)
        return self.motor_zero + self.motor_dir * counts

    def joint_rad(self, raw: np.ndarray) -> np.ndarray:
        """``(6,)`` 12-bit encoder counts -> joint angles [rad] in [-pi, pi)."""
        counts = self.encoder_dir * (np.asarray(raw, dtype=np.int64) - self.encoder_zero)
        half = TICKS_PER_REV // 2
        return (np.mod(counts + half, TICKS_PER_REV) - half) * RAD_PER_TICK

    def joint_raw(self, rad: np.ndarray) -> np.ndarray:
        """``(6,)`` joint angles [rad] -> the 12-bit counts an encoder reports."""
        counts = np.floor(np.asarray(rad, dtype=float) / RAD_PER_TICK + 0.5).astype(np.int64)
        return np.mod(self.encoder_zero + self.encoder_dir * counts, TICKS_PER_REV)
