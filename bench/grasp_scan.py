"""How opposed can the two fingertip contacts be? The preset grasp over a family of hands.

The paper's tactile ambiguity ("above or below the diameter") needs the fingertips to meet the
cylinder from nearly opposite sides, with the object held off the palm. For each hand of a
grid (base spacing, each finger's mounting angle, joint-zero offsets, link lengths,
sensor-array angle, palm depth; everything else hand=pinning's), this asks the approach's
own grasp search (:func:`proxexp.hand.poses.contact_pose`: both fingertips touching, no link in
the object, the approach clear of it, the fingers clear of each other) for the grasp at a set
of places and object radii, and prints per place the angle between the two contact normals
(180 deg: opposite) and the gap between the object and the palm.

A hand is judged on every place, not one pose: the task's start, the midline and the goal,
each also shifted along y by ``--y-shifts-mm``, with every radius of ``--radii-mm``. Its line
ends with how many places have a grasp, the worst normals angle among them and the
smallest palm gap;
the scan ends with the best hands by their worst angle.

    python bench/grasp_scan.py [--step-deg 4] [--base-half-spacing-mm 80 100 ...]
        [--mount-deg -60 0 ...] [--offset-deg 0 20 ...] [--link0-mm ...] [--link1-mm ...]
        [--link2-mm ...] [--sensor-angle-deg ...] [--palm-surface-mm ...]
        [--radii-mm 30 40 50] [--y-shifts-mm -10 0 10] [--hand opposed]

``--hand NAME`` scans one hand of ``proxexp/conf/hand/`` instead of the grid.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
from pathlib import Path

import numpy as np
import yaml

from proxexp.config import HandConfig, TaskConfig, goal_of
from proxexp.hand import HandDescription
from proxexp.hand.poses import contact_pose
from proxexp.objects import Cylinder, CylinderConfig

MM = 1e-3
HAND_CONF = Path(__file__).resolve().parents[1] / "proxexp" / "conf" / "hand"


def normals_apart_deg(hand: HandDescription, xy: np.ndarray, radius: float, step: float):
    """Angle [deg] between the contact normals of the preset grasp at ``xy``, or the reason."""
    try:
        q = contact_pose(hand, xy, Cylinder(radius, CylinderConfig().height_mm * MM), step_deg=step)
    except ValueError as error:
        return None, "crossing" if "through the other" in str(error) else "no grasp"
    left, right = hand.fingertip_centers(q) - xy
    cos = left @ right / (np.linalg.norm(left) * np.linalg.norm(right))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))), ""


def palm_gap_mm(hand: HandDescription, xy: np.ndarray, radius: float) -> float:
    """How far the object's edge stays above the palm's surface [mm] (<= 0: on the palm)."""
    return (xy[1] - radius - hand.palm_surface_y) / MM


def places(task: TaskConfig, y_shifts_mm: list[float]) -> dict[str, np.ndarray]:
    """The task's start, midline and goal, each shifted along y: name -> ``(2,)`` [m]."""
    start = np.asarray(task.start_mm, dtype=float) * MM
    goal = goal_of(task)
    nominal = {"start": start, "mid": (start + goal) / 2, "goal": goal}
    return {
        f"{name}{dy:+g}": xy + [0.0, dy * MM] for name, xy in nominal.items() for dy in y_shifts_mm
    }


def judge(hand: HandDescription, where: dict[str, np.ndarray], radii_mm, step: float):
    """Per place and radius the normals' angle (None: no grasp) and the palm gap."""
    rows = []
    for (name, xy), r_mm in itertools.product(where.items(), radii_mm):
        apart, why = normals_apart_deg(hand, xy, r_mm * MM, step)
        rows.append((name, r_mm, apart, why, palm_gap_mm(hand, xy, r_mm * MM)))
    return rows


def hand_from_conf(name: str) -> HandConfig:
    """A hand of ``proxexp/conf/hand/NAME.yaml`` on top of the schema's defaults."""
    values = yaml.safe_load((HAND_CONF / f"{name}.yaml").read_text())
    values = {k: v for k, v in values.items() if k != "defaults"}
    return dataclasses.replace(HandConfig(), **values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step-deg", type=float, default=4.0, help="joint grid of the search")
    parser.add_argument("--base-half-spacing-mm", type=float, nargs="+", default=[60, 80, 100])
    parser.add_argument(
        "--mount-deg",
        type=float,
        nargs="+",
        default=[-75, -60, -45, 0],
        help="both fingers' mounting angle toward the midline (negative: splayed outward)",
    )
    parser.add_argument(
        "--offset-deg",
        type=float,
        nargs="+",
        default=[0, 20],
        help="zero offset of joints 1 and 2 (toward flexion)",
    )
    parser.add_argument("--link0-mm", type=float, nargs="+", default=[30, 40, 60])
    parser.add_argument("--link1-mm", type=float, nargs="+", default=[20, 30])
    parser.add_argument("--link2-mm", type=float, nargs="+", default=[30])
    parser.add_argument("--sensor-angle-deg", type=float, nargs="+", default=[20, 60])
    parser.add_argument("--palm-surface-mm", type=float, nargs="+", default=[-40])
    parser.add_argument("--radii-mm", type=float, nargs="+", default=[30, 40, 50])
    parser.add_argument("--y-shifts-mm", type=float, nargs="+", default=[-10, 0, 10])
    parser.add_argument("--hand", help="scan this hand of proxexp/conf/hand/ only")
    parser.add_argument("--detail", action="store_true", help="print every place's grasp")
    parser.add_argument("--top", type=int, default=10, help="best hands listed at the end")
    args = parser.parse_args()

    task = TaskConfig()
    where = places(task, args.y_shifts_mm)
    if args.hand:
        configs = [hand_from_conf(args.hand)]
    else:
        grid = itertools.product(
            args.base_half_spacing_mm,
            args.mount_deg,
            args.offset_deg,
            args.link0_mm,
            args.link1_mm,
            args.link2_mm,
            args.sensor_angle_deg,
            args.palm_surface_mm,
        )
        configs = [
            dataclasses.replace(
                HandConfig(),
                base_half_spacing_mm=half,
                finger_mount_deg=[mount, mount],
                joint_zero_offsets_deg=[0.0, offset, offset],
                link_lengths_mm=[l0, l1, l2],
                sensor_center_angle_deg=angle,
                palm_surface_mm=palm,
            )
            for half, mount, offset, l0, l1, l2, angle, palm in grid
        ]
    ranked = []
    for cfg in configs:
        hand = HandDescription.from_config(cfg)
        which = (
            f"base_half_spacing_mm={cfg.base_half_spacing_mm:g} "
            f"mount_deg={'/'.join(f'{m:g}' for m in cfg.finger_mount_deg)} "
            f"offsets_deg={'/'.join(f'{o:g}' for o in cfg.joint_zero_offsets_deg)} "
            f"links_mm={'/'.join(f'{v:g}' for v in cfg.link_lengths_mm)} "
            f"sensor_deg={cfg.sensor_center_angle_deg:g} palm_mm={cfg.palm_surface_mm:g}"
        )
        rows = judge(hand, where, args.radii_mm, args.step_deg)
        angles = [a for _, _, a, _, _ in rows if a is not None]
        worst = min(angles, default=-1.0)  # over the places that have a grasp
        gap = min(g for *_, g in rows)
        nominal = [
            f"{a:.0f}" if a is not None else why
            for name, r_mm, a, why, _ in rows
            if name == "start+0" and r_mm == CylinderConfig().radius_mm
        ]
        if args.hand or args.detail:
            for name, r_mm, apart, why, g in rows:
                shown = why if apart is None else f"{apart:.0f}"
                print(
                    f"place={name} radius_mm={r_mm:g} normals_apart_deg={shown} palm_gap_mm={g:.0f}"
                )
        print(
            f"hand {which} grasped={len(angles)}/{len(rows)} "
            f"worst_normals_apart_deg={worst:.0f} "
            f"nominal_start_deg={nominal[0] if nominal else None} "
            f"min_palm_gap_mm={gap:.0f}",
            flush=True,
        )
        ranked.append((len(angles), worst, which))
    ranked.sort(reverse=True)
    for grasped, worst, which in ranked[: args.top]:
        print(f"best grasped={grasped} worst_normals_apart_deg={worst:.0f} hand=[{which}]")


if __name__ == "__main__":
    main()
