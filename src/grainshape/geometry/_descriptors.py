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
once, as polynomials in the radii with coefficients fixed per face
(:mod:`grainshape.geometry._radial`); it can compute a subset (``descriptors=``), e.g. the cheap
``"basic"`` descriptors of the registry that need neither principal frames nor convex hulls.

Descriptors that were not asked for are NaN in the :class:`ShapeDescriptors` arrays and absent
from :meth:`ShapeDescriptors.table` (whose keys are :attr:`ShapeDescriptors.computed`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._params import check_int
from ..errors import MeshQualityError, ParameterError
from ..mesh import TriangleMesh
from . import _registry as _reg
from ._frame import Frame, _flat_frames
from ._mass import _as_mesh_list, _chunks, _flat_batch, _flat_mass

__all__ = ["ShapeDescriptors", "descriptors", "radial_properties"]

#: Names accepted by ``radial_properties(descriptors=...)`` besides the registered descriptors
#: (read from the registry at call time).
def _groups() -> dict[str, tuple[str, ...]]:
    # opt-in descriptors (Descriptor.default False) are in no group: asked for by name only
    return {"all": _reg.descriptor_names("radial"),
            "basic": _reg.descriptor_names("radial", basic=True), "extents": ("L", "I", "S")}


#: Grains x max(faces, directions) handled at once by :func:`radial_properties` (blocks of about
#: 64 grains x 1000 faces: the (F, g) arrays stay in the CPU caches).
_RADIAL_CHUNK = 1 << 16

#: Grains per task of the convex hulls in worker processes (``jobs > 1``).
_HULL_TASK = 256

_SCALARS = ("volume", "area", "equivalent_diameter", "elongation", "flatness", "sphericity",
            "convexity", "mean_radius")


@dataclass(frozen=True, eq=False)
class ShapeDescriptors:
    """Shape descriptors of ``G`` grains (definitions: the descriptor registry,
    :data:`grainshape.geometry.DESCRIPTORS`, and docs/architecture.md, "Definitions").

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
    computed : tuple of str
        The registered descriptors that were computed, in registry order (default: all those
        of geometry). The others are NaN (columns of ``extents`` for L, I, S) and absent from
        :meth:`table`.
    extra : dict of str to (G,) arrays
        Registered descriptors beyond the fields above (e.g. added with
        :func:`~grainshape.geometry.register_descriptor`); also reachable as attributes.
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
    computed: tuple | None = None
    extra: dict = field(default_factory=dict)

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
        mesh_names = _reg.descriptor_names("mesh", extra=True)
        known = mesh_names + tuple(k for k in _reg.descriptor_names("radial", extra=True)
                                   if k not in mesh_names)
        extra = {}
        for key, value in dict(self.extra).items():
            if key not in _reg.DESCRIPTORS or key in _CORE:
                raise ParameterError(f"`extra` keys must be registered descriptors other than "
                                     f"{', '.join(_CORE)}; got {key!r}")
            value = np.array(value, dtype=np.float64)
            if value.shape != (n,):
                raise ParameterError(f"`extra[{key!r}]` must have shape ({n},), got "
                                     f"{value.shape}")
            value.setflags(write=False)
            extra[key] = value
        object.__setattr__(self, "extra", extra)
        computed = self.computed
        if computed is None:
            computed = tuple(k for k in known if k in _CORE or k in extra)
        computed = (computed,) if isinstance(computed, str) else tuple(computed)
        unknown = [key for key in computed if key not in known
                   or (key not in _CORE and key not in extra)]
        if unknown:
            raise ParameterError(f"`computed` must hold registered descriptors of meshes or "
                                 f"radial meshes {known} (with values), got {unknown[0]!r}")
        object.__setattr__(self, "computed", tuple(k for k in known if k in computed))

    def __getattr__(self, name):
        extra = self.__dict__.get("extra", {})
        if name in extra:
            return extra[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __len__(self) -> int:
        return len(self.volume)

    def table(self) -> dict[str, np.ndarray]:
        """Descriptors as ``{name: (G,) array}`` in registry order (volume, area, mean_radius,
        equivalent_diameter, elongation, flatness, sphericity, convexity, L, I, S, then any
        registered later), restricted to :attr:`computed`."""
        out = {key: getattr(self, key) for key in _SCALARS}
        out.update(L=self.extents[:, 0], I=self.extents[:, 1], S=self.extents[:, 2])
        out.update(self.extra)
        return {key: out[key] for key in self.computed}

    def to_dict(self) -> dict[str, list]:
        """JSON-ready ``{name: list}`` of :meth:`table`."""
        return {key: value.tolist() for key, value in self.table().items()}


#: Descriptors held in the fields of ShapeDescriptors (the others go to ``extra``).
_CORE = _SCALARS + ("L", "I", "S")


def _hull_volumes(points: Iterable[np.ndarray], labels, progress) -> np.ndarray:
    from ._hull import hull_volume

    items = progress(points) if progress is not None else points
    out = []
    for i, p in enumerate(items):
        path, desc = labels[i]
        out.append(hull_volume(p, where=path, what=desc))
    return np.array(out, dtype=np.float64)


def _assemble(volume, area, extents, hull_volume, mean_radius, computed: tuple[str, ...],
              *, meshes=None, radii=None, directions=None, unit: str = "",
              parameters=None, progress=None) -> ShapeDescriptors:
    """The registered descriptors ``computed`` from the measurements (their compute functions);
    the fields of those not computed are NaN."""
    extents = -np.sort(-np.asarray(extents, dtype=np.float64), axis=1)
    measures = _reg.Measures(volume=np.asarray(volume, dtype=np.float64),
                             area=np.asarray(area, dtype=np.float64), extents=extents,
                             hull_volume=np.asarray(hull_volume, dtype=np.float64),
                             mean_radius=np.asarray(mean_radius, dtype=np.float64),
                             meshes=meshes, radii=radii, directions=directions,
                             unit=unit or "", parameters=dict(parameters or {}),
                             progress=progress)
    values = _reg.compute_all(computed, measures)
    n = len(measures)
    fields = {key: values.get(key, np.full(n, np.nan)) for key in _SCALARS}
    fields["extents"] = np.stack([values.get(k, np.full(n, np.nan)) for k in ("L", "I", "S")],
                                 axis=1) if n else np.empty((0, 3))
    extra = {k: v for k, v in values.items() if k not in _CORE}
    return ShapeDescriptors(**fields, computed=computed, extra=extra)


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
                progress: Callable[[Iterable], Iterable] | None = None,
                extra=(), parameters=None) -> ShapeDescriptors:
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
        Wrapper of the per-grain convex-hull loop (e.g. tqdm), and of the loops of costly
        opt-in descriptors.
    extra : sequence of str, optional
        Opt-in descriptors to compute as well (``Descriptor.default`` False, e.g. ``"mass"``,
        ``"sieve_size"``; :func:`~grainshape.geometry.optional_descriptors`).
    parameters : mapping, optional
        Values of the parameters the asked descriptors declare (``{"density": 2700.0}``
        kg/m^3 for ``mass``). The grains' length unit is that of the meshes.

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
    chosen = _reg.descriptor_names("mesh", extra=extra)
    hull = (_hull_volumes((m.vertices for m in meshes), batch.labels, progress)
            if "hull" in _reg.needs_of(chosen) else np.full(len(meshes), np.nan))
    units = {m.unit for m in meshes}
    return _assemble(mass.volume, mass.area, np.stack([f.extents for f in frames]), hull,
                     _mean_radius_array(mean_radius, len(meshes)), chosen, meshes=meshes,
                     unit=units.pop() if len(units) == 1 else "", parameters=parameters,
                     progress=progress)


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


def _check_radii(radii, *, values: bool = True) -> np.ndarray:
    r = np.asarray(radii, dtype=np.float64)
    if r.ndim == 1:
        r = r[None]
    if r.ndim != 2 or r.shape[0] == 0 or r.shape[1] < 4:
        raise ParameterError(f"`radii` must be a (G, M) array with G >= 1 and M >= 4, got "
                             f"shape {np.shape(radii)}")
    if values:
        _check_radii_values(r, r)
    return r


def _check_radii_values(block: np.ndarray, r: np.ndarray) -> None:
    """ParameterError unless ``block`` (a part of ``r``) is finite and positive; the message
    counts the bad values of all of ``r``. No (G, M) temporaries when all is well."""
    if not (block.min() > 0 and np.isfinite(block.max())):
        finite = np.isfinite(r)
        raise ParameterError(
            f"`radii` must be finite and positive, got {np.count_nonzero(~finite)} non-finite "
            f"and {np.count_nonzero(finite & (r <= 0))} non-positive values")


def _selection(names) -> tuple[str, ...]:
    """Checked ``descriptors=`` argument -> the requested registered descriptors of radial
    meshes, in registry order."""
    items = (names,) if isinstance(names, str) else names
    try:
        items = list(items)
    except TypeError:
        raise ParameterError(f"`descriptors` must be a name or a sequence of names, got "
                             f"{type(names).__name__}") from None
    groups = _groups()
    known = _reg.descriptor_names("radial", extra=True)
    allowed = tuple(groups) + known
    chosen: set[str] = set()
    for item in items:
        if not isinstance(item, str) or item not in allowed:
            raise ParameterError(f"`descriptors` names must be among {', '.join(allowed)}; "
                                 f"got {item!r}")
        chosen.update(groups.get(item, (item,)))
    if not chosen:
        raise ParameterError("`descriptors` must name at least one descriptor, got an empty "
                             "sequence")
    return tuple(key for key in known if key in chosen)


def radial_properties(radii: np.ndarray, directions, *, descriptors="all", jobs: int = 1,
                      progress: Callable[[Iterable], Iterable] | None = None,
                      unit: str = "", parameters=None,
                      hull_volume: np.ndarray | None = None) -> ShapeDescriptors:
    """Shape descriptors of radial meshes, all grains at once.

    Grain ``g`` is the mesh with vertices ``radii[g, i] * directions.directions[i]`` on the
    triangulation ``directions.faces``. Volume ``sum_faces r_a r_b r_c det(d_a, d_b, d_c) / 6``,
    area (norms of ``r_b r_c (d_b x d_c) + r_c r_a (d_c x d_a) + r_a r_b (d_a x d_b)``) and the
    volume moments are polynomials in the radii with coefficients fixed per face, evaluated for
    blocks of grains in a few array passes; extents come from the principal frame of each radial
    mesh (batched ``eigh``); convexity is exactly 1 for a grain without reflex edge (its hull is
    the radial mesh itself), from the convex hull of its vertices otherwise
    (:func:`grainshape.geometry._hull.radial_hull_volumes`); mean radius
    ``sum_i w_i r_i / sum_i w_i``, i.e. ``(1 / 4 pi) sum_i w_i r_i`` for solid-angle weights
    summing to ``4 pi``. Details: :mod:`grainshape.geometry._radial`; definitions:
    docs/architecture.md, "Definitions". Memory: blocks of about ``2**16 / F`` grains, so the
    working arrays stay within a few MB whatever ``G`` (plus the ``(G,)`` results).

    Parameters
    ----------
    radii : (G, M) float array
        Positive radial distances (one row per grain; a (M,) array is one grain).
    directions : DirectionSet
        Any object with ``directions (M, 3)`` unit vectors, ``faces (F, 3)`` outward
        triangulation and ``weights (M,)`` solid angles.
    descriptors : str or sequence of str, optional
        What to compute: registered descriptor names (``descriptor_names("radial")``),
        ``"extents"`` (L, I, S), ``"basic"`` (``descriptor_names("radial", basic=True)``:
        volume, area, mean_radius, equivalent_diameter, sphericity; no frames, no hulls) or
        ``"all"`` (default). Cost, from cheap to dear: mean_radius;
        volume, equivalent_diameter; area, sphericity; L, I, S, elongation, flatness
        (moments and frames); convexity (hulls of the non-convex grains). Opt-in descriptors
        (``mass``, ``sieve_size``) are in no group: name them, e.g. ``("all", "mass")``.
    jobs : int, optional
        Worker processes for the convex hulls (:func:`grainshape.parallel.map_grains`);
        the results do not depend on it. Worth it for tens of thousands of non-convex grains.
    progress : callable, optional
        Wrapper of the convex-hull loop (e.g. tqdm): it yields once per block of
        ``_HULL_TASK`` grains that need a hull; also of the per-grain loops of costly opt-in
        descriptors (``sieve_size``).
    unit : str, optional
        Length unit of the radii, for descriptors with a fixed unit (``mass`` in kg,
        ``sieve_size`` in mm).
    parameters : mapping, optional
        Values of the parameters the asked descriptors declare (``{"density": 2700.0}``).
    hull_volume : (G,) float array, optional
        Convex-hull volumes already known for these radii (e.g. measured on the generator's
        candidates, :attr:`grainshape.generate.GeneratedGrains.hull_volume`); NaN entries are
        computed and, when the hulls are needed and ``hull_volume`` is a writable float64
        array, written into it (so a caller keeps them for a later call on the same radii).
        They must be the hulls of exactly these radial meshes.

    Returns
    -------
    ShapeDescriptors
        One entry per grain; ``computed`` lists the descriptors asked for, the others are NaN
        and absent from ``table()``.

    Raises
    ------
    ParameterError
        Bad ``radii``, ``directions``, ``descriptors`` or ``jobs``.
    MeshQualityError
        A radial mesh has a non-positive volume (inward or folded triangulation), or Qhull
        cannot build a hull.
    """
    from . import _radial

    r = _check_radii(radii, values=False)          # values: block by block, below
    d, f, w = _direction_arrays(directions, r.shape[1])
    chosen = _selection(descriptors)
    jobs = check_int(jobs, "jobs", low=1)
    needs = _reg.needs_of(chosen)
    need_extents = "extents" in needs
    need_hull = "hull" in needs
    need_volume = need_extents or need_hull or "volume" in needs
    need_area = "area" in needs
    n = len(r)
    top = _radial.topology(d, f)
    nan = np.full(n, np.nan)
    volume, area = nan.copy(), nan.copy()
    extents = np.full((n, 3), np.nan)
    convex = np.zeros(n, dtype=bool)
    mean_radius = nan.copy()
    need_mesh = need_volume or need_area or need_extents or need_hull
    size = min(n, radial_chunk(len(f), r.shape[1]))
    kernels = {size: _radial.Kernel(top, size)} if need_mesh else {}
    weights = w / w.sum()
    for sl in _chunks(n, size):
        rt = np.ascontiguousarray(r[sl].T)                           # (M, g), in cache now
        _check_radii_values(rt, r)
        if "mean_radius" in needs:
            mean_radius[sl] = weights @ rt
        if need_mesh:
            g = sl.stop - sl.start
            kernel = kernels.get(g) or kernels.setdefault(g, _radial.Kernel(top, g))
            part = kernel.measure(rt, volume=need_volume, area=need_area,
                                  extents=need_extents, convex=need_hull)
            if need_volume:
                volume[sl] = part.volume
                _check_volume(part.volume, part.area, sl.start)
            if need_area:
                area[sl] = part.area
            if need_extents:
                extents[sl] = part.extents
            if part.convex is not None:
                convex[sl] = part.convex
    hull = nan.copy()
    if need_hull:
        if hull_volume is not None:
            known = np.asarray(hull_volume, dtype=np.float64).ravel()
            if known.shape != (n,):
                raise ParameterError(f"`hull_volume` must have shape ({n},), one value per "
                                     f"grain, got {np.shape(hull_volume)}")
            hull[:] = known
        hull[convex] = volume[convex]
        todo = np.flatnonzero(~convex & np.isnan(hull))
        if len(todo):
            hull[todo] = _hull_volumes_of(r, top, todo, jobs, progress)
        if (isinstance(hull_volume, np.ndarray) and hull_volume.dtype == np.float64
                and hull_volume.flags.writeable and hull_volume.shape == (n,)):
            hull_volume[:] = hull
    return _assemble(volume, area, extents, hull, mean_radius, chosen, radii=r,
                     directions=directions, unit=unit, parameters=parameters, progress=progress)


def radial_chunk(n_faces: int, n_directions: int) -> int:
    """Grains per block of :func:`radial_properties` on a triangulation of ``n_faces`` faces
    and ``n_directions`` directions (blocks start at the first grain). A grain's descriptors
    can depend, in the last bits, on the block it was measured in (the moments' matrix products
    round by block): parts of a larger call that start at multiples of this give the same
    numbers as the call."""
    return max(1, _RADIAL_CHUNK // max(int(n_faces), int(n_directions)))


def _check_volume(volume: np.ndarray, area: np.ndarray | None, first: int) -> None:
    bad = ~(volume > (0.0 if area is None else 1e-12 * area ** 1.5))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        size = "" if area is None else f" for area {area[i]:.6g}"
        raise MeshQualityError(
            None, f"grain #{first + i} has a non-positive or negligible volume "
                  f"{volume[i]:.6g}{size} (open, inward-oriented or flat surface)")


def _hull_volumes_of(r: np.ndarray, top, todo: np.ndarray, jobs: int,
                     progress) -> np.ndarray:
    """Hull volumes of the radial meshes ``todo`` (indices), in blocks of ``_HULL_TASK``."""
    from ._hull import radial_hull_task

    def tasks():
        for a in range(0, len(todo), _HULL_TASK):
            idx = todo[a:a + _HULL_TASK]
            yield idx, r[idx]

    if jobs == 1 or len(todo) <= _HULL_TASK:
        loop = progress(tasks()) if progress is not None else tasks()
        return np.concatenate([radial_hull_task(top.directions, task) for task in loop])
    from functools import partial

    from ..parallel import map_grains

    parts = map_grains(partial(radial_hull_task, top.directions), list(tasks()), jobs=jobs,
                       chunksize=1, progress=progress)
    return np.concatenate(parts)
