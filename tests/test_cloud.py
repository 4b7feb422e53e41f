"""Spread along/across the contact line and the split flag, on synthetic clouds."""

from __future__ import annotations

import numpy as np
import pytest

from proxexp.config import HandConfig
from proxexp.estimation.cloud import (
    SPLIT_MIN_WEIGHT,
    cloud_shape,
    contact_points,
    spread_along_across,
    two_means_split,
)
from proxexp.hand import HandDescription

N = 1000
A, B = np.array([-0.04, 0.05]), np.array([0.04, 0.05])  # a horizontal contact line


def uniform(n: int = N) -> np.ndarray:
    return np.full(n, 1.0 / n)


def test_one_round_cluster_is_not_split_and_spreads_equally():
    pts = np.random.default_rng(0).normal([0.0, 0.05], 0.003, (N, 2))
    along, across = spread_along_across(pts, uniform(), A, B)
    assert along == pytest.approx(0.003, rel=0.1)
    assert across == pytest.approx(0.003, rel=0.1)
    assert two_means_split(pts, uniform())[0] is False


def test_two_clusters_across_the_line_are_split():
    # The paper's ambiguity: above or below the contact line, 20 mm apart, 2 mm wide each.
    rng = np.random.default_rng(1)
    pts = np.concatenate(
        [rng.normal([0.0, 0.04], 0.002, (N // 2, 2)), rng.normal([0.0, 0.06], 0.002, (N // 2, 2))]
    )
    split, separation = two_means_split(pts, uniform())
    assert split is True
    assert separation == pytest.approx(0.02, rel=0.1)
    along, across = spread_along_across(pts, uniform(), A, B)
    assert across == pytest.approx(np.hypot(0.01, 0.002), rel=0.1)
    assert along == pytest.approx(0.002, rel=0.1)


def test_a_line_is_spread_along_its_direction_but_not_split():
    rng = np.random.default_rng(2)
    pts = np.column_stack([rng.uniform(-0.02, 0.02, N), np.full(N, 0.05)])
    pts += rng.normal(0.0, 2e-4, (N, 2))
    along, across = spread_along_across(pts, uniform(), A, B)
    assert along == pytest.approx(0.04 / np.sqrt(12), rel=0.1)
    assert across < 5e-4
    # Measured across a vertical contact line the two swap.
    along_v, across_v = spread_along_across(pts, uniform(), np.array([0.0, 0.0]), [0.0, 1.0])
    assert along_v == pytest.approx(across, rel=1e-9)
    assert across_v == pytest.approx(along, rel=1e-9)
    assert two_means_split(pts, uniform())[0] is False


def test_a_light_second_cluster_does_not_count_as_split():
    rng = np.random.default_rng(3)
    pts = np.concatenate(
        [rng.normal([0.0, 0.04], 0.002, (N // 2, 2)), rng.normal([0.0, 0.06], 0.002, (N // 2, 2))]
    )
    w = np.where(np.arange(N) < N // 2, 1.0, 0.5 * SPLIT_MIN_WEIGHT)
    w /= w.sum()
    assert two_means_split(pts, w)[0] is False
    # The same light cluster with its weight restored: split.
    assert two_means_split(pts, uniform())[0] is True


def test_weights_matter_not_just_positions():
    # Two equal-weight clusters, but one weighted to near nothing: a single cluster's spread.
    rng = np.random.default_rng(4)
    pts = np.concatenate(
        [rng.normal([0.0, 0.04], 0.002, (N // 2, 2)), rng.normal([0.0, 0.06], 0.002, (N // 2, 2))]
    )
    w = np.where(np.arange(N) < N // 2, 1.0, 1e-9)
    w /= w.sum()
    along, across = spread_along_across(pts, w, A, B)
    assert across == pytest.approx(0.002, rel=0.15)


def test_close_tight_clumps_are_not_split():
    # Two 0.05 mm clumps 1 mm apart: far apart in their own widths, but under the 2 mm floor.
    rng = np.random.default_rng(5)
    pts = np.concatenate(
        [rng.normal([0.0, 0.05], 5e-5, (N // 2, 2)), rng.normal([0.001, 0.05], 5e-5, (N // 2, 2))]
    )
    assert two_means_split(pts, uniform())[0] is False


def test_coincident_contacts_are_refused():
    with pytest.raises(ValueError, match="contact points coincide"):
        spread_along_across(np.zeros((3, 2)), uniform(3), A, A)


def test_contact_points_lie_on_the_fingertip_surfaces_facing_the_object():
    hand = HandDescription.from_config(HandConfig())
    q = np.radians([20.0, 20.0, 10.0, 20.0, 20.0, 10.0])
    centres = hand.fingertip_centers(q)
    obj = centres.mean(axis=0)  # between the fingertips, as a held object is
    assert np.linalg.norm(obj - centres[0]) > hand.fingertip_radius
    contacts = contact_points(hand, q, obj)
    assert np.linalg.norm(contacts - centres, axis=1) == pytest.approx([hand.fingertip_radius] * 2)
    # Facing the object: nearer to it than the fingertip's centre is by the tip's radius.
    assert np.linalg.norm(obj - contacts, axis=1) == pytest.approx(
        np.linalg.norm(obj - centres, axis=1) - hand.fingertip_radius
    )
    shape = cloud_shape(hand, q, np.random.default_rng(6).normal(obj, 0.002, (N, 2)), uniform())
    assert shape.split is False and shape.along > 0 and shape.across > 0
