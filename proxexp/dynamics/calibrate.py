"""Fitting the model's beliefs to logged trials (``proxexp calibrate``).

At every control tick of a logged trial the model starts from the logged joint angles, motor
positions and object pose and replays the logged commands; its object position one control
step (0.2 s) and ten steps (2 s, open loop) later is compared with the logged one. The fit
moves the beliefs that decide how far a push carries the object and what holds it still:

* ``support_friction``: what a push must beat before the object slides;
* ``palm_friction``: what an object pressed onto the palm must beat;
* ``tip_friction``: the fingertips' friction against the object sliding across them, in the
  sequential contact solve;
* ``fingertip_friction``: the fingertips' Coulomb coefficient where they stick or slide, in the
  joint contact solve (and the sequential one's ``tip_stick``);
* ``contact_stiffness_n_per_m``: how deep a fingertip presses for a given force, so how far
  the object gives before the finger stops;
* ``joint_damping_nms_per_rad``: how fast a finger follows its tendon, so how far it pushes
  within one step.

A belief the runs' model does not read (``tip_friction`` in the joint solve) is not searched.
The tendon's stiffness, the springs and the geometry are the hand's measured description, not
beliefs, and stay. The objective is the mean one-step error plus the mean ten-step error, each
over what predicting no motion would err (so the two weigh alike); scipy's Powell search, which
needs no gradient (the quasi-static model's contacts make the error piecewise flat), moves the
frictions in their bounds and the stiffness and damping by their logarithms, after a spread of
candidates over the bounds (differential evolution, seeded: the same logs give the same fit) has
found where to start it.

The same logs come from ``backend=sim`` and ``backend=real``: the real hand logs its encoders
as the exact joint angles and the tracker's pose as the object's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf
from scipy.optimize import differential_evolution, minimize

from proxexp import portable
from proxexp.config import (
    ContactSolve,
    DynamicsConfig,
    HandConfig,
    MPPIConfig,
    TaskConfig,
    to_dataclass,
    with_current_names,
)
from proxexp.dynamics.layout import OBJ_THETA, OBJ_XY
from proxexp.dynamics.model import GRAVITY, HandDynamics, make_action, make_state
from proxexp.hand import HandDescription
from proxexp.objects import OBJECT_OPTIONS, ObjectShape, shape_from_config

MM = 1e-3
HORIZON = 10  # control steps of the open-loop prediction the fit and its report look at


@dataclass(frozen=True)
class Belief:
    """One fitted belief: its key in the ``dynamics`` group, its bounds, and whether the
    search moves its logarithm (a scale) or the value itself (a coefficient that may be 0)."""

    key: str
    low: float
    high: float
    log: bool


BELIEFS = (
    Belief("support_friction", 0.0, 1.5, log=False),
    Belief("palm_friction", 0.0, 1.5, log=False),
    Belief("tip_friction", 0.0, 1.5, log=False),
    Belief("fingertip_friction", 0.0, 3.0, log=False),
    Belief("contact_stiffness_n_per_m", 300.0, 30000.0, log=True),
    Belief("joint_damping_nms_per_rad", 0.005, 0.5, log=True),
)


def beliefs_of(dynamics: DynamicsConfig) -> tuple[Belief, ...]:
    """The beliefs the model under ``dynamics`` reads: the sequential solve's fingertips slide
    against ``tip_friction`` and stick at ``fingertip_friction`` only with ``tip_stick``; the
    joint solve's stick and slide at ``fingertip_friction``."""
    joint = dynamics.contact == ContactSolve.joint
    unread = {"tip_friction"} if joint else set() if dynamics.tip_stick else {"fingertip_friction"}
    return tuple(b for b in BELIEFS if b.key not in unread)


class CalibrationError(ValueError):
    """Run folders that cannot be fitted to: none given, no trial long enough, another hand."""


@dataclass(frozen=True)
class LoggedRuns:
    """The transitions of some run folders, and the hand, task and object that made them.

    Attributes:
        episodes: per trial, ``(states (n + 1, 21), actions (n, 8))`` at control ticks.
        hand_cfg, task, object_cfg, dynamics: the first run's, as its ``config.yaml`` says.
        runs: the run folders, as given.
    """

    episodes: list[tuple[np.ndarray, np.ndarray]]
    hand_cfg: HandConfig
    task: TaskConfig
    object_cfg: object
    dynamics: DynamicsConfig
    runs: tuple[Path, ...]

    @property
    def shape(self) -> ObjectShape:
        return shape_from_config(self.object_cfg)


def load_runs(run_dirs: Sequence[Path], like: Sequence[Path] = ()) -> LoggedRuns:
    """Every logged trial of ``run_dirs`` long enough for a ten-step prediction.

    All of them, and the runs ``like`` names (the fitting runs, for held-out ones), must be of
    one hand and one object: one model is fitted to one.
    """
    if not run_dirs:
        raise CalibrationError("no run folders given")
    configs = {}
    for run in [*like, *run_dirs]:
        config = Path(run) / "config.yaml"
        if not config.is_file():
            raise CalibrationError(f"{run}: not a run folder (no config.yaml)")
        configs[Path(run)] = with_current_names(OmegaConf.load(config))
    first_run, saved = next(iter(configs.items()))
    for run, this in configs.items():
        for group in ("hand", "object"):
            ours, first = (OmegaConf.to_container(c[group]) for c in (this, saved))
            if ours != first:
                differ = sorted(
                    k for k in ours.keys() | first.keys() if ours.get(k) != first.get(k)
                )
                raise CalibrationError(
                    f"{run}: its {group} differs from {first_run}'s ({', '.join(differ)}): one "
                    "model is fitted to one hand and object"
                )
    saved = configs[Path(run_dirs[0])]
    hand_cfg = to_dataclass(saved.hand, HandConfig)
    task = to_dataclass(saved.task, TaskConfig)
    dynamics = to_dataclass(saved.dynamics, DynamicsConfig)
    object_cfg = to_dataclass(saved.object, OBJECT_OPTIONS[saved.object.name].schema)
    period = 1.0 / MPPIConfig().rate_hz
    ticks = int(round(period * hand_cfg.tof_rate_hz))
    episodes = logged_episodes(run_dirs, ticks)
    if not episodes:
        raise CalibrationError(
            f"no trial in {', '.join(map(str, run_dirs))} has the {HORIZON + 1} control steps "
            "a ten-step prediction needs (or none has its steps.csv)"
        )
    return LoggedRuns(episodes, hand_cfg, task, object_cfg, dynamics, tuple(map(Path, run_dirs)))


def logged_episodes(run_dirs: Sequence[Path], ticks_per_control: int):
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
            if "true_theta_deg" in at:
                theta = np.radians(at["true_theta_deg"].to_numpy())
                states[:, OBJ_THETA] = np.where(np.isfinite(theta), theta, 0.0)
            actions = make_action(cmd[: len(states) - 1], brakes[: len(states) - 1])
            # A tick without a tracker pose (the real hand's tracker can fall silent) cannot be
            # started from or reached: each stretch of ticks between such ticks is an episode.
            finite = np.isfinite(states).all(axis=1)
            edges = np.flatnonzero(np.diff(np.concatenate([[0], finite.astype(int), [0]])))
            for first, end in zip(edges[::2], edges[1::2], strict=True):
                if end - 1 - first >= HORIZON + 1:
                    episodes.append((states[first:end], actions[first : end - 1]))
    return episodes


def predictions(model: HandDynamics, states, actions, horizon: int):
    """``horizon``-step open-loop predictions ``(n, 21)`` from every start of one episode, the
    world's states at their ends, and the starts."""
    starts = np.arange(max(len(actions) - horizon + 1, 0))
    if starts.size == 0:
        empty = states[:0]
        return empty, empty, empty
    x = states[starts]  # every start at once: the model is batched
    for k in range(horizon):
        x = model.step(x, actions[starts + k])
    return x, states[starts + horizon], states[starts]


def errors(model: HandDynamics, episodes, horizon: int) -> np.ndarray:
    """Object-position errors [m] of ``horizon``-step predictions from every logged start."""
    out = []
    for states, actions in episodes:
        predicted, actual, _ = predictions(model, states, actions, horizon)
        out.append(portable.hypot(*(predicted[:, OBJ_XY] - actual[:, OBJ_XY]).T))
    return np.concatenate(out)


def standing_errors(episodes, horizon: int) -> np.ndarray:
    """The errors of predicting no motion: how far the object moved in ``horizon`` steps."""
    return np.concatenate(
        [portable.hypot(*(s[horizon:, OBJ_XY] - s[:-horizon, OBJ_XY]).T) for s, _ in episodes]
    )


@dataclass(frozen=True)
class Errors:
    """Mean and median object-position errors [mm], one step and ten steps ahead."""

    one_mean: float
    one_median: float
    ten_mean: float
    ten_median: float

    @classmethod
    def of(cls, one: np.ndarray, ten: np.ndarray) -> Errors:
        one, ten = one / MM, ten / MM
        return cls(one.mean(), np.median(one), ten.mean(), np.median(ten))

    def line(self, label: str) -> str:
        return (
            f"{label}: one step mean {self.one_mean:.2f} median {self.one_median:.2f} mm, "
            f"ten steps mean {self.ten_mean:.2f} median {self.ten_median:.2f} mm"
        )


def model_of(logs: LoggedRuns, dynamics: DynamicsConfig) -> HandDynamics:
    hand = HandDescription.from_config(logs.hand_cfg)
    return HandDynamics(hand, logs.shape, logs.task, dynamics, dt=1.0 / MPPIConfig().rate_hz)


def model_errors(logs: LoggedRuns, dynamics: DynamicsConfig, episodes=None) -> Errors:
    model = model_of(logs, dynamics)
    episodes = logs.episodes if episodes is None else episodes
    return Errors.of(errors(model, episodes, 1), errors(model, episodes, HORIZON))


def standing(episodes) -> Errors:
    return Errors.of(standing_errors(episodes, 1), standing_errors(episodes, HORIZON))


def believed(logs: LoggedRuns, dynamics: DynamicsConfig) -> dict[str, float]:
    """The value of each fitted belief the model holds under ``dynamics``."""
    model = model_of(logs, dynamics)
    support = model.support_force / (logs.task.object_mass_kg * GRAVITY)
    return {
        "support_friction": float(support),
        "palm_friction": float(model.palm_friction),
        "tip_friction": float(model.tip_friction),
        "fingertip_friction": float(model.stick_friction),
        "contact_stiffness_n_per_m": float(model.k_contact),
        "joint_damping_nms_per_rad": float(model.joint_damping),
    }


def _to_search(belief: Belief, value: float) -> float:
    value = min(max(value, belief.low), belief.high)
    return math.log(value) if belief.log else value


def _from_search(belief: Belief, x: float) -> float:
    return math.exp(x) if belief.log else x


def fit(logs: LoggedRuns, max_evaluations: int = 1500) -> tuple[DynamicsConfig, int]:
    """The ``dynamics`` config whose beliefs best predict ``logs``, and the evaluations spent.

    Starts from the runs' own beliefs (``logs.dynamics``).
    """
    start = believed(logs, logs.dynamics)
    zero = standing(logs.episodes)
    scale_one = max(zero.one_mean, 1e-6)
    scale_ten = max(zero.ten_mean, 1e-6)

    beliefs = beliefs_of(logs.dynamics)

    def config_of(x: np.ndarray) -> DynamicsConfig:
        values = {b.key: _from_search(b, float(v)) for b, v in zip(beliefs, x, strict=True)}
        return replace(logs.dynamics, **values)

    def objective(x: np.ndarray) -> float:
        e = model_errors(logs, config_of(x))
        return e.one_mean / scale_one + e.ten_mean / scale_ten

    x0 = np.array([_to_search(b, start[b.key]) for b in beliefs])
    bounds = [(math.log(b.low), math.log(b.high)) if b.log else (b.low, b.high) for b in beliefs]
    # The quasi-static model's error is flat in a belief over wide ranges (a push that does not
    # beat the support's friction moves nothing, however much it falls short), so a local
    # search from the runs' beliefs stays where it starts: a population spread over the bounds
    # (the runs' beliefs among it) finds the basins, and Powell's search refines the best.
    population = 8 * len(beliefs)
    evaluations = 0

    def counted(x: np.ndarray) -> float:
        nonlocal evaluations
        evaluations += 1
        return objective(x)

    generations = max(1, (max_evaluations // 2) // population - 1)
    spread = differential_evolution(
        counted,
        bounds,
        x0=x0,
        popsize=8,
        maxiter=generations,
        init="latinhypercube",
        polish=False,
        rng=np.random.default_rng(0),
    )
    refined = minimize(
        counted,
        spread.x,
        method="Powell",
        bounds=bounds,
        options={"maxfev": max(1, max_evaluations - evaluations), "xtol": 1e-3, "ftol": 1e-4},
    )
    best = min((refined.x, spread.x, x0), key=objective)
    return config_of(best), evaluations


def dynamics_yaml(name: str, dynamics: DynamicsConfig, runs: Sequence[Path], report: str) -> str:
    """``conf/dynamics/NAME.yaml``: the fitted beliefs over the schema, a short header saying
    what it is, and, after the values, comments naming the runs and what the fit gave."""
    values = asdict(dynamics)
    values["name"] = name
    header = [
        f"# The model's beliefs fitted by proxexp calibrate to {len(runs)} run folder(s), named",
        f"# at the end with the fit's errors; use with dynamics={name}.",
    ]
    footer = [
        "# Fitted to:",
        *[f"#   {run.as_posix()}" for run in runs],
        *[f"# {line}" for line in report.splitlines()],
    ]
    body = OmegaConf.to_yaml(OmegaConf.create({"defaults": ["dynamics_schema", "_self_"]}))
    body += OmegaConf.to_yaml(OmegaConf.create(values))
    return "\n".join(header) + "\n" + body + "\n".join(footer) + "\n"
