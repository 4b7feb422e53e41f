"""Wall time of the PyBullet world per simulated second.

A trial as the runner drives it, on hand=pinning (the schema's hand): reset, the
joint-position approach to the nominal contact pose (``proxexp.hand.poses.contact_pose``),
then random controller-like commands (a random braking configuration with one brake off per
finger and motor targets around the present motor positions, held 0.2 s) until ``--seconds``
of simulated time. Prints wall seconds per simulated second and the split between physics
and sensing.

    python bench/world_sim.py [--seconds 60] [--trials 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from proxexp.config import HandConfig, SimBackendConfig, TaskConfig, ToFModel
from proxexp.control.approach import JointPositionApproach
from proxexp.hand import HandDescription
from proxexp.hand.poses import contact_pose
from proxexp.objects import CylinderConfig, shape_from_config
from proxexp.world.base import Action
from proxexp.world.sim import SimWorld

MM = 1e-3
SHAPE = shape_from_config(CylinderConfig())  # the paper's object


def run_trial(hand, task, backend, seed, seconds):
    rng = np.random.default_rng(seed)
    world = SimWorld(hand, SHAPE, task, backend, rng)
    policy_rng = np.random.default_rng([seed, 1])
    start = np.asarray(task.start_mm) * MM
    target = contact_pose(hand, start, SHAPE)
    t0 = time.perf_counter()
    obs = world.reset()
    approach = JointPositionApproach(hand, target)
    while not approach.done(obs) and not obs.contacts.all() and obs.t < task.approach_timeout_s:
        obs = world.step(approach.action(obs))
    t_contact = obs.t
    action = approach.action(obs)
    k = 0
    while obs.t < seconds:
        if k % 6 == 0:  # a new command every 0.2 s, as the 5 Hz controller
            brakes = np.ones(6, dtype=bool)
            brakes[policy_rng.integers(0, 3)] = False
            brakes[3 + policy_rng.integers(0, 3)] = False
            motors = obs.motor_positions + policy_rng.normal(0.0, 0.3, 2)
            action = Action(motors, brakes)
        obs = world.step(action)
        k += 1
    wall = time.perf_counter() - t0
    world.close()
    return wall, obs.t, t_contact, obs


def time_parts(hand, task, backend, n=300):
    world = SimWorld(hand, SHAPE, task, backend, np.random.default_rng(0))
    world.reset()
    t0 = time.perf_counter()
    for _ in range(n * world._substeps):
        world._physics_step()
    physics = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for _ in range(n):
        world.noise_free_ranges(ToFModel.cone)
    cone = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for _ in range(n):
        world.noise_free_ranges(ToFModel.line)
    line = (time.perf_counter() - t0) / n
    world.close()
    return physics, cone, line


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--trials", type=int, default=3)
    args = ap.parse_args()
    hand = HandDescription.from_config(HandConfig())
    task = TaskConfig()
    backend = SimBackendConfig()
    walls = []
    for seed in range(args.trials):
        wall, sim_t, t_contact, obs = run_trial(hand, task, backend, seed, args.seconds)
        walls.append(wall / sim_t)
        print(
            f"trial {seed}: {sim_t:.1f} s simulated in {wall:.2f} s wall "
            f"({wall / sim_t * 1e3:.1f} ms per simulated s, {sim_t / wall:.0f}x real time); "
            f"approach ended at {t_contact:.2f} s, contacts {obs.contacts.tolist()}, "
            f"object at {np.round(obs.true_xy / MM, 1).tolist()} mm"
        )
    physics, cone, line = time_parts(hand, task, backend)
    fps = 1.0 / SimWorld(hand, SHAPE, task, backend, np.random.default_rng(0)).sensor_period
    print(f"mean: {np.mean(walls) * 1e3:.1f} ms wall per simulated second")
    print(
        f"per 1/30 s sensor period: physics {physics * 1e3:.2f} ms "
        f"({backend.timestep_s * 1e3:.2f} ms steps), ToF cone cast {cone * 1e3:.2f} ms, "
        f"line cast {line * 1e3:.2f} ms -> {(physics + cone) * fps * 1e3:.0f} ms per sim second"
    )


if __name__ == "__main__":
    main()
