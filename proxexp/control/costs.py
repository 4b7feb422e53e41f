"""The paper's cost (3) as scalar compiled functions, and MPPI's rollouts costed in one call.

:func:`proxexp.control.mppi.paper_cost`'s batched callables and :func:`_rollout_costs_part` are
both built from :func:`contact_cost` and :func:`goal_cost`, so the cost is written once.
:func:`_rollout_costs_part` runs each rollout through the horizon with the model's compiled
sub-step (:mod:`proxexp.dynamics.substep`) and sums its cost as it goes: one call per MPPI
command instead of a model step, a concatenation and two cost calls per step of the horizon.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from functools import partial

import numpy as np

import proxexp.dynamics.substep as substep
from proxexp.dynamics.layout import CONTACT, MOTOR, OBJ_THETA, OBJ_XY
from proxexp.portable import compiled

_CONTACT, _OBJ, _MOTOR = CONTACT.start, OBJ_XY.start, MOTOR.start


@compiled
def contact_cost(c_contact, contact_left, contact_right):
    """``c1`` per fingertip not in contact (the flags 0 or 1)."""
    return c_contact * (2.0 - (contact_left + contact_right))


@compiled
def goal_cost(c_goal, goal_x, goal_y, height_scale, x, y):
    """``c2`` times the distance of ``(x, y)`` from the goal, its height (y) scaled by
    ``height_scale`` (1: the paper's Euclidean distance, untouched to the last bit)."""
    dx = x - goal_x
    dy = y - goal_y
    if height_scale != 1.0:
        dy = dy * height_scale
    return c_goal * math.sqrt(dx * dx + dy * dy)


@compiled
def contact_costs(c_contact, state, out):
    """:func:`contact_cost` of every row of ``state`` ``(K, 21)`` into ``out`` ``(K,)``."""
    for k in range(state.shape[0]):
        out[k] = contact_cost(c_contact, state[k, _CONTACT], state[k, _CONTACT + 1])


@compiled
def goal_costs(c_goal, goal_x, goal_y, height_scale, state, out):
    """:func:`goal_cost` of every row of ``state`` ``(K, 21)`` into ``out`` ``(K,)``."""
    for k in range(state.shape[0]):
        out[k] = goal_cost(c_goal, goal_x, goal_y, height_scale, state[k, _OBJ], state[k, _OBJ + 1])


@compiled
def motor_paths(c, state, sequences, n_sub, h):
    """``(K, T * n_sub, 2)`` each rollout's motors after each of its sub-steps, from
    ``state``'s under the targets ``sequences`` ``(K, T, 2)``: they follow the targets alone
    (:func:`proxexp.dynamics.substep.motor_step`), as the sub-step moves them."""
    n_rollouts, horizon, nu = sequences.shape
    paths = np.empty((n_rollouts, horizon * n_sub, 2))
    step = c[substep.MOTOR_SPEED] * h
    for k in range(n_rollouts):
        for f in range(2):
            motor = state[_MOTOR + f]
            for t in range(horizon):
                target = substep._clip(
                    sequences[k, t, f], c[substep.MOTOR_MIN], c[substep.MOTOR_MAX]
                )
                for i in range(n_sub):
                    motor = substep.motor_step(motor, target, step)
                    paths[k, t * n_sub + i, f] = motor
    return paths


@compiled
def _precedes(a, b):
    """Does row ``a`` come before row ``b`` (int64 bits, compared in order)?"""
    for i in range(len(a)):
        if a[i] != b[i]:
            return a[i] < b[i]
    return False


@compiled
def sharing_order(modes, paths):
    """The rollouts in the order of their modes' and motor paths' bits: a rollout then
    shares the longest start it shares with any other with the one before it."""
    n = len(modes)
    mode_bits = modes.view(np.int64)
    path_bits = paths.reshape(n, -1).view(np.int64)
    order = np.arange(n)
    for i in range(1, n):
        k = order[i]
        j = i
        while j > 0:
            before = order[j - 1]
            mode_first = _precedes(mode_bits[k], mode_bits[before])
            same_mode = not mode_first and not _precedes(mode_bits[before], mode_bits[k])
            if not (mode_first or (same_mode and _precedes(path_bits[k], path_bits[before]))):
                break
            order[j] = before
            j -= 1
        order[j] = k
    return order


@compiled
def rollout_plan(c, state, sequences, modes, n_sub, h):
    """The order :func:`_rollout_costs_part` runs the rollouts in (:func:`sharing_order`), and
    how many first sub-steps each shares with the one before it in that order (``(K + 1,)``:
    0 for the first, and a 0 after the last)."""
    n_rollouts = sequences.shape[0]
    paths = motor_paths(c, state, sequences, n_sub, h)
    order = sharing_order(modes, paths)
    shares = np.zeros(n_rollouts + 1, dtype=np.int64)
    for p in range(1, n_rollouts):
        shares[p] = _shared_start(modes, paths, order[p], order[p - 1])
    return order, shares


@compiled(inline=True)  # into its two entries, one per contact solve
def _rollout_costs_part(
    c, state, sequences, modes, order, shares, lo, hi, n_sub, h, dt, cost, out, joint
):
    """The paper's cost of the rollouts ``order[lo:hi]`` from ``state`` ``(21,)``, into their
    rows of ``out``.

    Every rollout starts from the one state, and its sub-steps depend on its targets only
    through its motors, which follow the targets alone (:func:`motor_paths`): two rollouts of
    one mode whose motors agree, bit for bit, over their first sub-steps (a target beyond
    what a motor reaches in a sub-step moves it as far as any other does) are in the same
    state after them. So the rollouts run in an order (:func:`rollout_plan`) in which each
    takes the state after the sub-steps it shares with the one before it from that one's
    record, and computes only the rest. Its contacts at the end of a step are those the next
    step's first sub-step starts from, so they are computed once.

    A part's first rollout shares nothing (a shared start is computed again, to the same
    bits) and its last records nothing, so parts cut anywhere in the order run at once on
    their own threads (:mod:`proxexp.parallel`) and give what the part ``0:K`` gives.

    Args:
        c: the model's constants (:func:`proxexp.dynamics.substep.pack`).
        sequences: ``(K, T, 2)`` motor targets; modes: ``(K, 6)`` each rollout's brakes.
        order, shares: :func:`rollout_plan`'s; lo, hi: the part of ``order`` costed.
        n_sub, h, dt: the model's sub-steps per step, their length and the step's [s].
        cost: ``(c_contact, c_goal, goal_x, goal_y, height_scale)``.
        out: ``(K,)`` the costs: the running cost summed over the horizon, then the
            terminal cost added.
    """
    c_contact, c_goal, goal_x, goal_y, height_scale = cost[0], cost[1], cost[2], cost[3], cost[4]
    horizon = sequences.shape[1]
    n_steps = horizon * n_sub
    # The start, the same for every rollout: its joint points and contacts.
    start = substep.rollout_room()
    for f in range(2):
        start[substep.W_MOTOR + f] = state[_MOTOR + f]
        for j in range(3):
            start[substep.W_Q + 2 * j + f] = state[3 * f + j]
    substep.points(c, start)
    turns = c[substep.TURNS] != 0.0
    ox0, oy0 = state[_OBJ], state[_OBJ + 1]
    ot0 = state[OBJ_THETA] if turns else 0.0
    ct0, st0 = (math.cos(ot0), math.sin(ot0)) if turns else (1.0, 0.0)
    for f in range(2):
        depth, nx, ny = substep.tip_contact(c, start, f, ox0, oy0, ct0, st0)
        start[substep.W_PEN + f] = depth
        start[substep.W_NX + f] = nx
        start[substep.W_NY + f] = ny
    # The last rollout's record: its room, pose (x, y, theta, cos and sin of theta) and
    # whether the room's contacts are at that pose after each sub-step, its running cost
    # after each step.
    rooms = np.empty((n_steps, substep.N_ROOM))
    poses = np.empty((n_steps, 5))
    known_after = np.empty(n_steps, dtype=np.bool_)
    totals = np.empty(horizon)
    w = np.empty(substep.N_ROOM)
    # A rollout records only the sub-steps the next one takes (those before them it took
    # itself).
    for p in range(lo, hi):
        k = order[p]
        shared = shares[p] if p > lo else 0
        kept = shares[p + 1] if p + 1 < hi else 0
        if shared == 0:
            substep.copy_slots(w, start, 0, substep.N_ROOM)
            ox, oy, ot, ct, st = ox0, oy0, ot0, ct0, st0
            known = True
        else:
            substep.copy_slots(w, rooms[shared - 1], 0, substep.N_ROOM)
            ox, oy, ot, ct, st = poses[shared - 1]
            known = known_after[shared - 1]
        done = shared // n_sub
        total = totals[done - 1] if done > 0 else 0.0
        for f in range(2):
            for j in range(3):
                w[substep.W_BRAKED + 2 * j + f] = 1.0 if modes[k, 3 * f + j] > 0.5 else 0.0
        # The sub-steps in runs: to the end of a step, where the cost is summed, or one at a
        # time where they are recorded.
        i = shared
        while i < n_steps:
            t = i // n_sub
            for f in range(2):
                if i == t * n_sub:  # a model step starts with no contact's stretch carried
                    w[substep.W_CARRY + f] = 0.0
                w[substep.W_TARGET + f] = substep._clip(
                    sequences[k, t, f], c[substep.MOTOR_MIN], c[substep.MOTOR_MAX]
                )
            last = (t + 1) * n_sub - 1
            stop = i if i < kept else last
            ox, oy, ot, ct, st, known = substep.substeps(
                c, w, ox, oy, ot, ct, st, known, h, stop - i + 1, joint
            )
            if stop == last:
                if not known:
                    for f in range(2):
                        depth, nx, ny = substep.tip_contact(c, w, f, ox, oy, ct, st)
                        w[substep.W_PEN + f] = depth
                        w[substep.W_NX + f] = nx
                        w[substep.W_NY + f] = ny
                    known = True
                tolerance = -c[substep.CONTACT_TOLERANCE]
                total = total + contact_cost(
                    c_contact,
                    1.0 if w[substep.W_PEN] > tolerance else 0.0,
                    1.0 if w[substep.W_PEN + 1] > tolerance else 0.0,
                )
                totals[t] = total
            if stop < kept:
                substep.copy_slots(rooms[stop], w, 0, substep.N_ROOM)
                poses[stop, 0], poses[stop, 1], poses[stop, 2] = ox, oy, ot
                poses[stop, 3], poses[stop, 4] = ct, st
                known_after[stop] = known
            i = stop + 1
        out[k] = total + goal_cost(c_goal, goal_x, goal_y, height_scale, ox, oy)


@compiled(nogil=True)
def _rollout_costs_part_joint(
    c, state, sequences, modes, order, shares, lo, hi, n_sub, h, dt, cost, out
):
    _rollout_costs_part(
        c, state, sequences, modes, order, shares, lo, hi, n_sub, h, dt, cost, out, True
    )


@compiled(nogil=True)
def _rollout_costs_part_sequential(
    c, state, sequences, modes, order, shares, lo, hi, n_sub, h, dt, cost, out
):
    _rollout_costs_part(
        c, state, sequences, modes, order, shares, lo, hi, n_sub, h, dt, cost, out, False
    )


# :func:`_rollout_costs_part` per contact solve (:func:`proxexp.dynamics.substep.joint_solve`).
ROLLOUT_COSTS_PART = {True: _rollout_costs_part_joint, False: _rollout_costs_part_sequential}


def rollout_cost_parts(
    c, state, sequences, modes, order, shares, bounds: Sequence[int], n_sub, h, dt, cost, out
) -> list[Callable[[], None]]:
    """:func:`_rollout_costs_part` of each run ``bounds[i]:bounds[i + 1]`` of ``order``, as
    calls for :func:`proxexp.parallel.run_parts` (the arguments are the part's), compiled for
    the contact solve of the model ``c`` (:data:`ROLLOUT_COSTS_PART`)."""
    kernel = ROLLOUT_COSTS_PART[substep.joint_solve(c)]
    return [
        partial(
            kernel, *(c, state, sequences, modes, order, shares, lo, hi, n_sub, h, dt, cost, out)
        )
        for lo, hi in itertools.pairwise(bounds)
    ]


@compiled
def _shared_start(modes, paths, k, other):
    """How many first sub-steps rollout ``k`` shares with rollout ``other``: none for another
    mode, else those after which their motors still agree bit for bit."""
    for m in range(modes.shape[1]):
        if not substep._same(modes[k, m], modes[other, m]):
            return 0
    shared = 0
    while shared < paths.shape[1] and (
        substep._same(paths[k, shared, 0], paths[other, shared, 0])
        and substep._same(paths[k, shared, 1], paths[other, shared, 1])
    ):
        shared += 1
    return shared
