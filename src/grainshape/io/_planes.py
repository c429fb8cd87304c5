"""The principal-component plane of each point's neighbours: their mean and smallest axis.

:func:`neighbourhood_planes` gives, for each row of a neighbour table, the mean of those points
and the unit eigenvector of the smallest eigenvalue of their scatter matrix (the normal of the
least-squares plane). The cleaning (stray points, estimated normals), the surface tests of the
implicit surface and its principal-component normals all ask for it, on every point of a
cloud. With numba installed it is one compiled pass (a cyclic Jacobi eigensolver of each 3 x 3
scatter matrix, about a tenth of the cost of the batched ``numpy.linalg.eigh`` and the
``einsum`` that builds the matrices); without numba, or with ``GRAINSHAPE_NO_NUMBA=1``, those
numpy calls. The two agree to rounding, the normal up to its sign (which every caller sets
itself); tests/scan/test_scan_implicit.py compares them.
"""

from __future__ import annotations

import functools

import numpy as np

from .._jit import compile_loops

__all__ = ["neighbourhood_planes"]

_SWEEPS = 16


def _planes_loops(points, nb, centre, normal):
    """Plain loops of :func:`neighbourhood_planes`, written for numba."""
    n, k = nb.shape
    a = np.empty((3, 3))
    v = np.empty((3, 3))
    for i in range(n):
        c0 = 0.0
        c1 = 0.0
        c2 = 0.0
        for j in range(k):
            p = nb[i, j]
            c0 += points[p, 0]
            c1 += points[p, 1]
            c2 += points[p, 2]
        c0 /= k
        c1 /= k
        c2 /= k
        for r in range(3):
            for s in range(3):
                a[r, s] = 0.0
                v[r, s] = 1.0 if r == s else 0.0
        for j in range(k):
            p = nb[i, j]
            d0 = points[p, 0] - c0
            d1 = points[p, 1] - c1
            d2 = points[p, 2] - c2
            a[0, 0] += d0 * d0
            a[0, 1] += d0 * d1
            a[0, 2] += d0 * d2
            a[1, 1] += d1 * d1
            a[1, 2] += d1 * d2
            a[2, 2] += d2 * d2
        a[1, 0] = a[0, 1]
        a[2, 0] = a[0, 2]
        a[2, 1] = a[1, 2]
        scale = a[0, 0] + a[1, 1] + a[2, 2]
        for _ in range(_SWEEPS):  # cyclic Jacobi rotations
            off = a[0, 1] * a[0, 1] + a[0, 2] * a[0, 2] + a[1, 2] * a[1, 2]
            if off <= 1e-30 * scale * scale:
                break
            for pq in range(3):
                p = 0 if pq < 2 else 1
                q = 1 if pq == 0 else 2
                apq = a[p, q]
                if apq == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * apq)
                t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta < 0.0:
                    t = -t
                cs = 1.0 / np.sqrt(t * t + 1.0)
                sn = t * cs
                for r in range(3):  # A <- A J (columns p, q)
                    arp = a[r, p]
                    arq = a[r, q]
                    a[r, p] = cs * arp - sn * arq
                    a[r, q] = sn * arp + cs * arq
                for r in range(3):  # A <- J^T A (rows p, q)
                    apr = a[p, r]
                    aqr = a[q, r]
                    a[p, r] = cs * apr - sn * aqr
                    a[q, r] = sn * apr + cs * aqr
                for r in range(3):  # V <- V J
                    vrp = v[r, p]
                    vrq = v[r, q]
                    v[r, p] = cs * vrp - sn * vrq
                    v[r, q] = sn * vrp + cs * vrq
        m = 0
        if a[1, 1] < a[m, m]:
            m = 1
        if a[2, 2] < a[m, m]:
            m = 2
        centre[i, 0] = c0
        centre[i, 1] = c1
        centre[i, 2] = c2
        normal[i, 0] = v[0, m]
        normal[i, 1] = v[1, m]
        normal[i, 2] = v[2, m]


@functools.lru_cache(maxsize=1)
def _compiled():
    """:func:`_planes_loops` compiled by numba, or None (:func:`grainshape._jit.compile_loops`)."""
    return compile_loops(_planes_loops)


def neighbourhood_planes(points, nb, *, compiled: bool = True):
    """``(centre (N, 3), normal (N, 3))``: the mean of the points ``points[nb[i]]`` of each row
    of ``nb (N, k)`` and the unit normal of their least-squares plane (any sign).
    ``compiled=False``: the numpy expressions whatever is installed."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    nb = np.ascontiguousarray(nb, dtype=np.int64)
    loops = _compiled() if compiled else None
    if loops is None:
        q = points[nb]
        c = q.mean(axis=1)
        _, vec = np.linalg.eigh(np.einsum("nki,nkj->nij", q - c[:, None], q - c[:, None]))
        return c, vec[:, :, 0]
    centre = np.empty((len(nb), 3))
    normal = np.empty((len(nb), 3))
    loops(points, nb, centre, normal)
    return centre, normal
