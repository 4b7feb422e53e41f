"""How opposed can the two fingertip contacts be? The preset grasp over a family of hands.

The paper's tactile ambiguity ("above or below the diameter") needs the fingertips to meet the
cylinder from nearly opposite sides. For each hand geometry of a grid (base spacing, link
lengths, sensor-array angle; everything else the default hand), this asks the approach's own
grasp search (:func:`proxexp.hand.poses.contact_pose`: both fingertips touching, no link in
the object, the approach clear of it, the fingers clear of each other) for the grasp at the
task's start and half-way across, and prints the angle between the two contact normals
(180 deg: opposite). Ends with the best angle found at each place.

    python bench/grasp_scan.py [--step-deg 4] [--base-half-spacing-mm 90 100 ...] [--link0-mm ...]
        [--link1-mm ...] [--link2-mm ...] [--sensor-angle-deg ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools

import numpy as np

from proxexp.config import HandConfig, TaskConfig
from proxexp.hand import HandDescription
from proxexp.hand.poses import contact_pose

MM = 1e-3


def normals_apart_deg(hand: HandDescription, xy: np.ndarray, radius: float, step: float):
    """Angle [deg] between the contact normals of the preset grasp at ``xy``, or the reason."""
    try:
        q = contact_pose(hand, xy, radius, step_deg=step)
    except ValueError as error:
        return None, "crossing" if "through the other" in str(error) else "no grasp"
    left, right = hand.fingertip_centers(q) - xy
    cos = left @ right / (np.linalg.norm(left) * np.linalg.norm(right))
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))), ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step-deg", type=float, default=4.0, help="joint grid of the search")
    parser.add_argument(
        "--base-half-spacing-mm", type=float, nargs="+", default=[90, 100, 130, 160, 200]
    )
    parser.add_argument("--link0-mm", type=float, nargs="+", default=[40, 60, 80, 100, 130])
    parser.add_argument("--link1-mm", type=float, nargs="+", default=[30, 50, 80])
    parser.add_argument("--link2-mm", type=float, nargs="+", default=[30, 50])
    parser.add_argument("--sensor-angle-deg", type=float, nargs="+", default=[30, 60, 90])
    args = parser.parse_args()

    task = TaskConfig()
    radius = task.object_radius_mm * MM
    places = {"start": np.asarray(task.start_mm) * MM, "midline": np.array([0.0, 45.0]) * MM}
    best = dict.fromkeys(places, (-1.0, None))
    grid = itertools.product(
        args.base_half_spacing_mm,
        args.link0_mm,
        args.link1_mm,
        args.link2_mm,
        args.sensor_angle_deg,
    )
    for half, l0, l1, l2, angle in grid:
        cfg = dataclasses.replace(
            HandConfig(),
            base_half_spacing_mm=half,
            link_lengths_mm=[l0, l1, l2],
            sensor_center_angle_deg=angle,
        )
        hand = HandDescription.from_config(cfg)
        which = f"base_half_spacing_mm={half:g} links_mm={l0:g}/{l1:g}/{l2:g} sensor_deg={angle:g}"
        found = []
        for name, xy in places.items():
            apart, why = normals_apart_deg(hand, xy, radius, args.step_deg)
            found.append(f"{name}={why}" if apart is None else f"{name}_deg={apart:.0f}")
            if apart is not None and apart > best[name][0]:
                best[name] = (apart, which)
        print("hand", which, *found, flush=True)
    for name, (apart, which) in best.items():
        print(f"best_normals_apart_deg place={name} value={apart:.0f} hand=[{which}]")


if __name__ == "__main__":
    main()
