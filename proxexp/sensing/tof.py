"""The VL6180X time-of-flight modules: detection-zone geometry and the reading noise.

The geometry helpers say which rays a module's detection zone is cast as (one ray for the
line model, a fan in the hand's plane for the cone model); :class:`ToFNoise` turns true
ranges into what a module reports: Gaussian noise, integer millimetres, occasional outliers
and dropouts, ``max_range`` meaning "nothing in range".
"""

from __future__ import annotations

import numpy as np

from proxexp import portable
from proxexp.config import ToFModel, ToFNoiseConfig
from proxexp.hand import HandDescription

MM = 1e-3


def cone_angles(hand: HandDescription, model: ToFModel | None = None) -> np.ndarray:
    """Angular offsets of the rays that stand for one module's detection zone.

    Args:
        hand: the hand description, whose sensors' beam (``hand.tof``) this casts.
        model: which zone model; defaults to the hand's (``hand.tof.model``).

    Returns:
        ``(R,)`` offsets from the module's normal [rad], in the hand's plane: ``[0]`` for the
        line model, ``cone_rays`` evenly spaced offsets spanning ±half angle for the cone.
    """
    model = hand.tof_model if model is None else ToFModel(model)
    if model == ToFModel.line or hand.cone_rays <= 1:
        return np.zeros(1)
    return np.linspace(-hand.cone_half_angle, hand.cone_half_angle, hand.cone_rays)


def beam_fan(directions: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Rotate each module's unit normal by every offset, in the plane.

    Args:
        directions: ``(..., M, 2)`` unit normals.
        offsets: ``(R,)`` angular offsets [rad].

    Returns:
        ``(..., M, R, 2)`` unit ray directions.
    """
    return turn_beams(directions, portable.cos(offsets), portable.sin(offsets))


def turn_beams(directions: np.ndarray, cos: np.ndarray, sin: np.ndarray) -> np.ndarray:
    """:func:`beam_fan` for offsets whose cosines and sines ``(R,)`` are known (a caller that
    casts the same fan every tick keeps them)."""
    dx, dy = directions[..., None, 0], directions[..., None, 1]
    return np.stack([cos * dx - sin * dy, sin * dx + cos * dy], axis=-1)


def quantise_mm(ranges: np.ndarray) -> np.ndarray:
    """Round ranges [m] to whole millimetres, as the module reports them (still in metres)."""
    return np.round(np.asarray(ranges) / MM) * MM


class ToFNoise:
    """Turns true ranges into reported readings.

    The order follows the device: a return gets Gaussian noise, is clipped to the sensing
    interval and rounded to whole millimetres; independently, a reading may be an outlier (a
    uniform draw over the sensing interval) or a dropout (reported as max range). Every call
    draws the same number of random numbers whatever the ranges are, so a seed fixes the
    whole sequence of readings.

    Args:
        cfg: noise parameters.
        min_range: the module's minimum range [m]; nearer returns read as this.
        max_range: the "nothing in range" reading [m].
        rng: the generator every draw comes from.
    """

    def __init__(
        self, cfg: ToFNoiseConfig, min_range: float, max_range: float, rng: np.random.Generator
    ) -> None:
        self.cfg = cfg
        self.min_range = float(min_range)
        self.max_range = float(max_range)
        # Each module's offset is fixed for a trial; its own stream keeps the per-reading
        # draws the same whatever the offsets are.
        self.rng, self._rng_offset = rng.spawn(2)
        self._offsets: np.ndarray | None = None

    def apply(self, ranges: np.ndarray) -> np.ndarray:
        """Noisy, quantised readings.

        Args:
            ranges: ``(..., M)`` true ranges [m]; values at or above ``max_range`` mean no return.

        Returns:
            ``(..., M)`` reported readings [m], whole millimetres in
            ``[min_range, max_range]``.
        """
        ranges = np.asarray(ranges, dtype=float)
        shape = ranges.shape
        sigma = self.cfg.sigma_mm * MM
        gauss = self.rng.standard_normal(shape)
        u_outlier = self.rng.random(shape)
        outlier_value = self.rng.uniform(self.min_range, self.max_range, shape)
        u_dropout = self.rng.random(shape)
        if self._offsets is None or self._offsets.shape != shape[-1:]:
            self._offsets = (
                self.cfg.offset_sigma_mm * MM * self._rng_offset.standard_normal(shape[-1:])
            )

        returned = ranges < self.max_range
        noisy = np.where(returned, ranges + self._offsets + sigma * gauss, self.max_range)
        noisy = np.where(u_outlier < self.cfg.outlier_prob, outlier_value, noisy)
        noisy = np.where(u_dropout < self.cfg.dropout_prob, self.max_range, noisy)
        return quantise_mm(np.clip(noisy, self.min_range, self.max_range))
