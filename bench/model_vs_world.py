"""How well the batched model predicts the PyBullet world: object-position errors.

Two sources of transitions, one step (0.2 s) and ten steps (2 s, open loop) ahead:

- ``--runs DIR...``: transitions logged by real trials (``proxexp run``): at every control
  tick of every trial the model starts from the logged exact joint angles, motor positions
  and object position and replays the logged commands; its object position is compared with
  the logged one 0.2 s and 2 s later.
- otherwise: from the nominal contact pose, ``SimWorld`` driven with random plausible
  actions (a random braking configuration and motor targets drawn around the present motor
  positions, held for one 0.2 s controller period).

Each figure is printed beside a zero-motion predictor's (the object stays where it is).

    python bench/model_vs_world.py --runs results/sweeps/table1_*/*_fiducial_*
    python bench/model_vs_world.py [--episodes 6] [--steps 20]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from proxexp.config import (
    DynamicsConfig,
    HandConfig,
    MPPIConfig,
    SimBackendConfig,
    TaskConfig,
    to_dataclass,
)
from proxexp.control.brakes import BRAKE_CONFIGS
from proxexp.dynamics import OBJ_XY, HandDynamics, make_action, make_state
from proxexp.hand import HandDescription, joint_first
from proxexp.hand.poses import contact_pose
from proxexp.objects import CylinderConfig, shape_from_config
from proxexp.world.base import Action
from proxexp.world.sim import SimWorld

MM = 1e-3
SHAPE = shape_from_config(CylinderConfig())  # the paper's object


def slack_motor(hand: HandDescription, q: np.ndarray) -> np.ndarray:
    """Motor positions at which each finger's tendon is just taut in pose ``q``."""
    return hand.actuation.slack_motor(joint_first(q))


def collect(world, hand, task, rng, steps, sigma, period):
    """One episode: ``(steps + 1)`` world states and the ``steps`` actions between them."""
    world.reset()
    start = np.asarray(task.start_mm) * MM
    q = contact_pose(hand, start, SHAPE)
    motor = slack_motor(hand, q) + 0.05  # a little tension: the grasp holds
    world.set_state(q, start)
    world.set_motor_positions(motor)
    n_sensor = int(round(period / world.sensor_period))
    states, actions = [], []
    obs = world.step(Action(motor, np.ones(6, dtype=bool)))
    for _ in range(steps):
        states.append(make_state(obs.true_joint_angles, obs.motor_positions, obs.true_xy))
        brakes = BRAKE_CONFIGS[rng.integers(len(BRAKE_CONFIGS))]
        targets = np.clip(
            obs.motor_positions + rng.normal(0, sigma, 2), 0.0, hand.config.motor_max_rad
        )
        actions.append(make_action(targets, brakes))
        for _ in range(n_sensor):
            obs = world.step(Action(targets, brakes))
    states.append(make_state(obs.true_joint_angles, obs.motor_positions, obs.true_xy))
    return np.array(states), np.array(actions)


def logged_episodes(run_dirs: list[Path], ticks_per_control: int):
    """``(states, actions)`` per logged trial, one row per control tick after first contact.

    States are built from the exact joint angles (``qtrue*``), motor positions and the true
    object position; actions from the commands and brakes the controller sent.
    """
    episodes = []
    for run in run_dirs:
        for steps_csv in sorted(Path(run).glob("trials/trial_*/steps.csv")):
            steps = pd.read_csv(steps_csv)
            control = steps[steps["phase"] == "control"]
            # A command is decided from the observation of the tick before it is logged:
            # states are those observations, actions the commands then held for 0.2 s.
            at = control.iloc[ticks_per_control - 1 :: ticks_per_control]
            sent = control.iloc[ticks_per_control::ticks_per_control]
            q = np.radians(at[[f"qtrue{j}_deg" for j in range(6)]].to_numpy())
            motors = at[["motor0_rad", "motor1_rad"]].to_numpy()
            xy = at[["true_x_mm", "true_y_mm"]].to_numpy() * MM
            cmd = sent[["cmd0_rad", "cmd1_rad"]].to_numpy()
            brakes = sent[[f"brake{j}" for j in range(6)]].to_numpy().astype(bool)
            states = make_state(q, motors, xy)
            actions = make_action(cmd[: len(states) - 1], brakes[: len(states) - 1])
            if len(actions) >= 11:
                episodes.append((states, actions))
    return episodes


def errors(model, states, actions, horizon):
    """Object-position errors [m] of ``horizon``-step open-loop predictions from every start."""
    out = []
    for i in range(len(actions) - horizon + 1):
        x = states[i][None]
        for k in range(horizon):
            x = model.step(x, actions[i + k][None])
        out.append(np.linalg.norm(x[0, OBJ_XY] - states[i + horizon][OBJ_XY]))
    return np.array(out)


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
    args = parser.parse_args()

    hand_cfg, task, dynamics = HandConfig(), TaskConfig(), DynamicsConfig()
    if args.runs:  # the model the runs' controller used
        saved = OmegaConf.load(args.runs[0] / "config.yaml")
        hand_cfg = to_dataclass(saved.hand, HandConfig)
        task = to_dataclass(saved.task, TaskConfig)
        if "dynamics" in saved:
            dynamics = to_dataclass(saved.dynamics, DynamicsConfig)
    hand = HandDescription.from_config(hand_cfg)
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
            world = SimWorld(hand, SHAPE, task, backend, np.random.default_rng([args.seed, e]))
            episodes.append(collect(world, hand, task, rng, args.steps, args.sigma, period))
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
        model = HandDynamics(model_hand, SHAPE, task, dynamics, dt=period)
        one = np.concatenate([errors(model, s, a, 1) for s, a in episodes])
        ten = np.concatenate([errors(model, s, a, 10) for s, a in episodes])
        label = f"k_contact={model.k_contact:g}"
        print(summary(f"{label} one-step (0.2 s)", one))
        print(summary(f"{label} ten-step (2 s)", ten))


if __name__ == "__main__":
    main()
