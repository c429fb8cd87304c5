"""Two-scale routes of issue 10: a coarse shape from the POD and copula, fine relief from elsewhere.

Every route starts from the size/shape-separated POD of the log radii on 10,000 directions
(direct path: ``GrainGenerator(normalize="mean_radius", transform="log")``'s working model) and
draws the coarse shape -- ``log R_m`` and the first ``kc`` coefficients -- from the Gaussian copula
with exact marginals. The fine relief comes from:

``field``
    a Gaussian random field on the sphere whose angular power spectrum is the pooled spectrum
    (real spherical harmonics up to ``--degree``, all grains) of the real grains' residuals
    beyond ``kc`` modes, normalised per grain; each generated grain's relief amplitude
    (``log sigma``) is one more copula variable. The field is made orthogonal to the ``kc``
    coarse modes. Second-order statistics of the relief (spectrum, amplitude, its dependence on
    the coarse shape) are those of the stones.
``facets``
    Voronoi-type facets: ``--vertices`` directions drawn by dart throwing (minimum separation
    ``--separation`` of the mean spacing, a blue-noise set, new for every grain) carry the
    grain's radii; the grain becomes the star-shaped polyhedron on them (spherical Delaunay
    triangulation, flat triangles), scaled back to its volume. ``--real`` facets the real
    stones' own ``kc``-mode shapes instead of generated ones (what faceting does by itself).
``donor``
    the relief (modes beyond ``kc``) of a real stone of similar coarse shape: one of the
    ``--knn`` nearest in the standardised coarse coefficients.
``closing``
    not a second scale but a filter of the best route's grains (energy 0.99, 75 modes): a
    morphological closing of ``log r`` on the sphere with the paraboloid ``theta^2 / (2 beta)``
    (``--beta``; a ball pressed on the surface from outside, of radius ``beta`` times the local
    radius), which fills the dents narrower than the ball and keeps every bump and edge.
    ``--real`` closes the real stones' own radial meshes instead.

Descriptors and KS tests against the 132 original meshes are those of
``benchmarks/original_match.py`` (its cache is shared). Usage::

    nice .venv/bin/python benchmarks/two_scale_routes.py field --kc 30
    nice .venv/bin/python benchmarks/two_scale_routes.py facets --kc 45 --vertices 96 --real
    nice .venv/bin/python benchmarks/two_scale_routes.py donor --kc 20
    nice .venv/bin/python benchmarks/two_scale_routes.py closing --beta 0.1 --angularity-subset 100
    nice .venv/bin/python benchmarks/two_scale_routes.py coherence     # relief vs coarse curvature

About 10 minutes a run on a busy 2-core machine (500 grains, angularity on 150).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import original_match as om


def coarse_model(m: int):
    from grainshape.generate import GrainGenerator
    from grainshape.pod import ShapeModel

    cache = om.Cache(Path("/tmp/grainshape-original-match"))
    ds = om.dataset(cache, m, "direct")
    gen = GrainGenerator(normalize="mean_radius", transform="log").fit(ShapeModel().fit(ds))
    return cache, ds, gen


def draw_coarse(columns: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    from grainshape.generate._copulas import COPULAS
    from grainshape.generate._marginals import EmpiricalMarginal

    copula = COPULAS["gaussian"]().fit(columns)
    marginals = EmpiricalMarginal(kind="exact").fit(columns)
    return marginals.ppf(copula.sample(n, rng))


def weighted_rms(f: np.ndarray, w: np.ndarray) -> np.ndarray:
    return np.sqrt((f ** 2 * w).sum(axis=1) / w.sum())


def field_route(args, ds, gen, rng):
    from grainshape.pod._harmonics import real_spherical_harmonics

    wm = gen.work_model_
    coef, modes, mean = (np.asarray(wm.coefficients_), np.asarray(wm.modes_),
                         np.asarray(wm.mean_))
    w, kc = gen._weights, args.kc
    resid = coef[:, kc:] @ modes[kc:]
    sigma = weighted_rms(resid, w)
    z = resid / sigma[:, None]
    x = draw_coarse(np.column_stack([gen._log_size, coef[:, :kc], np.log(sigma)]), args.n, rng)
    log_size, a, amp = x[:, 0], x[:, 1:1 + kc], np.exp(x[:, -1])
    sh = real_spherical_harmonics(ds.directions, args.degree)
    degree = np.floor(np.sqrt(np.arange(sh.shape[1]))).astype(int)
    power = (((z * w) @ sh) ** 2).mean(axis=0)
    spectrum = np.bincount(degree, power) / np.bincount(degree)
    f = (rng.standard_normal((args.n, sh.shape[1])) * np.sqrt(spectrum[degree])) @ sh.T
    f -= ((f * w) @ modes[:kc].T) @ modes[:kc]
    f /= weighted_rms(f, w)[:, None]
    y = mean + a @ modes[:kc] + amp[:, None] * f
    return np.exp(y) * np.exp(log_size)[:, None]


def _facet(radii: np.ndarray, d: np.ndarray, n_vertices: int, separation: float, rng
           ) -> np.ndarray:
    from scipy.spatial import ConvexHull

    cos_min = np.cos(separation * np.sqrt(4 * np.pi / n_vertices))
    chosen: list[int] = []
    for i in rng.permutation(len(d)):
        if not chosen or np.max(d[chosen] @ d[i]) < cos_min:
            chosen.append(int(i))
            if len(chosen) == n_vertices:
                break
    idx = np.array(chosen)
    hull = ConvexHull(d[idx])
    normal, offset = hull.equations[:, :3], -hull.equations[:, 3]
    dots = d @ normal.T
    with np.errstate(divide="ignore"):
        face = np.argmin(np.where(dots > 1e-12, offset / dots, np.inf), axis=1)
    p = d[idx] * radii[idx, None]
    tri = hull.simplices
    m = np.cross(p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]])
    return np.einsum("ij,ij->i", m, p[tri[:, 0]])[face] / np.einsum("ij,ij->i", m[face], d)


def facets_route(args, ds, gen, rng):
    wm = gen.work_model_
    coef, modes, mean = (np.asarray(wm.coefficients_), np.asarray(wm.modes_),
                         np.asarray(wm.mean_))
    kc = args.kc
    if args.real:
        log_size, a = gen._log_size, coef[:, :kc]
    else:
        x = draw_coarse(np.column_stack([gen._log_size, coef[:, :kc]]), args.n, rng)
        log_size, a = x[:, 0], x[:, 1:]
    radii = np.exp(mean + a @ modes[:kc]) * np.exp(log_size)[:, None]
    d = np.asarray(ds.directions.directions)
    w = np.asarray(ds.directions.weights)
    out = np.empty_like(radii)
    for i, r in enumerate(radii):
        f = _facet(r, d, args.vertices, args.separation, rng)
        out[i] = f * ((w @ r ** 3) / (w @ f ** 3)) ** (1 / 3)     # volume kept
    return out


def donor_route(args, ds, gen, rng):
    wm = gen.work_model_
    coef, modes, mean = (np.asarray(wm.coefficients_), np.asarray(wm.modes_),
                         np.asarray(wm.mean_))
    kc = args.kc
    x = draw_coarse(np.column_stack([gen._log_size, coef[:, :kc]]), args.n, rng)
    log_size, a = x[:, 0], x[:, 1:]
    scale = coef[:, :kc].std(axis=0)
    dist = (((a[:, None, :] - coef[None, :, :kc]) / scale) ** 2).sum(axis=-1)
    near = np.argsort(dist, axis=1)[:, :args.knn]
    donor = near[np.arange(args.n), rng.integers(0, args.knn, args.n)]
    y = mean + a @ modes[:kc] + coef[donor, kc:] @ modes[kc:]
    print(f"distinct donors: {len(set(donor.tolist()))} of {len(coef)}")
    return np.exp(y) * np.exp(log_size)[:, None]


def _neighbours(d: np.ndarray, theta_max: float) -> tuple[np.ndarray, np.ndarray]:
    """(M, K) indices of the directions within ``theta_max`` of each (padded with itself) and
    their angles."""
    from scipy.spatial import cKDTree

    lists = cKDTree(d).query_ball_point(d, 2 * np.sin(theta_max / 2))
    idx = np.repeat(np.arange(len(d))[:, None], max(len(v) for v in lists), axis=1)
    for i, v in enumerate(lists):
        idx[i, :len(v)] = v
    return idx, np.arccos(np.clip(np.einsum("ij,ikj->ik", d, d[idx]), -1.0, 1.0))


def closing_route(args, ds, gen, rng):
    from grainshape.generate import GrainGenerator
    from grainshape.pod import ShapeModel

    if args.real:
        radii = np.asarray(ds.radii)
    else:
        best = GrainGenerator(normalize="mean_radius", transform="log", energy=0.99)
        radii = np.asarray(best.fit(ShapeModel().fit(ds)).sample(args.n, args.seed).radii)
    d = np.asarray(ds.directions.directions)
    # the paraboloid reaches 0.6 (in log r) at theta_max: beyond it no relief is that deep
    idx, ang = _neighbours(d, min(np.sqrt(2 * args.beta * 0.6), 0.6))
    pen = ang ** 2 / (2 * args.beta)
    f = np.log(radii)
    out = np.empty_like(f)
    for s in range(0, len(f), 16):
        dilated = (f[s:s + 16][:, idx] - pen).max(axis=2)
        out[s:s + 16] = (dilated[:, idx] + pen).min(axis=2)
    print(f"closing beta {args.beta}: {idx.shape[1]} neighbours, mean change of log r "
          f"{np.mean(out - f):.4f}")
    return np.exp(out)


ROUTES = {"field": field_route, "facets": facets_route, "donor": donor_route,
          "closing": closing_route}


def coherence(args, ds, gen) -> None:
    """Can the relief be predicted from the coarse shape's local geometry? Pooled (all grains,
    all directions, solid-angle weighted) least squares of the residual beyond ``kc`` modes on
    nonlinear functions of the coarse shape's curvature (its spherical Laplacian, degree
    ``--degree``), each centred per grain; prints R^2 and each feature's correlation."""
    from grainshape.pod._harmonics import real_spherical_harmonics

    wm = gen.work_model_
    coef, modes, mean = (np.asarray(wm.coefficients_), np.asarray(wm.modes_),
                         np.asarray(wm.mean_))
    w = gen._weights
    sh = real_spherical_harmonics(ds.directions, args.degree)
    deg = np.floor(np.sqrt(np.arange(sh.shape[1])))
    for kc in (20, 30, 45):
        coarse = mean + coef[:, :kc] @ modes[:kc]
        resid = coef[:, kc:] @ modes[kc:]
        lap = (((coarse * w) @ sh) * (-deg * (deg + 1))) @ sh.T
        dev = coarse - coarse.mean(axis=1, keepdims=True)
        feats = {"laplacian": lap, "laplacian^2": lap ** 2, "|laplacian|": np.abs(lap),
                 "convex part": np.maximum(-lap, 0), "deviation^2": dev ** 2}
        x = np.stack([v - v.mean(axis=1, keepdims=True) for v in feats.values()], -1)
        x = x.reshape(-1, len(feats))
        y = resid.ravel()
        sw = np.sqrt(np.tile(w, len(resid)))
        beta = np.linalg.lstsq(x * sw[:, None], y * sw, rcond=None)[0]
        r2 = 1 - (((y - x @ beta) * sw) ** 2).sum() / ((y * sw) ** 2).sum()
        corr = ", ".join(f"{k} {np.corrcoef(x[:, i] * sw, y * sw)[0, 1]:+.3f}"
                         for i, k in enumerate(feats))
        print(f"kc {kc}: R^2 {r2:.4f}; correlations: {corr}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("route", choices=(*ROUTES, "coherence"))
    p.add_argument("--kc", type=int, default=30, help="coarse modes from the copula")
    p.add_argument("--degree", type=int, default=60, help="field: spherical-harmonic degree")
    p.add_argument("--vertices", type=int, default=96, help="facets: vertices per grain")
    p.add_argument("--separation", type=float, default=0.7, help="facets: dart-throwing "
                   "minimum separation, fraction of the mean vertex spacing")
    p.add_argument("--real", action="store_true", help="facets / closing: the real stones' "
                   "shapes instead of generated ones")
    p.add_argument("--beta", type=float, default=0.1, help="closing: ball radius / local radius")
    p.add_argument("--knn", type=int, default=3, help="donor: draw among the k nearest")
    p.add_argument("--directions", type=int, default=10000)
    p.add_argument("--n", type=int, default=500)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--angularity-subset", type=int, default=150)
    args = p.parse_args(argv)
    cache, ds, gen = coarse_model(args.directions)
    if args.route == "coherence":
        coherence(args, ds, gen)
        return 0
    rng = np.random.default_rng(args.seed)
    radii = ROUTES[args.route](args, ds, gen, rng)
    table = om.measure(radii, ds.directions, args.angularity_subset)
    result = om.ks(om.original_table(cache), table)
    print(f"{args.route}: {vars(args)}")
    print("| " + " | ".join(k for k in om.EIGHT) + " |")
    print("|" + "---|" * len(om.EIGHT))
    print("| " + " | ".join(f"{om._fmt_p(v[1])} ({v[2]:.4g})" for v in result.values()) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
