"""The wider hand family: finger mounts, joint-zero offsets and the palm's depth.

At their defaults the new parameters must leave hand=pinning exactly as it was; away from them
every stage (description, dynamics model, PyBullet world) must agree on the new geometry.
"""

import numpy as np
import pytest

from proxexp.config import DynamicsConfig, HandConfig, SimBackendConfig, TaskConfig
from proxexp.dynamics import HandDynamics
from proxexp.hand import HandDescription
from proxexp.hand.poses import contact_pose
from proxexp.objects import CylinderConfig, shape_from_config
from proxexp.world.sim import SimWorld

CYLINDER = shape_from_config(CylinderConfig())  # the paper's object

PINNING = HandDescription.from_config(HandConfig())
START = np.array([-0.045, 0.045])

# Computed by the code before the family grew these parameters (commit aac31a7), as exact
# hex floats: the preset grasps at the start, the midline and the goal of the paper's task...
PINNING_CONTACT_POSES = {
    (-0.045, 0.045): [
        "0x0.0p+0", "0x0.0p+0", "0x1.f46bb9c109324p-1",
        "0x1.2fd3b0c77c70dp-1", "0x1.1df46a2529d39p-5", "0x1.03258031ade7cp+0",
    ],
    (0.0, 0.045): [
        "0x0.0p+0", "0x1.893011f31982ep-2", "0x1.80406ea1f0345p+0",
        "0x0.0p+0", "0x1.893011f31982ep-2", "0x1.80406ea1f0345p+0",
    ],
    (0.045, 0.045): [
        "0x1.2fd3b0c77c70dp-1", "0x1.1df46a2529d39p-5", "0x1.03258031ade7cp+0",
        "0x0.0p+0", "0x0.0p+0", "0x1.f46bb9c109324p-1",
    ],
}  # fmt: skip
# ...and the world's noise-free cone readings [mm] at the start's grasp and at a bent pose.
BENT_Q = np.radians([10.0, 35.0, 60.0, 5.0, 80.0, 20.0])
PINNING_READINGS_AT_GRASP = [255.0, 55.610643, 17.911403, 13.750415, 14.399005, 21.992045,
                           53.225792, 52.801175]  # fmt: skip
PINNING_READINGS_BENT = [46.591738, 59.598069, 52.553375, 56.945196, 10.0, 39.910073,
                       34.637378, 37.939758]  # fmt: skip


@pytest.mark.parametrize("xy", list(PINNING_CONTACT_POSES))
def test_default_family_parameters_keep_the_pinning_hands_grasps_bit_for_bit(xy):
    q = contact_pose(PINNING, np.array(xy), CYLINDER)
    assert [float(v).hex() for v in q] == PINNING_CONTACT_POSES[xy]


def test_default_family_parameters_keep_the_pinning_hands_readings():
    world = SimWorld(PINNING, CYLINDER, TaskConfig(), SimBackendConfig(), np.random.default_rng(0))
    try:
        world.set_state(contact_pose(PINNING, START, CYLINDER), START)
        got = world.noise_free_ranges("cone") * 1e3
        np.testing.assert_allclose(got, PINNING_READINGS_AT_GRASP, rtol=0, atol=1e-5)
        world.set_state(BENT_Q, np.array([-0.01, 0.07]))
        got = world.noise_free_ranges("cone") * 1e3
        np.testing.assert_allclose(got, PINNING_READINGS_BENT, rtol=0, atol=1e-5)
    finally:
        world.close()


def test_mount_turns_a_straight_finger_toward_the_midline():
    hand = HandDescription.from_config(HandConfig(finger_mount_deg=[90.0, -30.0]))
    points = hand.joint_points(np.zeros(6))
    reach = sum(hand.config.link_lengths_mm) * 1e-3
    b = hand.config.base_half_spacing_mm * 1e-3
    # Left finger lies along +x (toward the midline); the right one splays 30 deg outward.
    np.testing.assert_allclose(points[0, 3], [-b + reach, 0.0], atol=1e-12)
    np.testing.assert_allclose(
        points[1, 3], [b + reach * np.sin(np.radians(30)), reach * np.cos(np.radians(30))]
    )


def test_a_joint_zero_offset_is_the_same_bend_as_that_joint_angle():
    offset = HandDescription.from_config(HandConfig(joint_zero_offsets_deg=[0.0, 40.0, 0.0]))
    q = np.radians([10.0, 20.0, 30.0, 5.0, 0.0, 60.0])
    bent = q + np.radians([0.0, 40.0, 0.0, 0.0, 40.0, 0.0])
    np.testing.assert_allclose(offset.joint_points(q), PINNING.joint_points(bent), atol=1e-12)
    np.testing.assert_allclose(offset.sensor_poses(q)[1], PINNING.sensor_poses(bent)[1], atol=1e-12)


FAMILY_HAND = HandDescription.from_config(
    HandConfig(finger_mount_deg=[-40.0, -25.0], joint_zero_offsets_deg=[5.0, 30.0, 20.0])
)


def test_dynamics_model_kinematics_follow_mounts_and_offsets():
    model = HandDynamics(FAMILY_HAND, CYLINDER, TaskConfig(), DynamicsConfig(), dt=0.2)
    q = np.random.default_rng(0).uniform(0, np.pi / 2, size=(5, 6))
    expected = FAMILY_HAND.joint_points(q)
    np.testing.assert_allclose(model.joint_points(q), expected, atol=1e-12)


def test_world_builds_the_mounted_and_offset_fingers_where_the_description_says():
    world = SimWorld(
        FAMILY_HAND, CYLINDER, TaskConfig(), SimBackendConfig(), np.random.default_rng(0)
    )
    try:
        q = np.radians([20.0, 10.0, 40.0, 0.0, 60.0, 30.0])
        far = np.array([0.0, 1.0])  # the object out of the way
        world.set_state(q, far)
        origins, directions = FAMILY_HAND.sensor_poses(q)
        # Each beam's reading is where the description's ray meets the world's shapes: a beam
        # aimed by the description at the other finger's tip disc hits it at the analytic range.
        ranges = world.noise_free_ranges("line")
        caps = FAMILY_HAND.capsules(q)
        expected = _ray_hits(origins, directions, caps, FAMILY_HAND.tof_max_range)
        hit = expected < FAMILY_HAND.tof_max_range
        assert hit.sum() >= 4
        # 1 mm: a beam grazing a capsule's rim meets PyBullet's shape a little early; a wrong
        # mount or offset would move the hits by centimetres.
        np.testing.assert_allclose(ranges[hit], expected[hit], atol=1e-3)
    finally:
        world.close()


def _ray_hits(origins, directions, caps, max_range):
    """Nearest hit of each ray on the capsules of the other finger and the palm (sampled)."""
    t = np.linspace(0.0, max_range, 25501)
    out = np.full(len(origins), max_range)
    for s in range(len(origins)):
        own = 0 if s < 4 else 1
        pts = origins[s] + t[:, None] * directions[s]
        for k in range(len(caps.radius)):
            if caps.is_fingertip[k] and caps.finger[k] == own:
                continue  # a module sits inside its own PDMS disc
            a, b = caps.start[k], caps.end[k]
            ab = b - a
            u = np.clip(((pts - a) @ ab) / max(ab @ ab, 1e-18), 0.0, 1.0)
            inside = np.linalg.norm(a + u[:, None] * ab - pts, axis=1) <= caps.radius[k]
            if inside.any():
                out[s] = min(out[s], t[np.argmax(inside)])
    return out
