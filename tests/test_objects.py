"""The object's shapes against independent references: PyBullet's ray casts, dense sampling.

The box's distance along rays is checked against ``rayTestBatch`` on the very collision shape
the world builds from it (a box is polyhedral, so Bullet casts it exactly, unlike the
cylinder's curved side); the cylinder's fan shortcut against casting every ray. Penetration
depths of capsules and discs are checked against the minimum translation found by brute
force over dense samples of both boundaries: for convex sets the depth (negative: the gap)
is ``min_u h_part(u) + h_object(-u)``, ``h`` the support function, and moving the object by
that much along the returned direction separates them.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from proxexp.objects import BeamFans, Box, BoxConfig, Cylinder, CylinderConfig, shape_from_config

MM = 1e-3
BOX = shape_from_config(BoxConfig())
CYLINDER = shape_from_config(CylinderConfig())
SHAPES = {"cylinder": CYLINDER, "box": BOX, "long box": Box(0.12, 0.03, 0.14)}
# ...and a square box, where a centred part's ways out along x and y tie.
BOXES = {"box": BOX, "long box": SHAPES["long box"], "square box": Box(0.06, 0.06, 0.14)}


def _fans(origins: np.ndarray, directions: np.ndarray, offsets: np.ndarray) -> BeamFans:
    c, s = np.cos(offsets), np.sin(offsets)
    dx, dy = directions[:, None, 0], directions[:, None, 1]
    rays = np.stack([c * dx - s * dy, s * dx + c * dy], axis=-1)
    return BeamFans(origins, directions, offsets, c, s, rays)


def _random_rays(rng, n, centre):
    """``n`` rays from 60-150 mm around ``centre``, aimed within 40 deg of it."""
    angle = rng.uniform(-np.pi, np.pi, n)
    origins = centre + rng.uniform(0.06, 0.15, (n, 1)) * np.stack(
        [np.cos(angle), np.sin(angle)], axis=-1
    )
    aim = angle + np.pi + rng.uniform(-0.7, 0.7, n)
    return origins, np.stack([np.cos(aim), np.sin(aim)], axis=-1)


def _yaw(theta: float) -> list[float]:
    return [0.0, 0.0, float(np.sin(theta / 2)), float(np.cos(theta / 2))]


@pytest.mark.parametrize("name", ["box", "long box"])
def test_box_ray_distances_equal_pybullet_ray_test_batch(name):
    # As for the cylinder in test_expected_vs_world: Bullet's ray-vs-convex cast
    # (btSubsimplexConvexCast) stops short of the surface, within a millimetre or so on a
    # box's face (more where a ray grazes a corner); most rays agree to numerical precision.
    shape = SHAPES[name]
    client = p.connect(p.DIRECT)
    try:
        body = p.createMultiBody(0.0, shape.collision_shape(client), physicsClientId=client)
        rng = np.random.default_rng(3)
        z, length = shape.height / 2, 0.3
        diffs, misses, corner = [], 0, []
        for _ in range(20):
            xy, theta = rng.uniform(-0.05, 0.05, 2), rng.uniform(-np.pi, np.pi)
            p.resetBasePositionAndOrientation(body, [*xy, z], _yaw(theta), physicsClientId=client)
            origins, dirs = _random_rays(rng, 40, xy)
            ends = origins + length * dirs
            out = p.rayTestBatch(
                [[*o, z] for o in origins], [[*e, z] for e in ends], physicsClientId=client
            )
            bullet = np.array([r[2] * length if r[0] == body else np.inf for r in out])
            ours = shape.beam_caster(_fans(origins, dirs, np.zeros(1)))(xy[None], theta)[:, 0]
            # Every ray that hits the exact box hits Bullet's; Bullet may see a grazing ray hit.
            assert np.all(np.isfinite(bullet[np.isfinite(ours)]))
            misses += int(np.sum(np.isinf(ours) & np.isfinite(bullet)))
            both = np.isfinite(ours)
            diffs.append(ours[both] - bullet[both])
            # Where Bullet reads longer, how far our hit lies from the nearest corner.
            gap = np.zeros(len(ours))
            gap[both] = ours[both] - bullet[both]
            longer = gap < -0.05 * MM
            hit = origins[longer] + ours[longer, None] * dirs[longer] - xy
            c, s = np.cos(theta), np.sin(theta)
            local = np.abs(hit @ np.array([[c, -s], [s, c]]))
            corner.append(np.linalg.norm(local - np.array(shape.half), axis=-1))
        d = np.concatenate(diffs)
        assert len(d) > 300  # most rays aim at the box: the comparison is not of misses
        assert misses <= 0.02 * len(d)
        # Bullet's box is rounded at its corners by its collision margin: there, and only
        # there, it reads a little longer than the exact box.
        assert np.all(d > -0.5 * MM)
        assert np.all(np.concatenate(corner) < 1 * MM)
        assert np.mean(np.abs(d) < 1e-6) > 0.8  # most rays agree to numerical precision
        assert np.mean(d >= 2.5 * MM) <= 0.02
    finally:
        p.disconnect(client)


@pytest.mark.parametrize("name", list(SHAPES))
def test_a_fan_returns_its_nearest_ray_for_every_shape(name):
    # The cylinder casts one ray per fan (the one nearest in angle to its centre); the box
    # casts them all. Either way the answer is the nearest of the fan's rays cast one by one.
    shape = SHAPES[name]
    rng = np.random.default_rng(4)
    centre = np.array([0.0, 0.05])
    origins, dirs = _random_rays(rng, 8, centre)
    offsets = np.linspace(-0.1, 0.1, 9)
    poses = centre + rng.uniform(-0.02, 0.02, (50, 2))
    fan = shape.beam_caster(_fans(origins, dirs, offsets))(poses, 0.3)  # (8, 50)
    rays = _fans(origins, dirs, offsets).ray_directions  # (8, 9, 2)
    one_by_one = np.stack(
        [
            shape.beam_caster(_fans(origins, rays[:, r], np.zeros(1)))(poses, 0.3)
            for r in range(len(offsets))
        ]
    ).min(axis=0)
    np.testing.assert_allclose(fan, one_by_one, atol=1e-12)
    assert np.isfinite(fan).mean() > 0.3  # rays that hit are compared, not only misses


@pytest.mark.parametrize("name", list(SHAPES))
def test_a_fan_reads_its_nearest_ray_with_the_object_anywhere_around_the_module(name):
    # Beside the fan, behind the module or around it: the readings (nearer returns read as
    # the minimum range, as the world and the filter report them) are the nearest ray's.
    shape = SHAPES[name]
    rng = np.random.default_rng(5)
    origins, dirs = _random_rays(rng, 8, np.zeros(2))
    offsets = np.linspace(-0.05, 0.05, 5)
    poses = origins[0] + rng.uniform(-0.12, 0.12, (2000, 2))
    min_range = 0.002
    fan = shape.beam_caster(_fans(origins, dirs, offsets))(poses, 0.3)
    rays = _fans(origins, dirs, offsets).ray_directions
    one_by_one = np.stack(
        [
            shape.beam_caster(_fans(origins, rays[:, r], np.zeros(1)))(poses, 0.3)
            for r in range(len(offsets))
        ]
    ).min(axis=0)
    np.testing.assert_allclose(
        np.maximum(fan, min_range), np.maximum(one_by_one, min_range), atol=1e-12
    )
    inside = one_by_one <= 0.0
    assert inside[0].any() and np.isinf(fan[0]).any()  # the module inside it, and misses


def _boundary(shape, xy, theta) -> np.ndarray:
    """Dense points on the object's boundary [m]."""
    if isinstance(shape, Cylinder):
        return shape.outline(xy, theta, n=720)
    corners = shape.outline(xy, theta)
    t = np.linspace(0.0, 1.0, 100, endpoint=False)[:, None]
    return np.concatenate(
        [a + t * (b - a) for a, b in zip(corners, np.roll(corners, -1, 0), strict=True)]
    )


def _capsule_boundary(a, e, r) -> np.ndarray:
    """Dense points on the capsule's end circles (its convex hull's support is theirs)."""
    phi = np.linspace(0.0, 2 * np.pi, 360, endpoint=False)
    ring = r * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    return np.concatenate([a + ring, a + e + ring])


_U = np.stack([np.cos(t := np.linspace(0, 2 * np.pi, 3600, endpoint=False)), np.sin(t)], -1)


def _overlap_along(part: np.ndarray, obj: np.ndarray, angles: np.ndarray) -> np.ndarray:
    u = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    return (part @ u.T).max(axis=0) + (-(obj @ u.T)).max(axis=0)


def _brute_depth(part: np.ndarray, obj: np.ndarray) -> float:
    """Minimum translation of ``obj`` clearing ``part`` (negative: their gap), from samples.

    Every direction at 0.1 deg, then every 0.001 deg around the best (a box's minimum lies
    on a kink, where a coarse grid overestimates it).
    """
    coarse = np.linspace(0.0, 2 * np.pi, 3600, endpoint=False)
    best = coarse[np.argmin(_overlap_along(part, obj, coarse))]
    fine = best + np.radians(np.linspace(-0.2, 0.2, 401))
    return float(np.min(_overlap_along(part, obj, fine)))


def _cases(rng, n):
    for _ in range(n):
        kind = rng.choice(["capsule", "disc"])
        a = rng.uniform(-0.07, 0.07, 2)
        e = rng.uniform(-0.06, 0.06, 2) if kind == "capsule" else np.zeros(2)
        r = rng.uniform(0.005, 0.03)
        # The object near the part: overlapping it deeply, touching, or a little apart.
        xy = a + rng.uniform(0.0, 1.0) * e + rng.uniform(-0.07, 0.07, 2)
        yield kind, a, e, r, xy, rng.uniform(-np.pi, np.pi)


@pytest.mark.parametrize("name", list(SHAPES))
def test_penetration_depth_and_direction_match_dense_sampling(name):
    shape = SHAPES[name]
    rng = np.random.default_rng(11)
    signs = []
    for kind, a, e, r, xy, theta in _cases(rng, 60):
        if kind == "disc":
            pen = shape.disc_penetration(a[0], a[1], r, xy[0], xy[1], theta)
        else:
            pen = shape.capsule_penetration(a[0], a[1], e[0], e[1], r, xy[0], xy[1], theta)
        depth = float(pen.depth)
        assert depth == pytest.approx(
            float(shape.capsule_depth(a[0], a[1], e[0], e[1], r, xy[0], xy[1], theta)), abs=1e-12
        )
        part = _capsule_boundary(a, e, r)
        ref = _brute_depth(part, _boundary(shape, xy, theta))
        assert depth == pytest.approx(ref, abs=1e-5), (kind, a, e, r, xy, theta)
        signs.append(depth > 0)
        if depth > 1e-3:
            # The direction pushes the object out: by the depth and a little, it is clear;
            # by less, it is not.
            u = np.array([float(pen.dx), float(pen.dy)]) / float(pen.norm)
            assert np.linalg.norm(u) == pytest.approx(1.0)
            moved = _brute_depth(part, _boundary(shape, xy + (depth + 1e-4) * u, theta))
            assert moved < 0.0
            short = _brute_depth(part, _boundary(shape, xy + (depth - 1e-4) * u, theta))
            assert short > 0.0
    assert 10 < sum(signs) < len(signs) - 10  # both overlaps and gaps were checked


@pytest.mark.parametrize("name", list(SHAPES))
def test_penetration_broadcasts_parts_against_poses(name):
    # The filter's layout: (S, 1) hand parts against (P,) poses give (S, P), equal to one by one.
    shape = SHAPES[name]
    rng = np.random.default_rng(2)
    a, e = rng.uniform(-0.05, 0.05, (4, 1, 2)), rng.uniform(-0.05, 0.05, (4, 1, 2))
    r = np.array([[0.008], [0.008], [0.03], [0.01]])
    xy = rng.uniform(-0.05, 0.05, (7, 2))
    depth = shape.capsule_depth(
        a[..., 0], a[..., 1], e[..., 0], e[..., 1], r, xy[:, 0], xy[:, 1], 0.2
    )
    assert depth.shape == (4, 7)
    for s in range(4):
        for k in range(7):
            one = shape.capsule_penetration(*a[s, 0], *e[s, 0], r[s, 0], *xy[k], 0.2)
            assert depth[s, k] == pytest.approx(float(one.depth), abs=1e-12)


@pytest.mark.parametrize("name", list(SHAPES))
def test_support_and_outline_agree(name):
    shape = SHAPES[name]
    xy, theta = np.array([0.01, -0.02]), 0.7
    pts = _boundary(shape, xy, theta) - xy
    for u in _U[::1000]:
        assert float(shape.support(*u, theta)) == pytest.approx((pts @ u).max(), abs=1e-6)
    np.testing.assert_allclose(shape.extent(theta), np.abs(pts).max(axis=0), atol=1e-6)


def test_shapes_are_built_from_their_config_in_si_units():
    assert CYLINDER == Cylinder(radius=0.04, height=0.14)
    assert BOX == Box(width=BoxConfig().width_mm * MM, depth=BoxConfig().depth_mm * MM, height=0.14)
    assert "radius 40.0 mm" in CYLINDER.describe()
    assert "box of 80.0 x 60.0 mm" in BOX.describe()


def test_a_run_saved_before_the_object_group_reads_as_its_cylinder():
    from omegaconf import OmegaConf

    from proxexp.config import object_config_of, task_node_of

    old = OmegaConf.create(
        {"task": {"name": "paper", "object_radius_mm": 32.0, "start_mm": [0, 1]}}
    )
    assert object_config_of(old) == CylinderConfig(radius_mm=32.0)
    assert "object_radius_mm" not in task_node_of(old)
    new = OmegaConf.create({"task": {"name": "paper"}, "object": {"name": "box", "width_mm": 50}})
    assert object_config_of(new) == BoxConfig(width_mm=50.0)


def test_a_box_against_a_disc_is_its_capsule_test_with_a_zero_segment():
    # The model asks a disc's penetration of both fingertips of every rollout: the box answers
    # it with the terms that vanish left out, and must give the same numbers bit for bit.
    rng = np.random.default_rng(7)
    for shape in BOXES.values():
        cx, cy = rng.uniform(-0.1, 0.1, (2, 2, 300))
        x, y = rng.uniform(-0.02, 0.02, (2, 300))
        cx[0, :5], cy[0, :5] = x[:5], y[:5]  # discs centred on the box's centre
        for theta in (0.0, rng.uniform(-np.pi, np.pi, 300)):
            fast = shape.disc_penetration(cx, cy, 0.011, x, y, theta)
            zero = np.zeros(cx.shape)
            slow = shape.capsule_penetration(cx, cy, zero, zero, 0.011, x, y, theta)
            for got, want in zip(fast, slow, strict=True):
                np.testing.assert_array_equal(got, want)
            # ...and its depth alone (the model's contact flags) the same depth.
            depth = shape.disc_depth(cx, cy, 0.011, x, y, theta)
            np.testing.assert_array_equal(depth, fast.depth)


def _batched_parts(rng, parts, poses):
    """Links ``(parts, poses)`` near boxes at ``poses``: some of no length, some level (a palm)."""
    ax, ay = rng.uniform(-0.08, 0.08, (2, parts, poses))
    ex, ey = rng.uniform(-0.07, 0.07, (2, parts, poses))
    ex[:, :4], ey[:, :4] = 0.0, 0.0
    ey[:, 4:8] = 0.0
    x, y = rng.uniform(-0.02, 0.02, (2, poses))
    theta = rng.uniform(-np.pi, np.pi, poses)
    theta[:3] = 0.0
    return ax, ay, ex, ey, x, y, theta


@pytest.mark.parametrize("name", list(BOXES))
def test_a_box_answers_a_batch_as_it_answers_each_part_and_pose_alone(name):
    # The box stacks its candidates and picks each element's first smallest from the stack:
    # the model's (links, rollouts) batches must get, bit for bit, what each pair gets alone
    # (which the dense-sampling test checks), and its depth alone must be the same depth.
    shape = BOXES[name]
    rng = np.random.default_rng(13)
    ax, ay, ex, ey, x, y, theta = _batched_parts(rng, 3, 40)
    r = 0.008
    batch = shape.capsule_penetration(ax, ay, ex, ey, r, x, y, theta)
    np.testing.assert_array_equal(shape.capsule_depth(ax, ay, ex, ey, r, x, y, theta), batch.depth)
    assert 10 < np.count_nonzero(batch.depth > 0.0) < batch.depth.size - 10
    for k, i in np.ndindex(ax.shape):
        one = shape.capsule_penetration(
            ax[k, i], ay[k, i], ex[k, i], ey[k, i], r, x[i], y[i], theta[i]
        )
        for got, want in zip(batch, one, strict=True):
            assert got[k, i] == want  # exact: the same arithmetic
    # A level part as the palm is asked: scalars against every pose.
    palm = shape.floor_penetration(ax[0, 0], ay[0, 0], ex[0, 0], r, x, y, theta)
    level = shape.capsule_penetration(ax[0, 0], ay[0, 0], ex[0, 0], 0.0, r, x, y, theta)
    for got, want in zip(palm, level, strict=True):
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("name", ["cylinder", *BOXES])
@pytest.mark.parametrize("poses", [30, 600])
def test_overlap_is_the_penetration_where_the_part_is_in_the_object(name, poses):
    # The model's push-out asks only where a link or the palm is in the object; from 512
    # pairs on the box sorts out the pairs apart along its axes first (here the links' and the
    # palm's at 600 poses, neither at 30), and must agree bit for bit with its full test
    # wherever the depth is positive. (That the sort-out runs at all is a matter of speed,
    # which no test asserts.)
    shape = {"cylinder": SHAPES["cylinder"], **BOXES}[name]
    rng = np.random.default_rng(17)
    ax, ay, ex, ey, x, y, theta = _batched_parts(rng, 4, poses)
    r = 0.008
    palm = np.abs(ex[0]) + 0.02  # level parts of some length
    for over, full in (
        (
            shape.capsule_overlap(ax, ay, ex, ey, r, x, y, theta),
            shape.capsule_penetration(ax, ay, ex, ey, r, x, y, theta),
        ),
        (
            shape.floor_overlap(ax[0], ay[0], palm, r, x, y, theta),
            shape.floor_penetration(ax[0], ay[0], palm, r, x, y, theta),
        ),
    ):
        np.testing.assert_array_equal(over.depth, np.maximum(full.depth, 0.0))
        inside = full.depth > 0.0
        assert 0 < np.count_nonzero(inside) < inside.size
        for got, want in zip(over[1:], full[1:], strict=True):
            np.testing.assert_array_equal(got[inside], want[inside])


@pytest.mark.parametrize("name", list(SHAPES))
def test_reach_is_the_farthest_point_of_the_outline(name):
    shape = SHAPES[name]
    pts = _boundary(shape, np.zeros(2), 0.3)
    assert shape.reach() == pytest.approx(np.hypot(*pts.T).max(), abs=1e-6)
