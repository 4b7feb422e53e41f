"""Times one hybrid-MPPI step (K = 297, T = 10) on the batched hand model.

Ends with ``mppi_hz=<value> paper_hz=5 ratio=<value/5>``. Where ``pytorch_mppi`` and torch
are importable it also times ``pytorch_mppi.MPPI.command`` on the same dynamics and cost at
the same K and T (one braking configuration, as it has no hybrid modes) and prints the ratio.

With ``--baseline REF`` it times instead this tree's code and commit ``REF``'s on the same
inputs, in turns (:mod:`baseline`), and ends with ``mppi_hz=<ours> baseline_hz=<REF's>
ratio_vs_baseline=<ours/REF's>``.

    python bench/mppi.py [--steps 30] [--object cylinder|box] [--baseline REF] [--threads N]
        [OVERRIDE ...]

The rollouts run on every core, as a run's do (:mod:`proxexp.parallel`); ``--threads 1`` times
them on one (a baseline older than the threads runs on one either way). ``OVERRIDE``s are the
run's, as ``proxexp run`` takes them (``hand=pinning``,
``dynamics.substep_s=0.025``): the controller, model, hand and task are those of the run
they compose, from the preset grasp at its start. Without any, the default run's
(hand=opposed).
"""

from __future__ import annotations

import argparse
import sys
import time

import baseline
import numpy as np
from hydra.errors import HydraException

from proxexp.config import PAPER_OBJECT, MPPIConfig, TaskConfig, compose_run_config, to_dataclass
from proxexp.control.brakes import BRAKE_CONFIGS
from proxexp.control.mppi import HandMPPI, paper_cost
from proxexp.dynamics import make_state
from proxexp.hand import HandDescription, joint_first
from proxexp.hand.poses import contact_pose
from proxexp.objects import OBJECT_OPTIONS, ObjectShape
from proxexp.trial.build import Components

MM = 1e-3
PAPER_HZ = 5.0


def start_state(hand: HandDescription, shape: ObjectShape, task: TaskConfig) -> np.ndarray:
    start = np.asarray(task.start_mm) * MM
    q = contact_pose(hand, start, shape)
    slack = hand.actuation.slack_motor(joint_first(q))
    return make_state(q, slack + 0.05, start, contacts=[1, 1])


def time_ours(ctrl: HandMPPI, state: np.ndarray, steps: int) -> float:
    ctrl.reset()
    ctrl.command(state)  # warm-up
    t0 = time.perf_counter()
    for _ in range(steps):
        ctrl.command(state)
    return steps / (time.perf_counter() - t0)


def time_pytorch_mppi(ctrl: HandMPPI, state: np.ndarray, steps: int) -> str:
    try:
        import torch
        from pytorch_mppi import MPPI
    except ImportError as err:
        return f"pytorch_mppi: skipped ({err.name} not importable)"
    cfg = ctrl.cfg
    brakes = torch.tensor(BRAKE_CONFIGS[0], dtype=torch.float64)
    running, terminal = paper_cost(ctrl.goal_xy, cfg.c_contact, cfg.c_goal)
    model = ctrl.model

    def dynamics(x, u):
        a = torch.cat([u, brakes.expand(len(u), 6)], dim=1)
        return torch.from_numpy(model.step(x.numpy(), a.numpy()))

    def cost(x, u):
        return torch.from_numpy(running(x.numpy(), None))

    def terminal_cost(states, actions):
        return torch.from_numpy(terminal(states[0, :, -1].numpy()))

    peer = MPPI(
        dynamics,
        cost,
        nx=len(state),
        noise_sigma=torch.eye(2, dtype=torch.float64) * cfg.motor_noise_sigma_rad**2,
        num_samples=cfg.rollouts,
        horizon=cfg.horizon,
        lambda_=cfg.lambda_,
        terminal_state_cost=terminal_cost,
        u_min=torch.zeros(2, dtype=torch.float64),
        u_max=torch.full((2,), 6.0, dtype=torch.float64),
        device="cpu",
    )
    x = torch.tensor(state)
    peer.command(x)
    t0 = time.perf_counter()
    for _ in range(steps):
        peer.command(x)
    hz = steps / (time.perf_counter() - t0)
    return f"pytorch_mppi_hz={hz:.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30)
    parser.add_argument("--object", choices=list(OBJECT_OPTIONS), default=PAPER_OBJECT)
    parser.add_argument("--baseline", metavar="REF", help="a commit to time alternately")
    parser.add_argument(
        "--threads", type=int, help="threads this tree's batches run on (default: every core)"
    )
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("overrides", nargs="*", help="the run's config overrides")
    args = parser.parse_args()
    threads = baseline.use_threads(args.threads)
    try:
        # MPPI even on the box, whose own controller is the gait (conf/object/box.yaml).
        run_cfg = compose_run_config([f"object={args.object}", "controller=mppi", *args.overrides])
    except HydraException as err:
        parser.error(str(err).splitlines()[0])
    if run_cfg.controller.name != "mppi":
        parser.error(f"controller={run_cfg.controller.name}: this bench times MPPI only")
    if args.baseline:
        argv = baseline.without_baseline(sys.argv[1:])
        ours, theirs = baseline.compare(__file__, argv, args.baseline, args.steps)["mppi"]
        print(
            f"hand={run_cfg.hand.name} object={run_cfg.object.name} baseline={args.baseline} "
            f"threads={threads} {' '.join(args.overrides)}".rstrip()
        )
        print(
            f"mppi_hz={1 / ours:.1f} baseline_hz={1 / theirs:.1f} "
            f"ratio_vs_baseline={theirs / ours:.2f}"
        )
        return
    parts = Components.from_config(run_cfg)
    cfg = to_dataclass(run_cfg.controller, MPPIConfig)
    ctrl = HandMPPI(
        parts.hand,
        parts.shape,
        parts.task,
        cfg,
        np.random.default_rng(0),
        dynamics=parts.dynamics,
    )
    state = start_state(parts.hand, parts.shape, parts.task)
    if args.serve:
        ctrl.reset()
        ctrl.command(state)  # warm-up
        baseline.serve({"mppi": lambda: ctrl.command(state)})
        return
    hz = time_ours(ctrl, state, args.steps)
    print(
        f"hand={run_cfg.hand.name} object={run_cfg.object.name} K={ctrl.mppi.rollouts} "
        f"T={cfg.horizon} threads={threads} "
        f"substep={ctrl.model.substep}s {' '.join(args.overrides)}".rstrip()
    )
    peer = time_pytorch_mppi(ctrl, state, args.steps)
    if peer.startswith("pytorch_mppi_hz="):
        peer_hz = float(peer.split("=")[1])
        print(f"{peer} ours/pytorch_mppi={hz / peer_hz:.2f}")
    else:
        print(peer)
    print(f"mppi_hz={hz:.1f} paper_hz={PAPER_HZ:g} ratio={hz / PAPER_HZ:.1f}")


if __name__ == "__main__":
    main()
