"""A contact-mode gait: fixed modes (brakes and motor targets) in phases that the object's
estimate moves between.

MPPI with the paper's model cannot move the box on the paper's hand (docs/tuning.md, "The
box"); a scripted gait can, from some placements, and gets close from all ("A scripted gait
for the box on hand=paper"). This controller plays that gait's contact modes with feedback: a
phase repeats until the estimate has crossed its threshold, the last phase repeats until the
trial ends, and once the estimate is past the goal every joint is braked.

The gait pushes toward +x, the paper task's direction; its thresholds are x across the hand.
"""

from __future__ import annotations

import numpy as np

from proxexp.config import GaitConfig, GaitStep
from proxexp.control.state import ControlState
from proxexp.world import Action

MM = 1e-3


class GaitController:
    """Plays ``cfg.phases`` from the hand-over, moving on as the estimate says.

    Args:
        cfg: the gait's modes, phases and stopping rule.
        goal_x: the goal's x across the hand [m].

    Raises:
        ValueError: a step names a mode the config does not define, a mode's brakes or
            motor targets have the wrong length, or a phase has no steps.
    """

    def __init__(self, cfg: GaitConfig, goal_x: float):
        problem = gait_problem(cfg)
        if problem is not None:
            raise ValueError(": ".join(problem))
        self.rate_hz = cfg.rate_hz
        self._cfg = cfg
        self._goal_x = goal_x
        self._modes = {
            name: Action(
                np.asarray(mode.motor_targets_rad, dtype=float),
                np.asarray(mode.brakes, dtype=bool),
            )
            for name, mode in cfg.modes.items()
        }
        self._targets_from: np.ndarray | None = None

    def reset(self, handover: Action) -> None:
        """Start at the first phase's first step; ``handover`` is the approach's last action."""
        self._targets_from = np.asarray(handover.motor_targets, dtype=float)
        self._start_phase(0, t=0.0)
        self._held: Action | None = None

    @property
    def phase(self) -> int:
        """Index of the phase being played (for logs and tests)."""
        return self._phase

    @property
    def holding(self) -> bool:
        """Whether the gait has stopped past the goal."""
        return self._held is not None

    def command(self, state: ControlState) -> Action:
        """The action for a control tick."""
        if self._targets_from is None:
            raise RuntimeError("reset() the controller before asking for a command")
        x = float(state.object_xy[0])
        if self._held is not None:
            if x >= self._goal_x - self._cfg.resume_short_mm * MM:
                return self._held
            self._targets_from = self._held.motor_targets
            self._held = None  # it fell back: push again, from the last phase's first step
            self._start_phase(len(self._cfg.phases) - 1, state.t)
        if x >= self._goal_x + self._cfg.stop_past_goal_mm * MM:
            self._held = Action(self._targets(state.t), np.ones(6, dtype=bool))
            return self._held
        self._advance(state.t, x)
        return Action(self._targets(state.t), self._modes[self._current().mode].brakes)

    def _start_phase(self, phase: int, t: float) -> None:
        self._phase, self._repeat, self._step, self._step_start = phase, 0, 0, t

    def _current(self) -> GaitStep:
        return self._cfg.phases[self._phase].steps[self._step]

    def _advance(self, t: float, x: float) -> None:
        """Move past every step whose time is up; at a repetition's end, decide what next."""
        while t - self._step_start >= self._current().duration_s:
            finished = self._current()
            self._targets_from = self._targets(self._step_start + finished.duration_s)
            self._step_start += finished.duration_s
            self._step += 1
            phase = self._cfg.phases[self._phase]
            if self._step < len(phase.steps):
                continue
            self._step, self._repeat = 0, self._repeat + 1
            if self._phase == len(self._cfg.phases) - 1:
                continue
            crossed = phase.until_x_mm is not None and x >= phase.until_x_mm * MM
            if crossed or self._repeat >= phase.max_repeats:
                self._phase, self._repeat = self._phase + 1, 0

    def _targets(self, t: float) -> np.ndarray:
        """The motor targets at ``t``: the current mode's, or on the way there in a ramp."""
        step = self._current()
        goal = self._modes[step.mode].motor_targets
        if step.ramp_s <= 0.0:
            return goal.copy()
        share = min(1.0, max(0.0, (t - self._step_start) / step.ramp_s))
        return self._targets_from + share * (goal - self._targets_from)


def gait_problem(cfg: GaitConfig) -> tuple[str, str] | None:
    """The first thing that keeps ``cfg`` from being played, as (config key, what is wrong),
    or None."""
    if not cfg.phases:
        return "controller.phases", "is empty; the gait needs at least one phase"
    for name, mode in cfg.modes.items():
        if len(mode.brakes) != 6 or len(mode.motor_targets_rad) != 2:
            return (
                f"controller.modes.{name}",
                f"needs 6 brakes and 2 motor targets, has {len(mode.brakes)} and "
                f"{len(mode.motor_targets_rad)}",
            )
    for index, phase in enumerate(cfg.phases):
        key = f"controller.phases[{index}]"
        if not phase.steps:
            return key, "has no steps"
        if phase.max_repeats < 1:
            return key, f"max_repeats must be at least 1, got {phase.max_repeats}"
        for step in phase.steps:
            if step.mode not in cfg.modes:
                return (
                    key,
                    f"plays mode {step.mode!r}, which controller.modes does not define "
                    f"(it has {', '.join(sorted(cfg.modes)) or 'none'})",
                )
            if step.duration_s <= 0.0:
                return key, f"step {step.mode!r} needs a positive duration_s, has {step.duration_s}"
    return None
