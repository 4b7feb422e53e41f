"""A top-down drawing of the hand, its ToF beams, the object, the goal and the filter's belief.

Inputs are SI (metres, radians) like everywhere else in proxexp; the drawing is in
millimetres because that is the scale a person reads a 100 mm hand at. Every shape comes
from :class:`proxexp.hand.HandDescription` (capsules, joint points, sensor poses), so the
picture is the geometry the world, the dynamics model and the filter use, not a copy of it.

Colours follow the paper's Fig. 1 and Fig. 4: cyan fingertips, red beams, orange particles,
a blue cylinder for the estimate, a green one for the ground truth and a red outline for the
goal. Each object is drawn at its own orientation; for a shape whose orientation matters (a
box) the particles also show theirs, as the outlines of a few hypotheses spanning the cloud's
orientations (:data:`HYPOTHESIS_QUANTILES`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PathCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon

from proxexp.hand import HandDescription
from proxexp.objects import ALIGNED, ObjectShape

M_TO_MM = 1e3

# Colours (paper Fig. 1/4) in one place so the legend and the shapes cannot disagree.
LINK_COLOR = "#7f7f7f"
PALM_COLOR = "#4d4d4d"
FINGERTIP_COLOR = "#bff4f7"  # light cyan PDMS
FINGERTIP_EDGE = "#1fa6b0"
JOINT_COLOR = "#222222"
SENSOR_COLOR = "#333399"
BEAM_COLOR = "#e41a1c"
TRUTH_COLOR = "#2ca02c"
ESTIMATE_COLOR = "#1f4fd6"
GOAL_COLOR = "#e41a1c"
PARTICLE_COLOR = "#ff8c00"

# A box's particles: the outlines of the hypotheses at these quantiles of the cloud's
# orientations, so the picture shows how far the belief in theta spreads (its middle and both
# tails) without a thousand overlapping rectangles.
HYPOTHESIS_QUANTILES = (0.05, 0.5, 0.95)
HYPOTHESIS_STYLE = {
    "fill": False,
    "edgecolor": PARTICLE_COLOR,
    "linewidth": 0.9,
    "alpha": 0.9,
    "zorder": 10,
    "label": "hypotheses (θ 5/50/95 %)",
}


@dataclass
class SceneArtists:
    """The matplotlib artists :func:`draw_scene` made, grouped by what they show.

    Attributes:
        palm: the palm's capsule outline.
        links: one polygon per finger link, left finger first (6 for the paper's hand).
        fingertips: the two PDMS discs.
        joints: one marker collection of all joints (3 per finger).
        sensors: one marker collection of the 8 ToF modules.
        beams: one line per ToF module, sensor order (left s0..s3, right s0..s3).
        beam_hits: True where that beam returned something (reading below max range).
        objects: the object circle(s): ground truth first, then the estimate.
        goal: the goal outline, or None.
        particles: the particle scatter, or None.
        hypotheses: a box's hypothesis outlines (see :data:`HYPOTHESIS_QUANTILES`).
        legend: the legend, or None.
    """

    palm: Polygon | None = None
    links: list[Polygon] = field(default_factory=list)
    fingertips: list[Circle] = field(default_factory=list)
    joints: PathCollection | None = None
    sensors: PathCollection | None = None
    beams: list[Line2D] = field(default_factory=list)
    beam_hits: list[bool] = field(default_factory=list)
    objects: list[Circle] = field(default_factory=list)
    goal: Patch | None = None
    particles: PathCollection | None = None
    hypotheses: list[Polygon] = field(default_factory=list)
    legend: object | None = None


def capsule_outline(a: np.ndarray, b: np.ndarray, radius: float, n_arc: int = 24) -> np.ndarray:
    """Closed outline of a planar capsule (segment ``a``-``b`` swept by a disc).

    Args:
        a: ``(2,)`` segment start.
        b: ``(2,)`` segment end (may equal ``a``: a disc).
        radius: disc radius, same unit as ``a`` and ``b``.
        n_arc: points per semicircular cap.

    Returns:
        ``(2 * n_arc, 2)`` polygon vertices, counter-clockwise.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    d = b - a
    heading = np.arctan2(d[1], d[0]) if np.hypot(*d) > 0 else 0.0
    # Cap around b from -90 deg to +90 deg relative to the heading, then around a.
    t_b = heading + np.linspace(-np.pi / 2, np.pi / 2, n_arc)
    t_a = heading + np.linspace(np.pi / 2, 3 * np.pi / 2, n_arc)
    cap_b = b + radius * np.stack([np.cos(t_b), np.sin(t_b)], axis=-1)
    cap_a = a + radius * np.stack([np.cos(t_a), np.sin(t_a)], axis=-1)
    return np.concatenate([cap_b, cap_a], axis=0)


def draw_scene(
    ax: Axes,
    hand: HandDescription,
    q: np.ndarray,
    object_xy: np.ndarray | None,
    shape: ObjectShape,
    ranges: np.ndarray | None = None,
    goal_xy: np.ndarray | None = None,
    particles: np.ndarray | None = None,
    estimate_xy: np.ndarray | None = None,
    true_xy: np.ndarray | None = None,
    title: str | None = None,
    legend: bool = True,
    object_theta: float = ALIGNED,
    estimate_theta: float | None = None,
    particles_theta: np.ndarray | None = None,
) -> SceneArtists:
    """Draw the hand in pose ``q`` seen from above, with its beams, object, goal and belief.

    Args:
        ax: the axes to draw into; its aspect is set equal and its units are mm.
        hand: the hand description (geometry, FK, sensor poses).
        q: ``(6,)`` joint angles [rad], left j0-j2 then right j0-j2.
        object_xy: ``(2,)`` centre of the object the readings were taken against [m], drawn
            as the ground-truth object (green, paper Fig. 4); None draws no object.
        shape: the object's shape (also drawn for the goal and estimate).
        ranges: ``(8,)`` ToF readings [m] in sensor order; each is drawn from its sensor
            along its direction for that length (red). A reading at or above
            ``hand.tof_max_range`` ("no return") is drawn faint and dashed to max range.
            None draws no beams.
        goal_xy: ``(2,)`` goal position [m], drawn as a red outline.
        particles: ``(N, 2)`` particle positions [m], drawn as small orange dots.
        estimate_xy: ``(2,)`` the estimator's object position [m], drawn as a blue cylinder.
        true_xy: ``(2,)`` ground truth known apart from ``object_xy`` (for instance the
            exact simulated position when ``object_xy`` is a tracker's reading) [m]; drawn
            as a green outline with a centre mark.
        title: axes title.
        legend: draw a legend beside the axes (off for strips of small panels).
        object_theta: the orientation of ``object_xy`` and ``true_xy`` [rad]. The goal, which
            names no orientation, is drawn :data:`~proxexp.objects.ALIGNED`.
        estimate_theta: the estimate's orientation [rad]; None draws it aligned.
        particles_theta: ``(N,)`` the particles' orientations [rad]; with them a few
            hypotheses are outlined (:data:`HYPOTHESIS_QUANTILES`).

    Returns:
        The artists, grouped (see :class:`SceneArtists`).
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (6,):
        raise ValueError(f"q must have shape (6,), got {q.shape}")
    art = SceneArtists()
    mm = M_TO_MM
    legend_handles: list[object] = []

    caps = hand.capsules(q)
    for i in range(len(caps.radius)):
        if caps.is_fingertip[i]:
            continue  # drawn as discs below, on top of the links
        outline = capsule_outline(caps.start[i] * mm, caps.end[i] * mm, caps.radius[i] * mm)
        is_palm = caps.finger[i] < 0
        poly = Polygon(
            outline,
            closed=True,
            facecolor=PALM_COLOR if is_palm else LINK_COLOR,
            edgecolor="black",
            linewidth=0.6,
            alpha=0.9,
            zorder=2,
        )
        ax.add_patch(poly)
        if is_palm:
            art.palm = poly
        else:
            art.links.append(poly)
    for i in np.flatnonzero(caps.is_fingertip):
        disc = Circle(
            tuple(caps.start[i] * mm),
            caps.radius[i] * mm,
            facecolor=FINGERTIP_COLOR,
            edgecolor=FINGERTIP_EDGE,
            linewidth=0.8,
            alpha=0.85,
            zorder=3,
        )
        ax.add_patch(disc)
        art.fingertips.append(disc)
    legend_handles.append(Patch(facecolor=LINK_COLOR, edgecolor="black", label="links, palm"))
    legend_handles.append(
        Patch(facecolor=FINGERTIP_COLOR, edgecolor=FINGERTIP_EDGE, label="fingertip (PDMS)")
    )

    # Joints: base, joint 1 and joint 2 of each finger (the 4th point is the arc centre).
    joints = hand.joint_points(q)[:, :3, :].reshape(-1, 2) * mm
    art.joints = ax.scatter(
        joints[:, 0], joints[:, 1], s=14, color=JOINT_COLOR, zorder=5, label="joints"
    )
    legend_handles.append(art.joints)

    origins, directions = hand.sensor_poses(q)
    art.sensors = ax.scatter(
        origins[:, 0] * mm,
        origins[:, 1] * mm,
        s=16,
        marker="s",
        color=SENSOR_COLOR,
        zorder=6,
        label="ToF modules",
    )
    legend_handles.append(art.sensors)

    if ranges is not None:
        ranges = np.asarray(ranges, dtype=float)
        if ranges.shape != (hand.n_sensors,):
            raise ValueError(f"ranges must have shape ({hand.n_sensors},), got {ranges.shape}")
        # Readings are integer mm on the wire; half a millimetre below max is still "none".
        no_return = ranges >= hand.tof_max_range - 0.5e-3
        lengths = np.where(no_return, hand.tof_max_range, ranges)
        ends = origins + lengths[:, None] * directions
        for j in range(hand.n_sensors):
            style = (
                {"linestyle": (0, (3, 3)), "alpha": 0.3, "linewidth": 0.8}
                if no_return[j]
                else {"linestyle": "-", "alpha": 0.95, "linewidth": 1.4}
            )
            (line,) = ax.plot(
                [origins[j, 0] * mm, ends[j, 0] * mm],
                [origins[j, 1] * mm, ends[j, 1] * mm],
                color=BEAM_COLOR,
                zorder=7,
                **style,
            )
            art.beams.append(line)
            art.beam_hits.append(not bool(no_return[j]))
        legend_handles.append(Line2D([], [], color=BEAM_COLOR, linewidth=1.4, label="ToF beam"))
        if no_return.any():
            legend_handles.append(
                Line2D(
                    [],
                    [],
                    color=BEAM_COLOR,
                    alpha=0.3,
                    linestyle=(0, (3, 3)),
                    label="no return (255 mm)",
                )
            )

    if object_xy is not None:
        truth = shape.patch(
            object_xy,
            object_theta,
            mm,
            facecolor=TRUTH_COLOR,
            edgecolor="darkgreen",
            alpha=0.45,
            linewidth=1.0,
            zorder=4,
            label="object (truth)",
        )
        ax.add_patch(truth)
        art.objects.append(truth)
        legend_handles.append(truth)
    if true_xy is not None:
        true_mm = np.asarray(true_xy) * mm
        outline = shape.patch(
            true_xy,
            object_theta,
            mm,
            fill=False,
            edgecolor=TRUTH_COLOR,
            linewidth=1.2,
            zorder=8,
            label="truth (exact)",
        )
        ax.add_patch(outline)
        ax.plot(*true_mm, marker="+", color=TRUTH_COLOR, markersize=8, zorder=9)
        art.objects.append(outline)
        legend_handles.append(outline)
    if estimate_theta is None:
        estimate_theta = ALIGNED
    if estimate_xy is not None:
        est_mm = np.asarray(estimate_xy) * mm
        est = shape.patch(
            estimate_xy,
            estimate_theta,
            mm,
            facecolor=ESTIMATE_COLOR,
            edgecolor=ESTIMATE_COLOR,
            alpha=0.3,
            linewidth=1.2,
            zorder=8,
            label="estimate",
        )
        ax.add_patch(est)
        ax.plot(*est_mm, marker="x", color=ESTIMATE_COLOR, markersize=6, zorder=9)
        art.objects.append(est)
        legend_handles.append(est)
    if goal_xy is not None:
        art.goal = shape.patch(
            goal_xy,
            ALIGNED,
            mm,
            fill=False,
            edgecolor=GOAL_COLOR,
            linewidth=1.5,
            zorder=4,
            label="goal",
        )
        ax.add_patch(art.goal)
        legend_handles.append(art.goal)
    if particles is not None:
        pts = np.asarray(particles, dtype=float).reshape(-1, 2) * mm
        art.particles = ax.scatter(
            pts[:, 0],
            pts[:, 1],
            s=2,
            color=PARTICLE_COLOR,
            alpha=0.6,
            zorder=10,
            linewidths=0,
            label="particles",
        )
        legend_handles.append(
            Line2D(
                [],
                [],
                marker="o",
                linestyle="",
                color=PARTICLE_COLOR,
                markersize=4,
                label="particles",
            )
        )
    if particles is not None and particles_theta is not None:
        art.hypotheses = _hypotheses(ax, shape, particles, particles_theta)
        legend_handles.append(art.hypotheses[0])

    poses = [
        (object_xy, object_theta),
        (true_xy, object_theta),
        (estimate_xy, estimate_theta),
        (goal_xy, ALIGNED),
    ]
    _frame(ax, hand, q, poses, shape)
    ax.set_xlabel("x across the hand [mm]")
    ax.set_ylabel("y along the fingers [mm]")
    if title:
        ax.set_title(title, fontsize=9)
    if legend:
        # Beside the axes: inside, it would sit on a fingertip in most poses.
        art.legend = ax.legend(
            handles=legend_handles,
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            fontsize=7,
            borderaxespad=0.0,
        )
    return art


def _hypotheses(
    ax: Axes, shape: ObjectShape, particles: np.ndarray, theta: np.ndarray
) -> list[Polygon]:
    """Outline the particles at :data:`HYPOTHESIS_QUANTILES` of the cloud's orientations.

    Quantiles of theta taken about the cloud's circular mean, so a cloud that straddles the
    shape's symmetry (a box near a half turn) is not read as spread across it.
    """
    xy = np.asarray(particles, dtype=float).reshape(-1, 2)
    theta = np.asarray(theta, dtype=float)
    centre = shape.mean_orientation(theta, np.full(len(theta), 1.0 / len(theta)))
    offsets = shape.orientation_error(theta, centre)
    order = np.argsort(offsets, kind="stable")
    picks = order[np.rint(np.asarray(HYPOTHESIS_QUANTILES) * (len(order) - 1)).astype(int)]
    outlines = []
    for k in picks:
        outline = shape.patch(xy[k], float(theta[k]), M_TO_MM, **HYPOTHESIS_STYLE)
        ax.add_patch(outline)
        outlines.append(outline)
    return outlines


def _frame(
    ax: Axes,
    hand: HandDescription,
    q: np.ndarray,
    poses: list[tuple[np.ndarray | None, float]],
    shape: ObjectShape,
) -> None:
    """Fit the view to the hand and the objects (true, estimated, goal); beams may run off it.

    A beam that hits the hand or the object ends inside this frame already. The others, no
    return (255 mm) or an outlier reading anywhere up to it, would stretch the view and shrink
    the hand to a corner, so they are left to run off the edge.
    """
    caps = hand.capsules(q)
    pts = [caps.start - caps.radius[:, None], caps.start + caps.radius[:, None]]
    pts += [caps.end - caps.radius[:, None], caps.end + caps.radius[:, None]]
    for xy, theta in poses:
        if xy is not None:
            c = np.asarray(xy, dtype=float)
            reach = shape.extent(theta)
            pts.append(np.stack([c - reach, c + reach]))
    allp = np.concatenate([np.reshape(p, (-1, 2)) for p in pts]) * M_TO_MM
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    margin = 10.0
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    ax.set_ylim(lo[1] - margin, hi[1] + margin)
    ax.set_aspect("equal", adjustable="box")
    ax.grid(True, linewidth=0.3, alpha=0.5)
