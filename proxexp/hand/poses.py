"""Grasp poses found by search over the joint grid: where both fingertips touch the object.

The trial's approach drives the hand to :func:`contact_pose` for the object's *nominal* start
(the hand, like the real robot, does not know the placement error). The same search proves
the task feasible for a hand geometry (``tests/test_hand.py``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from proxexp import portable
from proxexp.hand.description import (
    JOINTS_PER_FINGER,
    N_FINGERS,
    HandDescription,
    segment_segment_distance,
)
from proxexp.objects import ALIGNED, ObjectShape


@dataclass(frozen=True)
class FingerContacts:
    """The joint configurations of one finger whose fingertip touches the object.

    Attributes:
        q: ``(C, 3)`` joint angles [rad] of the finger.
        normal: ``(C, 2)`` unit contact normal, from the object toward the fingertip centre.
        clearance: ``(C,)`` smallest gap between the finger's links and the object [m].
        facing: ``(C,)`` cosine between the sensor array's centre normal and the direction
            to the object's centre (1 when the sensors look straight at it).
    """

    q: np.ndarray
    normal: np.ndarray
    clearance: np.ndarray
    facing: np.ndarray


@lru_cache(maxsize=4)
def _joint_grid(step_deg: float, joint_min: float, joint_max: float) -> np.ndarray:
    axis = np.arange(joint_min, joint_max + 1e-9, np.radians(step_deg))
    mesh = np.meshgrid(axis, axis, axis, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=-1)


def _finger_only(finger_q: np.ndarray, finger: int) -> np.ndarray:
    """``(C, 6)`` hand poses with ``finger``'s joints at ``finger_q`` ``(C, 3)`` and the other
    finger's straight."""
    q = np.zeros((len(finger_q), N_FINGERS * JOINTS_PER_FINGER))
    q[:, finger * JOINTS_PER_FINGER : (finger + 1) * JOINTS_PER_FINGER] = finger_q
    return q


def _grid_fingertips(hand: HandDescription, finger: int, step_deg: float) -> np.ndarray:
    """``(G, 2)`` the fingertip centre of ``finger`` in every pose of the joint grid [m].

    The grid's kinematics do not depend on the object, and they are most of a grasp
    search: computed once per hand geometry and kept (read-only).
    """
    key = (_hashable(dataclasses.asdict(hand.config)), finger, step_deg)
    if key not in _GRID_FINGERTIPS:
        q = _finger_only(_joint_grid(step_deg, hand.joint_min, hand.joint_max), finger)
        tips = np.ascontiguousarray(hand.fingertip_centers(q)[:, finger, :])
        tips.flags.writeable = False
        _GRID_FINGERTIPS[key] = tips
    return _GRID_FINGERTIPS[key]


# The grid's fingertip centres, per hand geometry, finger and grid step (each 1.5 MB).
_GRID_FINGERTIPS: dict[tuple, np.ndarray] = {}


def finger_contacts(
    hand: HandDescription,
    finger: int,
    object_xy: np.ndarray,
    shape: ObjectShape,
    penetration: float = 1e-3,
    tolerance: float = 0.75e-3,
    step_deg: float = 2.0,
    approach_margin: float = 2e-3,
    theta: float = ALIGNED,
) -> FingerContacts:
    """All grid configurations of ``finger`` that touch the object with no link inside it.

    Args:
        hand: the hand description.
        finger: 0 (left) or 1 (right).
        object_xy: ``(2,)`` object centre [m].
        shape: the object's shape.
        penetration: how far the PDMS surface should press into the object [m].
        tolerance: accepted deviation from that penetration [m].
        step_deg: grid resolution.
        approach_margin: the gap [m] the approach's path must keep from the object until
            the last joint closes in (room for the object's placement error).
        theta: the object's orientation [rad] (a box's; the task's nominal is aligned).
    """
    grid = _joint_grid(step_deg, hand.joint_min, hand.joint_max)
    center = np.asarray(object_xy, dtype=float)
    tips = _grid_fingertips(hand, finger, step_deg)
    press = shape.disc_penetration(
        tips[:, 0], tips[:, 1], hand.fingertip_radius, center[0], center[1], theta
    )
    # Only a thin shell of the grid presses the object as deep as asked: the rest of the
    # checks need only those poses (each pose's figures are its own, whatever else is asked).
    shell = np.flatnonzero(np.abs(press.depth - penetration) <= tolerance)
    grid = grid[shell]
    q = _finger_only(grid, finger)
    tip = tips[shell]
    capsules = hand.capsules(q)
    towards = np.stack([press.dx[shell], press.dy[shell]], axis=-1) / press.norm[shell, None]
    links = np.flatnonzero((capsules.finger == finger) & ~capsules.is_fingertip)
    clearance = np.min(
        [-_depth(shape, capsules, k, center, theta) for k in links], axis=0, initial=np.inf
    )
    origins, directions = hand.sensor_poses(q)
    sensors = hand.sensor_finger() == finger
    mean_dir = directions[:, sensors].mean(axis=1)
    mean_dir /= portable.norm(mean_dir, axis=-1, keepdims=True)
    facing = np.sum(mean_dir * towards, axis=-1)
    # Nothing of the finger may dip into the palm.
    points = hand.joint_points(q)[:, finger]
    floor = hand.palm_surface_y
    above_palm = (points[:, 1:, 1].min(axis=-1) >= floor + hand.link_radius) & (
        tip[:, 1] >= floor + hand.fingertip_radius
    )
    keep = (clearance >= 0.0) & above_palm
    gaps = approach_clearance(hand, finger, grid[keep], center, shape, theta=theta)
    keep[keep] = gaps >= approach_margin
    return FingerContacts(
        q=grid[keep],
        normal=-towards[keep],
        clearance=clearance[keep],
        facing=facing[keep],
    )


def approach_clearance(
    hand: HandDescription,
    finger: int,
    targets: np.ndarray,
    object_xy: np.ndarray,
    shape: ObjectShape,
    samples: int = 10,
    final_fraction: float = 0.8,
    theta: float = ALIGNED,
) -> np.ndarray:
    """Smallest gap between the finger and the object on the way to each target pose.

    The approach (:class:`proxexp.control.approach.JointPositionApproach`) moves one joint
    at a time, proximal first, from zero. This samples that path; the last stage is sampled
    only up to ``final_fraction``, since it ends touching the object by design.

    Args:
        targets: ``(C, 3)`` target joint angles of ``finger`` [rad].
        theta: the object's orientation [rad].

    Returns:
        ``(C,)`` the smallest gap [m] (negative where the finger would sweep into the object).
    """
    c = len(targets)
    if c == 0:
        return np.zeros(0)
    moving = np.flatnonzero(np.any(targets > 0, axis=0))
    last = moving[-1] if moving.size else 0
    paths = []
    for stage in range(JOINTS_PER_FINGER):
        upto = final_fraction if stage == last else 1.0
        for t in np.linspace(0.0, upto, samples):
            q = np.zeros((c, JOINTS_PER_FINGER))
            q[:, :stage] = targets[:, :stage]
            q[:, stage] = t * targets[:, stage]
            paths.append(q)
    q_path = np.concatenate(paths)  # (stages * samples * C, 3)
    capsules = hand.capsules(_finger_only(q_path, finger))
    own = np.flatnonzero(capsules.finger == finger)
    center = np.asarray(object_xy, dtype=float)
    gaps = np.min([-_depth(shape, capsules, k, center, theta) for k in own], axis=0)
    return gaps.reshape(-1, c).min(axis=0)


def _depth(shape: ObjectShape, caps, k: int, center: np.ndarray, theta: float) -> np.ndarray:
    """``(C,)`` how deep capsule ``k`` of every pose in ``caps`` is in the object at ``center``
    turned by ``theta``."""
    a, e = caps.start[:, k], caps.end[:, k] - caps.start[:, k]
    return shape.capsule_depth(
        a[:, 0], a[:, 1], e[:, 0], e[:, 1], caps.radius[k], center[0], center[1], theta
    )


def contact_pose(
    hand: HandDescription,
    object_xy: np.ndarray,
    shape: ObjectShape,
    penetration: float = 1e-3,
    step_deg: float = 2.0,
    theta: float = ALIGNED,
) -> np.ndarray:
    """A pose in which both fingertips touch the object: the approach's preset pose.

    Among all grid configurations where both fingertips press ``penetration`` into the object
    with no link inside it, picks the pair whose contact normals are most nearly opposed
    (the object is squeezed rather than pushed away), then the one whose sensors face the
    object best, among the pairs whose fingers keep clear of each other
    (:func:`finger_clearance`; checked at the grasp, not along the approach).

    Args:
        hand: the hand description.
        object_xy: ``(2,)`` the object's centre [m].
        shape: the object's shape.
        penetration: how far each PDMS surface presses into the object [m].
        step_deg: grid resolution.
        theta: the object's orientation [rad]; the task's is aligned (0), and only a shape
            whose orientation matters (a box) sees it.

    Returns:
        ``(6,)`` joint angles [rad].

    Raises:
        ValueError: if no such pose exists within the joint limits, or every one of them
            runs one finger through the other.
    """
    # The search takes ~0.7 s and the CLI's check, the job's validation and the runner all
    # ask for the same poses: remember them per hand config and arguments.
    key = (
        _hashable(dataclasses.asdict(hand.config)),
        *np.round(object_xy, 9),
        shape,
        penetration,
        step_deg,
        float(theta),
    )
    if key not in _CONTACT_POSES:
        _CONTACT_POSES[key] = _search_contact_pose(
            hand, object_xy, shape, penetration, step_deg, theta
        )
    pose = _CONTACT_POSES[key]
    if isinstance(pose, str):
        raise ValueError(pose)
    return pose.copy()


# Found poses, or the reason there is none.
_CONTACT_POSES: dict[tuple, np.ndarray | str] = {}


def _hashable(value):
    if isinstance(value, dict):
        return tuple(sorted((k, _hashable(v)) for k, v in value.items()))
    if isinstance(value, (list, tuple)):
        return tuple(_hashable(v) for v in value)
    return value


def _search_contact_pose(
    hand: HandDescription,
    object_xy: np.ndarray,
    shape: ObjectShape,
    penetration: float,
    step_deg: float,
    theta: float,
) -> np.ndarray | str:
    left, right = (
        finger_contacts(hand, f, object_xy, shape, penetration, step_deg=step_deg, theta=theta)
        for f in range(N_FINGERS)
    )
    if len(left.q) == 0 or len(right.q) == 0:
        which = "left" if len(left.q) == 0 else "right"
        turned = f" turned {np.degrees(theta):.1f} deg" if shape.oriented and theta else ""
        return (
            f"no pose within the joint limits lets the {which} fingertip touch "
            f"{shape.describe()}{turned} at ({object_xy[0] * 1e3:.1f}, "
            f"{object_xy[1] * 1e3:.1f}) mm without a link inside it"
        )
    # (L, R): 1 when the normals are opposed
    opposition = -portable.matmul(left.normal, right.normal.T)
    score = opposition + 0.25 * (left.facing[:, None] + right.facing[None, :])
    # Best first, the first pair whose fingers keep clear of each other: each finger's search
    # saw only the object, and long fingers reaching far across can pass through each other.
    order = np.argsort(-score, axis=None, kind="stable")
    for chunk in np.array_split(order, max(1, len(order) // 256)):
        i, j = np.unravel_index(chunk, score.shape)
        q = np.concatenate([left.q[i], right.q[j]], axis=1)
        clear = np.flatnonzero(finger_clearance(hand, q) >= 0.0)
        if clear.size:
            return q[clear[0]]
    return (
        f"every pose that lets both fingertips touch "
        f"{shape.describe()} at ({object_xy[0] * 1e3:.1f}, "
        f"{object_xy[1] * 1e3:.1f}) mm runs one finger through the other"
    )


def finger_clearance(hand: HandDescription, q: np.ndarray) -> np.ndarray:
    """Smallest gap between the left finger's shapes and the right finger's [m].

    Args:
        hand: the hand description.
        q: ``(C, 6)`` joint angles [rad].

    Returns:
        ``(C,)`` the gap between the closest pair of a left and a right link or fingertip,
        negative where they overlap.
    """
    caps = hand.capsules(np.asarray(q, dtype=float))
    left = np.flatnonzero(caps.finger == 0)
    right = np.flatnonzero(caps.finger == 1)
    gaps = [
        segment_segment_distance(caps.start[:, a], caps.end[:, a], caps.start[:, b], caps.end[:, b])
        - caps.radius[a]
        - caps.radius[b]
        for a in left
        for b in right
    ]
    return np.min(gaps, axis=0)
