"""The ToF noise model and the detection-zone geometry (proxexp.sensing.tof)."""

import numpy as np
import pytest

from proxexp.config import HandConfig, ToFBeamConfig, ToFModel, ToFNoiseConfig
from proxexp.hand import HandDescription
from proxexp.sensing import ToFNoise, beam_fan, cone_angles, quantise_mm

MIN, MAX = 0.010, 0.255


def quiet(**kw) -> ToFNoiseConfig:
    base = dict(sigma_mm=0.0, outlier_prob=0.0, dropout_prob=0.0)
    base.update(kw)
    return ToFNoiseConfig(**base)


def test_noise_free_readings_are_whole_millimetres_clipped_to_the_sensing_interval():
    noise = ToFNoise(quiet(), MIN, MAX, np.random.default_rng(0))
    z = noise.apply(np.array([0.0423, 0.0427, 0.004, 0.300, 0.255, 0.1]))
    np.testing.assert_allclose(z, [0.042, 0.043, MIN, MAX, MAX, 0.1], atol=1e-12)


def test_gaussian_noise_has_the_configured_sigma_and_no_return_stays_max_range():
    noise = ToFNoise(quiet(sigma_mm=3.0), MIN, MAX, np.random.default_rng(1))
    z = noise.apply(np.full((4000, 2), [0.1, MAX]))
    err_mm = (z[:, 0] - 0.1) * 1e3
    assert abs(err_mm.mean()) < 0.3
    assert 2.7 < err_mm.std() < 3.3
    assert np.all(z[:, 1] == MAX)
    np.testing.assert_allclose(err_mm, np.round(err_mm), atol=1e-9)


def test_dropouts_report_max_range_and_outliers_spread_over_the_interval():
    drop = ToFNoise(quiet(dropout_prob=1.0), MIN, MAX, np.random.default_rng(2))
    assert np.all(drop.apply(np.full(50, 0.05)) == MAX)
    out = ToFNoise(quiet(outlier_prob=1.0), MIN, MAX, np.random.default_rng(3))
    z = out.apply(np.full(4000, 0.05))
    assert z.min() >= MIN and z.max() <= MAX
    assert abs(z.mean() - (MIN + MAX) / 2) < 0.005
    rare = ToFNoise(quiet(outlier_prob=0.1, dropout_prob=0.05), MIN, MAX, np.random.default_rng(4))
    z = rare.apply(np.full(20000, 0.05))
    assert 0.04 < np.mean(z == MAX) < 0.06
    assert 0.08 < np.mean((z != 0.05) & (z != MAX)) < 0.11


def test_same_seed_same_readings_different_seed_different_readings():
    cfg = ToFNoiseConfig()
    z = np.full((30, 8), 0.05)
    a = ToFNoise(cfg, MIN, MAX, np.random.default_rng(7)).apply(z)
    b = ToFNoise(cfg, MIN, MAX, np.random.default_rng(7)).apply(z)
    c = ToFNoise(cfg, MIN, MAX, np.random.default_rng(8)).apply(z)
    np.testing.assert_array_equal(a, b)
    assert np.any(a != c)


def test_quantise_rounds_to_millimetres():
    np.testing.assert_allclose(quantise_mm([0.0014, 0.0016]), [0.001, 0.002])


def test_line_is_one_ray_cone_is_a_fan_spanning_the_hands_half_angle():
    hand = HandDescription.from_config(
        HandConfig(tof=ToFBeamConfig(cone_half_angle_deg=4.0, cone_rays=5))
    )
    np.testing.assert_array_equal(cone_angles(hand, ToFModel.line), [0.0])
    fan = cone_angles(hand, ToFModel.cone)
    assert fan.shape == (5,)
    np.testing.assert_allclose([fan.min(), fan.max()], np.radians([-4.0, 4.0]))
    assert 0.0 in fan  # odd count keeps the normal itself
    np.testing.assert_array_equal(cone_angles(hand), fan)  # the hand's own model by default
    lines = HandDescription.from_config(HandConfig(tof=ToFBeamConfig(model=ToFModel.line)))
    np.testing.assert_array_equal(cone_angles(lines), [0.0])


@pytest.mark.parametrize("heading", [0.0, 1.0, -2.5])
def test_beam_fan_rotates_unit_normals_in_the_plane(heading):
    d = np.array([[np.cos(heading), np.sin(heading)]])
    offsets = np.radians([-3.0, 0.0, 3.0])
    rays = beam_fan(d, offsets)
    assert rays.shape == (1, 3, 2)
    np.testing.assert_allclose(np.arctan2(rays[0, :, 1], rays[0, :, 0]), heading + offsets)
    np.testing.assert_allclose(np.linalg.norm(rays, axis=-1), 1.0)


def test_module_offsets_stay_for_the_trial_and_differ_between_modules():
    z = np.full(8, 0.050)
    noise = ToFNoise(quiet(offset_sigma_mm=3.0), MIN, MAX, np.random.default_rng(5))
    first, second = noise.apply(z), noise.apply(z)
    np.testing.assert_array_equal(first, second)  # no per-reading noise: the offset repeats
    assert len(np.unique(first)) > 4  # each module has its own offset
    assert np.all(np.abs(first - z) < 0.015)
    # A new trial (a new generator) draws new offsets.
    other = ToFNoise(quiet(offset_sigma_mm=3.0), MIN, MAX, np.random.default_rng(6)).apply(z)
    assert not np.array_equal(first, other)


def test_offsets_leave_the_per_reading_noise_stream_unchanged():
    z = np.full((20, 8), 0.080)
    plain = ToFNoise(quiet(sigma_mm=2.0), MIN, MAX, np.random.default_rng(9)).apply(z)
    shifted = ToFNoise(
        quiet(sigma_mm=2.0, offset_sigma_mm=2.0), MIN, MAX, np.random.default_rng(9)
    ).apply(z)
    residual = shifted - plain  # per module: its offset (up to 1 mm rounding), every reading
    assert np.all(np.ptp(residual, axis=0) <= 0.0011)
