"""The measures of the tests, from an engine's end state (SI units throughout).

* **Porosity of the central region** (settle): ``1 - V_solid / V_region`` by Monte Carlo
  (``n_points`` uniform points, a point is solid inside a grain: a convex polyhedron, or a sphere
  of a clump), in the box inset by ``inset`` from each side wall and from the floor, up to
  ``inset`` under the bed height ``H`` (``H`` = twice the median height of the grains' centres:
  a uniform bed of height ``H`` has its median centre at ``H / 2``). The standard error is
  ``sqrt(phi (1 - phi) / n_points)``.
* **In the repose test's column** (before the cylinder is lifted) the same two measures, in
  the cylinder inset by ``inset`` from its wall, the floor and the bed's top.
* **Mean coordination number** (settle): grain-grain contacts (a pair once) per grain, over the
  grains whose centre lies in the central region, ``Z = sum of their contacts / their count``
  (walls not counted).
* **Angle of repose** (repose): the free surface is the highest grain point in each cell of a
  polar grid about the heap's axis (the grains' mass centre; rings of ``d50 / 2``, 16 sectors);
  a ring's height is the median over its sectors (rings with grains in a quarter of the
  sectors at least). The angle is ``atan(-slope)`` of the least-squares line of ring height
  against radius over the rings from the highest one outwards whose height lies between 0.15
  and 0.85 of the heap's height (the rounded top and the toe left out); when fewer than three
  rings are in that band (a heap spread into a layer or two), over every ring from the highest
  outwards.
* **Shear** (direct shear at normal stress ``sigma``, a number or one per point): ``tau = F_x /
  A`` on the upper half box against the shear displacement ``u``; peak friction angle
  ``atan(max tau / sigma)``, the maximum of the running mean of ``tau / sigma`` over a 40th
  of the points (one noisy record point is no peak);
  residual ``atan(mean tau / sigma)`` over the last quarter of ``u``; dilatancy angle
  ``atan(max dh/du)`` of the lid height ``h`` (slopes over windows of a tenth of the run).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["central_porosity", "central_coordination", "repose_angle", "shear_measures"]


def _region(lo, hi, positions, inset):
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    height = 2.0 * float(np.median(np.asarray(positions)[:, 2] - lo[2]))
    a = lo + inset
    b = np.array([hi[0] - inset, hi[1] - inset, lo[2] + height - inset])
    return a, b, height


def _in_column(points, lo, hi, inset, round_):
    """Which ``points`` lie in the round column inscribed in the box ``lo``-``hi``, inset by
    ``inset`` from its side (all of them when ``round_`` is False)."""
    if not round_:
        return np.ones(len(points), dtype=bool)
    c = 0.5 * (np.asarray(lo, dtype=np.float64) + np.asarray(hi, dtype=np.float64))
    radius = 0.5 * (float(hi[0]) - float(lo[0])) - inset
    return np.hypot(points[:, 0] - c[0], points[:, 1] - c[1]) <= radius


def central_porosity(inside, lo, hi, positions, inset, *, n_points=50_000, rng=0,
                     round_=False):
    """``(porosity, stderr, region_lo, region_hi)``; ``inside(points) -> bool array``. None
    when the region is empty (a bed less than two insets high). ``round_``: the grains stand
    in a cylinder inscribed in the box ``lo``-``hi`` (the repose test's column), and the region
    is that cylinder inset by ``inset``; ``n_points`` are then the points kept inside it."""
    a, b, _ = _region(lo, hi, positions, inset)
    if np.any(b <= a):
        return None
    gen = np.random.default_rng(rng)
    pts = np.empty((0, 3))
    while len(pts) < n_points:
        more = a + gen.random((n_points, 3)) * (b - a)
        pts = np.vstack([pts, more[_in_column(more, lo, hi, inset, round_)]])
    pts = pts[:n_points]
    solid = float(np.mean(inside(pts)))
    return 1.0 - solid, math.sqrt(solid * (1 - solid) / n_points), a, b


def central_coordination(contacts, lo, hi, positions, inset, *, round_=False):
    """Mean grain-grain contacts of the grains whose centre is in the central region (and how
    many grains that is); over all grains when the region holds none. ``round_``: as for
    :func:`central_porosity`."""
    p = np.asarray(positions, dtype=np.float64)
    a, b, _ = _region(lo, hi, p, inset)
    count = np.zeros(len(p))
    for i, j in {tuple(sorted(c)) for c in contacts}:
        count[i] += 1
        count[j] += 1
    sel = np.all((p >= a) & (p <= b), axis=1) & _in_column(p, lo, hi, inset, round_)
    if not sel.any():
        sel = np.ones(len(p), dtype=bool)
    return float(count[sel].mean()), int(sel.sum())


def repose_angle(points, centre, d50, *, sectors=16, low=0.15, high=0.85):
    """Angle of repose (degrees) of a heap whose surface points (x, y, z; the floor at z = 0)
    are ``points``: see the module documentation. Returns ``(angle, rings)`` with ``rings`` the
    (radius, height, used) rows of the fit; the angle is NaN with fewer than 2 rings used."""
    p = np.asarray(points, dtype=np.float64)
    dx, dy = p[:, 0] - centre[0], p[:, 1] - centre[1]
    r = np.hypot(dx, dy)
    width = 0.5 * d50
    ring = (r // width).astype(int)
    sector = ((np.arctan2(dy, dx) + math.pi) / (2 * math.pi) * sectors).astype(int) % sectors
    top = {}
    for k, s, z in zip(ring, sector, p[:, 2], strict=True):
        key = (int(k), int(s))
        if z > top.get(key, -np.inf):
            top[key] = float(z)
    rows = []
    for k in range(int(ring.max()) + 1):
        zs = [top[k, s] for s in range(sectors) if (k, s) in top]
        if len(zs) >= sectors // 4:           # a ring the heap covers (a quarter of its sectors)
            rows.append([(k + 0.5) * width, float(np.median(zs))])
    rows = np.array(rows).reshape(-1, 2)
    if len(rows) < 3:
        return float("nan"), rows
    h = rows[:, 1].max()
    outward = np.arange(len(rows)) >= int(np.argmax(rows[:, 1]))     # from the summit out
    used = outward & (rows[:, 1] >= low * h) & (rows[:, 1] <= high * h)
    if used.sum() < 3:            # a heap spread into a layer or two: every ring outwards
        used = outward
    out = np.column_stack([rows, used])
    if used.sum() < 2:
        return float("nan"), out
    slope = np.polyfit(rows[used, 0], rows[used, 1], 1)[0]
    return float(math.degrees(math.atan(max(-slope, 0.0)))), out


def shear_measures(u, tau, h, sigma):
    """Peak and residual friction angles and the dilatancy angle (degrees) of one shear curve
    (displacement ``u`` m, shear stress ``tau`` Pa, lid height ``h`` m, normal stress ``sigma``
    Pa); see the module documentation."""
    u, tau, h = (np.asarray(x, dtype=np.float64) for x in (u, tau, h))
    ratio = tau / np.asarray(sigma, dtype=np.float64)
    k = max(1, len(ratio) // 40)
    smooth = np.convolve(ratio, np.ones(k) / k, mode="valid")      # running mean
    peak = math.degrees(math.atan(float(np.max(smooth))))
    last = u >= u.min() + 0.75 * (u.max() - u.min())
    residual = math.degrees(math.atan(float(np.mean(ratio[last]))))
    w = max(2, len(u) // 10)
    slopes = [(h[i + w] - h[i]) / (u[i + w] - u[i]) for i in range(len(u) - w)
              if u[i + w] > u[i]]
    dil = math.degrees(math.atan(max(slopes))) if slopes else float("nan")
    return {"peak_friction_angle": peak, "residual_friction_angle": residual,
            "dilatancy_angle": dil, "peak_stress_ratio": float(np.max(smooth))}
