"""Convex-hull volumes of many point sets, compiled: Quickhull in plain loops for numba.

:func:`hull_volume_loops` is the 3D Quickhull of Barber, Dobkin and Huhdanpaa (1996), the
algorithm Qhull implements, written over preallocated arrays so that numba compiles it and one
call measures a whole block of grains without a Python-level call per grain:

1. an initial tetrahedron of extreme points (the two farthest apart of the six coordinate
   extremes, the point farthest from their line, the point farthest from that plane);
2. every other point is put in the *outside set* of the face it lies farthest above (points
   below every face are inside and dropped for good);
3. while a face has an outside set: its farthest point ``p`` is added -- the faces ``p`` sees
   (a connected set, found breadth-first across edges from that face) are removed, their
   boundary (the *horizon*, one cycle of edges) is joined to ``p`` by new faces, and the
   outside points of the removed faces go to the new face they lie farthest above, if any;
4. the volume is the sum of the signed tetrahedra of the final faces with an interior point.

A point counts as above a face when its distance to the face's plane exceeds
``HULL_TOLERANCE`` times the largest coordinate magnitude of the grain: points within that
distance of the hull (coplanar or nearly so) are not made vertices, which changes the volume by
at most that distance times the area -- about 1e-13 relative, far below what any descriptor
resolves. Qhull makes the same kind of decision with its own tolerances, so the two volumes
agree to about 1e-13 relative, not bit for bit.

Every step checks what the algorithm relies on; when a check fails (a horizon that is not one
simple cycle, a new face without a normal or facing inwards, more faces than the work arrays
hold, a flat initial tetrahedron) the grain's volume is returned as NaN and the caller
(:func:`grainshape.geometry._hull.radial_hull_volumes`) asks Qhull for that grain instead. On
ballast-like grains of 500 to 10,000 vertices this never happened in the tests; it is the
safety net for degenerate inputs.
"""

from __future__ import annotations

import numpy as np

try:
    import numba
    from numba import prange
except ImportError:         # the loops stay plain Python (tests run them on tiny inputs)
    numba = None
    prange = range


def _compiled(func=None, *, parallel: bool = False, inline: bool = False):
    """``func`` compiled by numba (machine code cached on disk), or as it is without numba;
    ``inline``: compiled into each caller (a step of a hot loop, at no cost of a call)."""
    if func is None:
        return lambda f: _compiled(f, parallel=parallel, inline=inline)
    if numba is None:
        return func
    options = dict(nogil=True, boundscheck=False, parallel=parallel,
                   inline="always" if inline else "never")
    try:
        return numba.njit(cache=True, **options)(func)
    except RuntimeError:    # no writable cache location: compile in every process
        return numba.njit(**options)(func)


def _threads() -> int:
    return 1 if numba is None else numba.get_num_threads()


#: Distance above a face plane, relative to the largest coordinate magnitude of the grain, from
#: which a point is outside (see the module docstring).
HULL_TOLERANCE = 1e-13


@_compiled(inline=True)
def _cross(pts, a, b, c):
    """``(b - a) x (c - a)`` of the points ``a, b, c`` of ``pts``, as three numbers."""
    ux = pts[b, 0] - pts[a, 0]
    uy = pts[b, 1] - pts[a, 1]
    uz = pts[b, 2] - pts[a, 2]
    vx = pts[c, 0] - pts[a, 0]
    vy = pts[c, 1] - pts[a, 1]
    vz = pts[c, 2] - pts[a, 2]
    return uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx


@_compiled(inline=True)
def _plane(pts, a, b, c, normal, offset, f):
    """Unit normal and offset of the face ``(a, b, c)`` into ``normal[f]``, ``offset[f]``;
    False when the face has no normal (zero area)."""
    nx, ny, nz = _cross(pts, a, b, c)
    ln = np.sqrt(nx * nx + ny * ny + nz * nz)
    if not ln > 0.0:
        return False
    nx /= ln
    ny /= ln
    nz /= ln
    normal[f, 0] = nx
    normal[f, 1] = ny
    normal[f, 2] = nz
    offset[f] = nx * pts[a, 0] + ny * pts[a, 1] + nz * pts[a, 2]
    return True


@_compiled(inline=True)
def _distance(pts, q, normal, offset, f):
    return normal[f, 0] * pts[q, 0] + normal[f, 1] * pts[q, 1] + normal[f, 2] * pts[q, 2] \
        - offset[f]


@_compiled(inline=True)
def _new_face(f, alive, head, far, fard, seen):
    """Face ``f`` alive, with an empty outside set, not yet seen by a visibility search."""
    alive[f] = True
    head[f] = -1
    far[f] = -1
    fard[f] = 0.0
    seen[f] = -1


@_compiled
def _hull_volume_one(pts, fv, normal, offset, adj, alive, head, far, fard, nxt, seen, queue,
                     hz, vstamp, vedge, pending):
    """Volume of the convex hull of ``pts (n, 3)``, NaN when a check fails (module docstring).

    The other arguments are work arrays of capacity ``C`` faces (``fv, adj (C, 3)``,
    ``normal (C, 3)``, ``offset, alive, head, far, fard, seen, queue, pending (C,)``,
    ``hz (C, 4)``) and ``n`` points (``nxt, vstamp, vedge (n,)``).
    """
    n = pts.shape[0]
    cap = fv.shape[0]
    nan = np.nan
    if n < 4:
        return nan
    # scale and tolerance
    big = 0.0
    for i in range(n):
        for k in range(3):
            x = abs(pts[i, k])
            if x > big:
                big = x
    if not (big > 0.0 and big < np.inf):
        return nan
    eps = HULL_TOLERANCE * big
    # 1. initial tetrahedron: the farthest pair among the six coordinate extremes
    ext = np.empty(6, dtype=np.int64)
    for k in range(3):
        lo = 0
        hi = 0
        for i in range(n):
            if pts[i, k] < pts[lo, k]:
                lo = i
            if pts[i, k] > pts[hi, k]:
                hi = i
        ext[2 * k] = lo
        ext[2 * k + 1] = hi
    i0 = ext[0]
    i1 = ext[1]
    best = -1.0
    for s in range(6):
        for t in range(s + 1, 6):
            a = ext[s]
            b = ext[t]
            d2 = 0.0
            for k in range(3):
                d2 += (pts[a, k] - pts[b, k]) ** 2
            if d2 > best:
                best = d2
                i0 = a
                i1 = b
    i2 = -1
    best = 0.0
    for i in range(n):
        cx, cy, cz = _cross(pts, i0, i1, i)   # |.|^2: |i1 - i0|^2 x squared distance to the line
        d2 = cx * cx + cy * cy + cz * cz
        if d2 > best:
            best = d2
            i2 = i
    if i2 < 0:
        return nan
    if not _plane(pts, i0, i1, i2, normal, offset, 0):
        return nan
    i3 = -1
    best = 0.0
    for i in range(n):
        d = abs(_distance(pts, i, normal, offset, 0))
        if d > best:
            best = d
            i3 = i
    if i3 < 0 or best <= eps:
        return nan
    # interior point: the centroid of the tetrahedron (inside every later hull)
    ox = (pts[i0, 0] + pts[i1, 0] + pts[i2, 0] + pts[i3, 0]) / 4.0
    oy = (pts[i0, 1] + pts[i1, 1] + pts[i2, 1] + pts[i3, 1]) / 4.0
    oz = (pts[i0, 2] + pts[i1, 2] + pts[i2, 2] + pts[i3, 2]) / 4.0
    tet = (i0, i1, i2, i3)
    nf = 0
    for skip in range(4):
        a = -1
        b = -1
        c = -1
        for j in range(4):
            if j == skip:
                continue
            if a < 0:
                a = tet[j]
            elif b < 0:
                b = tet[j]
            else:
                c = tet[j]
        if not _plane(pts, a, b, c, normal, offset, nf):
            return nan
        if normal[nf, 0] * ox + normal[nf, 1] * oy + normal[nf, 2] * oz - offset[nf] > 0.0:
            b, c = c, b
            normal[nf, 0] = -normal[nf, 0]
            normal[nf, 1] = -normal[nf, 1]
            normal[nf, 2] = -normal[nf, 2]
            offset[nf] = -offset[nf]
        fv[nf, 0] = a
        fv[nf, 1] = b
        fv[nf, 2] = c
        nf += 1
    # adjacency of the tetrahedron: the face across edge (u, v) holds the edge (v, u)
    for f in range(4):
        for k in range(3):
            u = fv[f, k]
            v = fv[f, (k + 1) % 3]
            adj[f, k] = -1
            for g in range(4):
                if g == f:
                    continue
                for h in range(3):
                    if fv[g, h] == v and fv[g, (h + 1) % 3] == u:
                        adj[f, k] = g
            if adj[f, k] < 0:
                return nan
    for f in range(4):
        _new_face(f, alive, head, far, fard, seen)
    # 2. outside sets
    for i in range(n):
        vstamp[i] = -1
        if i == i0 or i == i1 or i == i2 or i == i3:
            continue
        bf = -1
        bd = eps
        for f in range(4):
            d = _distance(pts, i, normal, offset, f)
            if d > bd:
                bd = d
                bf = f
        if bf >= 0:
            nxt[i] = head[bf]
            head[bf] = i
            if bd > fard[bf]:
                fard[bf] = bd
                far[bf] = i
    npend = 0
    for f in range(4):
        if head[f] >= 0:
            pending[npend] = f
            npend += 1
    # 3. add the farthest point of a face with an outside set, until none is left
    stamp = 0
    while npend > 0:
        npend -= 1
        f0 = pending[npend]
        if not alive[f0] or head[f0] < 0:
            continue
        p = far[f0]
        stamp += 1
        # visible faces, breadth-first from f0; horizon edges (u, v, face beyond, its edge)
        seen[f0] = stamp
        queue[0] = f0
        nq = 1
        qi = 0
        nh = 0
        while qi < nq:
            f = queue[qi]
            qi += 1
            for k in range(3):
                g = adj[f, k]
                if seen[g] == stamp:
                    continue
                if _distance(pts, p, normal, offset, g) > eps:
                    seen[g] = stamp
                    queue[nq] = g
                    nq += 1
                else:
                    if nh >= cap:
                        return nan
                    hz[nh, 0] = fv[f, k]
                    hz[nh, 1] = fv[f, (k + 1) % 3]
                    hz[nh, 2] = g
                    back = -1
                    for h in range(3):
                        if adj[g, h] == f:
                            back = h
                    if back < 0:
                        return nan
                    hz[nh, 3] = back
                    nh += 1
        # the horizon must be one simple cycle: each vertex starts one edge and ends one
        for e in range(nh):
            u = hz[e, 0]
            if vstamp[u] == stamp:
                return nan
            vstamp[u] = stamp
            vedge[u] = e
        for e in range(nh):
            if vstamp[hz[e, 1]] != stamp:
                return nan
        if nf + nh > cap:
            return nan
        first = nf
        for e in range(nh):
            u = hz[e, 0]
            v = hz[e, 1]
            f = first + e
            fv[f, 0] = u
            fv[f, 1] = v
            fv[f, 2] = p
            if not _plane(pts, u, v, p, normal, offset, f):
                return nan
            if normal[f, 0] * ox + normal[f, 1] * oy + normal[f, 2] * oz - offset[f] >= 0.0:
                return nan
            g = hz[e, 2]
            adj[f, 0] = g
            adj[g, hz[e, 3]] = f
            _new_face(f, alive, head, far, fard, seen)
        for e in range(nh):
            f = first + e
            e2 = vedge[hz[e, 1]]
            adj[f, 1] = first + e2
            adj[first + e2, 2] = f
        nf += nh
        # one traversal of a closed cycle visits every edge: nh steps from edge 0 back to it
        e = 0
        for _ in range(nh):
            e = vedge[hz[e, 1]]
        if e != 0:
            return nan
        # 4. the outside points of the removed faces go to the new faces
        for qi in range(nq):
            f = queue[qi]
            alive[f] = False
            q = head[f]
            while q >= 0:
                q_next = nxt[q]
                if q != p:
                    bf = -1
                    bd = eps
                    for g in range(first, nf):
                        d = _distance(pts, q, normal, offset, g)
                        if d > bd:
                            bd = d
                            bf = g
                    if bf >= 0:
                        nxt[q] = head[bf]
                        head[bf] = q
                        if bd > fard[bf]:
                            fard[bf] = bd
                            far[bf] = q
                q = q_next
            head[f] = -1
        for g in range(first, nf):
            if head[g] >= 0:
                if npend >= cap:
                    return nan
                pending[npend] = g
                npend += 1
    # 5. volume: signed tetrahedra of the faces with the interior point
    vol = 0.0
    for f in range(nf):
        if not alive[f]:
            continue
        a = fv[f, 0]
        b = fv[f, 1]
        c = fv[f, 2]
        ax = pts[a, 0] - ox
        ay = pts[a, 1] - oy
        az = pts[a, 2] - oz
        bx = pts[b, 0] - ox
        by = pts[b, 1] - oy
        bz = pts[b, 2] - oz
        cx = pts[c, 0] - ox
        cy = pts[c, 1] - oy
        cz = pts[c, 2] - oz
        vol += ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx) + az * (bx * cy - by * cx)
    return vol / 6.0


@_compiled
def _hull_block(radii, directions, out, lo, hi):
    """:func:`hull_volume_loops` of the grains ``lo .. hi - 1``, with work arrays of its own."""
    m = radii.shape[1]
    cap = 16 * m + 64
    pts = np.empty((m, 3))
    fv = np.empty((cap, 3), dtype=np.int64)
    normal = np.empty((cap, 3))
    offset = np.empty(cap)
    adj = np.empty((cap, 3), dtype=np.int64)
    alive = np.zeros(cap, dtype=np.bool_)
    head = np.empty(cap, dtype=np.int64)
    far = np.empty(cap, dtype=np.int64)
    fard = np.empty(cap)
    seen = np.empty(cap, dtype=np.int64)
    queue = np.empty(cap, dtype=np.int64)
    pending = np.empty(cap, dtype=np.int64)
    hz = np.empty((cap, 4), dtype=np.int64)
    nxt = np.empty(m, dtype=np.int64)
    vstamp = np.empty(m, dtype=np.int64)
    vedge = np.empty(m, dtype=np.int64)
    for j in range(lo, hi):
        for i in range(m):
            r = radii[j, i]
            pts[i, 0] = r * directions[i, 0]
            pts[i, 1] = r * directions[i, 1]
            pts[i, 2] = r * directions[i, 2]
        out[j] = _hull_volume_one(pts, fv, normal, offset, adj, alive, head, far, fard, nxt,
                                  seen, queue, hz, vstamp, vedge, pending)


@_compiled(parallel=True)
def _hull_blocks(radii, directions, out, parts):
    b = radii.shape[0]
    for t in prange(parts):
        _hull_block(radii, directions, out, t * b // parts, (t + 1) * b // parts)


def hull_volume_loops(radii, directions, out, threads: int | None = None):
    """Convex-hull volumes of the radial point sets ``radii[j, i] * directions[i]`` of
    ``radii (b, M)`` into ``out (b,)`` (NaN where the checks of the module docstring fail).

    The grains are shared among ``threads`` (default: numba's thread count) threads; a grain's
    volume does not depend on which thread computes it, nor on the other grains.
    """
    b = radii.shape[0]
    parts = max(1, min(_threads() if threads is None else int(threads), b // 8))
    if parts == 1:
        _hull_block(radii, directions, out, 0, b)
    else:
        _hull_blocks(radii, directions, out, parts)
