"""Floating-point arithmetic whose bits do not depend on the CPU that runs it.

A trial is chaotic: one different last bit in one step changes its outcome a few seconds
later. Two things in numpy give different bits on different x86-64 CPUs for the same input:

- **BLAS.** ``a @ b``, ``np.dot``, ``np.einsum(..., optimize=True)``, ``np.linalg`` and
  ``np.linalg.norm`` of a vector call OpenBLAS, which picks its kernels from the CPU it finds
  (``OPENBLAS_CORETYPE`` forces one): kernels with and without fused multiply-add round
  differently, and a threaded kernel may split a sum differently.
- **Dispatched transcendental loops.** numpy chooses SIMD implementations of ``sin``,
  ``cos``, ``exp``, ``log``, ``arctan2``, ``power`` ... by the CPU's features (AVX-512
  machines get other ones than AVX2 machines), and those are not correctly rounded.

Element-wise ``+ - * /``, ``sqrt``, ``abs``, comparisons and numpy's sums are correctly
rounded or fixed in their order whatever the CPU, so they stay numpy. What is here replaces
the rest: the transcendental functions as numba ufuncs over the C library's scalar functions
(the same variant is chosen on every CPU with AVX2 and FMA), and products and norms as
explicit multiply-and-add in a fixed order. The trial's path (world, sensing, estimation,
model, control, logging) uses these, never numpy's own.

numba compiles without ``fastmath`` (no reassociation, no fused multiply-add contraction) and
without Intel's SVML (which would vectorise the scalar calls with other roundings); the
compiled ufuncs are cached on disk, so only the first run after an install compiles them.
"""

from __future__ import annotations

import math
import os

# Must be set before numba is first imported: SVML would replace the scalar libm calls in a
# vectorised loop with its own, differently rounded, ones.
os.environ.setdefault("NUMBA_DISABLE_INTEL_SVML", "1")

import numba  # noqa: E402
import numpy as np  # noqa: E402

if numba.config.USING_SVML:
    raise ImportError(
        "numba was imported with Intel SVML enabled before proxexp, so trials would depend on "
        "the CPU; set NUMBA_DISABLE_INTEL_SVML=1 or import proxexp first"
    )


# Every function :func:`compiled` made, by its qualified name (what a test asks of them: which
# argument types each has been compiled for).
COMPILED: dict[str, numba.core.registry.CPUDispatcher] = {}


def compiled(fn=None, *, inline=False, refcounts=True, nogil=False):
    """``fn`` compiled by numba on its first call, for the trial's hot paths.

    Without ``fastmath`` (IEEE ``+ - * /`` and ``sqrt`` in the order written, no fused
    multiply-add), ``math``'s functions calling the same C library as the ufuncs here, and
    cached on disk (numba falls back to a user cache folder where the package's is not
    writable). Lazily compiled: a run compiles only the kernels it calls, before its first
    trial (:meth:`proxexp.trial.build.Components.compile_ahead`).

    ``@compiled(...)`` takes two options for a function called many times per command:

    - ``inline``: its code is compiled into each compiled caller instead of called (numba's
      ``inline="always"``), which saves the call and its arrays' reference counts. Its
      callers' caches hold its code: they are stale when it changes.
    - ``refcounts=False``: for a function that neither allocates nor keeps an array, only
      reads and writes the arrays its caller passes (which the caller holds for the call).
      It then skips the two atomic reference counts per array argument that each call
      otherwise costs (numba's ``_nrt=False``; an allocation in it does not compile).

    and one for a function that a thread runs on part of a batch (:mod:`proxexp.parallel`):

    - ``nogil``: it releases the GIL while it runs, so other threads run Python or other
      compiled calls meanwhile. It must write only what no other thread reads.

    None changes an operation or its order: the bits are those of a plain call.
    """
    if fn is None:
        return lambda fn: compiled(fn, inline=inline, refcounts=refcounts, nogil=nogil)
    dispatcher = numba.njit(
        cache=True,
        fastmath=False,
        error_model="numpy",
        inline="always" if inline else "never",
        _nrt=refcounts,
        nogil=nogil,
    )(fn)
    COMPILED[f"{fn.__module__}.{fn.__qualname__}"] = dispatcher
    return dispatcher


def compiled_signatures() -> dict[str, int]:
    """How many argument types each compiled function has been compiled (or loaded) for."""
    return {name: len(dispatcher.signatures) for name, dispatcher in COMPILED.items()}


# ------------------------------------------------------------------ numpy's rules, one number
# What numpy's element-wise functions do, written out for compiled scalar code (a compiled
# ``max``, ``min`` or ``math.copysign`` treats nan and signed zeros otherwise).


@compiled
def np_maximum(a, b):
    """``np.maximum``: nan from either; ``b`` where they are equal (so of 0 and -0, the second)."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a > b else b


@compiled
def np_clip(x, lo, hi):
    """``np.clip``: ``x`` unless it lies beyond a bound (a -0.0 at a bound of 0 stays)."""
    if x != x:
        return x
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@compiled
def np_sign(x):
    """``np.sign``: 0.0 for either zero, nan for nan."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0 if x == 0.0 else x


@compiled
def same_bits(a, b):
    """Are ``a`` and ``b`` the same number, sign of zero included (what gives the same bits)?"""
    return a == b and (a != 0.0 or math.copysign(1.0, a) == math.copysign(1.0, b))


_UNARY = ["float64(float64)"]
_BINARY = ["float64(float64, float64)"]


@numba.vectorize(_UNARY, cache=True)
def sin(x):
    """Element-wise sine [rad]."""
    return math.sin(x)


@numba.vectorize(_UNARY, cache=True)
def cos(x):
    """Element-wise cosine [rad]."""
    return math.cos(x)


@numba.vectorize(_UNARY, cache=True)
def exp(x):
    """Element-wise exponential (``inf`` on overflow, with numpy's warning)."""
    return math.exp(x)


@numba.vectorize(_UNARY, cache=True)
def log(x):
    """Element-wise natural logarithm (``-inf`` at 0, ``nan`` below, with numpy's warnings)."""
    if x > 0.0:
        return math.log(x)
    if x == 0.0:
        return -math.inf
    return math.nan


@numba.vectorize(_UNARY, cache=True)
def log1p(x):
    """Element-wise ``log(1 + x)``, accurate near 0."""
    if x > -1.0:
        return math.log1p(x)
    if x == -1.0:
        return -math.inf
    return math.nan


@numba.vectorize(_BINARY, cache=True)
def arctan2(y, x):
    """Element-wise angle of ``(x, y)`` [rad], in ``[-pi, pi]``."""
    return math.atan2(y, x)


@numba.vectorize(_BINARY, cache=True)
def hypot(x, y):
    """Element-wise ``sqrt(x**2 + y**2)`` without overflow."""
    return math.hypot(x, y)


@numba.vectorize(_BINARY, cache=True)
def logaddexp(x, y):
    """Element-wise ``log(exp(x) + exp(y))`` without overflow."""
    if x == y:
        return x + math.log(2.0)  # also the case of two equal infinities
    d = x - y
    if d > 0.0:
        return x + math.log1p(math.exp(-d))
    if d <= 0.0:
        return y + math.log1p(math.exp(d))
    return d  # nan


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum over the last axis of ``a * b``: a batched inner product without BLAS.

    Args:
        a, b: arrays broadcastable against each other, the last axis the vectors'.
    """
    return np.multiply(a, b).sum(axis=-1)


def norm(v: np.ndarray, axis: int = -1, keepdims: bool = False) -> np.ndarray:
    """Euclidean length along ``axis`` (``np.linalg.norm`` of a vector calls BLAS)."""
    v = np.asarray(v, dtype=float)
    return np.sqrt(np.multiply(v, v).sum(axis=axis, keepdims=keepdims))


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` without BLAS, for the small matrices of the trial's path.

    Both have at least two axes (a vector is a ``(1, n)`` or ``(n, 1)`` matrix); leading axes
    broadcast as in ``np.matmul``. Each entry is a sum over the inner axis in a fixed order.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.multiply(a[..., :, :, None], b[..., None, :, :]).sum(axis=-2)


def weighted_mean(weights: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``weights @ values`` for ``(N,)`` weights and ``(N, ...)`` values, without BLAS."""
    w = np.asarray(weights, dtype=float)
    values = np.asarray(values, dtype=float)
    return np.multiply(w.reshape(w.shape + (1,) * (values.ndim - 1)), values).sum(axis=0)


# numpy's pairwise summation: blocks of at most this many elements are summed with eight
# interleaved partial sums, longer runs split in two (the first part a multiple of 8 long).
_PAIRWISE_BLOCK = 128


@compiled
def _block_sum(a, first, n):
    """numpy's sum of a block ``a[first:first + n]`` of at most ``_PAIRWISE_BLOCK``."""
    if n < 8:
        total = 0.0
        for i in range(first, first + n):
            total += a[i]
        return total
    r0, r1, r2, r3 = a[first], a[first + 1], a[first + 2], a[first + 3]
    r4, r5, r6, r7 = a[first + 4], a[first + 5], a[first + 6], a[first + 7]
    end = first + n - n % 8
    for i in range(first + 8, end, 8):
        r0 += a[i]
        r1 += a[i + 1]
        r2 += a[i + 2]
        r3 += a[i + 3]
        r4 += a[i + 4]
        r5 += a[i + 5]
        r6 += a[i + 6]
        r7 += a[i + 7]
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for i in range(end, first + n):
        total += a[i]
    return total


@compiled
def total(a):
    """``np.sum(a)`` of a 1-D float array, the same bits, for compiled code.

    numpy sums a contiguous array pairwise (its partial sums in a fixed order, whatever the
    CPU), not from left to right; a plain loop would round differently. numpy's recursion is
    walked here with a stack of its own (numba's cache cannot hold a recursive function
    called from another module).
    """
    # Per pending split: its first element, length, how far it is (0: neither half summed,
    # 1: the first half summed, 2: both) and its halves' sums.
    depth = 64
    first = np.empty(depth, dtype=np.int64)
    length = np.empty(depth, dtype=np.int64)
    stage = np.empty(depth, dtype=np.int64)
    left = np.empty(depth)
    right = np.empty(depth)
    first[0], length[0], stage[0] = 0, len(a), 0
    top = 0
    while True:
        n = length[top]
        if n <= _PAIRWISE_BLOCK or stage[top] == 2:
            value = _block_sum(a, first[top], n) if n <= _PAIRWISE_BLOCK else left[top] + right[top]
            if top == 0:
                return 0.0 + value
            top -= 1
            if stage[top] == 1:
                left[top] = value
            else:
                right[top] = value
            continue
        half = n // 2
        half -= half % 8
        stage[top] += 1
        if stage[top] == 1:
            first[top + 1], length[top + 1] = first[top], half
        else:
            first[top + 1], length[top + 1] = first[top] + half, n - half
        stage[top + 1] = 0
        top += 1
