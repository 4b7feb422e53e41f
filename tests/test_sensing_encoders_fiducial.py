"""Joint encoders and the fiducial tracker (proxexp.sensing.encoders / fiducial)."""

import numpy as np
import pytest

from proxexp.config import FiducialConfig
from proxexp.sensing import Encoders, FiducialTracker


def test_encoder_readings_are_whole_counts_nearest_the_angle():
    enc = Encoders(12, 0.0, 30.0, np.random.default_rng(0))
    count = 2 * np.pi / 4096
    q = np.array([0.0, 0.1, 0.4 * count, 0.6 * count, np.pi / 2])
    z = enc.read(q)
    np.testing.assert_allclose(z / count, np.round(z / count), atol=1e-9)
    assert np.all(np.abs(z - q) <= count / 2 + 1e-12)
    np.testing.assert_allclose(z[2:4], [0.0, count])


def test_encoder_noise_is_drawn_from_the_generator():
    a = Encoders(12, np.radians(0.5), 30.0, np.random.default_rng(1)).read(np.full(2000, 0.3))
    b = Encoders(12, np.radians(0.5), 30.0, np.random.default_rng(1)).read(np.full(2000, 0.3))
    np.testing.assert_array_equal(a, b)
    assert 0.4 < np.degrees(a.std()) < 0.6


def test_encoders_sample_and_hold_at_their_rate():
    enc = Encoders(12, 0.0, 30.0, np.random.default_rng(0))
    enc.reset(0.0, np.zeros(1))
    dt = 1 / 240
    samples, held = [], {}
    for k in range(1, 241):  # one second at the physics rate, angle ramping
        before = enc.value.copy()
        enc.update(k * dt, np.array([k * 0.01]))
        samples.append(not np.array_equal(before, enc.value))
        held[k] = enc.value[0]
    assert sum(samples) == 30
    # Between samples the reading is the angle at the last sample (t = 29/30 s is k = 232).
    count = 2 * np.pi / 4096
    assert held[239] == held[232] == np.round(2.32 / count) * count


def test_fiducial_reports_nothing_before_the_latency_then_the_delayed_pose():
    cfg = FiducialConfig(sigma_mm=0.0, latency_s=0.1, rate_hz=30.0)
    trk = FiducialTracker(cfg, np.random.default_rng(0))
    dt = 1 / 240
    seen = {}
    for k in range(0, 241):
        t = k * dt
        if trk.due(t):
            trk.sample(t, np.array([t, 0.0]))  # x encodes the sample time
        seen[k] = trk.reading(t)
    assert seen[int(0.09 / dt)] is None
    late = seen[240]
    assert late is not None
    assert 1.0 - 0.1 - 1 / 30 - 1e-9 <= late[0] <= 1.0 - 0.1 + 1e-9


def test_fiducial_noise_has_the_configured_sigma():
    cfg = FiducialConfig(sigma_mm=2.0, latency_s=0.0, rate_hz=30.0)
    trk = FiducialTracker(cfg, np.random.default_rng(5))
    xs = []
    for k in range(3000):
        t = k / 30
        trk.sample(t, np.zeros(2))
        xs.append(trk.reading(t))
    assert 1.8 < np.std(np.array(xs)) * 1e3 < 2.2


def test_fiducial_reads_an_orientation_with_its_own_noise_and_a_position_as_before():
    cfg = FiducialConfig(sigma_mm=2.0, theta_sigma_deg=1.5, latency_s=0.0, rate_hz=30.0)
    posed, plain = (FiducialTracker(cfg, np.random.default_rng(5)) for _ in range(2))
    poses = []
    for k in range(3000):
        t = k / 30
        posed.sample(t, np.array([0.0, 0.0, 0.3]))
        plain.sample(t, np.zeros(2))
        poses.append(posed.reading(t))
        assert plain.reading(t).shape == (2,)
    poses = np.array(poses)
    assert 1.8 < np.std(poses[:, :2]) * 1e3 < 2.2
    assert np.mean(poses[:, 2]) == pytest.approx(0.3, abs=0.002)
    assert 1.35 < np.degrees(np.std(poses[:, 2])) < 1.65
