"""The implicit moving-least-squares distance of oriented points with osculating quadrics.

``f(x) = sum_k w_k d_k(x) / sum_k w_k`` over the ``k`` nearest points ``p_k`` of ``x``, with
``w_k = exp(-(|x - p_k| / h_k)^2)`` (shifted by the smallest exponent for range) and
``d_k(x) = n_k . (x - p_k) - q_k(t)``, the distance along the normal to point ``k``'s osculating
quadric ``q_k(t) = c0 t1^2 + c1 t1 t2 + c2 t2^2`` of the tangential offset ``t`` (tangent frame
``fr_k``). :func:`imls_values` evaluates it for many ``x`` at once, from their neighbours and
distances (a k-d tree query): one compiled pass over the points when numba is installed (about
a quarter of the cost of the array expressions, which allocate several (M, k, 3) temporaries),
the same arithmetic in numpy otherwise, or with ``GRAINSHAPE_NO_NUMBA=1`` in the environment.
The two agree to rounding (tests/scan/test_scan_implicit.py).
"""

from __future__ import annotations

import functools
import os

import numpy as np

__all__ = ["imls_values"]


def _imls_loops(x, nb, d, pts, nrm, width, fr, c, reach, out):
    """Plain loops of :func:`imls_values`, written for numba (``out (M,)`` filled in)."""
    m, k = nb.shape
    for i in range(m):
        zmin = np.inf
        for a in range(k):
            z = (d[i, a] / width[nb[i, a]]) ** 2
            if z < zmin:
                zmin = z
        num = 0.0
        den = 0.0
        for a in range(k):
            j = nb[i, a]
            w = np.exp(-((d[i, a] / width[j]) ** 2 - zmin))
            o0 = x[i, 0] - pts[j, 0]
            o1 = x[i, 1] - pts[j, 1]
            o2 = x[i, 2] - pts[j, 2]
            h = nrm[j, 0] * o0 + nrm[j, 1] * o1 + nrm[j, 2] * o2
            t1 = fr[j, 0, 0] * o0 + fr[j, 0, 1] * o1 + fr[j, 0, 2] * o2
            t2 = fr[j, 1, 0] * o0 + fr[j, 1, 1] * o1 + fr[j, 1, 2] * o2
            q = c[j, 0] * t1 * t1 + c[j, 1] * t1 * t2 + c[j, 2] * t2 * t2
            tt = t1 * t1 + t2 * t2
            r2 = reach[j] * reach[j]
            if tt > r2:
                q *= r2 / tt
            h -= q
            num += w * h
            den += w
        out[i] = num / den


@functools.lru_cache(maxsize=1)
def _compiled():
    """:func:`_imls_loops` compiled by numba (machine code cached on disk), or None (numba not
    installed, or ``GRAINSHAPE_NO_NUMBA`` set to a non-empty value other than ``0``)."""
    if os.environ.get("GRAINSHAPE_NO_NUMBA", "0") not in ("", "0"):
        return None
    try:
        import numba
    except ImportError:
        return None
    try:
        return numba.njit(nogil=True, boundscheck=False, cache=True)(_imls_loops)
    except RuntimeError:        # no writable cache location: compile in every process
        return numba.njit(nogil=True, boundscheck=False)(_imls_loops)


def _imls_numpy(x, nb, d, pts, nrm, width, fr, c, reach):
    z = (d / width[nb]) ** 2
    w = np.exp(-(z - z.min(axis=1, keepdims=True)))
    off = x[:, None, :] - pts[nb]
    h = np.einsum("nkj,nkj->nk", nrm[nb], off)
    t = np.einsum("nkj,nkaj->nka", off, fr[nb])
    q = c[nb, 0] * t[..., 0] ** 2 + c[nb, 1] * t[..., 0] * t[..., 1] + c[nb, 2] * t[..., 1] ** 2
    tt = t[..., 0] ** 2 + t[..., 1] ** 2
    r2 = reach[nb] ** 2
    h = h - np.where(tt > r2, q * r2 / np.maximum(tt, 1e-300), q)
    return (w * h).sum(axis=1) / w.sum(axis=1)


def imls_values(x, nb, d, pts, nrm, width, fr, c, reach, *,
                compiled: bool = True) -> np.ndarray:
    """(M,) implicit distance at the points ``x (M, 3)`` (module docstring).

    ``nb, d (M, k)``: the indices of the nearest points of each ``x`` and their distances;
    ``pts, nrm (N, 3)`` the points and their unit normals, ``width (N,)`` the weights' widths,
    ``fr (N, 2, 3), c (N, 3)`` the quadrics' tangent frames and coefficients. ``compiled=False``:
    the numpy expressions whatever is installed.
    """
    x = np.ascontiguousarray(x, dtype=np.float64)
    nb = np.ascontiguousarray(nb, dtype=np.int64)
    d = np.ascontiguousarray(d, dtype=np.float64)
    loops = _compiled() if compiled else None
    if loops is None:
        return _imls_numpy(x, nb, d, pts, nrm, width, fr, c, reach)
    out = np.empty(len(x))
    loops(x, nb, d, np.ascontiguousarray(pts, dtype=np.float64),
          np.ascontiguousarray(nrm, dtype=np.float64),
          np.ascontiguousarray(width, dtype=np.float64),
          np.ascontiguousarray(fr, dtype=np.float64), np.ascontiguousarray(c, dtype=np.float64),
          np.ascontiguousarray(reach, dtype=np.float64), out)
    return out
