"""How well the batched model predicts the PyBullet world: object-position errors.

Two sources of transitions, one step (0.2 s) and ten steps (2 s, open loop) ahead:

- ``--runs DIR...``: transitions logged by real trials (``proxexp run``): at every control
  tick of every trial the model starts from the logged exact joint angles, motor positions
  and object position and replays the logged commands; its object position is compared with
  the logged one 0.2 s and 2 s later.
- otherwise: from the nominal contact pose, ``SimWorld`` driven with random plausible
  actions (a random braking configuration and motor targets drawn around the present motor
  positions, held for one 0.2 s controller period).

Each figure is printed beside a zero-motion predictor's (the object stays where it is). For
a shape whose orientation matters (``object=box``) it also prints the orientation's errors
and how the model's turn over five and ten steps compares with the world's: their correlation,
and in the windows where the world turned by more than 3 degrees, both turns' mean size and
how often they turn the same way.

    python bench/model_vs_world.py --runs results/sweeps/table1_*/*_fiducial_*
    python bench/model_vs_world.py [--episodes 6] [--steps 20] [--object cylinder|box]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from proxexp.config import (
    PAPER_OBJECT,
    DynamicsConfig,
    HandConfig,
    MPPIConfig,
    SimBackendConfig,
    TaskConfig,
    to_dataclass,
    with_dotlist,
)
from proxexp.control.brakes import BRAKE_CONFIGS
from proxexp.dynamics import OBJ_THETA, OBJ_XY, HandDynamics, make_action, make_state
from proxexp.dynamics.calibrate import errors, logged_episodes, predictions
from proxexp.hand import HandDescription, joint_first
from proxexp.hand.poses import contact_pose
from proxexp.objects import OBJECT_OPTIONS, ObjectShape, shape_from_config
from proxexp.world.base import Action
from proxexp.world.sim import SimWorld

MM = 1e-3
TURNED_DEG = 3.0  # a window in which the world's object turned more than this is "turning"
STILL_MM = 0.1  # a step over which the world's object moved less than this: it was held still
MOVED_MM = 3.0  # ...and more than this: it was pushed


def slack_motor(hand: HandDescription, q: np.ndarray) -> np.ndarray:
    """Motor positions at which each finger's tendon is just taut in pose ``q``."""
    return hand.actuation.slack_motor(joint_first(q))


def world_state(obs) -> np.ndarray:
    """The model state of an observation's exact joints, motors and object pose."""
    state = make_state(obs.true_joint_angles, obs.motor_positions, obs.true_xy)
    state[OBJ_THETA] = obs.true_theta
    return state


def collect(world, hand, shape, task, rng, steps, sigma, period):
    """One episode: ``(steps + 1)`` world states and the ``steps`` actions between them."""
    world.reset()
    start = np.asarray(task.start_mm) * MM
    q = contact_pose(hand, start, shape)
    motor = slack_motor(hand, q) + 0.05  # a little tension: the grasp holds
    world.set_state(q, start)
    world.set_motor_positions(motor)
    n_sensor = int(round(period / world.sensor_period))
    states, actions = [], []
    obs = world.step(Action(motor, np.ones(6, dtype=bool)))
    for _ in range(steps):
        states.append(world_state(obs))
        brakes = BRAKE_CONFIGS[rng.integers(len(BRAKE_CONFIGS))]
        targets = np.clip(
            obs.motor_positions + rng.normal(0, sigma, 2), 0.0, hand.config.motor_max_rad
        )
        actions.append(make_action(targets, brakes))
        for _ in range(n_sensor):
            obs = world.step(Action(targets, brakes))
    states.append(world_state(obs))
    return np.array(states), np.array(actions)


def held_and_pushed(model, episodes) -> str:
    """The model's one-step motion of the object where the world held it and where it pushed it.

    Open-loop error alone cannot tell a model that moves what the world holds from one that
    moves too little what the world pushes; this says which.
    """
    world, ours = [], []
    for states, actions in episodes:
        predicted, actual, start = predictions(model, states, actions, 1)
        world.append(actual[:, OBJ_XY] - start[:, OBJ_XY])
        ours.append(predicted[:, OBJ_XY] - start[:, OBJ_XY])
    world, ours = np.concatenate(world) / MM, np.concatenate(ours) / MM
    w, m = np.linalg.norm(world, axis=1), np.linalg.norm(ours, axis=1)
    lines = []
    still = w < STILL_MM
    if still.any():
        lines.append(
            f"one step where the world held the object (moved < {STILL_MM:g} mm, n={still.sum()}):"
            f" the model moved it mean={m[still].mean():.3f} median={np.median(m[still]):.2f} mm,"
            f" {np.mean(ours[still, 1]):+.2f} mm in y on average"
        )
    pushed = w > MOVED_MM
    if pushed.any():
        cos = np.sum(world[pushed] * ours[pushed], axis=1) / np.maximum(
            w[pushed] * m[pushed], 1e-12
        )
        lines.append(
            f"one step where the world pushed it (> {MOVED_MM:g} mm, n={pushed.sum()}, mean "
            f"{w[pushed].mean():.2f} mm): the model moved it mean={m[pushed].mean():.2f} mm, "
            f"direction cosine median {np.median(cos):.2f}"
        )
    return "\n".join(lines)


def turns(model, shape: ObjectShape, episodes, horizon) -> str:
    """How the model's turn of the object over ``horizon`` steps compares with the world's."""
    world, ours, wrong = [], [], []
    for states, actions in episodes:
        predicted, actual, start = predictions(model, states, actions, horizon)
        world.append(shape.orientation_error(actual[:, OBJ_THETA], start[:, OBJ_THETA]))
        ours.append(shape.orientation_error(predicted[:, OBJ_THETA], start[:, OBJ_THETA]))
        wrong.append(shape.orientation_error(predicted[:, OBJ_THETA], actual[:, OBJ_THETA]))
    world, ours, wrong = (np.degrees(np.concatenate(a)) for a in (world, ours, wrong))
    turning = np.abs(world) > TURNED_DEG
    lines = [
        f"orientation error, {horizon} steps: mean={np.abs(wrong).mean():.2f} "
        f"p90={np.percentile(np.abs(wrong), 90):.2f} deg (zero-motion predictor: "
        f"mean={np.abs(world).mean():.2f} deg)",
        f"turn over {horizon} steps, model against world: correlation "
        f"{np.corrcoef(world, ours)[0, 1]:.2f} (n={world.size})",
    ]
    if turning.any():
        same = np.mean(np.sign(world[turning]) == np.sign(ours[turning]))
        lines.append(
            f"windows where the world turned > {TURNED_DEG:g} deg: {turning.sum()}; there the "
            f"world turned {np.abs(world[turning]).mean():.1f} deg, the model "
            f"{np.abs(ours[turning]).mean():.1f} deg, the same way in {same:.0%}"
        )
    return "\n".join(lines)


def summary(name, e):
    e = np.asarray(e) / MM
    p90 = np.percentile(e, 90)
    return f"{name}: mean={e.mean():.2f} median={np.median(e):.2f} p90={p90:.2f} mm (n={e.size})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=6)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--sigma", type=float, default=0.3, help="motor target spread [rad]")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--contact-stiffness", type=float, nargs="*", default=[None])
    parser.add_argument(
        "--substep", type=float, default=None, help="model sub-step [s]; the config's if absent"
    )
    parser.add_argument("--runs", type=Path, nargs="*", help="run folders of logged trials")
    parser.add_argument(
        "--set",
        nargs="*",
        action="extend",
        default=[],
        metavar="KEY=VALUE",
        help="the model's dynamics beliefs to change, e.g. tip_friction=0.4 (repeatable)",
    )
    parser.add_argument(
        "--object",
        choices=list(OBJECT_OPTIONS),
        default=PAPER_OBJECT,
        help="the shape of the random-action episodes (--runs use the runs' own)",
    )
    args = parser.parse_args()
    if not args.runs and args.steps < 11:
        parser.error("--steps must be at least 11: the ten-step figures need ten steps ahead")

    hand_cfg, task, dynamics = HandConfig(), TaskConfig(), DynamicsConfig()
    object_cfg = OBJECT_OPTIONS[args.object].schema()
    if args.runs:  # the model the runs' controller used
        saved = OmegaConf.load(args.runs[0] / "config.yaml")
        hand_cfg = to_dataclass(saved.hand, HandConfig)
        task = to_dataclass(saved.task, TaskConfig)
        if "dynamics" in saved:
            dynamics = to_dataclass(saved.dynamics, DynamicsConfig)
        if "object" in saved:
            object_cfg = to_dataclass(saved.object, OBJECT_OPTIONS[saved.object.name].schema)
    hand = HandDescription.from_config(hand_cfg)
    shape = shape_from_config(object_cfg)
    period = 1.0 / MPPIConfig().rate_hz
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    if args.runs:
        ticks = int(round(period * hand.config.tof_rate_hz))
        episodes = logged_episodes(args.runs, ticks)
        source = f"{len(episodes)} logged trials from {len(args.runs)} run folder(s)"
    else:
        episodes = []
        for e in range(args.episodes):
            backend = SimBackendConfig()
            world = SimWorld(hand, shape, task, backend, np.random.default_rng([args.seed, e]))
            episodes.append(collect(world, hand, shape, task, rng, args.steps, args.sigma, period))
            world.close()
        source = f"{args.episodes} x {args.steps} random-action transitions"
    print(f"collected {source} in {time.perf_counter() - t0:.1f} s")
    moved = np.concatenate(
        [np.linalg.norm(np.diff(s[:, OBJ_XY], axis=0), axis=1) for s, _ in episodes]
    )
    print(summary("world's own object motion per 0.2 s", moved))
    print(summary("zero-motion predictor, 1 step", moved))
    ten_moved = np.concatenate(
        [np.linalg.norm(s[10:, OBJ_XY] - s[:-10, OBJ_XY], axis=1) for s, _ in episodes]
    )
    print(summary("zero-motion predictor, 10 steps", ten_moved))
    if args.set:
        dynamics = with_dotlist(dynamics, args.set)
    if args.substep is not None:
        dynamics = replace(dynamics, substep_s=args.substep)
    for k in args.contact_stiffness:
        # The model's contact stiffness is the hand's: another belief is another hand.
        model_hand = (
            hand
            if k is None
            else HandDescription.from_config(
                replace(hand_cfg, fingertip_contact_stiffness_n_per_m=k)
            )
        )
        model = HandDynamics(model_hand, shape, task, dynamics, dt=period)
        one = errors(model, episodes, 1)
        ten = errors(model, episodes, 10)
        label = f"k_contact={model.k_contact:g}"
        print(summary(f"{label} one-step (0.2 s)", one))
        print(summary(f"{label} ten-step (2 s)", ten))
        print(held_and_pushed(model, episodes))
        if shape.oriented:
            print(turns(model, shape, episodes, 5))
            print(turns(model, shape, episodes, 10))


if __name__ == "__main__":
    main()
