"""Where a simulated trial's wall time goes: the world, the estimator, the controller.

Runs trials as ``proxexp run`` does (``proxexp.trial.runner.run_trial_of``, in this process)
with each part's calls timed: the world's ``reset`` and ``step`` (PyBullet's physics, the
hand's actuation and the simulated sensors), the estimator's ``initialize`` and ``step`` (the
particle filter with its motion model, or the tracker's Kalman filter), the controller's
``command`` (MPPI). What is left is the trial loop itself: the approach, logging, the
summary. Ends with one line per modality,
``modality=<name> trials=<n> trial_wall_s=<mean> world_share=<s> estimator_share=<s>
controller_share=<s> other_share=<s>``, the shares of the summed trial wall time.

    python bench/trial_split.py [--trials 10] [--seed 0] [OVERRIDE ...]

``OVERRIDE``s are the run's, as ``proxexp run`` takes them (``hand=opposed``); the modalities
are the three of Table I unless a ``modality=`` is given.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

from hydra.errors import HydraException

from proxexp.config import compose_run_config
from proxexp.trial.build import Components
from proxexp.trial.runner import run_trial_of, trial_seed

MODALITIES = ("proximity", "tactile", "fiducial")


class Timed:
    """``inner`` with the wall time of the calls of ``methods`` added to ``clock[part]``."""

    def __init__(self, inner, clock: dict[str, float], part: str, methods: tuple[str, ...]):
        self._inner, self._clock, self._part, self._methods = inner, clock, part, methods

    def __getattr__(self, name):
        value = getattr(self._inner, name)
        if name not in self._methods:
            return value

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return value(*args, **kwargs)
            finally:
                self._clock[self._part] += time.perf_counter() - t0

        return timed


def timed_parts(parts: Components, clock: dict[str, float]) -> Components:
    """``parts`` whose worlds, estimators and controllers report their time to ``clock``."""
    make_world, make_estimator = parts.make_world, parts.make_estimator
    make_controller = parts.make_controller
    parts.make_world = lambda rng: Timed(make_world(rng), clock, "world", ("reset", "step"))
    parts.make_estimator = lambda rng: Timed(
        make_estimator(rng), clock, "estimator", ("initialize", "step")
    )
    parts.make_controller = lambda rng: Timed(
        make_controller(rng), clock, "controller", ("command",)
    )
    return parts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10, help="trials per modality")
    parser.add_argument("--seed", type=int, default=0, help="the first trial's seed")
    parser.add_argument("overrides", nargs="*", help="the run's config overrides")
    args = parser.parse_args()
    chosen = [o.split("=", 1)[1] for o in args.overrides if o.startswith("modality=")]
    others = [o for o in args.overrides if not o.startswith("modality=")]
    for modality in chosen or MODALITIES:
        try:
            cfg = compose_run_config([f"modality={modality}", *others])
        except HydraException as err:
            parser.error(str(err).splitlines()[0])
        if cfg.backend.name != "sim":
            parser.error(f"backend={cfg.backend.name}: this bench times simulated trials")
        clock: dict[str, float] = defaultdict(float)
        parts = timed_parts(Components.from_config(cfg), clock)
        parts.compile_ahead()  # numba's compile (or cache load) is not a trial's time
        clock.clear()
        wall = 0.0
        for trial in range(args.trials):
            record = run_trial_of(parts, trial, trial_seed(args.seed, trial))
            wall += record.summary["wall_time_s"]
        shares = {part: clock[part] / wall for part in ("world", "estimator", "controller")}
        other = 1.0 - sum(shares.values())
        print(
            f"hand={cfg.hand.name} modality={modality} trials={args.trials} "
            f"trial_wall_s={wall / args.trials:.2f} "
            + " ".join(f"{part}_share={share:.2f}" for part, share in shares.items())
            + f" other_share={other:.2f}",
            flush=True,
        )


if __name__ == "__main__":
    main()
