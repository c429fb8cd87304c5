"""The radial dataset: aligned grains as a (grains x directions) matrix of radial distances.

:func:`build_dataset` follows the method: each grain is centred and rotated to its principal
frame (:func:`grainshape.geometry.align_all`), its radial function is sampled by ray casting
(:func:`cast_radii`) and brought onto the uniform set B2 (``directions``):

``path="two-stage"`` (the method's path)
    rays along the constant-step set B1, then linear interpolation onto B2
    (:func:`interpolate`). The paper projects scans onto B1 first because raw point clouds have
    no common directions; B1 defaults to the equal-step grid with about ``4 M`` directions
    (:func:`grainshape.sphere.constant_step_for`): its coarsest spacing, at the equator,
    ``pi sqrt(2 / N) = 2.2 / sqrt(M)``, is 0.63 times the mean spacing ``3.5 / sqrt(M)`` of B2, so
    the interpolation adds an error well below the sampling error of B2 itself.
``path="direct"``
    rays along B2 directly (what a triangle mesh allows; no interpolation error).

The non-star fraction is measured on the directions actually cast (B1 or B2). The properties are
those of the ORIGINAL meshes (:func:`grainshape.geometry.descriptors`), except the mean radius,
which is defined on B2 (docs/architecture.md, "Definitions"): the solid-angle weighted mean of the
B2 radii.

Measurements on the 132 embedded stones (``python benchmarks/radial_fidelity.py``; embree
engine, 2-core machine under load; median / max over stones of the absolute relative
difference):

(a) two-stage vs direct path, same B2:

    ======  =======  ===============  ===============  ===============  ===========  ========
    M       B1 size  radii (RMS)      radial volume    radial area      t two-stage  t direct
    ======  =======  ===============  ===============  ===============  ===========  ========
    500     1986     0.95 / 4.9 %     0.34 / 1.1 %     1.4 / 3.6 %      3.6 s        2.1 s
    2000    8066     0.38 / 3.5 %     0.12 / 0.55 %    0.63 / 1.8 %     4.4 s        2.8 s
    10000   40046    0.14 / 2.8 %     0.03 / 0.39 %    0.29 / 1.3 %     28 s         7.2 s
    ======  =======  ===============  ===============  ===============  ===========  ========

    The interpolated radii are slightly smoothed: the two-stage radial meshes are systematically
    smaller (signed median -0.34 % volume, -1.4 % area at M = 500). The maxima come from stones
    with sharp edges or thin non-star features that the equatorial B1 spacing misses.

(b) radial mesh (direct path) vs the original mesh, all 132 stones [the 58 stones with no ray
    crossing twice on 10000 directions]:

    ======  ============================  ============================
    M       volume                        area
    ======  ============================  ============================
    500     3.4 / 8.7 %  [3.2 / 6.3 %]    4.3 / 10.8 %  [4.0 / 6.0 %]
    2000    0.91 / 2.1 %  [0.84 / 1.7 %]  1.8 / 4.3 %  [1.7 / 2.3 %]
    10000   0.19 / 2.4 %  [0.18 / 0.39 %] 0.72 / 2.3 %  [0.70 / 0.89 %]
    ======  ============================  ============================

    The errors are negative (the radial mesh has its vertices on the surface and flat faces
    between them, a polyhedron inscribed in the convex parts) except the volume of 2 non-star
    stones at M = 10000 (up to +2.4 %): the outermost crossing fills the cavity under an
    overhang. On average 0.07 % of the directions of a stone cross its surface more than once.
"""

from __future__ import annotations

import csv
import functools
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .._files import atomic_write, load_archive, save_archive
from .._version import __version__
from ..errors import GrainshapeError, ModelFileError, ParameterError
from ..mesh import TriangleMesh
from ..sphere import DirectionSet, constant_step, constant_step_for, repulsion
from ._interpolate import interpolate
from ._rays import ENGINES, cast_radii

__all__ = ["RadialDataset", "build_dataset", "radial_mesh", "csv_columns"]

KIND = "radial-dataset"
FORMAT_VERSION = 1


def csv_columns() -> tuple[str, ...]:
    """Columns of :meth:`RadialDataset.write_properties_csv`: ``name`` and every registered
    descriptor (:func:`grainshape.geometry.property_columns`), in registry order."""
    from ..geometry import property_columns

    return ("name", *property_columns())

PATHS = ("two-stage", "direct")


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class RadialDataset:
    """Radial distances of G aligned grains along the M directions of a direction set.

    Attributes
    ----------
    directions : DirectionSet
        The common directions (B2).
    radii : (G, M) float64 array
        ``radii[g, i]``: distance from grain g's centroid to its outermost surface crossing along
        ``directions.directions[i]``, in the principal frame.
    names : tuple of G str
        Grain names.
    unit : str
        Length unit of the radii ("" when unknown).
    properties : dict of str -> (G,) float64 array
        Exact properties of the original meshes (keys of
        :meth:`grainshape.geometry.ShapeDescriptors.table`: volume, area, mean_radius,
        equivalent_diameter, elongation, flatness, sphericity, convexity, L, I, S); the mean
        radius is the one measured on ``directions``.
    non_star_fraction : (G,) float64 array
        Share of the sampled directions whose ray crosses the surface more than once.
    rotations : (G, 3, 3) float64 array or None
        Principal frames: aligned points are ``(p - centroid) @ rotation.T``.
    centroids : (G, 3) float64 array or None
        Centroids of the original meshes.
    reflected : (G,) bool array or None
        Whether each alignment mirrored the grain.
    provenance : dict
        How the dataset was built: ``path``, ``b1`` (size, kind, params) or None, ``engine``,
        ``grainshape_version``.
    """

    directions: DirectionSet
    radii: np.ndarray
    names: tuple = ()
    unit: str = ""
    properties: dict = field(default_factory=dict)
    non_star_fraction: np.ndarray | None = None
    rotations: np.ndarray | None = None
    centroids: np.ndarray | None = None
    reflected: np.ndarray | None = None
    provenance: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.directions, DirectionSet):
            raise ParameterError(
                f"`directions` must be a DirectionSet, got {type(self.directions).__name__}")
        r = np.asarray(self.radii, dtype=np.float64)
        m = len(self.directions)
        if r.ndim != 2 or r.shape[1] != m or r.shape[0] == 0:
            raise ParameterError(f"`radii` must have shape (G, {m}) with G >= 1, got {r.shape}")
        if not (np.all(np.isfinite(r)) and np.all(r > 0)):
            raise ParameterError("`radii` must be finite and positive")
        g = len(r)
        names = tuple(str(n) for n in self.names) if len(self.names) else tuple(
            f"grain_{i:03d}" for i in range(g))
        if len(names) != g:
            raise ParameterError(f"`names` must hold {g} names, got {len(names)}")
        props = {}
        for key, value in dict(self.properties).items():
            v = np.asarray(value, dtype=np.float64)
            if v.shape != (g,):
                raise ParameterError(f"property {key!r} must have shape ({g},), got {v.shape}")
            props[str(key)] = _readonly(v)
        nsf = (np.zeros(g) if self.non_star_fraction is None
               else np.asarray(self.non_star_fraction, dtype=np.float64))
        if nsf.shape != (g,) or np.any(~(nsf >= 0) | (nsf > 1)):
            raise ParameterError(f"`non_star_fraction` must be ({g},) values in [0, 1], got "
                                 f"shape {nsf.shape}")
        frames = {}
        for name, shape, dtype in (("rotations", (g, 3, 3), np.float64),
                                   ("centroids", (g, 3), np.float64),
                                   ("reflected", (g,), bool)):
            value = getattr(self, name)
            if value is not None:
                value = np.asarray(value, dtype=dtype)
                if value.shape != shape:
                    raise ParameterError(f"`{name}` must have shape {shape}, got {value.shape}")
                value = _readonly(value)
            frames[name] = value
        object.__setattr__(self, "radii", _readonly(r))
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "unit", str(self.unit))
        object.__setattr__(self, "properties", props)
        object.__setattr__(self, "non_star_fraction", _readonly(nsf))
        for name, value in frames.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "provenance", dict(self.provenance))

    def __len__(self) -> int:
        return len(self.radii)

    def __repr__(self) -> str:
        return (f"RadialDataset(grains={len(self)}, directions={len(self.directions)}, "
                f"unit={self.unit!r}, path={self.provenance.get('path')!r})")

    def mesh(self, index: int) -> TriangleMesh:
        """The radial mesh of grain ``index`` (vertices ``r_i d_i`` on the direction faces)."""
        return radial_mesh(self.radii[index], self.directions, name=self.names[index],
                           unit=self.unit)

    def subset(self, indices) -> RadialDataset:
        """A dataset with the grains selected by ``indices`` (ints, a slice or a (G,) bool mask)."""
        g = len(self)
        if isinstance(indices, slice):
            idx = np.arange(g)[indices]
        else:
            idx = np.asarray(indices)
            if idx.dtype == bool:
                if idx.shape != (g,):
                    raise ParameterError(f"a boolean `indices` mask must have shape ({g},), got "
                                         f"{idx.shape}")
                idx = np.flatnonzero(idx)
            elif idx.ndim != 1 or (idx.size and not np.issubdtype(idx.dtype, np.integer)):
                raise ParameterError(f"`indices` must be integers, a slice or a mask, got "
                                     f"{idx.dtype} array of shape {idx.shape}")
        if idx.size == 0:
            raise ParameterError("`indices` selects no grain")
        if idx.min() < -g or idx.max() >= g:
            raise ParameterError(f"`indices` must be in [-{g}, {g - 1}], got {idx.min()}..{idx.max()}")
        idx = np.asarray(idx, dtype=np.int64)

        def pick(a):
            return None if a is None else a[idx]

        return RadialDataset(
            directions=self.directions, radii=self.radii[idx],
            names=tuple(self.names[i] for i in idx), unit=self.unit,
            properties={k: v[idx] for k, v in self.properties.items()},
            non_star_fraction=self.non_star_fraction[idx], rotations=pick(self.rotations),
            centroids=pick(self.centroids), reflected=pick(self.reflected),
            provenance=self.provenance)

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike):
        """Write the dataset to one ``.npz`` archive (kind "radial-dataset", format 1)."""
        arrays = {"directions": self.directions.directions, "faces": self.directions.faces,
                  "weights": self.directions.weights, "radii": self.radii,
                  "non_star_fraction": self.non_star_fraction}
        for key, value in self.properties.items():
            arrays[f"property.{key}"] = value
        for name in ("rotations", "centroids", "reflected"):
            if getattr(self, name) is not None:
                arrays[name] = getattr(self, name)
        meta = {"names": list(self.names), "unit": self.unit,
                "direction_kind": self.directions.kind,
                "direction_params": self.directions.params,
                "property_keys": list(self.properties), "provenance": self.provenance}
        return save_archive(path, kind=KIND, format_version=FORMAT_VERSION, arrays=arrays,
                            meta=meta)

    @classmethod
    def load(cls, path: str | os.PathLike) -> RadialDataset:
        """Read a dataset written by :meth:`save`.

        Raises
        ------
        ModelFileError
            Missing, truncated, corrupt, foreign, newer-version or inconsistent file.
        """
        arrays, meta, _ = load_archive(path, kind=KIND, max_version=FORMAT_VERSION)
        try:
            directions = DirectionSet(arrays["directions"], arrays["faces"], arrays["weights"],
                                      kind=meta["direction_kind"],
                                      params=meta["direction_params"])
            props = {k: arrays[f"property.{k}"] for k in meta["property_keys"]}
            return cls(directions=directions, radii=arrays["radii"], names=tuple(meta["names"]),
                       unit=meta["unit"], properties=props,
                       non_star_fraction=arrays["non_star_fraction"],
                       rotations=arrays.get("rotations"), centroids=arrays.get("centroids"),
                       reflected=arrays.get("reflected"), provenance=meta.get("provenance", {}))
        except (KeyError, TypeError, ValueError, GrainshapeError) as exc:
            raise ModelFileError(path, f"is not a consistent radial dataset ({exc})") from exc

    def write_properties_csv(self, path: str | os.PathLike):
        """Write one row per grain with the columns of :func:`csv_columns` (atomic write).

        Properties missing from the dataset are written as ``nan``; numbers keep full
        precision (``repr`` of the float).
        """
        values = dict(self.properties)
        values["non_star_fraction"] = self.non_star_fraction
        with atomic_write(path) as handle:
            writer = csv.writer(handle, lineterminator="\n")
            columns = csv_columns()
            writer.writerow(columns)
            for i, name in enumerate(self.names):
                row = [name]
                for key in columns[1:]:
                    row.append(repr(float(values[key][i])) if key in values else "nan")
                writer.writerow(row)
        return path


def radial_mesh(radii, directions: DirectionSet, *, name: str = "", unit: str = "") -> TriangleMesh:
    """The star-shaped mesh with vertex ``radii[i] * directions.directions[i]``.

    Parameters
    ----------
    radii : (M,) array_like
        Positive radial distances.
    directions : DirectionSet
        Its outward faces become the mesh faces.
    name, unit : str
        Name and length unit of the mesh.

    Returns
    -------
    TriangleMesh
        Closed and outward-oriented (for positive radii), ``source="radial"``.
    """
    if not isinstance(directions, DirectionSet):
        raise ParameterError(
            f"`directions` must be a DirectionSet, got {type(directions).__name__}")
    r = np.asarray(radii, dtype=np.float64)
    if r.shape != (len(directions),):
        raise ParameterError(f"`radii` must have shape ({len(directions)},), got {r.shape}")
    if not (np.all(np.isfinite(r)) and np.all(r > 0)):
        raise ParameterError("`radii` must be finite and positive")
    return TriangleMesh(r[:, None] * directions.directions, directions.faces, name=name,
                        unit=unit, source="radial")


def _as_meshes(meshes) -> list[TriangleMesh]:
    if isinstance(meshes, TriangleMesh):
        return [meshes]
    try:
        out = list(meshes)
    except TypeError as exc:
        raise ParameterError(f"`meshes` must be TriangleMesh objects, got "
                             f"{type(meshes).__name__}") from exc
    if not out:
        raise ParameterError("`meshes` is empty: at least one grain is needed")
    for i, m in enumerate(out):
        if not isinstance(m, TriangleMesh):
            raise ParameterError(f"`meshes[{i}]` must be a TriangleMesh, got {type(m).__name__}")
    return out


def _resolve_directions(directions) -> DirectionSet:
    if isinstance(directions, DirectionSet):
        return directions
    if isinstance(directions, (int, np.integer)) and not isinstance(directions, bool):
        return repulsion(int(directions))
    raise ParameterError(f"`directions` must be a number of directions or a DirectionSet, got "
                         f"{directions!r}")


def _resolve_b1(b1, m: int) -> DirectionSet:
    if b1 is None:
        return _default_b1(m)
    if isinstance(b1, DirectionSet):
        return b1
    if isinstance(b1, (tuple, list)) and len(b1) == 2:
        return constant_step(*b1)
    raise ParameterError(f"`b1` must be None, (n_theta, n_phi) or a DirectionSet, got {b1!r}")


@functools.lru_cache(maxsize=4)
def _default_b1(m: int) -> DirectionSet:
    """The default B1 of ``m`` directions: built once (its Voronoi weights take about 8 ms,
    which ``grainshape analyze`` paid once per stone); a DirectionSet is read-only."""
    return constant_step_for(4 * m)


def build_dataset(meshes: TriangleMesh | Sequence[TriangleMesh], *, directions=500,
                  path: str = "two-stage", b1=None, engine: str = "auto",
                  progress: Callable[[Iterable], Iterable] | None = None) -> RadialDataset:
    """Align grains and sample their radial functions on a common direction set.

    Parameters
    ----------
    meshes : TriangleMesh or sequence of G TriangleMesh
        Closed, outward-oriented grains in any position and orientation.
    directions : int or DirectionSet
        B2: a number M of directions (``repulsion(M)``) or a set (default 500).
    path : {"two-stage", "direct"}
        Rays along B1 then interpolation onto B2 (the method), or rays along B2.
    b1 : None, (n_theta, n_phi) or DirectionSet
        B1 for the two-stage path; default ``constant_step_for(4 * M)`` (module docstring).
    engine : {"auto", "embree", "numpy"}
        Ray-casting engine (:func:`cast_radii`).
    progress : callable, optional
        Wrapper of the per-grain ray-casting loop (e.g. tqdm).

    Returns
    -------
    RadialDataset

    Raises
    ------
    StarShapeError
        A grain's centroid is outside it or its surface has holes (rays miss).
    """
    from ..geometry import align_all, descriptors

    grains = _as_meshes(meshes)
    b2 = _resolve_directions(directions)
    if path not in PATHS:
        raise ParameterError(f"`path` must be one of {PATHS}, got {path!r}")
    if engine not in ENGINES:
        raise ParameterError(f"`engine` must be one of {ENGINES}, got {engine!r}")
    cast_set = _resolve_b1(b1, len(b2)) if path == "two-stage" else b2
    aligned, frames = align_all(grains)
    iterator = range(len(aligned)) if progress is None else progress(range(len(aligned)))
    sampled = np.empty((len(aligned), len(cast_set)))
    nsf = np.empty(len(aligned))
    used = set()
    for i in iterator:   # one ray-casting scene per grain
        sample = cast_radii(aligned[i], cast_set, engine=engine)
        sampled[i] = sample.radii
        nsf[i] = sample.non_star_fraction
        used.add(sample.engine)
    radii = interpolate(sampled, cast_set, b2) if path == "two-stage" else sampled
    mean_radius = radii @ b2.weights / b2.weights.sum()
    props = descriptors(grains, mean_radius=mean_radius, frames=frames).table()
    units = {g.unit for g in grains}
    provenance = {
        "path": path,
        "b1": None if path == "direct" else {"n": len(cast_set), "kind": cast_set.kind,
                                             "params": cast_set.params},
        "directions": {"m": len(b2), "kind": b2.kind, "params": b2.params},
        "engine": "+".join(sorted(used)),
        "grainshape_version": __version__,
    }
    return RadialDataset(
        directions=b2, radii=radii, names=tuple(g.name or f"grain_{i:03d}"
                                                for i, g in enumerate(grains)),
        unit=units.pop() if len(units) == 1 else "", properties=props, non_star_fraction=nsf,
        rotations=np.stack([f.rotation for f in frames]),
        centroids=np.stack([f.centroid for f in frames]),
        reflected=np.array([f.reflected for f in frames]), provenance=provenance)

