"""grainshape._kstest: the two-sample KS test against exact rational path counts and scipy."""

from __future__ import annotations

import math
from fractions import Fraction
from itertools import combinations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from grainshape import _kstest


def _outside_by_enumeration(n: int, m: int, k: int) -> Fraction:
    """Share of the C(n + m, n) orderings of two samples whose path reaches |i m - j n| >= k."""
    hit = 0
    total = 0
    for first in combinations(range(n + m), n):
        chosen = set(first)
        i = j = 0
        out = k <= 0
        for step in range(n + m):
            if step in chosen:
                i += 1
            else:
                j += 1
            out = out or abs(i * m - j * n) >= k
        hit += out
        total += 1
    assert total == math.comb(n + m, n)
    return Fraction(hit, total)


def _outside_by_counting(n: int, m: int, k: int) -> Fraction:
    """The same share by counting, in integers, the paths that never reach the band's edge."""
    inside = [[0] * (m + 1) for _ in range(n + 1)]
    for i in range(n + 1):
        for j in range(m + 1):
            if abs(i * m - j * n) >= k:
                continue
            if i == 0 and j == 0:
                inside[i][j] = 1
            else:
                inside[i][j] = (inside[i - 1][j] if i else 0) + (inside[i][j - 1] if j else 0)
    return 1 - Fraction(inside[n][m], math.comb(n + m, n))


@pytest.mark.parametrize("n,m", [(1, 1), (2, 3), (4, 4), (5, 3), (6, 2)])
def test_pvalue_is_the_share_of_orderings_that_leave_the_band(n, m):
    for k in range(0, n * m + 2):
        expected = _outside_by_enumeration(n, m, k)
        assert _kstest.ks_pvalue(n, m, k) == pytest.approx(float(expected), rel=1e-14, abs=0)


@pytest.mark.parametrize("n,m", [(40, 40), (37, 61), (132, 20), (25, 300)])
def test_pvalue_matches_exact_integer_counts_also_far_in_the_tail(n, m):
    g = math.gcd(n, m)
    for frac in (0.05, 0.2, 0.4, 0.7, 0.95):
        k = max(g, int(frac * n * m) // g * g)
        exact = float(_outside_by_counting(n, m, k))
        got = _kstest.ks_pvalue(n, m, k)
        # the recursion sums the mass that leaves: relative accuracy also for tiny p-values
        assert got == pytest.approx(exact, rel=1e-12, abs=0), (n, m, k)


def test_numpy_twin_and_compiled_loops_agree():
    for n, m, k in [(132, 132, 3000), (33, 2500, 20000), (132, 1000, 9000), (7, 5, 12)]:
        k = -(-k // math.gcd(n, m)) * math.gcd(n, m)
        a = _kstest._outside_numpy(min(n, m), max(n, m), k)
        b = _kstest._outside_loops(min(n, m), max(n, m), k)
        assert a == pytest.approx(b, rel=1e-13, abs=0)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 400), m=st.integers(1, 400), shift=st.floats(0.0, 2.0),
       seed=st.integers(0, 2**32 - 1), ties=st.booleans())
def test_agrees_with_scipy(n, m, shift, seed, ties):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=n)
    b = rng.normal(shift, 1.0, size=m)
    if ties:
        a = np.round(a, 1)
        b = np.round(b, 1)
    d, p = _kstest.ks_2samp(a, b)
    ref = stats.ks_2samp(a, b)
    assert d == ref.statistic          # the same float, bit for bit
    assert p == pytest.approx(ref.pvalue, rel=1e-11, abs=1e-300)
    assert _kstest.ks_statistic(a, b) == pytest.approx(d, rel=1e-15)


def test_statistic_is_invariant_under_monotone_maps_and_swapping_samples():
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=90), rng.normal(0.4, 1.3, size=70)
    d, p = _kstest.ks_2samp(a, b)
    assert _kstest.ks_2samp(b, a) == pytest.approx((d, p), rel=1e-14)
    assert _kstest.ks_2samp(np.exp(a), np.exp(b)) == (d, p)


def test_large_samples_take_scipys_asymptotic_pvalue():
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=_kstest.EXACT_MAX_N + 1), rng.normal(0.05, 1.0, size=132)
    ref = stats.ks_2samp(a, b)
    assert _kstest.ks_2samp(a, b) == (ref.statistic, ref.pvalue)


def test_identical_and_disjoint_samples():
    a = np.arange(10.0)
    assert _kstest.ks_2samp(a, a) == (0.0, 1.0)
    d, p = _kstest.ks_2samp(a, a + 100.0)
    assert d == 1.0
    assert p == pytest.approx(2.0 / math.comb(20, 10), rel=1e-14)   # the two extreme paths


def test_nan_propagates_as_in_scipy():
    d, p = _kstest.ks_2samp([1.0, 2.0, np.nan], [1.0, 2.0, 3.0])
    assert np.isnan(d) and np.isnan(p)


def test_empty_sample_is_refused():
    with pytest.raises(ValueError, match="non-empty"):
        _kstest.ks_2samp([], [1.0])
    with pytest.raises(ValueError, match="positive"):
        _kstest.ks_pvalue(0, 3, 1)
