"""Hybrid MPPI (design §4, paper §III-D): MPPI over motor targets, one braking mode per rollout.

:class:`HybridMPPI` is generic: plain callables for the dynamics and costs, a set of discrete
modes (rows of values appended to the continuous action), so a toy 2-D point mass drives it
in the tests. :class:`HandMPPI` wires it to the hand: the batched model of
:mod:`proxexp.dynamics`, the nine braking configurations (or the subset that
``controller.brake_configs`` lists) and the paper's cost.

One step of :meth:`HybridMPPI.command`:

1. every mode ``c`` keeps a nominal sequence ``U_c`` ``(T, nu)`` (warm-started by shifting
   last step's); ``K_c`` samples ``U_c + eps`` (``eps ~ N(0, sigma^2)``, the first sample of
   each mode noise-free) are clipped to the mode's bounds and rolled out, all ``C * K_c`` in
   one batch;
2. rollout cost ``S = sum_tau running_cost(s_tau) + terminal_cost(s_T)``;
3. per mode, weights ``w = softmax(-(S - min S) / lambda)`` over that mode's rollouts only,
   ``U_c <- sum_k w_k V_k``; the mode's cost is ``sum_k w_k S_k`` (the cost-weighted mean of
   its rollouts' costs);
4. the first call picks the cheapest mode; later calls switch only if the cheapest is at least
   ``switch_threshold`` (25 %) cheaper than the current mode (:func:`select_mode`);
5. returns the first action of the chosen mode's sequence; then all sequences shift by one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import proxexp.control.costs as costs
from proxexp import parallel, portable
from proxexp.config import DynamicsConfig, MPPIConfig, TaskConfig, goal_of
from proxexp.control.brakes import BRAKE_CONFIGS, searched_configs
from proxexp.dynamics.model import MOTOR, HandDynamics, Q
from proxexp.hand import HandDescription
from proxexp.objects import ObjectShape
from proxexp.world.base import Action

MM = 1e-3

Dynamics = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``dynamics(state (K, nx), action (K, nu + nd)) -> next state (K, nx)``."""
RunningCost = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``running_cost(next state (K, nx), action (K, nu + nd)) -> (K,)``."""
TerminalCost = Callable[[np.ndarray], np.ndarray]
"""``terminal_cost(final state (K, nx)) -> (K,)``."""
RolloutCosts = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""``rollout_costs(state (nx,), sequences (K, T, nu), modes (K, nd)) -> costs (K,)``."""
Bounds = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""``bounds(state (nx,)) -> (lo (C, nu), hi (C, nu))``: per-mode action limits."""


def select_mode(costs: np.ndarray, current: int | None, threshold: float) -> int:
    """The paper's switching rule between candidate modes.

    Args:
        costs: ``(C,)`` cost of each mode's candidate sequence.
        current: the mode in use, or None before the first choice.
        threshold: fraction (0.25): switch only if the cheapest mode costs at most
            ``(1 - threshold)`` times the current mode's cost.

    Returns:
        The mode to execute.
    """
    best = int(np.argmin(costs))
    if current is None or best == current:
        return best
    if costs[best] <= (1.0 - threshold) * costs[current]:
        return best
    return int(current)


def per_mode_average(
    costs: np.ndarray, sequences: np.ndarray, lambda_: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MPPI's cost-weighted average, taken separately within each mode.

    Args:
        costs: ``(C, K_c)`` rollout costs, grouped by mode.
        sequences: ``(C, K_c, T, nu)`` the rollouts' continuous action sequences.
        lambda_: MPPI temperature.

    Returns:
        averaged sequences ``(C, T, nu)``, mode costs ``(C,)`` (weighted mean of that mode's
        rollout costs) and weights ``(C, K_c)`` (each row sums to 1).
    """
    shifted = costs - costs.min(axis=1, keepdims=True)
    weights = portable.exp(-shifted / lambda_)
    weights /= weights.sum(axis=1, keepdims=True)
    averaged = (weights[:, :, None, None] * sequences).sum(axis=1)
    return averaged, np.sum(weights * costs, axis=1), weights


class HybridMPPI:
    """MPPI over a continuous action, with a discrete mode held fixed along each rollout.

    Args:
        dynamics: batched model, see :data:`Dynamics`.
        running_cost: see :data:`RunningCost`; summed over the horizon.
        terminal_cost: see :data:`TerminalCost`; added once for the final state.
        modes: ``(C, nd)`` the discrete part of the action per mode (appended after the
            continuous part when calling ``dynamics``); ``nd`` may be 0.
        noise_sigma: ``(nu,)`` standard deviation of the continuous perturbations.
        samples_per_mode: rollouts per mode ``K_c`` (``K = C * K_c``).
        horizon: ``T`` steps.
        lambda_: temperature of the cost weighting.
        rng: the generator every perturbation is drawn from.
        bounds: per-mode action limits from the present state, see :data:`Bounds`; or a pair
            of ``(nu,)`` arrays; None for unbounded.
        switch_threshold: fraction a new mode must undercut the current one by.
        initial_action: ``state (nx,) -> (nu,)``: the nominal sequences' value after
            :meth:`reset` (e.g. "hold the motors where they are"); zeros if None.
        rollout_costs: the rollouts' costs in one call (see :data:`RolloutCosts`), for a
            model and cost compiled together; if None, ``dynamics`` is stepped and the costs
            summed here.
    """

    def __init__(
        self,
        dynamics: Dynamics,
        running_cost: RunningCost,
        terminal_cost: TerminalCost,
        modes: np.ndarray,
        noise_sigma: np.ndarray,
        samples_per_mode: int,
        horizon: int,
        lambda_: float,
        rng: np.random.Generator,
        bounds: Bounds | tuple[np.ndarray, np.ndarray] | None = None,
        switch_threshold: float = 0.25,
        initial_action: Callable[[np.ndarray], np.ndarray] | None = None,
        rollout_costs: RolloutCosts | None = None,
    ) -> None:
        self.dynamics = dynamics
        self.rollout_costs = rollout_costs or self._stepped_costs
        self.running_cost = running_cost
        self.terminal_cost = terminal_cost
        self.modes = np.atleast_2d(np.asarray(modes, dtype=float))
        self.sigma = np.asarray(noise_sigma, dtype=float)
        self.nu = self.sigma.size
        self.n_modes = len(self.modes)
        self.samples = int(samples_per_mode)
        self.horizon = int(horizon)
        self.lambda_ = float(lambda_)
        self.rng = rng
        self.bounds = bounds
        self.switch_threshold = float(switch_threshold)
        self.initial_action = initial_action
        if self.samples < 1 or self.horizon < 1 or self.lambda_ <= 0:
            raise ValueError("samples_per_mode and horizon must be >= 1 and lambda_ > 0")
        # Mode row of every rollout, fixed for the whole horizon: (K, nd).
        self._rollout_modes = np.repeat(self.modes, self.samples, axis=0)
        self.reset()

    @property
    def rollouts(self) -> int:
        """``K``: all rollouts of one step."""
        return self.n_modes * self.samples

    def reset(self) -> None:
        """Forget the nominal sequences and the current mode (a new trial)."""
        self.nominal: np.ndarray | None = None  # (C, T, nu)
        self.mode: int | None = None
        self.mode_costs: np.ndarray | None = None
        self.last_costs: np.ndarray | None = None  # (C, K_c)

    def _limits(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.bounds is None:
            inf = np.full((self.n_modes, self.nu), np.inf)
            return -inf, inf
        lo, hi = self.bounds(state) if callable(self.bounds) else self.bounds
        shape = (self.n_modes, self.nu)
        return np.broadcast_to(lo, shape), np.broadcast_to(hi, shape)

    def rollout(self, state: np.ndarray, sequences: np.ndarray) -> np.ndarray:
        """Costs of action sequences from ``state``.

        Args:
            state: ``(nx,)`` present state.
            sequences: ``(C, K_c, T, nu)`` continuous sequences; rollout ``(c, k)`` uses mode c.

        Returns:
            ``(C, K_c)`` costs.
        """
        n_c, k_c, horizon, _ = sequences.shape
        modes = np.repeat(self.modes[:n_c], k_c, axis=0)
        flat = sequences.reshape(n_c * k_c, horizon, self.nu)
        return self.rollout_costs(np.asarray(state, dtype=float), flat, modes).reshape(n_c, k_c)

    def _stepped_costs(self, state: np.ndarray, sequences: np.ndarray, modes: np.ndarray):
        """:data:`RolloutCosts` by stepping ``dynamics`` over the horizon, all rollouts at once."""
        x = np.repeat(state[None], len(sequences), axis=0)
        cost = np.zeros(len(sequences))
        for t in range(sequences.shape[1]):
            action = np.concatenate([sequences[:, t], modes], axis=1)
            x = self.dynamics(x, action)
            cost += self.running_cost(x, action)
        cost += self.terminal_cost(x)
        return cost

    def command(self, state: np.ndarray) -> tuple[np.ndarray, int]:
        """One MPPI step from ``state``.

        Args:
            state: ``(nx,)`` present state.

        Returns:
            the continuous action ``(nu,)`` to execute now and the index of its mode.
        """
        state = np.asarray(state, dtype=float)
        lo, hi = self._limits(state)
        if self.nominal is None:
            start = np.zeros(self.nu) if self.initial_action is None else self.initial_action(state)
            self.nominal = np.broadcast_to(start, (self.n_modes, self.horizon, self.nu)).copy()
        self.nominal = np.clip(self.nominal, lo[:, None], hi[:, None])
        noise = (
            self.rng.normal(size=(self.n_modes, self.samples, self.horizon, self.nu)) * self.sigma
        )
        noise[:, 0] = 0.0  # each mode's warm-started sequence is always one of its rollouts
        sequences = np.clip(self.nominal[:, None] + noise, lo[:, None, None], hi[:, None, None])
        costs = self.rollout(state, sequences)
        self.nominal, self.mode_costs, _ = per_mode_average(costs, sequences, self.lambda_)
        self.last_costs = costs
        self.mode = select_mode(self.mode_costs, self.mode, self.switch_threshold)
        action = self.nominal[self.mode, 0].copy()
        # Warm start: time moves on by one step for every mode's sequence.
        self.nominal[:, :-1] = self.nominal[:, 1:]
        return action, self.mode


def paper_cost(
    goal_xy: np.ndarray, c_contact: float, c_goal: float, height_weight: float = 1.0
) -> tuple[RunningCost, TerminalCost]:
    """The paper's cost (3): ``c1 * sum_tau I(s_tau) + c2 * |x_goal - x_{t+T}|``.

    Args:
        goal_xy: ``(2,)`` goal position of the object [m].
        c_contact: ``c1``, per fingertip not in contact per step.
        c_goal: ``c2``, per metre of final distance to the goal.
        height_weight: the weight of the squared height error (y) in that distance: 1 is
            the paper's Euclidean distance, 0 the distance across the hand alone (what
            success measures).

    Returns:
        running cost (fingertips not in contact, from the state's contact flags) and
        terminal cost (the weighted distance of the object to the goal), both ``(K,)``.
    """
    goal_x, goal_y = (float(v) for v in goal_xy)
    height_scale = math.sqrt(height_weight)

    def running(state: np.ndarray, action: np.ndarray) -> np.ndarray:
        out = np.empty(len(state))
        costs.contact_costs(float(c_contact), np.ascontiguousarray(state, dtype=float), out)
        return out

    def terminal(state: np.ndarray) -> np.ndarray:
        out = np.empty(len(state))
        state = np.ascontiguousarray(state, dtype=float)
        costs.goal_costs(float(c_goal), goal_x, goal_y, height_scale, state, out)
        return out

    return running, terminal


@dataclass(frozen=True)
class HandCommand:
    """What :meth:`HandMPPI.command` returns.

    Attributes:
        motor_targets: ``(2,)`` [rad].
        brakes: ``(6,)`` bool, True where engaged.
        brake_config: index into :data:`proxexp.control.brakes.BRAKE_CONFIGS`.
        action: the same as a :class:`proxexp.world.Action`.
        mode_costs: ``(9,)`` candidate cost of every braking configuration; NaN for those
            ``controller.brake_configs`` leaves out.
    """

    motor_targets: np.ndarray
    brakes: np.ndarray
    brake_config: int
    action: Action
    mode_costs: np.ndarray


class HandMPPI:
    """The hybrid MPPI controller of the hand, built from the configs.

    Usage by the trial runner, at the controller rate (``cfg.rate_hz``, 5 Hz)::

        ctrl = HandMPPI(hand, shape, task, cfg, rng)   # once per trial
        ctrl.reset()                                   # at first contact
        state = make_state(obs.joint_angles, obs.motor_positions, object_xy,
                           contacts=obs.contacts)      # object_xy: estimate or tracker
        cmd = ctrl.command(state)
        world.step(cmd.action)                         # hold it for 1 / rate_hz

    Args:
        hand: the hand description.
        shape: the object's shape.
        task: object and goal; the goal is ``task.goal_mm`` or the start mirrored in x.
        cfg: rollouts (a multiple of the number of braking configurations searched, which
            share them equally), horizon, lambda, costs, threshold, rate, noise, and those
            configurations (``brake_configs``; all nine if None).
        rng: the generator for the perturbations.
        model: the dynamics model; built from hand, task and ``dynamics`` with the controller
            period if None.
        goal_xy: ``(2,)`` goal [m], overriding the task's.
        dynamics: the ``dynamics`` group (the model's sub-step and friction beliefs).
    """

    def __init__(
        self,
        hand: HandDescription,
        shape: ObjectShape,
        task: TaskConfig,
        cfg: MPPIConfig,
        rng: np.random.Generator,
        model: HandDynamics | None = None,
        goal_xy: np.ndarray | None = None,
        dynamics: DynamicsConfig | None = None,
    ) -> None:
        self.configs = searched_configs(cfg.brake_configs)
        n_modes = len(self.configs)
        if cfg.rollouts % n_modes:
            raise ValueError(f"controller.rollouts={cfg.rollouts} must be a multiple of {n_modes}")
        self.hand = hand
        self.cfg = cfg
        self.period = 1.0 / cfg.rate_hz
        self.model = model or HandDynamics(
            hand, shape, task, dynamics or DynamicsConfig(), dt=self.period
        )
        if goal_xy is None:
            goal_xy = goal_of(task)
        self.goal_xy = np.asarray(goal_xy, dtype=float)
        running, terminal = paper_cost(
            self.goal_xy, cfg.c_contact, cfg.c_goal, cfg.goal_height_weight
        )
        self.mppi = HybridMPPI(
            dynamics=self.model.step,
            running_cost=running,
            terminal_cost=terminal,
            modes=BRAKE_CONFIGS[self.configs].astype(float),
            noise_sigma=np.full(2, cfg.motor_noise_sigma_rad),
            samples_per_mode=cfg.rollouts // n_modes,
            horizon=cfg.horizon,
            lambda_=cfg.lambda_,
            rng=rng,
            bounds=self.motor_bounds,
            switch_threshold=cfg.switch_threshold,
            initial_action=lambda state: state[MOTOR],
            rollout_costs=self._rollout_costs,
        )
        # The cost's numbers as the compiled rollout takes them (costs.rollout_cost_parts).
        self._cost = np.array(
            [
                cfg.c_contact,
                cfg.c_goal,
                *self.goal_xy,
                math.sqrt(cfg.goal_height_weight),
            ],
            dtype=float,
        )

    def _rollout_costs(self, state: np.ndarray, sequences: np.ndarray, modes: np.ndarray):
        """The paper's cost of each rollout, model and cost compiled together (the same
        numbers as stepping ``self.model`` and summing :func:`paper_cost`'s), the rollouts
        shared among the run's threads (:mod:`proxexp.parallel`)."""
        model = self.model
        n_sub, h = model.sub_steps(model.dt)
        out = np.empty(len(sequences))
        c = model.constants
        state = np.ascontiguousarray(state, dtype=float)
        sequences = np.ascontiguousarray(sequences, dtype=float)
        modes = np.ascontiguousarray(modes, dtype=float)
        order, shares = costs.rollout_plan(c, state, sequences, modes, n_sub, h)
        # Each rollout computes the sub-steps it does not share with the one before it; a
        # part starts best where one shares none.
        work = sequences.shape[1] * n_sub - shares[:-1]
        bounds = parallel.cut(work, shares[:-1] == 0, parallel.pieces())
        parallel.run_parts(
            costs.rollout_cost_parts(
                c,
                state,
                sequences,
                modes,
                order,
                shares,
                bounds,
                n_sub,
                h,
                model.dt,
                self._cost,
                out,
            )
        )
        return out

    def motor_bounds(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(C, 2)`` lower and upper motor targets per searched configuration (joint limits)."""
        brakes = BRAKE_CONFIGS[self.configs]
        limits = self.model.motor_limits(np.broadcast_to(state[Q], (len(brakes), 6)), brakes)
        return limits[..., 0], limits[..., 1]

    def reset(self) -> None:
        """Start a new trial: no nominal sequences, no current configuration."""
        self.mppi.reset()

    def command(self, state: np.ndarray) -> HandCommand:
        """One controller step.

        Args:
            state: ``(21,)`` model state (:func:`proxexp.dynamics.make_state`): encoder joint
                angles, motor positions, the object's estimated position, contact flags.

        Returns:
            the motor targets, brakes and configuration to hold until the next call.
        """
        targets, mode = self.mppi.command(state)
        index = int(self.configs[mode])
        brakes = BRAKE_CONFIGS[index].copy()
        mode_costs = np.full(len(BRAKE_CONFIGS), np.nan)
        mode_costs[self.configs] = self.mppi.mode_costs
        return HandCommand(
            motor_targets=targets,
            brakes=brakes,
            brake_config=index,
            action=Action(motor_targets=targets.copy(), brakes=brakes.copy()),
            mode_costs=mode_costs,
        )
