"""Times one full particle-filter update (motion + weights + resampling), N = 1000, M = 8,
for every object shape in one process.

The hand is at the preset contact pose for the task's nominal start and the object sits a
few mm off it; each iteration is what the trial runner does every 30 Hz tick: the motion
model (the batched dynamics model, ``HandDynamics.predict_object``, predicts every particle's
object pose for the executed action over one sensor period, then motion noise), the weights
against noisy readings, and resampling with roughening (forced every iteration, so the figure
is the worst case; the filter itself resamples only when ESS < N/2). A shape whose
orientation matters (the box) runs the (x, y, theta) filter: its particles are ``(N, 3)``
and the motion model turns them; the bench prints both facts. The shapes' repeats alternate,
so the machine's load falls on each alike. The same run times
``filterpy.monte_carlo.systematic_resample`` against our seeded resampler, and (unless
``--accuracy-trials 0``) reports the static position error on the PyBullet world's noisy
readings, at the start and with the object half-way across.

Ends with one ``object=<name> filter_hz=<value> paper_hz=18 ratio=<value/18>`` per shape.

With ``--baseline REF`` it times instead the full update of this tree's code and commit
``REF``'s on the same inputs, in turns (:mod:`baseline`), and ends with one ``object=<name>
filter_hz=<ours> baseline_hz=<REF's> ratio_vs_baseline=<ours/REF's>`` per shape.

    python bench/filter.py [--iterations 100] [--model line|cone]
        [--accuracy-trials 10] [--object cylinder box] [--baseline REF] [--threads N]
        [OVERRIDE ...]

The motion model runs on every core, as a run's does (:mod:`proxexp.parallel`); ``--threads 1``
times it on one. ``OVERRIDE``s are the run's, as ``proxexp run`` takes them (``hand=pinning``):
the hand, task, sensors, filter and dynamics model are those of the run they compose (its
object is the one ``--object`` names). Without any, the default run's (hand=opposed).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass, replace
from typing import TypeVar

import baseline
import numpy as np
from filterpy.monte_carlo import systematic_resample as filterpy_systematic_resample
from hydra.errors import HydraException

from proxexp.config import (
    DynamicsConfig,
    FilterConfig,
    HandConfig,
    SimBackendConfig,
    TaskConfig,
    ToFModel,
    compose_run_config,
    to_dataclass,
)
from proxexp.dynamics import HandDynamics
from proxexp.estimation import ParticleFilter, expected_ranges, systematic_resample
from proxexp.hand import HandDescription, joint_first
from proxexp.hand.poses import contact_pose
from proxexp.objects import OBJECT_OPTIONS, ObjectShape, shape_from_config
from proxexp.world import Action

MM = 1e-3
PAPER_HZ = 18.0

Key = TypeVar("Key", bound=Hashable)


def median_seconds(
    fns: dict[Key, Callable[[], None]], iterations: int, repeats: int = 11
) -> dict[Key, float]:
    """Per function: median over ``repeats`` of the mean time per call over ``iterations`` calls.

    Many short repeats, the functions taking turns: on this shared machine other work comes
    in bursts of a second or so, which then slow a few repeats of each, not the medians.
    """
    runs: dict[Key, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            for _ in range(iterations):
                fn()
            runs[name].append((time.perf_counter() - t0) / iterations)
    return {name: float(np.median(times)) for name, times in runs.items()}


@dataclass
class FilterBench:
    """One shape's filter at the task's start, and the steps of its update to time."""

    shape: ObjectShape
    pf: ParticleFilter
    truth: np.ndarray
    full_update: Callable[[], None]
    motion_only: Callable[[], None]
    weights_only: Callable[[], None]
    turn: float  # the motion model's largest turn of a particle in one update [rad]


def filter_bench(
    hand, task, tof, shape: ObjectShape, cfg: FilterConfig, dynamics: DynamicsConfig
) -> FilterBench:
    """The filter over ``shape`` after one update, with the hand at its start's grasp."""
    nominal = np.asarray(task.start_mm) * MM
    truth = nominal + np.array([1.5, -1.0]) * MM
    q = contact_pose(hand, nominal, shape)
    half, rays = hand.cone_half_angle, hand.cone_rays
    model_name = cfg.expected_model.value
    rng = np.random.default_rng(0)
    pf = ParticleFilter(hand, cfg, shape, rng)
    pf.initialize(nominal)
    clean = expected_ranges(hand, q, truth[None], shape, model_name, half, rays)[0]
    readings = np.clip(
        np.round((clean + tof.sigma_mm * MM * rng.standard_normal(8)) / MM) * MM,
        hand.tof_min_range,
        hand.tof_max_range,
    )
    # The runner's motion model: the dynamics model over one sensor period, for an action
    # that frees left j2 and right j1 and pulls the left tendon a little past the pose.
    period = 1.0 / hand.config.tof_rate_hz
    model = HandDynamics(hand, shape, task, dynamics, dt=period)
    motors = hand.actuation.slack_motor(joint_first(q))
    action = Action(motors + [0.2, 0.0], np.array([True, True, False, True, False, True]))

    def full_update() -> None:
        pf.predict(model.predict_object(pf.particles, q, motors, action, period))
        pf.update(readings, q)
        if not pf.resampled:
            pf.resample()

    def motion_only() -> None:
        model.predict_object(pf.particles, q, motors, action, period)

    def weights_only() -> None:
        pf.log_likelihood(readings, q)

    full_update()  # warm up caches and lazy imports
    predicted = model.predict_object(pf.particles, q, motors, action, period)
    turn = 0.0
    if shape.oriented:
        turn = float(np.max(np.abs(shape.orientation_error(predicted[:, 2], pf.particles[:, 2]))))
    return FilterBench(shape, pf, truth, full_update, motion_only, weights_only, turn)


def static_accuracy(
    hand, shape, task, backend, q, nominal, seeds: int, pose: str = "start"
) -> None:
    """Pose error after 1 s of the world's noisy cone readings, object held still.

    The object sits at ``nominal`` plus a placement error (2 mm per axis; a box also turned
    by the task's orientation error), the hand at ``q``; the filter starts at ``nominal``.
    Prints mean and max error over ``seeds`` trials for the proximity and the tactile filter,
    each with the line and the cone model (for a box, the orientation's too).
    """
    from proxexp.sensing import ToFNoise
    from proxexp.world.sim import SimWorld

    world = SimWorld(hand, shape, task, backend, np.random.default_rng(0))
    variants = [
        (name, truncate, model)
        for name, truncate in (("proximity", None), ("tactile", 18.0))
        for model in ("line", "cone")
    ]
    try:
        for name, truncate_mm, model in variants:
            errors, turn_errors = [], []
            for seed in range(seeds):
                rng = np.random.default_rng(seed)
                truth = nominal + task.placement_sigma_mm * MM * rng.standard_normal(2)
                turn = 0.0
                if shape.oriented:
                    turn = np.radians(task.placement_theta_sigma_deg) * rng.standard_normal()
                world.set_state(q, truth, turn)
                clean = world.noise_free_ranges(hand.tof_model)
                noise = ToFNoise(backend.tof, hand.tof_min_range, hand.tof_max_range, rng)
                truncate = None if truncate_mm is None else truncate_mm * MM
                cfg = FilterConfig(expected_model=ToFModel(model))
                pf = ParticleFilter(hand, cfg, shape, rng, truncate)
                pf.initialize(nominal)
                for _ in range(int(hand.config.tof_rate_hz)):
                    pf.predict(pf.particles)
                    pf.update(noise.apply(clean), q)
                errors.append(np.linalg.norm(pf.estimate() - truth) / MM)
                if shape.oriented:
                    turn_errors.append(abs(shape.orientation_error(pf.orientation(), turn)))
            where = (
                f"pose={pose} modality={name} filter_model={model} "
                f"world_model={hand.tof_model.value}"
            )
            print(
                f"static_err_mm {where} mean={np.mean(errors):.2f} "
                f"max={np.max(errors):.2f} trials={seeds}"
            )
            if turn_errors:
                deg = np.degrees(turn_errors)
                print(
                    f"static_err_deg {where} mean={np.mean(deg):.2f} "
                    f"max={np.max(deg):.2f} trials={seeds}"
                )
    finally:
        world.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=100, help="calls per repeat")
    parser.add_argument(
        "--model", choices=[m.value for m in ToFModel], default=FilterConfig().expected_model.value
    )
    parser.add_argument(
        "--accuracy-trials", type=int, default=10, help="static accuracy trials (0: skip)"
    )
    parser.add_argument(
        "--object",
        nargs="+",
        choices=list(OBJECT_OPTIONS),
        default=list(OBJECT_OPTIONS),
        help="the shapes to time (default: every one)",
    )
    parser.add_argument("--baseline", metavar="REF", help="a commit to time alternately")
    parser.add_argument(
        "--threads", type=int, help="threads this tree's batches run on (default: every core)"
    )
    parser.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("overrides", nargs="*", help="the run's config overrides")
    args = parser.parse_args()
    threads = baseline.use_threads(args.threads)

    try:
        run_cfg = compose_run_config(args.overrides)
    except HydraException as err:
        parser.error(str(err).splitlines()[0])
    if run_cfg.backend.name != "sim":
        parser.error(f"backend={run_cfg.backend.name}: this bench reads the simulated sensors")
    hand = HandDescription.from_config(to_dataclass(run_cfg.hand, HandConfig))
    task = to_dataclass(run_cfg.task, TaskConfig)
    backend = to_dataclass(run_cfg.backend, SimBackendConfig)
    dynamics = to_dataclass(run_cfg.dynamics, DynamicsConfig)
    filter_cfg = replace(
        to_dataclass(run_cfg.filter, FilterConfig), expected_model=ToFModel(args.model)
    )
    chosen = " ".join(args.overrides)
    header = f"hand={run_cfg.hand.name} substep={dynamics.substep_s}s threads={threads}"
    print(f"{header} {chosen}".rstrip())
    if args.baseline:
        argv = baseline.without_baseline(sys.argv[1:])
        times = baseline.compare(__file__, argv, args.baseline, args.iterations)
        for name, (ours, theirs) in times.items():
            print(
                f"object={name} filter_hz={1 / ours:.1f} baseline_hz={1 / theirs:.1f} "
                f"ratio_vs_baseline={theirs / ours:.2f}"
            )
        return
    benches = {
        name: filter_bench(
            hand,
            task,
            backend.tof,
            shape_from_config(OBJECT_OPTIONS[name].schema()),
            filter_cfg,
            dynamics,
        )
        for name in args.object
    }
    if args.serve:
        baseline.serve({name: b.full_update for name, b in benches.items()})
        return
    steps = ("full_update", "motion_only", "weights_only")
    times = median_seconds(
        {(name, step): getattr(b, step) for name, b in benches.items() for step in steps},
        args.iterations,
    )

    w = np.random.default_rng(1).gamma(0.5, size=FilterConfig().particles)
    w /= w.sum()
    res_rng = np.random.default_rng(2)
    resampling = median_seconds(
        {
            "ours": lambda: systematic_resample(w, res_rng),
            "filterpy": lambda: filterpy_systematic_resample(w),
        },
        args.iterations * 4,
    )

    if args.accuracy_trials > 0:
        nominal = np.asarray(task.start_mm) * MM
        # At the start and half-way across (the hand's grasp there is another pose).
        midline = np.array([0.0, nominal[1]])
        for name, b in benches.items():
            print(f"object={name}")
            for pose, xy in (("start", nominal), ("midline", midline)):
                q_xy = contact_pose(hand, xy, b.shape)  # remembered: not searched again
                static_accuracy(hand, b.shape, task, backend, q_xy, xy, args.accuracy_trials, pose)
    print(
        f"resample_us ours={resampling['ours'] * 1e6:.1f} "
        f"filterpy={resampling['filterpy'] * 1e6:.1f} "
        f"resample_ratio_vs_filterpy={resampling['filterpy'] / resampling['ours']:.2f}"
    )
    for name, b in benches.items():
        pose = "(x, y, theta)" if b.pf.dim == 3 else "(x, y)"
        print(
            f"object={name} model={args.model} particles={b.pf.particles.shape} pose={pose} "
            f"beams={hand.n_sensors} motion_turn_max_deg={np.rad2deg(b.turn):.3f}"
        )
        print(
            f"object={name} full_update_ms={times[name, 'full_update'] * 1e3:.3f} "
            f"dynamics_motion_ms={times[name, 'motion_only'] * 1e3:.3f} "
            f"weights_ms={times[name, 'weights_only'] * 1e3:.3f} "
            f"estimate_err_mm={np.linalg.norm(b.pf.estimate() - b.truth) / MM:.2f}"
        )
    for name in benches:
        hz = 1.0 / times[name, "full_update"]
        print(f"object={name} filter_hz={hz:.1f} paper_hz={PAPER_HZ:.0f} ratio={hz / PAPER_HZ:.1f}")


if __name__ == "__main__":
    main()
