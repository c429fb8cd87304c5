"""Robust smooth fit of the radial function to a scanned point cloud (points -> closed surface).

The grain is described as it is everywhere else in grainshape: by its radial function ``r(u)``
seen from the volume centroid. Here ``r`` is unknown at the nodes of a geodesic sphere
(icosahedron subdivided ``level`` times: 2562 nodes at level 4, 10242 at level 5) and linear on
its triangles; the points give the data, and a smoothness term fills what they do not say:

    minimize  sum_i w_i c_i^2 (r(u_i) - |p_i - o|)^2  +  lambda ||L r||^2

* ``u_i``, ``|p_i - o|``: direction and distance of point ``i`` from the centre ``o``; ``r(u_i)`` is
  the barycentric interpolation of the node radii in the node triangle that ``u_i`` falls in
  (one sparse row of three weights per point);
* ``c_i = |n_i . u_i|`` (clipped below at 0.2) turns the radial residual into the distance along
  the surface normal, which is where the scanner's noise is: with the file's normals, or normals
  estimated from the neighbours;
* ``w_i``: Tukey biweight of the normal residual with a cut-off of 4.685 robust standard
  deviations (1.4826 x median absolute residual), recomputed in a few iterations starting from
  plain least squares: stray points near the surface get weight 0 and are counted as rejected;
* ``L``: the umbrella Laplacian of the node graph, ``lambda = smoothing x sum(w c^2) / M`` so that
  the balance between data and smoothness does not depend on the number of points; the
  bi-Laplacian penalty makes holes and a missing bottom a smooth continuation of the surface
  around them (a thin-plate patch), not a flat lid.

The centre is updated to the volume centroid of the fitted surface and the fit repeated
(``centre_iterations``). One sparse symmetric solve of M unknowns per iteration (SuperLU).

The fit cannot describe a grain that is not star-shaped about its centroid: then whole sheets of
points get rejected, and :func:`fit_radial_surface` refuses the cloud when more than
``max_rejected`` of the points are rejected, or when a node radius is not positive (the centre
is outside the grain).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError, StarShapeError

__all__ = ["RadialFit", "fit_radial_surface", "geodesic_sphere"]

#: smoothing = AUTO_SMOOTHING x (robust noise scale / size)^2 when not given (see fit_radial_surface)
AUTO_SMOOTHING = 36_000.0
_COARSE_SMOOTHING = 0.3
_TUKEY = 4.685
_MIN_CUT = 2e-3   # Tukey cut-off never below 0.2 % of the size (clean, sharp-edged points)
_OFF = 0.01      # a point counts as off the surface (refusal test) beyond max(cut, 1 % of the size)
_MAD = 1.4826


@functools.lru_cache(maxsize=4)
def geodesic_sphere(level: int):
    """(M, 3) unit nodes, (F, 3) outward faces, (F, 3, 3) inverse corner matrices, face-centroid tree, Laplacian."""
    from scipy.sparse import coo_matrix, identity
    from scipy.spatial import cKDTree

    from ..mesh import subdivide_mesh, unit_icosahedron

    v, f = unit_icosahedron()
    for _ in range(level):
        v, f = subdivide_mesh(v, f, 1)
        v /= np.linalg.norm(v, axis=1, keepdims=True)
    corners = np.transpose(v[f], (0, 2, 1))  # columns are the corners
    inv = np.linalg.inv(corners)
    cent = v[f].mean(axis=1)
    tree = cKDTree(cent / np.linalg.norm(cent, axis=1, keepdims=True))
    e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    m = len(v)
    adj = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(m, m)).tocsr()
    adj = ((adj + adj.T) > 0).astype(np.float64)
    deg = np.asarray(adj.sum(axis=1)).ravel()
    lap = (identity(m, format="csr") - adj.multiply(1.0 / deg[:, None])).tocsr()
    return v, f, inv, tree, lap


def _locate(u: np.ndarray, level: int):
    """Face index (N,) and barycentric weights (N, 3) of the node triangle each unit ``u`` falls in."""
    _, f, inv, tree, _ = geodesic_sphere(level)
    _, face = tree.query(u, k=1)
    bary = np.einsum("nij,nj->ni", inv[face], u)
    bad = bary.min(axis=1) < -1e-12
    if bad.any():
        _, cand = tree.query(u[bad], k=8)
        b = np.einsum("nkij,nj->nki", inv[cand], u[bad])
        best = np.argmax(b.min(axis=2), axis=1)  # the candidate it is most inside
        face[bad] = cand[np.arange(len(cand)), best]
        bary[bad] = b[np.arange(len(cand)), best]
    bary = np.clip(bary, 0.0, None)
    return face, bary / bary.sum(axis=1, keepdims=True)


@dataclass(frozen=True)
class RadialFit:
    """Result of :func:`fit_radial_surface`.

    Attributes
    ----------
    vertices : (M, 3) float64
        ``centre + radii * nodes``: the closed fitted surface, outward faces ``faces``.
    faces : (F, 3) int64
    centre : (3,) float64
        Volume centroid of the fitted surface (last iteration).
    radii : (M,) float64
    inlier : (N,) bool
        Points that kept a positive robust weight.
    residual_scale : float
        Robust standard deviation of the normal residuals of the inliers.
    smoothing : float
        The smoothing weight used on the fine sphere.
    off : (N,) bool
        Points off the fitted surface: normal residual beyond the robust cut-off and 1 % of the
        size (stray points, and the sheets of a concave grain that no radial function reaches).
    """

    vertices: np.ndarray
    faces: np.ndarray
    centre: np.ndarray
    radii: np.ndarray
    inlier: np.ndarray
    residual_scale: float
    smoothing: float
    off: np.ndarray | None = None


def _volume_centroid(v, f):
    ref = v.mean(axis=0)
    a, b, c = (v[f[:, i]] - ref for i in range(3))
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
    total = vol.sum()
    return float(total), ref + (vol[:, None] * (a + b + c)).sum(axis=0) / (4.0 * total)


@functools.lru_cache(maxsize=4)
def _ltl(level: int):
    lap = geodesic_sphere(level)[4]
    return (lap.T @ lap).tocsr()


def _system(pts, o, level, nrm):
    """Sparse interpolation rows (N, M), ray distances (N,), squared normal cosines (N,)."""
    from scipy.sparse import csr_matrix

    nodes, faces, _, _, _ = geodesic_sphere(level)
    n, m = len(pts), len(nodes)
    d = pts - o
    r = np.linalg.norm(d, axis=1)
    ok = r > 0
    u = d / np.where(ok, r, 1.0)[:, None]
    u[~ok] = (0.0, 0.0, 1.0)
    face, bary = _locate(u, level)
    b = csr_matrix((bary.ravel(), (np.repeat(np.arange(n), 3), faces[face].ravel())), shape=(n, m))
    c = np.ones(n) if nrm is None else np.clip(np.abs(np.einsum("ij,ij->i", nrm, u)), 0.2, 1.0)
    return b, r, c, ok


def _robust_solves(b, r, c, ok, ltl, w, smoothing, iterations, size):
    """Iteratively reweighted (Tukey) least squares.

    The first step factors the symmetric system (SuperLU, minimum-degree ordering); the later
    steps, whose matrices differ only by the weights, are solved by conjugate gradients
    preconditioned with that factorization (a few iterations each).
    """
    from scipy.sparse.linalg import LinearOperator, cg, splu

    m = b.shape[1]
    c2 = c * c * ok
    x, lu, scale = None, None, 0.0
    for _ in range(iterations):
        wt = w * c2
        lam = smoothing * wt.sum() / m
        a = (b.T @ b.multiply(wt[:, None])).tocsr() + lam * ltl
        rhs = b.T @ (wt * r)
        if lu is None:
            lu = splu(a.tocsc(), permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
            x = lu.solve(rhs)
        else:
            pre = LinearOperator((m, m), matvec=lu.solve, dtype=np.float64)
            x, _ = cg(a, rhs, x0=x, M=pre, rtol=1e-10, maxiter=200)
        res = (b @ x - r) * c
        sel = w > 0
        scale = _MAD * float(np.median(np.abs(res[sel]))) if sel.any() else 0.0
        cut = max(_TUKEY * scale, _MIN_CUT * size)
        z = np.abs(res) / cut
        w = np.where(z < 1.0, (1.0 - z * z) ** 2, 0.0)
    return x, w, scale, res, cut


def fit_radial_surface(points, *, normals=None, centre=None, level: int = 5,
                       smoothing: float | None = None, robust_iterations: int = 4,
                       centre_iterations: int = 2, max_rejected: float = 0.2,
                       where: str = "<points>") -> RadialFit:
    """Fit a smooth closed radial surface to a point cloud (see the module docstring).

    The robust weights and the centre are found on the next coarser sphere (``level - 1``,
    direct sparse solves); the surface is then fitted at ``level`` with these weights (one
    solve, which also updates the weights reported).

    Parameters
    ----------
    points : (N, 3) array
    normals : (N, 3) array, optional
        Unit normals (any sign); without them the residual is taken along the ray.
    centre : (3,) array, optional
        Starting centre (default: the mean of the points).
    level : int
        Subdivisions of the icosahedron (3 to 6; 5 = 10242 nodes, 20480 triangles).
    smoothing : float, optional
        Weight of the bi-Laplacian term relative to the mean data weight per node (> 0).
        Default: ``AUTO_SMOOTHING x (s / size)^2``, where ``s`` is the robust residual scale of
        the coarse fit (an estimate of the noise along the normal) and ``size`` twice the RMS
        distance of the points from the centre, clipped to [0.05, 5]. The roughness that noise
        leaves in the fitted surface, and so its excess area, goes as noise^2 / smoothing: this
        rule keeps the excess area of noisy sphere and ellipsoid scans at 0.6 % to 0.8 % from
        0.2 % to 1 % noise, where a smoothing proportional to the noise leaves 0.4 % to 2.5 %
        (measured, docs/scans.md); on the sharper-edged stones it costs some rounding instead.
    robust_iterations, centre_iterations : int
        Reweighting steps per centre, and centre updates, on the coarse sphere.
    max_rejected : float
        Share of the points that the robust weights may reject before the cloud is refused.
    where : str
        Starts error messages (the file).

    Raises
    ------
    StarShapeError
        A node radius is not positive (the centre lies outside the grain), or more than
        ``max_rejected`` of the points lie off any radial surface (not star-shaped).
    """
    pts = np.asarray(points, dtype=np.float64)
    if not (isinstance(level, int | np.integer) and 3 <= level <= 6):  # (geodesic_sphere takes 0..)
        raise ParameterError(f"`level` must be an integer in 3..6, got {level!r}")
    if smoothing is not None and not (np.isfinite(smoothing) and smoothing > 0):
        raise ParameterError(f"`smoothing` must be a finite number > 0, got {smoothing!r}")
    if not 0 < max_rejected < 1:
        raise ParameterError(f"`max_rejected` must be in (0, 1), got {max_rejected!r}")
    nrm = None if normals is None else np.asarray(normals, dtype=np.float64)
    o = pts.mean(axis=0) if centre is None else np.asarray(centre, dtype=np.float64)
    size = 2.0 * float(np.sqrt(((pts - o) ** 2).sum(axis=1).mean()))
    coarse = level - 1
    cnodes, cfaces, _, _, _ = geodesic_sphere(coarse)
    cltl = _ltl(coarse)
    w = np.ones(len(pts))
    for it in range(max(1, centre_iterations)):
        b, r, c, ok = _system(pts, o, coarse, nrm)
        x, w, coarse_scale, _, _ = _robust_solves(b, r, c, ok, cltl,
                                            np.ones(len(pts)) if it == 0 else w,
                                            _COARSE_SMOOTHING if smoothing is None else smoothing,
                                            max(1, robust_iterations), size)
        _check_radii(x, where)
        _, o = _volume_centroid(o + x[:, None] * cnodes, cfaces)
    # fine level: the coarse robust weights, about the final centre, one more reweighting step
    nodes, faces, _, _, lap = geodesic_sphere(level)
    b, r, c, ok = _system(pts, o, level, nrm)
    if smoothing is None:
        smoothing = float(np.clip(AUTO_SMOOTHING * (coarse_scale / size) ** 2, 0.05, 5.0))
    x, w, scale, res, cut = _robust_solves(b, r, c, ok, _ltl(level), w, smoothing, 1, size)
    _check_radii(x, where)
    off = np.abs(res) > max(cut, _OFF * size)
    rejected = float(off.mean())
    if rejected > max_rejected:
        raise StarShapeError(where, f"{100 * rejected:.1f}% of the points lie off the fitted "
                                    f"radial surface (more than {100 * max_rejected:g}%): the "
                                    "points do not describe a grain star-shaped about its centroid")
    verts = o + x[:, None] * nodes
    return RadialFit(verts, faces.copy(), o, x, w > 0, scale, smoothing, off)


def _check_radii(x, where):
    if not (np.isfinite(x).all() and (x > 0).all()):
        raise StarShapeError(where, f"the centroid falls outside the points ({int((~(x > 0)).sum())} "
                                    f"of {len(x)} fitted radii are not positive); the grain is not "
                                    "star-shaped about it")
