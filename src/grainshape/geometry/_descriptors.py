"""Shape descriptors of grains: one array per descriptor, one entry per grain.

All definitions are those of docs/architecture.md, "Definitions":

* volume ``V`` and area ``A``: exact polyhedral sums (:mod:`grainshape.geometry._mass`);
* equivalent diameter ``d_eq = (6 V / pi)^(1/3)``;
* extents ``L >= I >= S``: ranges of the vertex coordinates along the principal axes
  (:mod:`grainshape.geometry._frame`), sorted decreasingly (for almost every grain this is the
  x, y, z order of the principal frame, but inertia order and vertex ranges may disagree for
  odd shapes, and the sorted values are the ones the ratios need);
* elongation ``I / L`` and flatness ``S / I`` (both in (0, 1]);
* sphericity (Wadell) ``pi^(1/3) (6 V)^(2/3) / A`` (1 for a sphere, less otherwise);
* convexity ``V / V_hull``, the hull being the convex hull of the vertices (scipy Qhull, the one
  per-grain loop);
* mean radius ``R_m = (1 / 4 pi) ∫ r(u) dΩ`` on a direction set with solid-angle weights; for
  meshes it is supplied by the caller (the radial module samples it), NaN when unknown.

:func:`radial_properties` computes the same descriptors for radial meshes (vertex
``r_i d_i`` for each direction ``d_i`` of a direction set, on its triangulation), all grains at
once: ``V = sum_faces r_a r_b r_c det(d_a, d_b, d_c) / 6``, area from the cross products, inertia
with :func:`~grainshape.geometry.shared_mass_properties`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ..errors import MeshQualityError, ParameterError
from ..mesh import TriangleMesh
from ._frame import Frame, _flat_frames, _principal_axes
from ._mass import _as_mesh_list, _chunks, _flat_batch, _flat_mass, _shared_mass

__all__ = ["ShapeDescriptors", "descriptors", "radial_properties", "TABLE_KEYS"]

#: Keys of :meth:`ShapeDescriptors.table`, in order.
TABLE_KEYS = ("volume", "area", "mean_radius", "equivalent_diameter", "elongation", "flatness",
              "sphericity", "convexity", "L", "I", "S")

#: Grains x max(faces, directions) handled at once by :func:`radial_properties`.
_RADIAL_CHUNK = 1 << 18

_SCALARS = ("volume", "area", "equivalent_diameter", "elongation", "flatness", "sphericity",
            "convexity", "mean_radius")


@dataclass(frozen=True, eq=False)
class ShapeDescriptors:
    """Shape descriptors of ``G`` grains (definitions: module docstring and
    docs/architecture.md, "Definitions").

    Attributes
    ----------
    volume, area : (G,) float64 arrays
        Exact volume and surface area.
    equivalent_diameter : (G,) float64 array
        ``(6 V / pi)^(1/3)``.
    extents : (G, 3) float64 array
        ``L >= I >= S``, sorted ranges of the vertices along the principal axes.
    elongation, flatness : (G,) float64 arrays
        ``I / L`` and ``S / I``.
    sphericity : (G,) float64 array
        Wadell's ``pi^(1/3) (6 V)^(2/3) / A``.
    convexity : (G,) float64 array
        ``V / V_hull``.
    mean_radius : (G,) float64 array
        Solid-angle mean of the radial distance from the centroid; NaN when not known.
    """

    volume: np.ndarray
    area: np.ndarray
    equivalent_diameter: np.ndarray
    extents: np.ndarray
    elongation: np.ndarray
    flatness: np.ndarray
    sphericity: np.ndarray
    convexity: np.ndarray
    mean_radius: np.ndarray

    def __post_init__(self):
        n = np.shape(self.volume)[0] if np.ndim(self.volume) == 1 else -1
        for name in _SCALARS + ("extents",):
            value = np.array(getattr(self, name), dtype=np.float64)
            shape = (n, 3) if name == "extents" else (n,)
            if n < 0 or value.shape != shape:
                text = "(G, 3)" if name == "extents" else "(G,)"
                raise ParameterError(f"`{name}` must have shape {text} with G = len(volume) = "
                                     f"{n}, got {value.shape}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def __len__(self) -> int:
        return len(self.volume)

    def table(self) -> dict[str, np.ndarray]:
        """Descriptors as ``{name: (G,) array}`` with the keys of :data:`TABLE_KEYS`:
        volume, area, mean_radius, equivalent_diameter, elongation, flatness, sphericity,
        convexity, L, I, S."""
        out = {key: getattr(self, key) for key in TABLE_KEYS[:8]}
        out.update(L=self.extents[:, 0], I=self.extents[:, 1], S=self.extents[:, 2])
        return out

    def to_dict(self) -> dict[str, list]:
        """JSON-ready ``{name: list}`` of :meth:`table`."""
        return {key: value.tolist() for key, value in self.table().items()}


def _hull_volumes(points: Iterable[np.ndarray], labels, progress) -> np.ndarray:
    from scipy.spatial import ConvexHull, QhullError

    items = progress(points) if progress is not None else points
    out = []
    for i, p in enumerate(items):
        try:
            out.append(ConvexHull(p).volume)
        except (QhullError, ValueError) as exc:
            path, desc = labels[i]
            raise MeshQualityError(
                path, f"{desc}: the convex hull of its vertices cannot be built "
                      f"({str(exc).splitlines()[0]})") from exc
    return np.array(out, dtype=np.float64)


def _assemble(volume, area, extents, hull_volume, mean_radius) -> ShapeDescriptors:
    extents = -np.sort(-np.asarray(extents, dtype=np.float64), axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        elongation = extents[:, 1] / extents[:, 0]
        flatness = extents[:, 2] / extents[:, 1]
    return ShapeDescriptors(
        volume=volume, area=area, equivalent_diameter=np.cbrt(6.0 * volume / np.pi),
        extents=extents, elongation=elongation, flatness=flatness,
        sphericity=np.cbrt(np.pi) * np.cbrt(6.0 * volume) ** 2 / area,
        convexity=volume / hull_volume, mean_radius=mean_radius)


def _mean_radius_array(mean_radius, n: int) -> np.ndarray:
    if mean_radius is None:
        return np.full(n, np.nan)
    r = np.asarray(mean_radius, dtype=np.float64)
    if r.shape == () and n == 1:
        r = r.reshape(1)
    if r.shape != (n,):
        raise ParameterError(f"`mean_radius` must have shape ({n},), one value per grain, got "
                             f"{r.shape}")
    bad = ~np.isnan(r) & ~(np.isfinite(r) & (r > 0))
    if bad.any():
        raise ParameterError(f"`mean_radius` must be positive and finite (NaN = unknown), got "
                             f"{r[bad][0]} for grain #{int(np.flatnonzero(bad)[0])}")
    return r


def descriptors(meshes: TriangleMesh | Sequence[TriangleMesh], *, mean_radius=None,
                frames: Sequence[Frame] | None = None,
                progress: Callable[[Iterable], Iterable] | None = None) -> ShapeDescriptors:
    """Shape descriptors of closed meshes (definitions: module docstring).

    Parameters
    ----------
    meshes : TriangleMesh or sequence of G TriangleMesh
        Closed, outward-oriented grains, in any position and orientation.
    mean_radius : (G,) float array, optional
        Mean radii from the radial sampling (NaN entries = unknown); all NaN when not given.
    frames : sequence of G Frame, optional
        Principal frames of the same grains, if already computed (their ``extents`` are used).
    progress : callable, optional
        Wrapper of the per-grain convex-hull loop (e.g. tqdm).

    Returns
    -------
    ShapeDescriptors
    """
    meshes = _as_mesh_list(meshes)
    batch = _flat_batch(meshes)
    mass = _flat_mass(batch)
    if frames is None:
        frames = _flat_frames(batch, mass)
    else:
        frames = list(frames)
        if len(frames) != len(meshes) or not all(isinstance(f, Frame) for f in frames):
            raise ParameterError(f"`frames` must be {len(meshes)} Frame objects, one per grain, "
                                 f"got {len(frames)} items")
    hull = _hull_volumes((m.vertices for m in meshes), batch.labels, progress)
    return _assemble(mass.volume, mass.area, np.stack([f.extents for f in frames]), hull,
                     _mean_radius_array(mean_radius, len(meshes)))


def _direction_arrays(directions, m: int):
    try:
        d = np.asarray(directions.directions, dtype=np.float64)
        f = np.asarray(directions.faces)
        w = np.asarray(directions.weights, dtype=np.float64)
    except AttributeError as exc:
        raise ParameterError(
            "`directions` must be a DirectionSet (attributes directions, faces, weights), got "
            f"{type(directions).__name__}") from exc
    if d.shape != (m, 3):
        raise ParameterError(f"`directions.directions` must have shape ({m}, 3) to match "
                             f"`radii`, got {d.shape}")
    if w.shape != (m,) or not (np.isfinite(w).all() and (w >= 0).all() and w.sum() > 0):
        raise ParameterError(f"`directions.weights` must be ({m},) finite non-negative solid "
                             f"angles, got shape {w.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
        raise ParameterError(f"`directions.faces` must be an (F, 3) integer array, got shape "
                             f"{f.shape} and dtype {f.dtype}")
    if f.shape[0] < 4 or f.min() < 0 or f.max() >= m:
        raise ParameterError(f"`directions.faces` must hold at least 4 triangles indexing "
                             f"0..{m - 1}, got {f.shape[0]} triangles indexing "
                             f"{f.min() if f.size else '-'}..{f.max() if f.size else '-'}")
    return d, f.astype(np.int64), w


def radial_properties(radii: np.ndarray, directions, *,
                      progress: Callable[[Iterable], Iterable] | None = None
                      ) -> ShapeDescriptors:
    """Shape descriptors of radial meshes, all grains at once.

    Grain ``g`` is the mesh with vertices ``radii[g, i] * directions.directions[i]`` on the
    triangulation ``directions.faces``. Volume ``sum_faces r_a r_b r_c det(d_a, d_b, d_c) / 6``
    and area (cross products) are batched polynomial formulas; extents come from the principal
    frame of each radial mesh (inertia by :func:`shared_mass_properties`); convexity from the
    convex hull of the vertices (per grain); mean radius ``sum_i w_i r_i / sum_i w_i``, i.e.
    ``(1 / 4 pi) sum_i w_i r_i`` for solid-angle weights summing to ``4 pi``. Definitions:
    docs/architecture.md, "Definitions".

    Parameters
    ----------
    radii : (G, M) float array
        Positive radial distances (one row per grain; a (M,) array is one grain).
    directions : DirectionSet
        Any object with ``directions (M, 3)`` unit vectors, ``faces (F, 3)`` outward
        triangulation and ``weights (M,)`` solid angles.
    progress : callable, optional
        Wrapper of the per-grain convex-hull loop (e.g. tqdm).

    Returns
    -------
    ShapeDescriptors
        One entry per grain.
    """
    r = np.asarray(radii, dtype=np.float64)
    if r.ndim == 1:
        r = r[None]
    if r.ndim != 2 or r.shape[0] == 0 or r.shape[1] < 4:
        raise ParameterError(f"`radii` must be a (G, M) array with G >= 1 and M >= 4, got "
                             f"shape {np.shape(radii)}")
    if not (np.isfinite(r).all() and (r > 0).all()):
        finite = np.isfinite(r)
        raise ParameterError(
            f"`radii` must be finite and positive, got {np.count_nonzero(~finite)} non-finite "
            f"and {np.count_nonzero(finite & (r <= 0))} non-positive values")
    d, f, w = _direction_arrays(directions, r.shape[1])
    n = len(r)
    det = np.einsum("fi,fi->f", d[f[:, 0]], np.cross(d[f[:, 1]], d[f[:, 2]]))
    volume, area, extents = np.empty(n), np.empty(n), np.empty((n, 3))
    # Chunks of grains bound the memory: (g, M, 3) vertices and (g, F) products at a time.
    for sl in _chunks(n, max(1, _RADIAL_CHUNK // max(len(f), r.shape[1]))):
        vertices = r[sl, :, None] * d[None]                                   # (g, M, 3)
        mass = _shared_mass(vertices, f, first=sl.start)
        volume[sl] = (r[sl, f[:, 0]] * r[sl, f[:, 1]] * r[sl, f[:, 2]]) @ det / 6.0
        area[sl] = mass.area
        _, axes = _principal_axes(mass.inertia)
        x = np.einsum("gij,gvj->gvi", axes, vertices - mass.centroid[:, None, :])
        extents[sl] = x.max(axis=1) - x.min(axis=1)
    labels = [(None, f"grain #{i}") for i in range(n)]
    hull = _hull_volumes((r[g, :, None] * d for g in range(n)), labels, progress)
    mean_radius = r @ w / w.sum()
    return _assemble(volume, area, extents, hull, mean_radius)
