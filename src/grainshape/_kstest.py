"""The two-sample Kolmogorov-Smirnov test, two-sided, without importing ``scipy.stats``.

``scipy.stats`` takes about half a second to import (its distribution classes are built at
import); ``grainshape analyze`` needs it only for the KS tests of its reconstruction study, and
``validate`` for its KS tables. :func:`ks_2samp` gives the same statistic and, for samples of at
most :data:`EXACT_MAX_N` values (scipy's ``method="auto"`` takes its exact p-value in the same
cases), the exact p-value, computed here by a lattice-path recursion.

The p-value is ``P(D >= d)`` for two independent samples of ``n`` and ``m`` values of one
continuous distribution: the pooled ordered sample is then a uniformly random path of ``n + m``
unit steps from ``(0, 0)`` to ``(n, m)`` (a step in ``i`` for a value of the first sample, in
``j`` for one of the second), and ``D >= d`` when the path reaches a point with
``|i m - j n| >= K``, ``K = d n m`` (an integer: ``d`` is a difference of two empirical CDFs).
The recursion carries the probability of every point of an anti-diagonal ``i + j = s`` reached
without having been outside; the step from ``(i, j)`` goes in ``i`` with probability
``(n - i) / (n + m - s)``. The mass that steps outside is summed as it leaves, so small p-values
are not a difference of two numbers near 1 (their relative error is a few ``(n + m) eps``).
Ties are treated as scipy does: the p-value is that of continuous data.

Larger samples take ``scipy.stats.ks_2samp`` (its asymptotic p-value), imported then.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import compile_loops

__all__ = ["EXACT_MAX_N", "ks_2samp", "ks_statistic", "ks_pvalue"]

#: The largest sample size with the exact p-value (scipy's ``ks_2samp(method="auto")`` bound).
EXACT_MAX_N = 10000


def _samples(a, b) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(a, dtype=np.float64).ravel()
    b = np.asarray(b, dtype=np.float64).ravel()
    if a.size == 0 or b.size == 0:
        raise ValueError("ks_2samp needs two non-empty samples")
    return a, b


def _lattice(a: np.ndarray, b: np.ndarray) -> tuple[int, float]:
    """``(k, D)`` of two non-empty NaN-free samples of ``n`` and ``m`` values: ``k = D n m``,
    the largest ``|i m - j n|`` over the pooled ordered sample (an integer), and ``D`` as the
    ratio of the integers ``k / g`` and ``lcm(n, m)`` (the rounding of scipy's exact mode)."""
    n, m = a.size, b.size
    sa, sb = np.sort(a), np.sort(b)
    pooled = np.concatenate([sa, sb])
    ca = np.searchsorted(sa, pooled, side="right").astype(np.int64)
    cb = np.searchsorted(sb, pooled, side="right").astype(np.int64)
    k = int(np.max(np.abs(ca * m - cb * n)))
    g = math.gcd(n, m)
    return k, (k // g) / ((n // g) * m)


def ks_statistic(a, b) -> float:
    """``sup |F_a - F_b|`` of the two empirical CDFs of NaN-free 1-D samples (the statistic of
    :func:`ks_2samp` for samples of up to :data:`EXACT_MAX_N` values), without the p-value."""
    return _lattice(*_samples(a, b))[1]


def _outside_loops(n: int, m: int, k: int) -> float:
    """Probability that a uniformly random lattice path from (0, 0) to (n, m) reaches a point
    with ``|i m - j n| >= k`` (``n <= m``; plain loops over the anti-diagonals)."""
    if k <= 0:
        return 1.0
    total = n + m
    prob = np.zeros(n + 2)
    nxt = np.zeros(n + 2)
    prob[0] = 1.0
    out = 0.0
    for s in range(total):
        lo = max(0, s - m)
        hi = min(n, s)
        rest = float(total - s)
        for i in range(lo, hi + 2):
            nxt[i] = 0.0
        for i in range(lo, hi + 1):
            p = prob[i]
            if p != 0.0:
                nxt[i + 1] += p * ((n - i) / rest)
                nxt[i] += p * ((m - (s - i)) / rest)
        s1 = s + 1
        lo1 = max(0, s1 - m)
        hi1 = min(n, s1)
        for i in range(lo1, hi1 + 1):
            if abs(i * m - (s1 - i) * n) >= k:
                out += nxt[i]
                nxt[i] = 0.0
        for i in range(lo, hi + 2):
            prob[i] = 0.0
        for i in range(lo1, hi1 + 1):
            prob[i] = nxt[i]
    return out


_outside_compiled = compile_loops(_outside_loops)


def _outside_numpy(n: int, m: int, k: int) -> float:
    """:func:`_outside_loops` with each anti-diagonal as one array operation."""
    if k <= 0:
        return 1.0
    total = n + m
    i_all = np.arange(n + 1, dtype=np.int64)
    prob = np.zeros(n + 2)
    prob[0] = 1.0
    out = 0.0
    for s in range(total):
        lo, hi = max(0, s - m), min(n, s)
        i = i_all[lo:hi + 1]
        p = prob[lo:hi + 1]
        rest = float(total - s)
        nxt = np.zeros(n + 2)
        nxt[lo + 1:hi + 2] += p * ((n - i) / rest)
        nxt[lo:hi + 1] += p * ((m - (s - i)) / rest)
        s1 = s + 1
        lo1, hi1 = max(0, s1 - m), min(n, s1)
        i1 = i_all[lo1:hi1 + 1]
        gone = np.abs(i1 * m - (s1 - i1) * n) >= k
        if gone.any():
            seg = nxt[lo1:hi1 + 1]
            out += float(seg[gone].sum())
            seg[gone] = 0.0
        prob = nxt
    return out


def ks_pvalue(n: int, m: int, k: int) -> float:
    """Exact two-sided p-value ``P(max |i m - j n| >= k)`` for samples of ``n`` and ``m`` values
    (``k = D n m``, an integer)."""
    n, m, k = int(n), int(m), int(k)
    if n < 1 or m < 1:
        raise ValueError(f"sample sizes must be positive, got {n} and {m}")
    g = math.gcd(n, m)
    # the path's points only reach multiples of g in i m - j n: the same event with k rounded up
    k = -(-k // g) * g
    if n > m:
        n, m = m, n
    value = _outside_compiled(n, m, k) if _outside_compiled is not None else _outside_numpy(n, m, k)
    return min(max(float(value), 0.0), 1.0)


def ks_2samp(a, b) -> tuple[float, float]:
    """Two-sided two-sample KS test of the 1-D samples ``a`` and ``b``: ``(D, p-value)``.

    The statistic is ``scipy.stats.ks_2samp``'s, to the last bit; the p-value is exact when neither sample has
    more than :data:`EXACT_MAX_N` values, else scipy's asymptotic one. A NaN in either sample
    gives ``(nan, nan)``, as scipy's.
    """
    a, b = _samples(a, b)
    n, m = a.size, b.size
    if np.isnan(a).any() or np.isnan(b).any():
        return float("nan"), float("nan")          # as scipy's (nan_policy "propagate")
    if max(n, m) > EXACT_MAX_N:
        from scipy.stats import ks_2samp as scipy_ks_2samp

        res = scipy_ks_2samp(a, b)
        return float(res.statistic), float(res.pvalue)
    k, d = _lattice(a, b)
    return d, ks_pvalue(n, m, k)
