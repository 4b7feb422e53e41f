"""The PyBullet world: geometry, ToF ray casts, actuation, brakes, limits, reproducibility."""

import functools

import numpy as np
import pytest
from scipy.stats import chi2

from proxexp.config import (
    HandConfig,
    SimBackendConfig,
    TaskConfig,
    ToFBeamConfig,
    ToFModel,
    ToFNoiseConfig,
)
from proxexp.hand import HandDescription, segment_point_distance
from proxexp.objects import BoxConfig, CylinderConfig, shape_from_config
from proxexp.world.base import Action
from proxexp.world.sim import SimWorld

CYLINDER = shape_from_config(CylinderConfig())  # the paper's object

FAR = np.array([0.0, 1.0])  # the object out of every beam's reach
ALL_BRAKED = np.ones(6, dtype=bool)


def quiet_backend(**tof) -> SimBackendConfig:
    cfg = dict(sigma_mm=0.0, outlier_prob=0.0, dropout_prob=0.0)
    cfg.update(tof)
    return SimBackendConfig(tof=ToFNoiseConfig(**cfg))


@pytest.fixture()
def world(hand):
    w = SimWorld(hand, CYLINDER, TaskConfig(), quiet_backend(), np.random.default_rng(0))
    w.reset()
    yield w
    w.close()


def hold(world, steps, motors=(0.0, 0.0), brakes=ALL_BRAKED):
    obs = None
    for _ in range(steps):
        obs = world.step(Action(np.asarray(motors, dtype=float), np.asarray(brakes)))
    return obs


# ---------------------------------------------------------------- sensor geometry
@pytest.mark.parametrize("q_deg", [[0] * 6, [10, 20, 30, 40, 50, 60]])
def test_sensors_sit_on_a_15mm_arc_25deg_apart_pointing_outward(hand, q_deg):
    q = np.radians(q_deg)
    origins, dirs = hand.sensor_poses(q)
    centers = hand.fingertip_centers(q)
    for f in range(2):
        rel = origins[4 * f : 4 * f + 4] - centers[f]
        np.testing.assert_allclose(np.linalg.norm(rel, axis=1), 0.015, atol=1e-12)
        # outward normal: direction parallel to the radius vector
        np.testing.assert_allclose(rel / 0.015, dirs[4 * f : 4 * f + 4], atol=1e-12)
        angles = np.unwrap(np.arctan2(rel[:, 1], rel[:, 0]))
        np.testing.assert_allclose(np.abs(np.diff(angles)), np.radians(25.0), atol=1e-12)
    # the PDMS surface is 15 mm beyond each module
    assert hand.fingertip_radius - hand.sensor_arc_radius == pytest.approx(0.015)


# ---------------------------------------------------------------- ToF ray casts
@pytest.mark.parametrize("sensor", range(8))
@pytest.mark.parametrize("distance_mm", [30.0, 80.0])
def test_reading_against_a_cylinder_in_front_of_a_sensor_is_the_analytic_distance(
    world, hand, sensor, distance_mm
):
    q = np.zeros(6)
    origins, dirs = hand.sensor_poses(q)
    radius = world.shape.radius
    d = distance_mm * 1e-3
    world.set_state(q, origins[sensor] + (d + radius) * dirs[sensor])
    line = world.noise_free_ranges("line")
    assert line[sensor] == pytest.approx(d, abs=1e-3)
    cone = world.noise_free_ranges("cone")
    assert cone[sensor] == pytest.approx(d, abs=1e-3)
    # And the reading the world reports (noise off) is the analytic distance in whole
    # millimetres, where the step it is read after leaves the object (placed against the
    # other finger, it is pushed out by up to ~1 mm).
    obs = world.step(Action(np.zeros(2), ALL_BRAKED))
    origins, dirs = hand.sensor_poses(obs.true_joint_angles)
    analytic = ray_circle_distance(origins[sensor], dirs[sensor], world.object_xy(), radius)
    assert obs.ranges[sensor] == pytest.approx(round(analytic * 1e3) * 1e-3, abs=1e-12)


def ray_circle_distance(origin, direction, center, radius):
    """Distance [m] along a unit ray from ``origin`` to a circle it meets from outside."""
    along = direction @ (center - origin)
    miss2 = np.sum((center - origin) ** 2) - along**2
    return along - np.sqrt(radius**2 - miss2)


def marched_hits(hand, q, object_xy, object_radius, pad=0.0, step=5e-5):
    """Reference readings by marching each beam through the hand's capsules and the object's
    circle (everything but the beam's own fingertip), independent of PyBullet.

    ``q`` is ``(6,)`` or a batch ``(P, 6)``; ``pad`` [m] grows (or shrinks, negative) every
    shape by that much.

    Returns:
        ranges ``(..., 8)`` [m] (max range where nothing is met) and the index of the shape
        met first ``(..., 8)``: a capsule of ``hand.capsules``, ``len(caps.radius)`` for the
        object, -1 for nothing.
    """
    q = np.asarray(q, dtype=float)
    origins, dirs = hand.sensor_poses(q)  # (..., 8, 2)
    caps = hand.capsules(q)
    s = np.arange(0.0, hand.tof_max_range, step)
    pts = origins[..., None, :] + s[:, None] * dirs[..., None, :]  # (..., 8, S, 2)
    n_caps = len(caps.radius)
    first = np.full(pts.shape[:-1], n_caps + 1)  # (..., 8, S): nearest shape so far
    inside = np.linalg.norm(pts - object_xy, axis=-1) <= object_radius + pad
    first[inside] = n_caps
    own_finger = hand.sensor_finger()[:, None]  # (8, 1)
    for c in range(n_caps):
        a = caps.start[..., None, None, c, :]
        b = caps.end[..., None, None, c, :]
        hit = segment_point_distance(a, b, pts) <= caps.radius[c] + pad
        if caps.is_fingertip[c]:
            hit &= own_finger != caps.finger[c]  # a module sees through its own PDMS
        first = np.where(hit & (first > n_caps), c, first)
    met = first <= n_caps
    any_met = met.any(axis=-1)
    k = np.argmax(met, axis=-1)
    ranges = np.where(any_met, np.maximum(s[k], hand.tof_min_range), hand.tof_max_range)
    shape = np.where(any_met, np.take_along_axis(first, k[..., None], axis=-1)[..., 0], -1)
    return ranges, shape


def marched_ranges(hand, q, object_xy, object_radius, pad=0.0, step=5e-5):
    """``(8,)`` reference readings of :func:`marched_hits`."""
    return marched_hits(hand, q, object_xy, object_radius, pad, step)[0]


PALM = -1  # caps.finger of the palm


@functools.cache
def palm_facing_pose(palm_surface_mm: float, finger: int) -> tuple[np.ndarray, int]:
    """A pose of ``finger`` (the other straight) in which one of its beams looks down at the
    palm's flat top from more than 20 mm, found on a 10 deg joint grid of the hand with this
    ``palm_surface_mm``, so the pose follows the hand's geometry.

    Every beam of the pose meets its first shape beyond 17 mm (a beam that saw its own
    fingertip would read under 15 mm), and no part of the hand dips into the palm.

    Returns:
        ``(6,)`` joint angles [rad] and the beam that sees the palm.
    """
    hand = HandDescription.from_config(HandConfig(palm_surface_mm=palm_surface_mm))
    axis = np.radians(np.arange(0.0, 91.0, 10.0))
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    q = np.zeros((len(grid), 6))
    q[:, 3 * finger : 3 * finger + 3] = grid
    points = hand.joint_points(q)[:, finger]  # (P, 4, 2)
    floor = hand.palm_surface_y + hand.palm_thickness / 2  # clear of the palm capsule's top
    above = (points[:, 1:3, 1].min(axis=-1) >= floor + hand.link_radius) & (
        points[:, 3, 1] >= floor + hand.fingertip_radius
    )
    q = q[above]
    ranges, shape = marched_hits(hand, q, FAR, 0.0, step=1e-3)
    origins, dirs = hand.sensor_poses(q)
    palm = int(np.flatnonzero(hand.capsules(np.zeros(6)).finger == PALM)[0])
    hit_x = origins[..., 0] + ranges * dirs[..., 0]
    own = hand.sensor_finger() == finger
    sees_palm = (
        own
        & (shape == palm)
        & (ranges > 0.020)
        & (dirs[..., 1] < -0.5)  # head-on enough for an exact reading
        & (np.abs(hit_x) < hand.base_xy[1, 0] - 0.010)  # on the flat top, not a rounded end
    )
    clear = np.all(ranges > 0.017, axis=-1)
    ok = sees_palm & clear[:, None]
    assert ok.any(), "no pose of this hand lets a beam look down at the palm"
    # The most nearly vertical look at the palm, for the cleanest reading.
    i, j = np.unravel_index(np.argmin(np.where(ok, dirs[..., 1], np.inf)), ok.shape)
    return q[i], int(j)


POSES = {
    "zero": lambda: np.zeros(6),
    "left_looks_at_palm": lambda: palm_facing_pose(0.0, 0)[0],
    "right_looks_at_palm": lambda: palm_facing_pose(0.0, 1)[0],
    "mixed": lambda: np.radians([20, 30, 40, 10, 10, 10]),
}


@pytest.mark.parametrize("pose", POSES)
def test_beams_see_the_other_finger_and_the_palm_but_not_their_own_fingertip(world, hand, pose):
    q = POSES[pose]()
    world.set_state(q, FAR)
    z = world.noise_free_ranges("line")
    radius = world.shape.radius
    # Within 1 mm of the true surfaces, measured along their normals: a beam grazing a
    # fingertip disc turns PyBullet's sub-millimetre shape tolerance into a longer error
    # along the beam.
    near = marched_ranges(hand, q, FAR, radius, pad=1e-3)
    far = marched_ranges(hand, q, FAR, radius, pad=-1e-3)
    assert np.all(z >= near - 1e-4) and np.all(z <= far + 1e-4), (z, near, far)
    head_on = np.abs(far - near) < 3e-3  # beams that meet a surface near its normal
    ref, shape = marched_hits(hand, q, FAR, radius)
    np.testing.assert_allclose(z[head_on], ref[head_on], atol=1e-3)
    # every sensor sits inside its own PDMS disc: seeing it would read under 15 mm
    assert np.all(z > 0.015)
    # The pose shows what it is chosen for (else the checks above would prove less).
    caps = hand.capsules(q)
    if pose == "zero":
        left, right = caps.finger[shape[:4]], caps.finger[shape[4:]]
        assert 1 in left[shape[:4] >= 0] and 0 in right[shape[4:] >= 0]
    elif pose.endswith("looks_at_palm"):
        f = 0 if pose.startswith("left") else 1
        mine = shape[4 * f : 4 * f + 4]
        assert PALM in caps.finger[mine[mine >= 0]]
    else:
        assert np.any(shape >= 0)


def test_nothing_in_range_reads_255_and_sensor_3_sees_across_the_hand(world, hand):
    world.set_state(np.zeros(6), FAR)
    z = world.noise_free_ranges("line")
    # at zero angles sensors 0-2 of each finger look past everything ...
    np.testing.assert_array_equal(z[[0, 1, 2, 4, 5, 6]], hand.tof_max_range)
    # ... and sensor 3 looks across the hand at the other finger
    assert 0.1 < z[3] < hand.tof_max_range and 0.1 < z[7] < hand.tof_max_range
    _, shape = marched_hits(hand, np.zeros(6), FAR, 0.0, step=1e-3)
    assert hand.capsules(np.zeros(6)).finger[shape[[3, 7]]].tolist() == [1, 0]
    obs = hold(world, 1)
    assert obs.ranges[0] == hand.tof_max_range
    z_model = world.noise_free_ranges(world.hand.tof_model)
    assert obs.ranges[3] == pytest.approx(round(z_model[3] * 1e3) * 1e-3, abs=1e-9)


@pytest.mark.parametrize("palm_surface_mm", [0.0, 5.0, -12.0])
def test_world_palm_surface_follows_the_hand_description(palm_surface_mm):
    hand = HandDescription.from_config(HandConfig(palm_surface_mm=palm_surface_mm))
    assert hand.palm_surface_y == pytest.approx(palm_surface_mm * 1e-3)
    q, s = palm_facing_pose(palm_surface_mm, 0)
    w = SimWorld(hand, CYLINDER, TaskConfig(), quiet_backend(), np.random.default_rng(0))
    try:
        w.reset()
        w.set_state(q, FAR)
        z = w.noise_free_ranges("line")
    finally:
        w.close()
    origins, dirs = hand.sensor_poses(q)
    # The beam ends on the line y = palm_surface_y, wherever the config puts it.
    assert dirs[s, 1] < -0.5
    expected = (origins[s, 1] - hand.palm_surface_y) / -dirs[s, 1]
    assert z[s] == pytest.approx(expected, abs=1e-3)
    # ... and not on the bases' line, where a palm placed by hand used to sit.
    if palm_surface_mm:
        assert abs(z[s] - origins[s, 1] / -dirs[s, 1]) > 0.005


def _grazing_ranges(hand) -> tuple[float, float, float]:
    """Line, cone and observed reading of a module whose line misses the object by 2 mm."""
    w = SimWorld(hand, CYLINDER, TaskConfig(), quiet_backend(), np.random.default_rng(0))
    try:
        w.reset()
        q = np.zeros(6)
        origins, dirs = hand.sensor_poses(q)
        s = 1  # a left sensor that sees nothing else at zero angles
        radius = w.shape.radius
        along = 0.100
        side = np.array([-dirs[s, 1], dirs[s, 0]])
        # 2 mm clear of the line, but inside the 3 deg cone (5.2 mm wide at 100 mm)
        w.set_state(q, origins[s] + along * dirs[s] + (radius + 0.002) * side)
        line = w.noise_free_ranges("line")[s]
        cone = w.noise_free_ranges("cone")[s]
        observed = hold(w, 1).ranges[s]
    finally:
        w.close()
    return line, cone, observed


def test_cone_reads_nearer_than_line_when_the_object_grazes_the_cone_edge():
    hand = HandDescription.from_config(
        HandConfig(tof=ToFBeamConfig(cone_half_angle_deg=3.0, cone_rays=7))
    )
    line, cone, observed = _grazing_ranges(hand)
    assert line == hand.tof_max_range
    assert cone < 0.11
    # The world's readings are cast with the hand's beam (hand.tof), a cone here.
    assert observed < 0.11


def test_the_worlds_readings_follow_the_hands_beam_model():
    hand = HandDescription.from_config(HandConfig(tof=ToFBeamConfig(model=ToFModel.line)))
    line, cone, observed = _grazing_ranges(hand)
    assert cone < 0.11
    assert observed == line == hand.tof_max_range


# ---------------------------------------------------------------- actuation, brakes, limits
def test_tendon_flexes_only_the_free_joint_to_the_shared_model_equilibrium(world, hand):
    world.set_state(np.zeros(6), FAR)
    act = hand.actuation
    theta = 1.0
    for free in range(3):
        world.set_state(np.zeros(6), FAR)
        world.set_motor_positions([0.0, 0.0])
        brakes = np.ones(6, dtype=bool)
        brakes[free] = False
        obs = hold(world, 75, motors=(theta, 0.0), brakes=brakes)
        r = act.moment_arms[free]
        k = act.spring_stiffness[free]
        kt = act.tendon_stiffness
        q_eq = (r * kt * act.pulley_radius * theta - act.spring_preload) / (k + r * r * kt)
        q = obs.true_joint_angles
        assert q[free] == pytest.approx(q_eq, abs=np.radians(1.0))
        others = np.delete(q, free)
        assert np.all(np.abs(others) < np.radians(0.5))
        assert obs.motor_positions[0] == pytest.approx(theta)


def test_motor_is_rate_limited_and_clipped(world, hand):
    world.set_state(np.zeros(6), FAR)
    obs = world.step(Action(np.array([100.0, -3.0]), ALL_BRAKED))
    speed = hand.config.motor_max_speed_rad_s
    assert obs.motor_positions[0] == pytest.approx(speed * world.sensor_period, rel=1e-6)
    assert obs.motor_positions[1] == pytest.approx(hand.config.motor_min_rad)
    ticks = int(np.ceil(hand.config.motor_max_rad / speed / world.sensor_period)) + 5
    obs = hold(world, ticks, motors=(100.0, 0.0))
    assert obs.motor_positions[0] == pytest.approx(hand.config.motor_max_rad)


@pytest.mark.parametrize("joint", [0, 4])
def test_braked_joint_holds_below_its_holding_torque_and_slips_above(world, hand, joint):
    holding = hand.actuation.brake_holding_torque
    q0 = np.zeros(6)
    q0[joint] = np.radians(20.0)
    k = hand.actuation.spring_stiffness[joint % 3]
    spring = k * q0[joint] + hand.actuation.spring_preload
    for net, moves in [(0.8 * holding, False), (1.3 * holding, True)]:
        world.set_state(q0, FAR)
        tau = np.zeros(6)
        tau[joint] = net + spring  # net torque on the joint at its start angle
        world.set_extra_joint_torques(tau)
        obs = hold(world, 30)
        moved = obs.true_joint_angles[joint] - q0[joint]
        if moves:
            assert moved > np.radians(10.0)
        else:
            assert abs(moved) < np.radians(0.2)
    world.set_extra_joint_torques(np.zeros(6))


def test_released_joint_is_free(world):
    world.set_state(np.radians([20, 0, 0, 0, 0, 0]), FAR)
    brakes = ALL_BRAKED.copy()
    brakes[0] = False
    obs = hold(world, 45, brakes=brakes)  # slack tendon: the spring extends it to 0
    assert obs.true_joint_angles[0] < np.radians(1.0)


def test_joint_limits_hold(world, hand):
    # The straight left finger curled at its proximal joint: the solid palm stops it first.
    brakes = np.array([False, True, True, True, True, True])
    world.set_state(np.zeros(6), FAR)
    obs = hold(world, 90, motors=(6.0, 0.0), brakes=brakes)  # far more tendon than needed
    assert obs.true_joint_angles[0] < hand.joint_max - np.radians(10.0)
    backend = quiet_backend()
    backend.solid_palm = False
    palmless = SimWorld(hand, CYLINDER, TaskConfig(), backend, np.random.default_rng(0))
    palmless.reset()
    palmless.set_state(np.zeros(6), FAR)
    obs = hold(palmless, 90, motors=(6.0, 0.0), brakes=brakes)
    palmless.close()
    assert obs.true_joint_angles[0] <= hand.joint_max + np.radians(0.5)
    assert obs.true_joint_angles[0] > hand.joint_max - np.radians(2.0)
    world.set_state(np.radians([0, 10, 0, 0, 0, 0]), FAR)
    tau = np.zeros(6)
    tau[1] = -0.3  # push past the lower limit
    world.set_extra_joint_torques(tau)
    obs = hold(world, 30, brakes=np.array([True, False, True, True, True, True]))
    world.set_extra_joint_torques(np.zeros(6))
    assert obs.true_joint_angles[1] >= hand.joint_min - np.radians(0.5)


# ---------------------------------------------------------------- contact, object, reset
def test_contact_flags_come_from_fingertip_object_contact(world, hand):
    q = np.zeros(6)
    radius = world.shape.radius
    center = hand.fingertip_centers(q)[0]
    # Object touching the left fingertip's disc on its inner side, slightly pressed in.
    world.set_state(q, center + np.array([hand.fingertip_radius + radius - 5e-4, 0.0]))
    obs = world.step(Action(np.zeros(2), ALL_BRAKED))
    assert obs.contacts.tolist() == [True, False]
    world.set_state(q, FAR)
    obs = world.step(Action(np.zeros(2), ALL_BRAKED))
    assert obs.contacts.tolist() == [False, False]


def test_object_at_rest_stays_put_and_support_friction_resists_a_push(world):
    start = np.array([0.0, 0.3])
    world.set_state(np.zeros(6), start)
    obs = hold(world, 30)
    np.testing.assert_allclose(obs.true_xy, start, atol=1e-4)
    # Coulomb friction with the support, at this trial's drawn coefficient
    weight = world.task.object_mass_kg * 9.81
    for ratio, slides in [(0.8, False), (1.2, True)]:
        world.set_state(np.zeros(6), start)
        world.set_object_push([ratio * world.support_friction * weight, 0.0])
        obs = hold(world, 30)
        moved = obs.true_xy[0] - start[0]
        if slides:
            assert moved > 0.02
        else:
            assert abs(moved) < 5e-4
    world.set_object_push([0.0, 0.0])


def test_fingertip_contact_is_compliant_with_the_configured_stiffness(world, hand):
    q = np.zeros(6)
    radius = world.shape.radius
    center = hand.fingertip_centers(q)[0]
    world.set_state(q, center + np.array([hand.fingertip_radius + radius + 5e-4, 0.0]))
    world.set_object_push([-3.0, 0.0])  # press the object onto the left fingertip
    hold(world, 60)
    normal = world.fingertip_normal_forces()[0]
    depth = hand.fingertip_radius + radius - np.linalg.norm(world.object_xy() - center)
    world.set_object_push([0.0, 0.0])
    assert normal > 1.0
    stiffness = normal / depth
    assert stiffness == pytest.approx(hand.config.fingertip_contact_stiffness_n_per_m, rel=0.2)


def test_reset_draws_placement_and_friction_from_the_seed(hand):
    task = TaskConfig()
    starts, frictions = [], []
    for seed in range(20):
        w = SimWorld(hand, CYLINDER, task, quiet_backend(), np.random.default_rng(seed))
        obs = w.reset()
        np.testing.assert_allclose(obs.true_xy, w.actual_start, atol=1e-6)
        starts.append(w.actual_start)
        frictions.append(w.support_friction)
        np.testing.assert_array_equal(obs.true_joint_angles, np.zeros(6))
        np.testing.assert_array_equal(obs.motor_positions, np.zeros(2))
        w.close()
    err_mm = (np.array(starts) - np.array(task.start_mm) * 1e-3) * 1e3
    assert np.abs(err_mm).max() < 10.0 and len(np.unique(err_mm[:, 0])) == 20
    # The nominal start rests on the palm: a draw toward it leaves the object on the palm.
    assert np.all(err_mm[:, 1] >= 0.0) and np.sum(err_mm[:, 1] == 0.0) >= 5
    assert np.sum(err_mm[:, 1] > 0.5) >= 5
    assert len(np.unique(frictions)) == 20


# Draws for the spread checks: at 2000, a chi-square interval at a 1e-6 false-alarm rate
# bounds a measured std within 8 % of the nominal (11 % for the ~1000 unclipped y draws).
SPREAD_DRAWS = 2000
FALSE_ALARM = 1e-6


def sigma_ratio_interval(dof: int) -> tuple[float, float]:
    """Two-sided interval of ``sqrt(sum(e^2) / (dof sigma^2))`` for ``dof`` N(0, sigma) draws.

    The mean is known (the nominal), so the sum of squares over sigma^2 is chi-square with
    ``dof`` degrees of freedom.
    """
    lo, hi = chi2.ppf([FALSE_ALARM / 2, 1 - FALSE_ALARM / 2], dof) / dof
    return float(np.sqrt(lo)), float(np.sqrt(hi))


def test_placement_and_friction_spreads_are_the_configured_sigmas(hand):
    task = TaskConfig()
    w = SimWorld(hand, CYLINDER, task, quiet_backend(), np.random.default_rng(0))
    starts, frictions = [], []
    for _ in range(SPREAD_DRAWS):  # each reset draws a new trial's placement and friction
        w.reset()
        starts.append(w.actual_start)
        frictions.append(w.support_friction)
    w.close()
    err = (np.array(starts) - np.array(task.start_mm) * 1e-3) / (task.placement_sigma_mm * 1e-3)
    lo, hi = sigma_ratio_interval(SPREAD_DRAWS)
    assert lo < np.sqrt(np.mean(err[:, 0] ** 2)) < hi
    # Across the palm a draw into the palm is clipped to 0: the others are half-normal, whose
    # squares over sigma^2 are still chi-square with one degree each; about half are clipped.
    lifted = err[err[:, 1] > 0.0, 1]
    assert abs(len(lifted) - SPREAD_DRAWS / 2) < 5 * np.sqrt(SPREAD_DRAWS) / 2
    lo_y, hi_y = sigma_ratio_interval(len(lifted))
    assert lo_y < np.sqrt(np.mean(lifted**2)) < hi_y
    rel = (np.array(frictions) / task.support_friction - 1.0) / task.friction_rel_sigma
    assert lo < np.sqrt(np.mean(rel**2)) < hi


def run_trace(hand, seed, steps=20):
    w = SimWorld(
        hand,
        CYLINDER,
        TaskConfig(),
        SimBackendConfig(encoder_noise_deg=0.2),
        np.random.default_rng(seed),
    )
    obs = [w.reset()]
    brakes = np.array([False, True, True, False, True, True])
    for _ in range(steps):
        obs.append(w.step(Action(np.array([0.8, 0.8]), brakes)))
    w.close()
    return obs


def test_same_seed_identical_observations_different_seed_different_noise(hand):
    a, b, c = run_trace(hand, 3), run_trace(hand, 3), run_trace(hand, 4)
    for x, y in zip(a, b, strict=True):
        for field in ("joint_angles", "ranges", "true_xy", "true_joint_angles", "motor_positions"):
            np.testing.assert_array_equal(getattr(x, field), getattr(y, field))
        assert (x.fiducial_xy is None) == (y.fiducial_xy is None)
        if x.fiducial_xy is not None:
            np.testing.assert_array_equal(x.fiducial_xy, y.fiducial_xy)
    assert any(np.any(x.ranges != z.ranges) for x, z in zip(a, c, strict=True))
    assert any(np.any(x.joint_angles != z.joint_angles) for x, z in zip(a, c, strict=True))


def test_step_advances_one_sensor_period_and_fiducial_lags(world):
    cfg = world.backend.fiducial
    obs = world.reset()
    assert obs.fiducial_xy is None
    t = [world.step(Action(np.zeros(2), ALL_BRAKED)).t for _ in range(3)]
    np.testing.assert_allclose(np.diff(t), 1 / 30, atol=1e-9)
    obs = hold(world, int(np.ceil(cfg.latency_s * 30)) + 1)
    assert obs.fiducial_xy is not None
    assert np.linalg.norm(obs.fiducial_xy - obs.true_xy) < 5 * cfg.sigma_mm * 1e-3 + 1e-3


def test_encoders_are_quantised_readings_of_the_true_angles(world, hand):
    world.set_state(np.radians([12.34, 0, 0, 0, 0, 0]), FAR)
    obs = hold(world, 2)
    count = 2 * np.pi / 2**hand.config.encoder_bits
    np.testing.assert_allclose(obs.joint_angles / count, np.round(obs.joint_angles / count))
    assert np.all(np.abs(obs.joint_angles - obs.true_joint_angles) <= count / 2 + 1e-4)


def test_two_worlds_in_one_process_are_independent(hand):
    a = SimWorld(hand, CYLINDER, TaskConfig(), quiet_backend(), np.random.default_rng(0))
    b = SimWorld(hand, CYLINDER, TaskConfig(), quiet_backend(), np.random.default_rng(0))
    a.reset()
    b.reset()
    a.set_state(np.radians([30, 0, 0, 0, 0, 0]), FAR)
    assert b.joint_positions()[0] == 0.0
    assert a.joint_positions()[0] == pytest.approx(np.radians(30))
    a.close()
    assert b.step(Action(np.zeros(2), ALL_BRAKED)).t > 0
    b.close()


def test_too_many_cone_rays_for_one_ray_batch_is_refused():
    hand = HandDescription.from_config(HandConfig(tof=ToFBeamConfig(cone_rays=5000)))
    with pytest.raises(ValueError, match="hand.tof.cone_rays=5000"):
        SimWorld(hand, CYLINDER, TaskConfig(), quiet_backend(), np.random.default_rng(0))


def test_a_box_is_placed_turned_by_the_seed_and_reported_at_its_orientation(hand):
    box = shape_from_config(BoxConfig())
    task = TaskConfig(placement_theta_sigma_deg=3.0)
    turns = []
    for seed in range(8):
        w = SimWorld(hand, box, task, quiet_backend(), np.random.default_rng(seed))
        obs = w.reset()
        assert obs.true_theta == pytest.approx(w.actual_theta, abs=1e-9)
        for _ in range(3):  # past the tracker's latency
            obs = w.step(Action(np.zeros(2), np.ones(6, dtype=bool)))
        assert abs(np.degrees(obs.fiducial_theta - obs.true_theta)) < 5 * 1.0
        turns.append(w.actual_theta)
        w.close()
    assert len(np.unique(turns)) == 8 and np.degrees(np.abs(turns)).max() < 15.0
    # The cylinder draws no orientation: its placement and friction draws are as before.
    w = SimWorld(hand, CYLINDER, task, quiet_backend(), np.random.default_rng(0))
    obs = w.reset()
    assert w.actual_theta == 0.0 and obs.true_theta == 0.0 and obs.fiducial_theta is None
    w.close()


@pytest.mark.parametrize("solid", [False, True])
def test_a_fingertip_meets_the_palm_only_where_the_palm_is_solid(hand, solid):
    # A pose controller=gait reached on hand=pinning: the left fingertip 23 mm into the palm.
    import pybullet as p

    backend = quiet_backend()
    backend.solid_palm = solid
    world = SimWorld(hand, CYLINDER, TaskConfig(), backend, np.random.default_rng(0))
    world.reset()
    q = np.radians([45.0, 48.0, 71.0, 0.0, 3.0, 41.0])
    tip = hand.fingertip_centers(q)[0]
    assert hand.palm_surface_y - (tip[1] - hand.fingertip_radius) == pytest.approx(0.023, abs=1e-3)
    client, body = world._client, world._hand_id
    for joint, angle in zip(world._joint_ids, q, strict=True):
        p.resetJointState(body, joint, angle, physicsClientId=client)
    p.performCollisionDetection(physicsClientId=client)
    touching = {(c[3], c[4]) for c in p.getContactPoints(body, body, physicsClientId=client)}
    palm, left_tip = -1, world._tip_ids[0]
    assert ((palm, left_tip) in touching) == solid
    # Nothing else of the hand touches itself at this pose, solid or not.
    assert touching <= {(palm, left_tip), (palm, world._joint_ids[2])}
    world.close()
