"""Expected ToF readings: closed-form ray-circle distances, robot self-hits, the cone fan."""

from __future__ import annotations

import numpy as np
import pytest

from proxexp.estimation import ExpectedRanges, expected_ranges, fan_offsets, robot_ranges
from proxexp.estimation.expected_ranges import beam_rays
from proxexp.hand import segment_point_distance
from proxexp.objects import CylinderConfig, shape_from_config

CYLINDER = shape_from_config(CylinderConfig())  # the paper's object

R = 0.04  # the task's cylinder


def _unit(angle: float) -> np.ndarray:
    return np.array([np.cos(angle), np.sin(angle)])


def _marched_range(hand, q, origin, direction, object_xy, step=2e-5) -> float:
    """Reference: march along the ray and return the first point inside any visible shape.

    Independent of the analytic casts: it only evaluates distances to segments. The module's
    own fingertip disc is skipped (it sits inside it); a shape the ray starts inside is hit at
    0; returns nearer than the minimum range read as the minimum range.
    """
    caps = hand.capsules(q)
    finger = hand.sensor_finger()[
        int(np.argmin(np.linalg.norm(hand.sensor_poses(q)[0] - origin, axis=-1)))
    ]
    t = np.arange(0.0, hand.tof_max_range, step)
    pts = origin + t[:, None] * direction
    inside = np.linalg.norm(pts - object_xy, axis=-1) <= R
    for k in range(len(caps.radius)):
        if caps.is_fingertip[k] and caps.finger[k] == finger:
            continue
        inside |= segment_point_distance(caps.start[k], caps.end[k], pts) <= caps.radius[k]
    hits = np.flatnonzero(inside)
    return max(float(t[hits[0]]), hand.tof_min_range) if len(hits) else hand.tof_max_range


def test_reading_equals_closed_form_chord_distance(hand):
    # At q = 0 put the object beside each beam's axis at along-distance D and perpendicular
    # offset h: the beam first meets the circle at D - sqrt(R^2 - h^2).
    q = np.zeros(6)
    origins, dirs = hand.sensor_poses(q)
    for j in range(8):
        for along, h in [(0.08, 0.0), (0.1, 0.025), (0.06, -0.039)]:
            normal = np.array([-dirs[j, 1], dirs[j, 0]])
            center = origins[j] + along * dirs[j] + h * normal
            z = expected_ranges(hand, q, center[None], CYLINDER)[0, j]
            expected = min(along - np.sqrt(R**2 - h**2), robot_ranges(hand, q)[j, 0])
            assert z == pytest.approx(expected, abs=1e-9)


def test_beam_misses_object_beside_it(hand):
    q = np.zeros(6)
    origins, dirs = hand.sensor_poses(q)
    j = 1
    normal = np.array([-dirs[j, 1], dirs[j, 0]])
    center = origins[j] + 0.1 * dirs[j] + (R + 1e-4) * normal
    z = expected_ranges(hand, q, center[None], CYLINDER)[0, j]
    assert z == pytest.approx(robot_ranges(hand, q)[j, 0])


def test_object_behind_sensor_is_not_seen(hand):
    q = np.zeros(6)
    origins, dirs = hand.sensor_poses(q)
    center = origins[0] - 0.1 * dirs[0]
    assert expected_ranges(hand, q, center[None], CYLINDER)[0, 0] == pytest.approx(
        robot_ranges(hand, q)[0, 0]
    )


def test_near_returns_read_minimum_range(hand):
    # A hypothesis containing the module, or 4 mm in front of it: the device reports 10 mm.
    q = np.zeros(6)
    origins, dirs = hand.sensor_poses(q)
    centers = np.stack([origins[2], origins[2] + (R + 0.004) * dirs[2]])
    np.testing.assert_allclose(
        expected_ranges(hand, q, centers, CYLINDER)[:, 2], hand.tof_min_range
    )


def test_free_beams_read_max_range_own_fingertip_invisible(hand):
    # At q = 0 the left finger's first module looks up and across (22.5 deg off the finger's
    # axis): nothing is there, and the fingertip disc it sits inside must not count.
    q = np.zeros(6)
    far = np.array([[5.0, 5.0]])
    z = expected_ranges(hand, q, far, CYLINDER)[0]
    assert z[0] == pytest.approx(hand.tof_max_range)
    assert z[4] == pytest.approx(hand.tof_max_range)
    assert np.all(z <= hand.tof_max_range)


def test_beam_sees_other_fingertip_disc(hand):
    # At q = 0 the left finger's last module points across the hand, slightly down: it meets
    # the right fingertip's PDMS disc (centre (b, L), radius 30 mm) first.
    q = np.zeros(6)
    origins, dirs = hand.sensor_poses(q)
    tip = hand.fingertip_centers(q)[1]
    o, d = origins[3], dirs[3]
    m = o - tip
    b = m @ d
    t_expected = -b - np.sqrt(b * b - (m @ m - hand.fingertip_radius**2))
    assert 0.1 < t_expected < hand.tof_max_range
    assert robot_ranges(hand, q)[3, 0] == pytest.approx(t_expected, abs=1e-9)


def test_beam_sees_palm(hand):
    # Curl the right finger until a module faces the palm with nothing else nearer (checked by
    # the marched reference): the first return is the palm's flat top at -(o_y - top) / d_y.
    caps0 = hand.capsules(np.zeros(6))
    palm = int(np.flatnonzero(caps0.finger == -1)[0])
    top = caps0.start[palm, 1] + caps0.radius[palm]
    found = 0
    for q1 in np.radians(np.arange(0.0, 91.0, 10.0)):
        for q2 in np.radians(np.arange(0.0, 91.0, 10.0)):
            q = np.array([0.0, 0.0, 0.0, 0.0, q1, q2])
            origins, dirs = hand.sensor_poses(q)
            for j in range(4, 8):
                if dirs[j, 1] > -0.3:
                    continue
                t = (top - origins[j, 1]) / dirs[j, 1]
                hit_x = origins[j, 0] + t * dirs[j, 0]
                if not (abs(hit_x) < hand.base_xy[1, 0] and 0.02 < t < hand.tof_max_range):
                    continue
                ref = _marched_range(hand, q, origins[j], dirs[j], np.array([5.0, 5.0]))
                if abs(ref - t) > 1e-4:
                    continue  # something else is nearer on this beam
                assert robot_ranges(hand, q)[j, 0] == pytest.approx(t, abs=1e-9)
                found += 1
                if found == 3:
                    return
    pytest.fail(f"only {found} palm-facing beams found")


def test_robot_hits_do_not_depend_on_hypothesis_and_nearer_wins(hand):
    q = np.radians([10.0, 30.0, 40.0, 10.0, 30.0, 40.0])
    robot = robot_ranges(hand, q)[:, 0]
    far = np.array([[3.0, -3.0], [-4.0, 2.0]])
    np.testing.assert_allclose(expected_ranges(hand, q, far, CYLINDER), np.tile(robot, (2, 1)))
    origins, dirs = hand.sensor_poses(q)
    j = int(np.argmax(robot))
    near = origins[j] + (R + 0.5 * robot[j]) * dirs[j]
    assert expected_ranges(hand, q, near[None], CYLINDER)[0, j] == pytest.approx(0.5 * robot[j])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_line_model_matches_marched_reference(hand, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(0.0, np.radians(80.0), 6)
    center = np.array([0.0, 0.08]) + rng.uniform(-0.04, 0.04, 2)
    z = expected_ranges(hand, q, center[None], CYLINDER)[0]
    origins, dirs = hand.sensor_poses(q)
    for j in range(8):
        ref = _marched_range(hand, q, origins[j], dirs[j], center)
        assert z[j] == pytest.approx(ref, abs=5e-5), j


def test_fan_is_evenly_spaced_inclusive():
    np.testing.assert_allclose(fan_offsets("cone", 0.1, 5), [-0.1, -0.05, 0.0, 0.05, 0.1])
    np.testing.assert_array_equal(fan_offsets("line", 0.1, 5), [0.0])
    with pytest.raises(ValueError):
        fan_offsets("cone", 0.1, 0)


def test_cone_is_nearest_return_of_its_rays(hand):
    q = np.radians([0.0, 20.0, 60.0, 0.0, 20.0, 60.0])
    half, rays = np.radians(3.0), 5
    rng = np.random.default_rng(3)
    centers = np.array([0.0, 0.07]) + rng.uniform(-0.03, 0.03, (50, 2))
    cone = expected_ranges(hand, q, centers, CYLINDER, "cone", half, rays)
    origins, dirs = beam_rays(hand, q, fan_offsets("cone", half, rays))
    for i in range(0, 50, 17):
        for j in range(8):
            ref = min(
                _marched_range(hand, q, origins[j, k], dirs[j, k], centers[i]) for k in range(rays)
            )
            assert cone[i, j] == pytest.approx(ref, abs=5e-5)


def test_cone_sees_grazing_object_line_does_not(hand):
    # An object just beside beam 1's axis: outside the line, inside the 3-degree cone (the
    # paper's explanation for its early tactile advantage).
    q = np.zeros(6)
    origins, dirs = hand.sensor_poses(q)
    j, along = 1, 0.1
    normal = np.array([-dirs[j, 1], dirs[j, 0]])
    center = origins[j] + along * dirs[j] + (R + 0.002) * normal
    line = expected_ranges(hand, q, center[None], CYLINDER)[0, j]
    cone = expected_ranges(hand, q, center[None], CYLINDER, "cone", np.radians(3.0), 5)[0, j]
    assert line == pytest.approx(robot_ranges(hand, q)[j, 0])
    assert cone < along


def test_shapes_and_reuse(hand):
    q = np.radians([0.0, 20.0, 60.0, 0.0, 20.0, 60.0])
    centers = np.random.default_rng(0).normal([0.0, 0.07], 0.01, (1000, 2))
    er = ExpectedRanges(hand, q, CYLINDER)
    z = er(centers)
    assert z.shape == (1000, 8)
    np.testing.assert_array_equal(z, expected_ranges(hand, q, centers, CYLINDER))
    assert np.all((z >= hand.tof_min_range) & (z <= hand.tof_max_range))
    assert expected_ranges(hand, q, centers[0], CYLINDER).shape == (1, 8)


def test_zero_width_cone_equals_line(hand):
    q = np.radians([0.0, 20.0, 60.0, 0.0, 20.0, 60.0])
    centers = np.random.default_rng(4).normal([0.0, 0.07], 0.02, (200, 2))
    np.testing.assert_allclose(
        expected_ranges(hand, q, centers, CYLINDER, "cone", 0.0, 5),
        expected_ranges(hand, q, centers, CYLINDER),
    )
