"""The top-down drawing shows what the hand description says, one artist per thing."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from proxexp.config import HandConfig
from proxexp.hand import HandDescription, segment_point_distance
from proxexp.hand.poses import contact_pose
from proxexp.objects import Box, CylinderConfig, shape_from_config
from proxexp.viz import capsule_outline, draw_scene
from proxexp.viz.topdown import HYPOTHESIS_QUANTILES

CYLINDER = shape_from_config(CylinderConfig())  # the paper's object

HAND = HandDescription.from_config(HandConfig())
OBJECT = np.array([-0.045, 0.045])
RADIUS = 0.040
# A grasp of the paper's object at its start on this hand's geometry: both fingertip discs
# touch the cylinder.
Q_CONTACT = contact_pose(HAND, OBJECT, CYLINDER, penetration=0.0)


def _axes():
    return Figure(figsize=(5, 4)).add_subplot()


def _ranges():
    """Eight readings: some hits of different lengths, two 'no return'."""
    return np.array([0.019, 0.0155, 0.0267, 0.030, 0.0176, 0.0151, 0.255, 0.255])


def test_draws_one_artist_per_part_of_the_scene():
    rng = np.random.default_rng(0)
    particles = OBJECT + rng.normal(0.0, 0.003, size=(500, 2))
    art = draw_scene(
        _axes(),
        HAND,
        Q_CONTACT,
        OBJECT,
        CYLINDER,
        ranges=_ranges(),
        goal_xy=np.array([0.045, 0.045]),
        particles=particles,
        estimate_xy=OBJECT + 0.002,
    )
    assert len(art.links) == 6
    assert art.palm is not None
    assert len(art.fingertips) == 2
    assert len(art.joints.get_offsets()) == 6
    assert len(art.sensors.get_offsets()) == 8
    assert len(art.beams) == 8
    assert art.beam_hits == [True] * 6 + [False] * 2
    assert len(art.objects) == 2  # truth and estimate
    assert art.goal is not None
    assert len(art.particles.get_offsets()) == 500
    assert art.legend is not None


def test_optional_parts_are_left_out():
    art = draw_scene(_axes(), HAND, np.zeros(6), OBJECT, CYLINDER, legend=False)
    assert art.beams == []
    assert art.goal is None
    assert art.particles is None
    assert len(art.objects) == 1
    assert art.legend is None


def test_object_colours_follow_the_paper():
    art = draw_scene(
        _axes(),
        HAND,
        Q_CONTACT,
        OBJECT,
        CYLINDER,
        estimate_xy=OBJECT + 0.003,
        true_xy=OBJECT - 0.001,
    )
    truth, exact, est = art.objects
    r, g, b, _ = truth.get_facecolor()
    assert g > r and g > b  # green truth
    r, g, b, _ = est.get_facecolor()
    assert b > r and b > g  # blue estimate
    assert not exact.get_fill()
    assert truth.center == pytest.approx(tuple(OBJECT * 1e3))
    assert est.center == pytest.approx(tuple((OBJECT + 0.003) * 1e3))
    assert exact.center == pytest.approx(tuple((OBJECT - 0.001) * 1e3))
    assert truth.radius == pytest.approx(RADIUS * 1e3)


def test_beam_starts_at_its_sensor_and_is_as_long_as_its_reading():
    ranges = _ranges()
    art = draw_scene(_axes(), HAND, Q_CONTACT, OBJECT, CYLINDER, ranges=ranges)
    origins, directions = HAND.sensor_poses(Q_CONTACT)
    for j, line in enumerate(art.beams):
        start, end = np.asarray(line.get_xydata())
        assert start == pytest.approx(origins[j] * 1e3)
        length = np.linalg.norm(end - start)
        assert length == pytest.approx(ranges[j] * 1e3)
        assert (end - start) / length == pytest.approx(directions[j])


def test_no_return_beams_run_to_max_range_faint_and_dashed():
    ranges = _ranges()
    ranges[6] = 0.2554  # rounding noise around 255 mm still means nothing was seen
    art = draw_scene(_axes(), HAND, Q_CONTACT, OBJECT, CYLINDER, ranges=ranges)
    hit, miss = art.beams[0], art.beams[6]
    start, end = np.asarray(miss.get_xydata())
    assert np.linalg.norm(end - start) == pytest.approx(HAND.tof_max_range * 1e3)
    assert miss.get_alpha() < hit.get_alpha()
    assert miss.get_linestyle() != hit.get_linestyle()


def test_fingertip_discs_and_links_come_from_the_hand_description():
    art = draw_scene(_axes(), HAND, Q_CONTACT, OBJECT, CYLINDER)
    tips = HAND.fingertip_centers(Q_CONTACT) * 1e3
    for disc, centre in zip(art.fingertips, tips, strict=True):
        assert disc.center == pytest.approx(tuple(centre))
        assert disc.radius == pytest.approx(HAND.fingertip_radius * 1e3)
    caps = HAND.capsules(Q_CONTACT)
    # Every link polygon lies within its capsule: no vertex farther than the radius.
    for k, poly in enumerate(art.links):
        xy = poly.get_xy() / 1e3
        a = np.broadcast_to(caps.start[k], xy.shape)
        b = np.broadcast_to(caps.end[k], xy.shape)
        d = segment_point_distance(a, b, xy)
        assert d == pytest.approx(np.full(len(xy), caps.radius[k]), abs=1e-9)


def test_view_is_equal_aspect_in_mm_and_holds_the_hand():
    ax = _axes()
    draw_scene(ax, HAND, Q_CONTACT, OBJECT, CYLINDER, ranges=_ranges())
    assert ax.get_aspect() == 1.0
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    bases = HAND.base_xy * 1e3
    assert x0 < bases[:, 0].min() and x1 > bases[:, 0].max()
    assert y0 < -HAND.palm_thickness * 1e3 and y1 > HAND.fingertip_centers(Q_CONTACT)[:, 1].max()
    # No-return beams do not stretch the view to 255 mm.
    assert y1 - y0 < 250.0
    assert "mm" in ax.get_xlabel() and "mm" in ax.get_ylabel()


def test_an_outlier_reading_runs_off_the_view_instead_of_stretching_it():
    # The start of a trial: fingers at zero, nothing in front of the sensors, and one reading
    # an outlier at 243 mm (the sensor's uniform outliers), which Fig. 4's start panel drew.
    quiet = np.full(8, 0.255)
    outlier = quiet.copy()
    outlier[2] = 0.243
    views = []
    for ranges in (quiet, outlier):
        ax = _axes()
        art = draw_scene(ax, HAND, np.zeros(6), OBJECT, CYLINDER, ranges=ranges)
        views.append((ax.get_xlim(), ax.get_ylim()))
    assert art.beam_hits[2] and not art.beam_hits[3]  # still drawn as the hit it reports
    assert views[1] == views[0]


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match="q must have shape"):
        draw_scene(_axes(), HAND, np.zeros(5), OBJECT, CYLINDER)
    with pytest.raises(ValueError, match="ranges must have shape"):
        draw_scene(_axes(), HAND, np.zeros(6), OBJECT, CYLINDER, ranges=np.ones(7))


def test_capsule_outline_of_a_disc_is_a_circle():
    pts = capsule_outline(np.array([1.0, 2.0]), np.array([1.0, 2.0]), 0.5)
    assert np.linalg.norm(pts - [1.0, 2.0], axis=1) == pytest.approx(np.full(len(pts), 0.5))


# ------------------------------------------------------------------ a box at its orientation

BOX = Box(width=0.06, depth=0.04, height=0.14)


def test_a_box_is_drawn_at_its_own_and_its_estimates_orientation():
    art = draw_scene(
        _axes(),
        HAND,
        np.zeros(6),
        OBJECT,
        BOX,
        goal_xy=np.array([0.045, 0.045]),
        estimate_xy=OBJECT + 0.002,
        object_theta=0.3,
        estimate_theta=-0.2,
    )
    truth, est = art.objects
    np.testing.assert_allclose(truth.get_xy()[:4], BOX.outline(OBJECT, 0.3) * 1e3)
    np.testing.assert_allclose(est.get_xy()[:4], BOX.outline(OBJECT + 0.002, -0.2) * 1e3)
    # The goal names a position only: drawn with the box's sides along the hand's axes.
    np.testing.assert_allclose(art.goal.get_xy()[:4], BOX.outline([0.045, 0.045], 0.0) * 1e3)
    assert art.hypotheses == []  # no particles, no hypotheses


def test_a_boxs_hypotheses_are_outlined_at_the_clouds_orientation_quantiles():
    rng = np.random.default_rng(1)
    particles = OBJECT + rng.normal(0.0, 0.002, size=(201, 2))
    # Straddling the rectangle's half-turn symmetry: -89 deg and +89 deg are 2 deg apart.
    theta = np.radians(np.where(np.arange(201) % 2 == 0, 89.0, -89.0) + rng.normal(0, 0.5, 201))
    art = draw_scene(
        _axes(), HAND, np.zeros(6), OBJECT, BOX, particles=particles, particles_theta=theta
    )
    assert len(art.hypotheses) == len(HYPOTHESIS_QUANTILES)
    spread = BOX.orientation_error(theta, np.pi / 2)
    order = np.argsort(spread)
    for outline, q in zip(art.hypotheses, HYPOTHESIS_QUANTILES, strict=True):
        k = order[round(q * 200)]
        np.testing.assert_allclose(outline.get_xy()[:4], BOX.outline(particles[k], theta[k]) * 1e3)
    assert art.legend is not None and "hypotheses" in art.legend.get_texts()[-1].get_text()


def test_the_view_holds_a_turned_box():
    ax = _axes()
    draw_scene(ax, HAND, np.zeros(6), np.array([0.0, 0.2]), BOX, object_theta=np.pi / 4)
    # Turned an eighth of a turn the box reaches 35 mm up from its centre (aligned, 20 mm).
    reach = float(BOX.support(0.0, 1.0, np.pi / 4))
    assert reach > 0.035
    assert ax.get_ylim()[1] >= (0.2 + reach) * 1e3
