"""A contact-mode gait: fixed modes (brakes and motor targets, or a fingertip placed beside
the object) in phases that the object's estimate moves between.

MPPI with the paper's model cannot move the box on hand=pinning (decision 0015). This
controller plays contact modes with feedback instead: a phase repeats until the estimate has
crossed its threshold or a count is reached, the last phase repeats until the trial ends, a
placing mode aims the left fingertip at the estimated object, and once the estimate is past the
goal every joint is braked.

The gait pushes toward +x, the paper task's direction; its thresholds are x across the hand.
"""

from __future__ import annotations

import numpy as np

from proxexp import portable
from proxexp.config import GaitConfig, GaitMode, GaitStep
from proxexp.control.approach import JointPositionApproach
from proxexp.control.scripted import mode_action
from proxexp.control.state import ControlState
from proxexp.hand import JOINTS_PER_FINGER, N_FINGERS, N_JOINTS, HandDescription
from proxexp.objects import ObjectShape
from proxexp.world import Action

MM = 1e-3
PLACE_GRID_DEG = 2.0  # the left-finger poses a placing mode chooses among, every 2 deg
PLACE_TOL = 2.0 * MM  # ...whose fingertip centre lies within this of the wanted one


class GaitController:
    """Plays ``cfg.phases`` from the hand-over, moving on as the estimate says.

    Args:
        cfg: the gait's modes, phases and stopping rule.
        goal_x: the goal's x across the hand [m].
        hand, shape: the hand and the object, which a placing mode
            (``place_left_at_y_mm``) needs to choose its pose.

    Raises:
        ValueError: a step names a mode the config does not define, a mode's brakes or
            motor targets have the wrong length, a phase has no steps, or a placing mode
            has no hand and object to place on.
    """

    def __init__(
        self,
        cfg: GaitConfig,
        goal_x: float,
        hand: HandDescription | None = None,
        shape: ObjectShape | None = None,
    ):
        problem = gait_problem(cfg)
        if problem is not None:
            raise ValueError(": ".join(problem))
        placing = [n for n, m in cfg.modes.items() if _places(m)]
        if placing and (hand is None or shape is None):
            raise ValueError(
                f"controller.modes.{placing[0]} places the fingertip: give the hand and object"
            )
        self.rate_hz = cfg.rate_hz
        self._cfg = cfg
        self._goal_x = goal_x
        self._hand, self._shape = hand, shape
        self._poses = _left_poses(hand) if placing else None
        self._placing = None  # the approach of the placing step being played
        self._modes = {name: mode_action(mode) for name, mode in cfg.modes.items()}
        self._targets_from: np.ndarray | None = None
        self._held: Action | None = None

    def reset(self, handover: Action) -> None:
        """Start at the first phase's first step; ``handover`` is the approach's last action."""
        self._targets_from = np.asarray(handover.motor_targets, dtype=float)
        self._start_phase(0, t=0.0)
        self._held = None
        self._placing = None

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
            self._held = Action(self._targets(state.t), np.ones(N_JOINTS, dtype=bool))
            return self._held
        self._advance(state.t, x)
        name = self._current().mode
        mode = self._cfg.modes[name]
        action = Action(self._targets(state.t), self._modes[name].brakes)
        if not _places(mode):
            return action
        return self._place(state, mode, action)

    def _place(self, state: ControlState, mode: GaitMode, right: Action) -> Action:
        """The left finger on its way to the placing pose; the right one as the mode says."""
        if self._placing is None or self._placing[0] != (self._phase, self._step, self._step_start):
            target = np.array(state.q, dtype=float)
            target[:JOINTS_PER_FINGER] = self._place_pose(state, mode, target[:JOINTS_PER_FINGER])
            approach = JointPositionApproach(self._hand, target, close_max_rad=0.0)
            self._placing = ((self._phase, self._step, self._step_start), approach)
        # No contact flags: the approach's closing stage is off (close_max_rad=0).
        left = self._placing[1].command(state.t, state.q, np.zeros(N_FINGERS, dtype=bool))
        targets = np.array([left.motor_targets[0], right.motor_targets[1]])
        brakes = np.concatenate([left.brakes[:JOINTS_PER_FINGER], right.brakes[JOINTS_PER_FINGER:]])
        return Action(targets, brakes)

    def _place_pose(self, state: ControlState, mode: GaitMode, current: np.ndarray) -> np.ndarray:
        """The left finger's joint angles [rad] whose fingertip touches the estimated object's
        left side at the mode's height, or its bounding box's top-left corner from the mode's
        direction, distal link most downward; ``current`` if none does."""
        q, centres, down = self._poses
        xy = np.asarray(state.object_xy, dtype=float)
        half = self._shape.extent(state.object_theta)
        reach = self._hand.fingertip_radius + mode.place_clearance_mm * MM
        if mode.place_on_corner_deg is not None:
            towards = np.radians(mode.place_on_corner_deg)
            corner = xy + np.array([-half[0], half[1]])
            wanted = corner + reach * np.array([-portable.sin(towards), portable.cos(towards)])
        else:
            wanted = np.array([xy[0] - half[0] - reach, mode.place_left_at_y_mm * MM])
        near = np.flatnonzero(portable.norm(centres - wanted, axis=1) < PLACE_TOL)
        if not len(near):
            return current
        return q[near[np.argmax(down[near])]]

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


def _left_poses(hand: HandDescription) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The left finger's poses on a grid within the joint limits: ``(P, 3)`` joint angles,
    ``(P, 2)`` fingertip centres and ``(P,)`` how far down the distal link points (-sin of
    its heading from the x axis, 1 = straight down)."""
    axis = np.arange(hand.joint_min, hand.joint_max + 1e-9, np.radians(PLACE_GRID_DEG))
    q = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    both = np.concatenate([q, np.zeros_like(q)], axis=1)
    centres = hand.fingertip_centers(both)[:, 0]
    heading = hand.link_angles(both)[:, 0, 2]
    return q, centres, -portable.sin(heading)


def _places(mode: GaitMode) -> bool:
    """Whether ``mode`` places the left fingertip rather than setting its brakes and motor."""
    return mode.place_left_at_y_mm is not None or mode.place_on_corner_deg is not None


def gait_problem(cfg: GaitConfig) -> tuple[str, str] | None:
    """The first thing that keeps ``cfg`` from being played, as (config key, what is wrong),
    or None."""
    if not cfg.phases:
        return "controller.phases", "is empty; the gait needs at least one phase"
    for name, mode in cfg.modes.items():
        if len(mode.brakes) != N_JOINTS or len(mode.motor_targets_rad) != N_FINGERS:
            return (
                f"controller.modes.{name}",
                f"needs {N_JOINTS} brakes and {N_FINGERS} motor targets, has "
                f"{len(mode.brakes)} and {len(mode.motor_targets_rad)}",
            )
        if mode.place_left_at_y_mm is not None and mode.place_on_corner_deg is not None:
            return (
                f"controller.modes.{name}",
                "sets both place_left_at_y_mm and place_on_corner_deg; a mode places the "
                "fingertip one way (set the other to null)",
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
