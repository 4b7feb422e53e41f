"""The model's sub-step and step as scalar compiled functions, looped over the batch.

One rollout (or one filter hypothesis) is advanced at a time through all its sub-steps, its
object pose kept in scalars and the rest in one array, its room (:func:`rollout_room`); the
batch functions loop over it. The physics and its order of operations are :mod:`.model`'s
(its docstring describes them): every ``+ - * /`` and ``sqrt`` is the one numpy did, in the
same grouping, and numpy's ``maximum``, ``clip`` and ``sign`` are written out with their
handling of nan and of signed zeros, so a step gives the same bits on every CPU
(:mod:`proxexp.portable`).

The model's numbers come as one float array ``constants`` (:func:`pack`): one array is cheap
for numba to pass on every call, where a tuple of thirty would not be. The object's shape is
its code and sizes (:mod:`proxexp.objects.primitives`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import types
from numba.core.errors import TypingError
from numba.extending import overload

import proxexp.objects.primitives as primitives
from proxexp.dynamics.layout import A_BRAKES, A_MOTOR, CONTACT, MOTOR, OBJ_THETA, OBJ_XY, QDOT
from proxexp.hand.actuation import motor_step
from proxexp.portable import compiled
from proxexp.portable import np_clip as _clip
from proxexp.portable import np_maximum as _maximum
from proxexp.portable import np_sign as _sign
from proxexp.portable import same_bits as _same

# Slots of ``constants`` (see :func:`pack` for what each holds).
MOTOR_SPEED, MOTOR_MIN, MOTOR_MAX = 0, 1, 2
PULLEY, K_TENDON, PRELOAD, DAMPING, BRAKE_HOLD = 3, 4, 5, 6, 7
Q_LO, Q_HI, TIP_RADIUS, K_CONTACT = 8, 9, 10, 11
SUPPORT_FORCE, SUPPORT_TORQUE, TIP_FRICTION, PALM_FRICTION, STICK_FRICTION = 12, 13, 14, 15, 16
PALM_TOLERANCE, PALM_SURFACE, BELOW, LINK_RADIUS = 17, 18, 19, 20
PALM_AX, PALM_AY, PALM_EX, PALM_RADIUS, CONTACT_TOLERANCE = 21, 22, 23, 24, 25
SHAPE_CODE, SIZE_A, SIZE_B, TURNS, TIP_STICK, LINK_REACH, PALM_REACH = 26, 27, 28, 29, 30, 31, 32
ARMS, SPRINGS, TENDON, LENGTHS = 33, 36, 39, 42  # (3,) each, per joint
BASE_X, BASE_Y, FLEX = 45, 47, 49  # (2,) each, per finger
HEADINGS = 51  # (6,): joint j of finger f at HEADINGS + 2 j + f
SPIN_TORQUE, K_TANGENT, JOINT_SOLVE, JOINT_TRAVEL = 57, 58, 59, 60
N_CONSTANTS = 61

_Q, _QDOT, _OBJ, _MOTOR, _CONTACT = 0, QDOT.start, OBJ_XY.start, MOTOR.start, CONTACT.start
_A_MOTOR, _A_BRAKES = A_MOTOR.start, A_BRAKES.start

# Slots of a rollout's room (:func:`rollout_room`), what it carries from one sub-step to the
# next: the joints (joint j of finger f at 2 j + f), motors, joint points (point k of finger f
# at 2 k + f, base first), each link's last heading with its cosine and sine, the fingertips'
# contacts, the clipped motor targets and the brakes (1.0 where engaged). One array, as each
# array a compiled call is passed costs it two atomic reference counts.
W_Q, W_MOTOR, W_PX, W_PY = 0, 6, 8, 16
W_HEADING, W_COS, W_SIN = 24, 30, 36
W_PEN, W_NX, W_NY = 42, 44, 46
W_TARGET, W_BRAKED = 48, 50
# ...and what :func:`joint_substep` works in: per fingertip contact, its contact point's free
# motion along the normal and tangent, its compliance through the finger's free joints (nn,
# nt, tt), its lever from the object's centre, its regime; per joint, its torque without
# contact, its gain h / (damping + h stiffness) and its contact point's motion per radian;
# the object's wrench at rest and its stiffness (3 x 3, row-major); per joint, whether its
# brake slips (the sign of its torque beyond the hold, 0 where it holds or is released); per
# contact, the tangential force its stuck contact carries over from the last piece of a
# sub-step (zero where it is open).
W_VN, W_VT, W_CNN, W_CNT, W_CTT, W_RX, W_RY, W_REGIME = 56, 58, 60, 62, 64, 66, 68, 70
W_TAU, W_GAIN, W_JX, W_JY = 72, 78, 84, 90
W_WRENCH, W_STIFF, W_SLIPPING, W_CARRY = 96, 99, 108, 114
N_ROOM = 116

# The most pieces :func:`joint_substep` cuts a sub-step into.
MAX_SPLITS = 16
# A fingertip contact's regime in :func:`joint_substep`.
OPEN, STICK, SLIP_UP, SLIP_DOWN = 0.0, 1.0, 2.0, 3.0

# An object's position beyond any part of the hand [m].
_OUT_OF_REACH = 1e3


def pack(**values) -> np.ndarray:
    """``(N_CONSTANTS,)`` the model's numbers in their slots, each named as its slot in lower
    case (``motor_speed=...``, ``arms=(3,)``, ``headings=(3, 2)`` joint-major)."""
    constants = np.full(N_CONSTANTS, np.nan)
    for name, value in values.items():
        slot = globals()[name.upper()]
        value = np.asarray(value, dtype=float).ravel()
        constants[slot : slot + len(value)] = value
    if np.isnan(constants).any():
        raise ValueError("a constant of the model was not given")
    return constants


@compiled
def _slip(tau, limit):
    """The part of ``tau`` beyond ``limit``, with its sign (zero within it)."""
    return _sign(tau) * _maximum(abs(tau) - limit, 0.0)


# ------------------------------------------------------------------ geometry
@compiled(refcounts=False)
def points(c, w):
    """The joint points of room ``w``'s joints into its slots.

    The room keeps each link's last heading, its cosine and sine: a braked joint's link keeps
    its heading from one sub-step to the next, and an equal heading (sign of zero included)
    has the same cosine, so it is not computed again.
    """
    for f in range(2):
        x = c[BASE_X + f]
        y = c[BASE_Y + f]
        w[W_PX + f] = x
        w[W_PY + f] = y
        turned = 0.0
        for j in range(3):
            k = 2 * j + f
            turned = w[W_Q + k] if j == 0 else turned + w[W_Q + k]
            heading = turned * c[FLEX + f] + c[HEADINGS + k]
            seen = w[W_HEADING + k]
            if heading != seen or (
                heading == 0.0 and math.copysign(1.0, heading) != math.copysign(1.0, seen)
            ):
                w[W_HEADING + k] = heading
                w[W_COS + k] = math.cos(heading)
                w[W_SIN + k] = math.sin(heading)
            x = x + c[LENGTHS + j] * w[W_COS + k]
            y = y + c[LENGTHS + j] * w[W_SIN + k]
            w[W_PX + k + 2] = x
            w[W_PY + k + 2] = y


@compiled(refcounts=False)
def tip_contact(c, w, f, ox, oy, ct, st):
    """Fingertip ``f``'s penetration of the object at ``(ox, oy)``, turned by ``(ct, st)``
    (its orientation's cosine and sine), and the unit normal (tip -> object)."""
    depth, dx, dy, norm = primitives.disc_penetration(
        int(c[SHAPE_CODE]),
        c[SIZE_A],
        c[SIZE_B],
        w[W_PX + 6 + f],
        w[W_PY + 6 + f],
        c[TIP_RADIUS],
        ox,
        oy,
        ct,
        st,
    )
    return depth, dx / norm, dy / norm


@compiled(refcounts=False)
def push_out_of_rigid(c, w, ox, oy, ct, st):
    """The object pushed out of the deepest of the six links (twice: links meet at joints, and
    two passes settle a corner), then out of the palm: its new ``(x, y)``."""
    code, size_a, size_b = int(c[SHAPE_CODE]), c[SIZE_A], c[SIZE_B]
    reach = c[LINK_REACH]
    for _ in range(2):
        deepest, scale_x, scale_y, norm = 0.0, 0.0, 0.0, 1.0
        unknown = False
        # A link whose ends both lie beyond the object's reach on one side, along x or y,
        # cannot touch it (its depth is below 0, which pushes nothing); most links of most
        # rollouts do. Plain comparisons, false for a nan, which is then computed.
        left, right, below, above = ox - reach, ox + reach, oy - reach, oy + reach
        # Joint-major order, as the first of equally deep links is the one that pushes.
        for k in range(6):
            ax, ay = w[W_PX + k], w[W_PY + k]
            bx, by = w[W_PX + k + 2], w[W_PY + k + 2]
            if (
                (ax < left and bx < left)
                or (ax > right and bx > right)
                or (ay < below and by < below)
                or (ay > above and by > above)
            ):
                continue
            depth, dx, dy, dist = primitives.capsule_penetration(
                code, size_a, size_b, ax, ay, bx - ax, by - ay, c[LINK_RADIUS], ox, oy, ct, st
            )
            depth = _maximum(depth, 0.0)
            if depth != depth:
                unknown = True
            elif depth > deepest:
                deepest, scale_x, scale_y, norm = depth, dx, dy, dist
        if unknown or not deepest > 0.0:
            break
        scale = deepest / norm
        ox = ox + scale * scale_x
        oy = oy + scale * scale_y
    # The palm's upper surface is y = palm_surface between the bases (a capsule below it).
    # An object beyond its reach, or not in it, would be moved by a zero, which changes
    # nothing but a zero coordinate's sign: hand=opposed holds the object off the palm.
    beside = ox != 0.0 and oy != 0.0
    if beside and abs(oy - c[PALM_AY]) > c[PALM_REACH]:
        return ox, oy
    depth, dx, dy, norm = primitives.floor_penetration(
        code, size_a, size_b, c[PALM_AX], c[PALM_AY], c[PALM_EX], c[PALM_RADIUS], ox, oy, ct, st
    )
    depth = _maximum(depth, 0.0)
    if beside and depth == 0.0:
        return ox, oy
    return ox + depth * dx / norm, oy + depth * dy / norm


@compiled(inline=True)
def _tendon(c, w, f):
    """Finger ``f``'s tendon tension in room ``w`` and 1.0 where it is taut (else 0.0)."""
    # The tendon's excursion sums the joints in order.
    excursion = w[W_Q + f] * c[ARMS] + w[W_Q + 2 + f] * c[ARMS + 1] + w[W_Q + 4 + f] * c[ARMS + 2]
    stretch = c[PULLEY] * w[W_MOTOR + f] - excursion
    return c[K_TENDON] * _maximum(stretch, 0.0), 1.0 if stretch > 0.0 else 0.0


# ------------------------------------------------------------------ dynamics
@compiled
def held(pen0, pen1, nx0, ny0, nx1, ny1, force0, force1, fx, fy, stick_friction):
    """Can the two fingertips' friction balance the net push ``(fx, fy)``?

    The tangential forces ``f0, f1`` along the contacts' tangents ``t = (-ny, nx)`` that
    cancel the push must lie within each fingertip's friction, ``stick_friction`` times its
    push ``force``. One touching fingertip, or two whose tangents are parallel, cannot balance
    a push along the normal.
    """
    tx0, ty0, tx1, ty1 = -ny0, nx0, -ny1, nx1
    det = tx0 * ty1 - ty0 * tx1
    solvable = abs(det) > 1e-9
    det = det if solvable else 1.0
    f0 = (fy * tx1 - fx * ty1) / det
    f1 = (fx * ty0 - fy * tx0) / det
    return (
        pen0 > 0.0
        and pen1 > 0.0
        and solvable
        and abs(f0) <= stick_friction * force0
        and abs(f1) <= stick_friction * force1
    )


@compiled
def slide_and_turn(c, w, ox, oy, ot, ct, st, fx, fy, resist, palm_load):
    """Move an object that can turn: ``(x, y, theta)`` after the fingertips' push.

    Quasi-static pushing on an ellipsoidal limit surface (:mod:`.model`): a wrench beyond
    ``(resist, support_torque + palm_load * half-width)`` moves the object along the surface's
    normal until the contacts' wrench, relaxed by the motion, is back on it: the fingertips'
    contacts are room ``w``'s, ``(ct, st)`` the cosine and sine of ``ot``.
    """
    k_contact = c[K_CONTACT]
    pen0, pen1 = w[W_PEN], w[W_PEN + 1]
    nx0, nx1, ny0, ny1 = w[W_NX], w[W_NX + 1], w[W_NY], w[W_NY + 1]
    # Levers of the contact normals about the centre: the torque per unit push.
    rx0 = w[W_PX + 6] + c[TIP_RADIUS] * nx0 - ox
    ry0 = w[W_PY + 6] + c[TIP_RADIUS] * ny0 - oy
    rx1 = w[W_PX + 7] + c[TIP_RADIUS] * nx1 - ox
    ry1 = w[W_PY + 7] + c[TIP_RADIUS] * ny1 - oy
    lever0 = rx0 * ny0 - ry0 * nx0
    lever1 = rx1 * ny1 - ry1 * nx1
    torque = k_contact * _maximum(pen0, 0.0) * lever0 + k_contact * _maximum(pen1, 0.0) * lever1
    f_max = _maximum(resist, 1e-9)
    pivot = primitives.support(int(c[SHAPE_CODE]), c[SIZE_A], c[SIZE_B], 1.0, 0.0, ct, st)
    t_max = _maximum(c[SUPPORT_TORQUE] + palm_load * pivot, 1e-12)
    turn = torque / t_max
    g = math.sqrt((fx * fx + fy * fy) / (f_max * f_max) + turn * turn)
    dx, dy, dt = fx / (f_max * f_max), fy / (f_max * f_max), torque / (t_max * t_max)
    jd0 = nx0 * dx + ny0 * dy + lever0 * dt
    jd1 = nx1 * dx + ny1 * dy + lever1 * dt
    touching0 = 1.0 if pen0 > 0.0 else 0.0
    touching1 = 1.0 if pen1 > 0.0 else 0.0
    relax = k_contact * (touching0 * jd0 * jd0 + touching1 * jd1 * jd1) / _maximum(g, 1e-12)
    s = _maximum(g - 1.0, 0.0) / _maximum(relax, 1e-12)
    return ox + s * dx, oy + s * dy, ot + s * dt


@compiled(refcounts=False)
def substep(c, w, ox, oy, ot, ct, st, known, h):
    """Advance one rollout, its room ``w`` (:func:`rollout_room`), by ``h`` s: its joints
    and motors in place, the object's pose ``(x, y, theta)``, the cosine and sine of theta
    ``(ct, st)`` and whether the room's contacts are those at that pose returned.

    The room's joint points are those of its joints on entry (:func:`points`) and of the new
    joints on return; its contacts are at the entry's joints and pose if ``known`` (an object
    that did not move is where the last sub-step found its contacts).

    It runs for every sub-step of every rollout, so it is compiled without reference counts
    (:func:`~proxexp.portable.compiled`), as are the joint solve's parts: each is compiled
    once and called, where compiled into each caller they made a first run's compiling take
    three times as long for no gain in speed. Its callers call :func:`substeps`.
    """
    k_contact = c[K_CONTACT]
    tip_stick = c[TIP_STICK] != 0.0
    turned = False  # has any joint moved (else the joint points stay)
    step = c[MOTOR_SPEED] * h
    for f in range(2):
        w[W_MOTOR + f] = motor_step(w[W_MOTOR + f], w[W_TARGET + f], step)

    for f in range(2):
        if known:
            depth, tnx, tny = w[W_PEN + f], w[W_NX + f], w[W_NY + f]
        else:
            depth, tnx, tny = tip_contact(c, w, f, ox, oy, ct, st)
        touching = 1.0 if depth > 0.0 else 0.0
        force = k_contact * _maximum(depth, 0.0)  # on the object, along n
        # Contact point on the PDMS surface; the force on the finger is -force * n.
        cx = w[W_PX + 6 + f] + c[TIP_RADIUS] * tnx
        cy = w[W_PY + 6 + f] + c[TIP_RADIUS] * tny
        tension, taut = _tendon(c, w, f)
        for j in range(3):
            k = 2 * j + f
            # Flexion torque per unit push at the joint: lever (contact - joint) x n.
            arm_x = cx - w[W_PX + k]
            arm_y = cy - w[W_PY + k]
            moment = (arm_x * tny - arm_y * tnx) * c[FLEX + f]
            before = w[W_Q + k]
            tau = c[ARMS + j] * tension - c[SPRINGS + j] * before - c[PRELOAD] - force * moment
            stiffness = (c[SPRINGS + j] + c[TENDON + j] * taut) + (
                k_contact * moment * moment * touching
            )
            if tip_stick:
                # The friction resists the joint up to the friction times the push times the
                # tangent's lever, (c - p) x t with t = (-ny, nx); the object feels no reaction.
                tau = _slip(tau, c[STICK_FRICTION] * force * abs(arm_x * tnx + arm_y * tny))
            braked = w[W_BRAKED + k] != 0.0
            if braked:
                tau = _slip(tau, c[BRAKE_HOLD])
            if braked and tau == 0.0 and before != 0.0:
                # The brake holds: the step below would add a zero (of either sign).
                after = _clip(before, c[Q_LO], c[Q_HI])
            else:
                after = _clip(before + h * tau / (c[DAMPING] + h * stiffness), c[Q_LO], c[Q_HI])
            w[W_Q + k] = after
            turned = turned or not _same(after, before)

    # The fingers have moved: push the object by the force in excess of support friction.
    if turned:
        points(c, w)
    # The fingers as int64, not literals, for which numba would compile tip_contact again.
    pen0, nx0, ny0 = tip_contact(c, w, np.int64(0), ox, oy, ct, st)
    pen1, nx1, ny1 = tip_contact(c, w, np.int64(1), ox, oy, ct, st)
    w[W_PEN], w[W_NX], w[W_NY] = pen0, nx0, ny0
    w[W_PEN + 1], w[W_NX + 1], w[W_NY + 1] = pen1, nx1, ny1
    pose_x, pose_y, pose_t = ox, oy, ot
    force0 = k_contact * _maximum(pen0, 0.0)
    force1 = k_contact * _maximum(pen1, 0.0)
    fx = force0 * nx0 + force1 * nx1
    fy = force0 * ny0 + force1 * ny1
    # An object resting on the palm and pushed into it: the palm carries the push's normal
    # part, and its Coulomb friction resists the object sliding along it.
    turns = c[TURNS] != 0.0
    if turns:
        below = primitives.support(int(c[SHAPE_CODE]), c[SIZE_A], c[SIZE_B], 0.0, -1.0, ct, st)
    else:
        below = c[BELOW]
    on_palm = oy - c[PALM_SURFACE] <= below + c[PALM_TOLERANCE]
    palm_load = _maximum(-fy, 0.0) if on_palm else 0.0
    fy = fy + palm_load
    idle = pen0 <= 0.0 and pen1 <= 0.0 and fx == 0.0 and fy == 0.0
    if idle:
        # Neither fingertip touches: the push is a zero (of either sign), and the lines below
        # come to these: its length 1e-12, its direction a zero, no stiffness along it (the
        # bound 1e-9 of either zero's) and no slide.
        fmag, ux, uy, k_dir = 1e-12, fx / 1e-12, fy / 1e-12, 0.0
        resist = c[SUPPORT_FORCE] + c[TIP_FRICTION] * 0.0 + c[PALM_FRICTION] * palm_load
    else:
        fmag = _maximum(math.sqrt(fx * fx + fy * fy), 1e-12)
        ux, uy = fx / fmag, fy / fmag
        # Stiffness of the contacts along the push, and the fingertips' friction against the
        # object sliding across them (the tangential part of the motion at each contact).
        align0 = nx0 * ux + ny0 * uy
        align1 = nx1 * ux + ny1 * uy
        along0 = (1.0 if pen0 > 0.0 else 0.0) * align0 * align0
        along1 = (1.0 if pen1 > 0.0 else 0.0) * align1 * align1
        k_dir = k_contact * (along0 + along1)
        slide0 = math.sqrt(_maximum(1.0 - align0 * align0, 0.0)) * force0
        slide1 = math.sqrt(_maximum(1.0 - align1 * align1, 0.0)) * force1
        resist = (
            c[SUPPORT_FORCE] + c[TIP_FRICTION] * (slide0 + slide1) + c[PALM_FRICTION] * palm_load
        )
    if turns:
        ox, oy, ot = slide_and_turn(c, w, ox, oy, ot, ct, st, fx, fy, resist, palm_load)
        if not _same(ot, pose_t):
            ct, st = math.cos(ot), math.sin(ot)
    else:
        move = _maximum(fmag - resist, 0.0) / _maximum(k_dir, 1e-9)
        # Untouched fingertips hold nothing (held asks both to touch).
        if (
            tip_stick
            and not idle
            and held(pen0, pen1, nx0, ny0, nx1, ny1, force0, force1, fx, fy, c[STICK_FRICTION])
        ):
            move = 0.0
        ox = ox + move * ux
        oy = oy + move * uy
    ox, oy = push_out_of_rigid(c, w, ox, oy, ct, st)
    known = _same(ox, pose_x) and _same(oy, pose_y) and _same(ot, pose_t)
    return ox, oy, ot, ct, st, known


# ------------------------------------------------------------------ the joint contact solve
@compiled(inline=True)
def _contact_force(c, w, i, ux, uy, ut):
    """Fingertip contact ``i``'s regime and its normal and tangential force on the object
    ``(regime, fn, ft)`` when the object moves by ``(ux, uy, ut)`` in this sub-step."""
    nx, ny = w[W_NX + i], w[W_NY + i]
    rx, ry = w[W_RX + i], w[W_RY + i]
    # The object's contact point moves by (ux - ut ry, uy + ut rx); along n and t = (-ny, nx):
    along_n = nx * ux + ny * uy + (rx * ny - ry * nx) * ut
    along_t = -ny * ux + nx * uy + (rx * nx + ry * ny) * ut
    depth = w[W_PEN + i] + (w[W_VN + i] - along_n)
    slide = w[W_VT + i] - along_t + w[W_CARRY + i] / c[K_TANGENT]
    if not depth > 0.0:
        return OPEN, 0.0, 0.0
    m00 = 1.0 / c[K_CONTACT] + w[W_CNN + i]
    m01 = w[W_CNT + i]
    m11 = 1.0 / c[K_TANGENT] + w[W_CTT + i]
    det = m00 * m11 - m01 * m01
    fn = (m11 * depth - m01 * slide) / det
    ft = (m00 * slide - m01 * depth) / det
    mu = c[STICK_FRICTION]
    if fn > 0.0 and abs(ft) <= mu * fn:
        return STICK, fn, ft
    up = ft > 0.0 or (ft == 0.0 and slide >= 0.0)
    sigma = 1.0 if up else -1.0
    den = m00 + sigma * mu * m01
    if not den > 0.5 * m00:
        # The friction on the finger would drive it into the object about as fast as the
        # normal force pushes it out (a wedge): the finger jams, and the contact holds.
        return (STICK, fn, ft) if fn > 0.0 else (OPEN, 0.0, 0.0)
    fn = depth / den
    if not fn > 0.0:
        return OPEN, 0.0, 0.0
    return (SLIP_UP if up else SLIP_DOWN), fn, sigma * mu * fn


@compiled(refcounts=False)
def _assemble(c, w):
    """The object's wrench ``(fx, fy, torque)`` with it at rest and its stiffness (the
    wrench's loss per unit motion), from the contacts in their room's regimes."""
    for a in range(3):
        w[W_WRENCH + a] = 0.0
    for a in range(9):
        w[W_STIFF + a] = 0.0
    mu = c[STICK_FRICTION]
    for i in range(2):
        regime = w[W_REGIME + i]
        if regime == OPEN:
            continue
        nx, ny = w[W_NX + i], w[W_NY + i]
        rx, ry = w[W_RX + i], w[W_RY + i]
        gn = (nx, ny, rx * ny - ry * nx)  # the wrench of a unit normal force, and its motion
        gt = (-ny, nx, rx * nx + ry * ny)  # ...of a unit tangential force
        depth = w[W_PEN + i] + w[W_VN + i]
        slide = w[W_VT + i] + w[W_CARRY + i] / c[K_TANGENT]
        m00 = 1.0 / c[K_CONTACT] + w[W_CNN + i]
        m01 = w[W_CNT + i]
        m11 = 1.0 / c[K_TANGENT] + w[W_CTT + i]
        if regime == STICK:
            det = m00 * m11 - m01 * m01
            i00, i01, i11 = m11 / det, -m01 / det, m00 / det
            fn = i00 * depth + i01 * slide
            ft = i01 * depth + i11 * slide
            for a in range(3):
                w[W_WRENCH + a] += gn[a] * fn + gt[a] * ft
                for b in range(3):
                    w[W_STIFF + 3 * a + b] += gn[a] * (i00 * gn[b] + i01 * gt[b]) + gt[a] * (
                        i01 * gn[b] + i11 * gt[b]
                    )
        else:
            # Sliding: the friction at the cone's edge, which follows the normal force.
            sigma = mu if regime == SLIP_UP else -mu
            den = m00 + sigma * m01
            for a in range(3):
                pushed = gn[a] + sigma * gt[a]
                w[W_WRENCH + a] += pushed * depth / den
                for b in range(3):
                    w[W_STIFF + 3 * a + b] += pushed * gn[b] / den


@compiled(inline=True)
def _relaxed(w, scale, f2, t2):
    """``v = (scale K + M^2)^-1 W`` for the room's wrench ``W`` and stiffness ``K``, ``M`` the
    limit surface's axes ``(f, f, t)`` (``f2, t2`` their squares), and the support's
    dissipation ``|M v|`` at it: ``(vx, vy, vt, dissipation)``."""
    k = W_STIFF
    a00, a01, a02 = scale * w[k] + f2, scale * w[k + 1], scale * w[k + 2]
    a10, a11, a12 = scale * w[k + 3], scale * w[k + 4] + f2, scale * w[k + 5]
    a20, a21, a22 = scale * w[k + 6], scale * w[k + 7], scale * w[k + 8] + t2
    wx, wy, wt = w[W_WRENCH], w[W_WRENCH + 1], w[W_WRENCH + 2]
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    vx = (c00 * wx + (a02 * a21 - a01 * a22) * wy + (a01 * a12 - a02 * a11) * wt) / det
    vy = (c01 * wx + (a00 * a22 - a02 * a20) * wy + (a02 * a10 - a00 * a12) * wt) / det
    vt = (c02 * wx + (a01 * a20 - a00 * a21) * wy + (a00 * a11 - a01 * a10) * wt) / det
    return vx, vy, vt, math.sqrt(f2 * (vx * vx + vy * vy) + t2 * vt * vt)


@compiled(refcounts=False)
def _object_motion(w, f_max, t_max):
    """How the object moves ``(ux, uy, ut)`` under the room's wrench ``W`` and stiffness ``K``.

    The support's friction is an ellipsoidal limit surface with axes ``M = (f_max, f_max,
    t_max)``: a wrench within it leaves the object at rest. Beyond it the object moves by the
    ``u`` at which the contacts' relaxed wrench ``W - K u`` lies on the surface, at the
    point whose normal is ``u`` (maximal dissipation): ``K u + M^2 u / |M u| = W``. With
    ``u = s v``, ``(s K + M^2) v = W`` and ``|M v| = 1``: ``|M v|`` falls from ``|W|`` (in
    the surface's measure) at ``s = 0`` as ``s`` grows, and ``s`` is found by bracketing and
    regula falsi (Illinois).
    """
    wx, wy, wt = w[W_WRENCH], w[W_WRENCH + 1], w[W_WRENCH + 2]
    f2, t2 = f_max * f_max, t_max * t_max
    outside = (wx * wx + wy * wy) / f2 + wt * wt / t2
    if not outside > 1.0:
        return 0.0, 0.0, 0.0
    # A first bracket: the scale at which the contacts' stiffness matches the surface's.
    lo, g_lo = 0.0, math.sqrt(outside) - 1.0
    hi = f2 / _maximum(w[W_STIFF] + w[W_STIFF + 4], 1e-9)
    vx, vy, vt, dissipation = _relaxed(w, hi, f2, t2)
    g_hi = dissipation - 1.0
    if not math.isfinite(g_hi):
        return 0.0, 0.0, 0.0
    for _ in range(24):
        if not g_hi > 0.0:
            break
        bx, by, bt, b_diss = _relaxed(w, 4.0 * hi, f2, t2)
        if not math.isfinite(b_diss):  # the system is singular there
            break
        lo, g_lo = hi, g_hi
        hi, vx, vy, vt, g_hi = 4.0 * hi, bx, by, bt, b_diss - 1.0
    if g_hi > 0.0:
        # Nothing stiff resists the push in some direction (a sliding contact's friction
        # along it): the object slides as far as the bracket, which the reach then bounds.
        return hi * vx, hi * vy, hi * vt
    scale, side = hi, 0
    for _ in range(30):
        if not g_lo > g_hi:
            break
        scale = (lo * g_hi - hi * g_lo) / (g_hi - g_lo)
        vx, vy, vt, dissipation = _relaxed(w, scale, f2, t2)
        g = dissipation - 1.0
        if abs(g) <= 1e-6 or g != g:
            break
        if g > 0.0:
            lo, g_lo = scale, g
            if side == 1:
                g_hi = 0.5 * g_hi
            side = 1
        else:
            hi, g_hi = scale, g
            if side == -1:
                g_lo = 0.5 * g_lo
            side = -1
    if not math.isfinite(scale * dissipation):
        return 0.0, 0.0, 0.0
    return scale * vx, scale * vy, scale * vt


@compiled(inline=True)
def _within_reach(w, ux, uy, ut):
    """The object's motion scaled down to what its touching fingertips can move it by in the
    sub-step: no farther than their contact points' free motion and depth (a sliding contact
    is linearised along its normal only, and would let a push carry the object on)."""
    reach, lever = 0.0, 0.0
    for i in range(2):
        if w[W_REGIME + i] == OPEN:
            continue
        move = abs(w[W_VN + i]) + abs(w[W_VT + i]) + _maximum(w[W_PEN + i], 0.0)
        reach = _maximum(reach, move)
        lever = _maximum(lever, math.sqrt(w[W_RX + i] ** 2 + w[W_RY + i] ** 2))
    travel = math.sqrt(ux * ux + uy * uy) + abs(ut) * lever
    if not math.isfinite(travel):
        return 0.0, 0.0, 0.0
    if travel > reach:
        scale = reach / travel
        return ux * scale, uy * scale, ut * scale
    return ux, uy, ut


@compiled(inline=True)
def _moment(w, k, f, fn, ft):
    """Joint ``k``'s torque from fingertip ``f``'s contact force ``(fn, ft)`` on the object
    (its finger feels the opposite: the torque opposing it)."""
    nx, ny = w[W_NX + f], w[W_NY + f]
    return w[W_JX + k] * (fn * nx - ft * ny) + w[W_JY + k] * (fn * ny + ft * nx)


@compiled(inline=True)
def _finger_motion(c, w, f):
    """Fingertip ``f``'s contact point's free motion along its normal and tangent, and its
    compliance there, through the joints that move: the released ones and the braked ones
    that slip (with the torque beyond their hold)."""
    nx, ny = w[W_NX + f], w[W_NY + f]
    vn, vt, cnn, cnt, ctt = 0.0, 0.0, 0.0, 0.0, 0.0
    for j in range(3):
        k = 2 * j + f
        braked = w[W_BRAKED + k] != 0.0
        slipping = w[W_SLIPPING + k]
        if braked and slipping == 0.0:
            continue
        tau = w[W_TAU + k] - slipping * c[BRAKE_HOLD] if braked else w[W_TAU + k]
        gain = w[W_GAIN + k]
        jn = w[W_JX + k] * nx + w[W_JY + k] * ny
        jt = -w[W_JX + k] * ny + w[W_JY + k] * nx
        vn += jn * gain * tau
        vt += jt * gain * tau
        cnn += gain * jn * jn
        cnt += gain * jn * jt
        ctt += gain * jt * jt
    w[W_VN + f], w[W_VT + f] = vn, vt
    w[W_CNN + f], w[W_CNT + f], w[W_CTT + f] = cnn, cnt, ctt


@compiled(refcounts=False)
def _prepare(c, w, ox, oy, ct, st, h):
    """Each fingertip's contact with the object at ``(ox, oy)`` and its contact point's free
    motion and compliance over ``h`` (:func:`_finger_motion`), into the room; returns the
    longest free travel of a fingertip that can reach the object in it."""
    for f in range(2):
        depth, nx, ny = tip_contact(c, w, f, ox, oy, ct, st)
        w[W_PEN + f], w[W_NX + f], w[W_NY + f] = depth, nx, ny
        cx = w[W_PX + 6 + f] + c[TIP_RADIUS] * nx
        cy = w[W_PY + 6 + f] + c[TIP_RADIUS] * ny
        w[W_RX + f] = cx - ox
        w[W_RY + f] = cy - oy
        tension, taut = _tendon(c, w, f)
        for j in range(3):
            k = 2 * j + f
            # The contact point's motion per radian of joint k: flex * (c - p) rotated by 90 deg.
            w[W_JX + k] = -(cy - w[W_PY + k]) * c[FLEX + f]
            w[W_JY + k] = (cx - w[W_PX + k]) * c[FLEX + f]
            tau = c[ARMS + j] * tension - c[SPRINGS + j] * w[W_Q + k] - c[PRELOAD]
            w[W_TAU + k] = tau
            w[W_GAIN + k] = h / (c[DAMPING] + h * (c[SPRINGS + j] + c[TENDON + j] * taut))
            w[W_SLIPPING + k] = _sign(_slip(tau, c[BRAKE_HOLD])) if w[W_BRAKED + k] != 0.0 else 0.0
        _finger_motion(c, w, f)

    travel = 0.0
    for f in range(2):
        move = math.sqrt(w[W_VN + f] ** 2 + w[W_VT + f] ** 2)
        if w[W_PEN + f] + move > 0.0:
            travel = _maximum(travel, move)
    return travel


@compiled(refcounts=False)
def joint_substep(c, w, ox, oy, ot, ct, st, known, h):
    """:func:`substep` with the fingertips' contacts and the object solved together.

    The contact problem, quasi-static over the sub-step and linearised at its start: the
    unknowns are each fingertip contact's normal and tangential force and the object's
    motion ``(x, y, theta)``. A finger's free joints follow their torque (tendon, springs,
    preload, and the contact force's moment) through the joint damping, integrated
    semi-implicitly in their own stiffness, so each contact point moves by its free motion
    less its compliance times the force on it. Each contact is a penalty spring along the
    normal (``k_contact``) and a stiff spring along the tangent (``k_tangent``, a
    regularisation of sticking, whose stretch a stuck contact keeps) with Coulomb friction at
    ``stick_friction``: it sticks
    where the tangential force lies within the cone and slides at the cone's edge
    otherwise, dragging the object along the fingertip's motion. The object meets the
    support's friction as an ellipsoidal limit surface (force and the footprint's torque,
    plus the palm's where pressed onto it): a wrench within it leaves the object at rest,
    beyond it the object slides and turns until the contacts' wrench is back on it.

    It is solved per rollout, a small complementarity problem by active sets: each contact's
    regime (open, stuck, sliding either way) and each braked joint's (holding, slipping
    either way) is fixed, which makes the contacts' wrench on the object linear in its
    motion; the object's motion then solves the maximal-dissipation condition on the limit
    surface (:func:`_object_motion`); the regimes are decided again at that motion, up to
    six times (a slide the motion reverses sticks); the joints then move under the final
    forces. A fingertip that would travel more than ``joint_travel`` in the sub-step is
    followed in as many shorter ones (at most :data:`MAX_SPLITS`), each linearised at its
    start. Where the friction on a finger
    would drive it into the object (a wedge) the finger jams and the contact holds.

    Not modelled: the links and the palm in the joint solve (the object is pushed out of
    them afterwards, as rigid bodies, and the palm's friction takes the push pressing the
    object onto it), a sliding contact's friction bounding the object's motion (the motion
    is limited to what the touching fingertips can move it by, :func:`_within_reach`), a
    stuck contact's stretch from one model step to the next (it is carried from piece to
    piece and sub-step to sub-step of a step, and starts from none at a step's start), a
    cylinder's turn beyond the sub-step (its orientation is not tracked), finger-finger
    contact.
    """
    # A fingertip that would travel far in the sub-step is followed in shorter ones: the
    # contact is linearised at each one's start.
    travel = _prepare(c, w, ox, oy, ct, st, h)
    splits = 1
    if travel > c[JOINT_TRAVEL]:
        splits = min(int(math.ceil(travel / c[JOINT_TRAVEL])), MAX_SPLITS)
    for _ in range(splits):
        ox, oy, ot, ct, st = _joint_part(c, w, ox, oy, ot, ct, st, h / splits)
    return ox, oy, ot, ct, st, False


@compiled(refcounts=False)
def _joint_part(c, w, ox, oy, ot, ct, st, h):
    """:func:`joint_substep`'s step of ``h``, its fingertips followed in one."""
    step = c[MOTOR_SPEED] * h
    for f in range(2):
        w[W_MOTOR + f] = motor_step(w[W_MOTOR + f], w[W_TARGET + f], step)
    _prepare(c, w, ox, oy, ct, st, h)

    # The palm carries a push pressing the object resting on it onto it, and adds its friction.
    if c[TURNS] != 0.0:
        below = primitives.support(int(c[SHAPE_CODE]), c[SIZE_A], c[SIZE_B], 0.0, -1.0, ct, st)
    else:
        below = c[BELOW]
    on_palm = oy - c[PALM_SURFACE] <= below + c[PALM_TOLERANCE]
    pivot = primitives.support(int(c[SHAPE_CODE]), c[SIZE_A], c[SIZE_B], 1.0, 0.0, ct, st)

    ux, uy, ut = 0.0, 0.0, 0.0
    for i in range(2):
        w[W_REGIME + i] = _contact_force(c, w, i, ux, uy, ut)[0]
    for _ in range(6):
        _assemble(c, w)
        palm_load = _maximum(-w[W_WRENCH + 1], 0.0) if on_palm else 0.0
        w[W_WRENCH + 1] += palm_load
        f_max = _maximum(c[SUPPORT_FORCE] + c[PALM_FRICTION] * palm_load, 1e-9)
        t_max = _maximum(c[SPIN_TORQUE] + palm_load * pivot, 1e-12)
        ux, uy, ut = _object_motion(w, f_max, t_max)
        if on_palm and uy < 0.0:
            uy = 0.0
        ux, uy, ut = _within_reach(w, ux, uy, ut)
        changed = False
        for i in range(2):
            regime, fn, ft = _contact_force(c, w, i, ux, uy, ut)
            was = w[W_REGIME + i]
            if (was == SLIP_UP and regime == SLIP_DOWN) or (was == SLIP_DOWN and regime == SLIP_UP):
                # The motion solved for one way of sliding reverses it: the slide passes
                # through rest, and the contact sticks.
                regime = STICK
            if regime != w[W_REGIME + i]:
                w[W_REGIME + i] = regime
                changed = True
            # A brake slips where the contact's moment and its finger's torque beat its hold.
            moved = False
            for j in range(3):
                k = 2 * j + i
                if w[W_BRAKED + k] == 0.0:
                    continue
                tau = w[W_TAU + k] - _moment(w, k, i, fn, ft)
                slipping = _sign(_slip(tau, c[BRAKE_HOLD]))
                if slipping != w[W_SLIPPING + k]:
                    w[W_SLIPPING + k] = slipping
                    moved = True
            if moved:
                _finger_motion(c, w, i)
                changed = True
        if not changed:
            break

    turned = False
    for f in range(2):
        regime, fn, ft = _contact_force(c, w, f, ux, uy, ut)
        # The tangent's spring keeps its stretch into the next piece, as a stuck contact does.
        w[W_CARRY + f] = ft if regime != OPEN else 0.0
        for j in range(3):
            k = 2 * j + f
            before = w[W_Q + k]
            tau = w[W_TAU + k] - _moment(w, k, f, fn, ft)
            braked = w[W_BRAKED + k] != 0.0
            if braked:
                tau = _slip(tau, c[BRAKE_HOLD])
            if braked and tau == 0.0:
                after = _clip(before, c[Q_LO], c[Q_HI])
            else:
                after = _clip(before + w[W_GAIN + k] * tau, c[Q_LO], c[Q_HI])
            w[W_Q + k] = after
            turned = turned or not _same(after, before)
    if turned:
        points(c, w)
    ox = ox + ux
    oy = oy + uy
    if c[TURNS] != 0.0 and ut != 0.0:
        ot = ot + ut
        ct, st = math.cos(ot), math.sin(ot)
    ox, oy = push_out_of_rigid(c, w, ox, oy, ct, st)
    return ox, oy, ot, ct, st


def contact_substep(c, w, ox, oy, ot, ct, st, known, h, joint):
    """One sub-step with the contact solve ``joint`` names, a literal of the compiled caller's:
    :func:`joint_substep` for True, :func:`substep` (the sequential solve) for False.

    The choice is made when the caller is compiled, so a kernel compiles the one solve it
    runs and a run compiles nothing of the other. Each kernel the run calls from Python
    comes in two, one per solve (``STEP``, ``PREDICT_START``, ``PREDICT_PART`` and
    :data:`proxexp.control.costs.ROLLOUT_COSTS_PART`, by :func:`joint_solve`); the functions
    between pass ``joint`` on.
    """
    raise NotImplementedError("contact_substep is called from compiled code only")


@overload(contact_substep, inline="always")
def _contact_substep(c, w, ox, oy, ot, ct, st, known, h, joint):
    if not isinstance(joint, types.BooleanLiteral):
        raise TypingError("contact_substep's joint must be the literal True or False")
    if joint.literal_value:
        return lambda c, w, ox, oy, ot, ct, st, known, h, joint: joint_substep(
            c, w, ox, oy, ot, ct, st, known, h
        )
    return lambda c, w, ox, oy, ot, ct, st, known, h, joint: substep(
        c, w, ox, oy, ot, ct, st, known, h
    )


def joint_solve(c: np.ndarray) -> bool:
    """Does the model of constants ``c`` (:func:`pack`) solve its contacts jointly?"""
    return bool(c[JOINT_SOLVE] != 0.0)


@compiled(refcounts=False)
def substeps(c, w, ox, oy, ot, ct, st, known, h, n, joint):
    """:func:`contact_substep` ``n`` times, as it returns: one call for a run of sub-steps,
    compiled without reference counts (it keeps no array), as a call of a function that
    counts them costs two atomic counts per array."""
    for _ in range(n):
        ox, oy, ot, ct, st, known = contact_substep(c, w, ox, oy, ot, ct, st, known, h, joint)
    return ox, oy, ot, ct, st, known


@compiled(refcounts=False)
def hold(c, w, action, row):
    """Room ``w``'s motor targets and brakes from ``action[row]`` ``(8,)``, and the joint
    points of its joints."""
    for f in range(2):
        w[W_TARGET + f] = _clip(action[row, _A_MOTOR + f], c[MOTOR_MIN], c[MOTOR_MAX])
        for j in range(3):
            # Brakes in the hand's order (finger-major), joints here joint-major.
            w[W_BRAKED + 2 * j + f] = 1.0 if action[row, _A_BRAKES + 3 * f + j] > 0.5 else 0.0
    points(c, w)


@compiled(refcounts=False)
def run(c, w, ox, oy, ot, n_sub, h, joint):
    """One rollout, its room ``w`` as :func:`hold` left it, through ``n_sub`` sub-steps of
    ``h`` s: its joints and motors in place, the object's pose ``(x, y, theta)`` and the
    cosine and sine of theta and whether the room's contacts are those at that pose
    returned, its joint points and contacts left at the last sub-step's."""
    # A shape that does not turn is asked nothing of its orientation.
    ct, st = (math.cos(ot), math.sin(ot)) if c[TURNS] != 0.0 else (1.0, 0.0)
    # Not the literal False: numba would compile substeps once more for a literal argument.
    return substeps(c, w, ox, oy, ot, ct, st, bool(0), h, n_sub, joint)


@compiled(refcounts=False)
def advance(c, w, ox, oy, ot, action, row, n_sub, h, joint):
    """:func:`run` under ``action[row]`` (:func:`hold`)."""
    hold(c, w, action, row)
    return run(c, w, ox, oy, ot, n_sub, h, joint)


@compiled(refcounts=False)
def copy_slots(dst, src, lo, hi):
    """``dst[lo:hi] = src[lo:hi]``, as a loop: a slice assignment compiles numba's message for
    arrays of unequal shape, some seconds of a first run's compile."""
    for i in range(lo, hi):
        dst[i] = src[i]


@compiled
def rollout_room():
    """``(N_ROOM,)`` the array a batch loop lends each rollout in turn (its slots are the
    ``W_`` constants), the links' headings nan (none computed yet), no contact's tangential
    force carried."""
    w = np.full(N_ROOM, np.nan)
    w[W_CARRY] = 0.0
    w[W_CARRY + 1] = 0.0
    return w


@compiled
def step_row(c, state, i, action, row, n_sub, h, dt, out, o, w, joint):
    """The model's step of ``state[i]`` ``(21,)`` under ``action[row]`` into ``out[o]``
    (velocities the mean over ``dt``, contacts the fingertips' flags at its end); ``w`` the
    loop's room (:func:`rollout_room`)."""
    for f in range(2):
        w[W_MOTOR + f] = state[i, _MOTOR + f]
        w[W_CARRY + f] = 0.0
        for j in range(3):
            w[W_Q + 2 * j + f] = state[i, _Q + 3 * f + j]
    ox, oy, ot, ct, st, known = advance(
        c,
        w,
        state[i, _OBJ],
        state[i, _OBJ + 1],
        state[i, OBJ_THETA] if c[TURNS] != 0.0 else 0.0,
        action,
        row,
        n_sub,
        h,
        joint,
    )
    for f in range(2):
        for j in range(3):
            out[o, _Q + 3 * f + j] = w[W_Q + 2 * j + f]
            out[o, _QDOT + 3 * f + j] = (w[W_Q + 2 * j + f] - state[i, _Q + 3 * f + j]) / dt
        out[o, _MOTOR + f] = w[W_MOTOR + f]
        depth = w[W_PEN + f] if known else tip_contact(c, w, f, ox, oy, ct, st)[0]
        out[o, _CONTACT + f] = 1.0 if depth > -c[CONTACT_TOLERANCE] else 0.0
    out[o, _OBJ] = ox
    out[o, _OBJ + 1] = oy
    out[o, _OBJ + 2] = (ox - state[i, _OBJ]) / dt
    out[o, _OBJ + 3] = (oy - state[i, _OBJ + 1]) / dt
    out[o, OBJ_THETA] = ot


@compiled(inline=True)  # into its two entries, one per contact solve
def _step(c, state, action, n_sub, h, dt, out, joint):
    """The model's step of every row: ``state`` ``(B, 21)``, ``action`` ``(B, 8)`` or
    ``(1, 8)``, into ``out`` ``(B, 21)``."""
    w = rollout_room()
    shared_action = action.shape[0] == 1
    for i in range(state.shape[0]):
        step_row(c, state, i, action, 0 if shared_action else i, n_sub, h, dt, out, i, w, joint)


@compiled
def _step_joint(c, state, action, n_sub, h, dt, out):
    _step(c, state, action, n_sub, h, dt, out, True)


@compiled
def _step_sequential(c, state, action, n_sub, h, dt, out):
    _step(c, state, action, n_sub, h, dt, out, False)


# :func:`_step` per contact solve (:func:`joint_solve`).
STEP = {True: _step_joint, False: _step_sequential}


@compiled(inline=True)  # into its two entries, one per contact solve
def _predict_start(c, q0, motor0, action, h, joint):
    """The room every hypothesis of the filter's motion model (:func:`_predict_part`) starts
    from: the one hand state ``q0`` ``(6,)`` (hand order), ``motor0`` ``(2,)`` under
    ``action`` ``(1, 8)``.

    The hand's start, its joint points with their links' cosines and sines, is the same for
    every hypothesis: it is computed once and each hypothesis starts from a copy. A finger
    clear of its hypothesis's object moves its joints alike for all of them, so the copy's
    links' headings, with their cosines and sines, are those a first sub-step with the
    object out of reach ends at: what those fingers' links turn to (a heading's cosine and
    sine are its own, whichever sub-step computed them).
    """
    start = rollout_room()
    for f in range(2):
        start[W_MOTOR + f] = motor0[f]
        for j in range(3):
            start[W_Q + 2 * j + f] = q0[3 * f + j]
    hold(c, start, action, 0)
    clear = start.copy()
    run(c, clear, _OUT_OF_REACH, _OUT_OF_REACH, 0.0, np.int64(1), h, joint)  # not a literal
    copy_slots(start, clear, W_HEADING, W_PEN)
    return start


@compiled
def _predict_start_joint(c, q0, motor0, action, h):
    return _predict_start(c, q0, motor0, action, h, True)


@compiled
def _predict_start_sequential(c, q0, motor0, action, h):
    return _predict_start(c, q0, motor0, action, h, False)


# :func:`_predict_start` per contact solve (:func:`joint_solve`).
PREDICT_START = {True: _predict_start_joint, False: _predict_start_sequential}


@compiled(inline=True)  # into its two entries, one per contact solve
def _predict_part(c, start, objects, lo, hi, n_sub, h, out, joint):
    """The filter's motion model: the hypotheses ``objects[lo:hi]`` of ``(N, 3)`` (x, y,
    theta) after ``n_sub`` sub-steps of ``h`` from the room ``start`` (:func:`_predict_start`),
    into their rows of ``out`` ``(N, 3)``. Each is computed alone, so parts run at once on
    their own threads (:mod:`proxexp.parallel`)."""
    w = np.empty(N_ROOM)
    for i in range(lo, hi):
        copy_slots(w, start, 0, N_ROOM)
        ox, oy, ot, _, _, _ = run(
            c, w, objects[i, 0], objects[i, 1], objects[i, 2], n_sub, h, joint
        )
        out[i, 0] = ox
        out[i, 1] = oy
        out[i, 2] = ot


@compiled(nogil=True)
def _predict_part_joint(c, start, objects, lo, hi, n_sub, h, out):
    _predict_part(c, start, objects, lo, hi, n_sub, h, out, True)


@compiled(nogil=True)
def _predict_part_sequential(c, start, objects, lo, hi, n_sub, h, out):
    _predict_part(c, start, objects, lo, hi, n_sub, h, out, False)


# :func:`_predict_part` per contact solve (:func:`joint_solve`).
PREDICT_PART = {True: _predict_part_joint, False: _predict_part_sequential}


@compiled
def motor_bounds(c, limit_stretch, q, brakes, out):
    """The motor targets that keep every free joint within its limits, per row.

    With a finger's braked joints where they are, its free joint ``j`` settles at its upper
    limit when the motor is where the tendon's stretch is ``limit_stretch[j]`` with that
    joint at the limit; the finger's bound is the least of those over its free joints, the
    motor's own maximum where none is free, the motor's minimum below.

    Args:
        c: the model's constants (:func:`pack`).
        limit_stretch: ``(3,)`` the stretch that holds each joint's spring at its limit [m].
        q: ``(B, 6)`` joint angles (hand order) [rad]; brakes: ``(B, 6)`` 1.0 where engaged.
        out: ``(B, 2, 2)``: per finger ``[lo, hi]`` [rad].
    """
    for i in range(q.shape[0]):
        for f in range(2):
            excursion = 0.0
            for j in range(3):
                at_limit = q[i, 3 * f + j] if brakes[i, 3 * f + j] > 0.5 else c[Q_HI]
                term = at_limit * c[ARMS + j]
                excursion = term if j == 0 else excursion + term
            hi = math.inf
            for j in range(3):
                if brakes[i, 3 * f + j] <= 0.5:
                    theta = (excursion + limit_stretch[j]) / c[PULLEY]
                    hi = theta if theta < hi or theta != theta else hi
            if not math.isfinite(hi):
                hi = c[MOTOR_MAX]
            out[i, f, 0] = c[MOTOR_MIN]
            out[i, f, 1] = _clip(hi, c[MOTOR_MIN], c[MOTOR_MAX])


@compiled
def contacts(c, state, out):
    """Does each fingertip touch the object in each row of ``state`` ``(B, 21)``: ``out``
    ``(B, 2)`` bool."""
    w = rollout_room()
    turns = c[TURNS] != 0.0
    for i in range(state.shape[0]):
        for f in range(2):
            for j in range(3):
                w[W_Q + 2 * j + f] = state[i, _Q + 3 * f + j]
        points(c, w)
        ot = state[i, OBJ_THETA]
        ct, st = (math.cos(ot), math.sin(ot)) if turns else (1.0, 0.0)
        for f in range(2):
            depth = tip_contact(c, w, f, state[i, _OBJ], state[i, _OBJ + 1], ct, st)[0]
            out[i, f] = depth > -c[CONTACT_TOLERANCE]


@compiled
def joint_points(c, q, out):
    """:func:`points` of every pose ``q`` ``(B, 6)`` (hand order) into ``out`` ``(B, 2, 4, 2)``
    (finger, point base first, xy), as :meth:`proxexp.hand.HandDescription.joint_points`."""
    w = rollout_room()
    for i in range(q.shape[0]):
        for f in range(2):
            for j in range(3):
                w[W_Q + 2 * j + f] = q[i, 3 * f + j]
        points(c, w)
        for f in range(2):
            for k in range(4):
                out[i, f, k, 0] = w[W_PX + 2 * k + f]
                out[i, f, k, 1] = w[W_PY + 2 * k + f]
