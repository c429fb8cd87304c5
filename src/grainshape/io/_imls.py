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

import numpy as np

from .._jit import compile_loops

__all__ = ["imls_values", "quadric_fits"]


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


def _quadric_loops(pts, nrm, fr, nb, ridge, c, reach):
    """Plain loops of :func:`quadric_fits`, written for numba (``c, reach`` filled in)."""
    n, k = nb.shape
    m = np.empty((3, 4))
    for i in range(n):
        for r in range(3):
            for s in range(4):
                m[r, s] = 0.0
        rr = 0.0
        for a in range(k):
            j = nb[i, a]
            d0 = pts[j, 0] - pts[i, 0]
            d1 = pts[j, 1] - pts[i, 1]
            d2 = pts[j, 2] - pts[i, 2]
            z = d0 * nrm[i, 0] + d1 * nrm[i, 1] + d2 * nrm[i, 2]
            t1 = d0 * fr[i, 0, 0] + d1 * fr[i, 0, 1] + d2 * fr[i, 0, 2]
            t2 = d0 * fr[i, 1, 0] + d1 * fr[i, 1, 1] + d2 * fr[i, 1, 2]
            tt = t1 * t1 + t2 * t2
            if tt > rr:
                rr = tt
            r0 = t1 * t1
            r1 = t1 * t2
            r2 = t2 * t2
            m[0, 0] += r0 * r0
            m[0, 1] += r0 * r1
            m[0, 2] += r0 * r2
            m[1, 1] += r1 * r1
            m[1, 2] += r1 * r2
            m[2, 2] += r2 * r2
            m[0, 3] += r0 * z
            m[1, 3] += r1 * z
            m[2, 3] += r2 * z
        m[1, 0] = m[0, 1]
        m[2, 0] = m[0, 2]
        m[2, 1] = m[1, 2]
        lam = ridge * (m[0, 0] + m[1, 1] + m[2, 2]) / 3.0 + 1e-300
        for r in range(3):
            m[r, r] += lam
        for col in range(3):  # Gaussian elimination (symmetric positive definite: no pivots)
            piv = m[col, col]
            for r in range(col + 1, 3):
                f = m[r, col] / piv
                for s in range(col, 4):
                    m[r, s] -= f * m[col, s]
        for r in range(2, -1, -1):
            x = m[r, 3]
            for s in range(r + 1, 3):
                x -= m[r, s] * c[i, s]
            c[i, r] = x / m[r, r]
        reach[i] = np.sqrt(rr)


@functools.lru_cache(maxsize=1)
def _compiled_quadrics():
    """:func:`_quadric_loops` compiled by numba, or None (:func:`grainshape._jit.compile_loops`)."""
    return compile_loops(_quadric_loops)


def quadric_fits(pts, nrm, fr, nb, ridge, *, compiled: bool = True):
    """``(c (N, 3), reach (N,))``: the least-squares quadric ``q(t) = c0 t1^2 + c1 t1 t2 +
    c2 t2^2`` of the heights of each point's neighbours ``nb (N, k)`` above its tangent plane
    (normal ``nrm``, tangents ``fr (N, 2, 3)``), with a ridge of ``ridge`` times the mean
    diagonal of the normal matrix, and the largest tangential offset of those neighbours."""
    pts = np.ascontiguousarray(pts, dtype=np.float64)
    nrm = np.ascontiguousarray(nrm, dtype=np.float64)
    fr = np.ascontiguousarray(fr, dtype=np.float64)
    nb = np.ascontiguousarray(nb, dtype=np.int64)
    loops = _compiled_quadrics() if compiled else None
    if loops is None:
        d = pts[nb] - pts[:, None, :]
        z = np.einsum("nkj,nj->nk", d, nrm)
        t = np.einsum("nkj,naj->nka", d, fr)
        a = np.stack([t[..., 0] ** 2, t[..., 0] * t[..., 1], t[..., 1] ** 2], axis=-1)
        ata = np.einsum("nki,nkj->nij", a, a)
        scale = np.einsum("nii->n", ata) / 3.0
        ata += (ridge * scale + 1e-300)[:, None, None] * np.eye(3)
        c = np.linalg.solve(ata, np.einsum("nki,nk->ni", a, z)[..., None])[..., 0]
        return c, np.sqrt((t ** 2).sum(axis=2).max(axis=1))
    c = np.empty((len(pts), 3))
    reach = np.empty(len(pts))
    loops(pts, nrm, fr, nb, float(ridge), c, reach)
    return c, reach


@functools.lru_cache(maxsize=1)
def _compiled():
    """:func:`_imls_loops` compiled by numba, or None (:func:`grainshape._jit.compile_loops`)."""
    return compile_loops(_imls_loops)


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
