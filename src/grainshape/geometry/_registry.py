"""The descriptor registry: every per-grain descriptor grainshape measures, in one table.

In the spirit of scikit-image's ``regionprops`` table: one :class:`Descriptor` entry per
descriptor gives its name, human label and symbol, dimension (power of the length unit), a
one-line definition (the full one is in docs/architecture.md, "Definitions"), where it can be
computed (``"mesh"``: exact closed meshes, :func:`grainshape.geometry.descriptors`;
``"radial"``: radial meshes, :func:`grainshape.geometry.radial_properties`; ``"sampling"``:
measured by the radial sampling itself), what measurements it needs (``"volume"``, ``"area"``,
``"extents"`` from the principal frames, ``"hull"`` for convex hulls, ``"mean_radius"`` from
the direction weights) and the function that computes it from those measurements.

Everything that lists descriptors reads this registry at call time: the columns of every
``properties.csv`` (:func:`property_columns`), the descriptor tables
(:meth:`grainshape.geometry.ShapeDescriptors.table`), the printed summaries, the KS tables and
studies (:func:`ks_descriptors`), the dependence comparison, the figures' axis labels and the
report. Adding a descriptor is one :func:`register_descriptor` call (or one entry below) with its
compute function; nothing else needs editing.

**Opt-in descriptors** (``Descriptor(default=False)``): a descriptor that is costly (a search over
orientations, a fine resampling) or needs an input the geometry does not have (a density) is
registered like the others but computed and written only when asked for by name: every selector
takes ``extra=("mass", ...)`` (:func:`property_columns`, :func:`descriptor_names`,
:func:`ks_descriptors`, ...), :func:`grainshape.geometry.descriptors` takes ``extra=`` and
:func:`grainshape.geometry.radial_properties` takes the names in ``descriptors=``. A descriptor
that needs a parameter declares it (``parameters=("density",)``); the caller gives its value in
``parameters={"density": 2700.0}`` and the compute function reads ``measures.parameters``;
asking for it without the value raises a :class:`ParameterError` naming the parameter. Registered
opt-in descriptors: ``mass`` (kg, needs ``density`` in kg/m^3) and ``sieve_size`` (mm, the
smallest square aperture, :func:`grainshape.geometry.sieve_size`), the columns of
``grainshape specimen``'s properties.csv; ``angularity`` (radians, the difference of normals of
:func:`grainshape.geometry.angularity`, 0.05 - 0.3 s a grain), eighth in the KS tables when
asked for (``grainshape validate --angularity``, ``report`` / ``demo --angularity N``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from ..units import mm_per
from ._sieve import sieve_size

__all__ = ["Descriptor", "Measures", "DESCRIPTORS", "register_descriptor", "descriptor_names",
           "property_columns", "ks_descriptors", "summary_descriptors", "dependence_descriptors",
           "optional_descriptors"]

#: Where a descriptor can be computed.
SOURCES = ("mesh", "radial", "sampling")
#: Measurements a compute function may use (``Measures`` attributes), cheap to dear.
NEEDS = ("mean_radius", "volume", "area", "extents", "hull")


@dataclass(frozen=True, eq=False)
class Measures:
    """The measurements of ``G`` grains a compute function receives.

    Attributes
    ----------
    volume, area, mean_radius, hull_volume : (G,) float64 arrays
        Exact volume and area, solid-angle mean radius (NaN when unknown), convex-hull volume;
        NaN where the measurement was not needed.
    extents : (G, 3) float64 array
        ``L >= I >= S`` (sorted principal-frame vertex ranges); NaN when not needed.
    meshes : sequence of TriangleMesh or None
        The closed meshes (source ``"mesh"``).
    radii : (G, M) float64 array or None
        The radii (source ``"radial"``), with ``directions`` their DirectionSet.
    unit : str
        Length unit of the grains ("cm"; "" when unknown), for descriptors with a fixed unit
        (``Descriptor.fixed_unit``: mass in kg, sieve size in mm).
    parameters : mapping of str to object
        Values of the parameters descriptors declare (``Descriptor.parameters``), e.g.
        ``{"density": 2700.0}`` (kg/m^3).
    progress : callable or None
        Wrapper of the per-grain loops of costly descriptors (e.g. tqdm).
    """

    volume: np.ndarray
    area: np.ndarray
    extents: np.ndarray
    hull_volume: np.ndarray
    mean_radius: np.ndarray
    meshes: object = None
    radii: np.ndarray | None = None
    directions: object = None
    unit: str = ""
    parameters: Mapping = field(default_factory=dict)
    progress: Callable[[Iterable], Iterable] | None = None

    def __len__(self) -> int:
        return len(self.volume)

    def points(self) -> list[np.ndarray]:
        """Per grain, its vertices (N, 3): the meshes' or ``radii[g, i] * directions[i]``."""
        if self.meshes is not None:
            return [np.asarray(m.vertices, dtype=np.float64) for m in self.meshes]
        if self.radii is None:
            raise ParameterError("these measures hold neither meshes nor radii: no vertices")
        d = np.asarray(self.directions.directions, dtype=np.float64)
        return [r[:, None] * d for r in np.asarray(self.radii, dtype=np.float64)]

    def parameter(self, name: str, what: str) -> object:
        """The value of parameter ``name``; ParameterError naming it (and ``what`` needs it)."""
        value = self.parameters.get(name) if self.parameters else None
        if value is None:
            raise ParameterError(f"{what} needs the parameter `{name}`: give it in "
                                 f"`parameters` (e.g. parameters={{{name!r}: ...}})")
        return value


def measures_of(n: int, **fields) -> Measures:
    """:class:`Measures` of ``n`` grains with the given fields, the other arrays NaN (for
    descriptors that need none of them, e.g. :func:`compute_all` of ``sieve_size``)."""
    nan = np.full(n, np.nan)
    base = dict(volume=nan, area=nan, extents=np.full((n, 3), np.nan), hull_volume=nan,
                mean_radius=nan)
    base.update(fields)
    return Measures(**base)


@dataclass(frozen=True)
class Descriptor:
    """One registered per-grain descriptor.

    Attributes
    ----------
    name : str
        Column name (a Python identifier).
    label : str
        Human name of figure axes and tables ("Surface area").
    symbol : str
        Short symbol ("S", "R_m"), "" for none.
    dimension : int
        Power of the length unit: 3 for a volume (length^3), 0 for a ratio.
    definition : str
        One line; docs/architecture.md, "Definitions" has the full one.
    sources : tuple of str
        Where it is computed: ``"mesh"``, ``"radial"``, ``"sampling"`` (see the module doc).
    needs : tuple of str
        Measurements used by ``compute`` (:data:`NEEDS`); ``"basic"`` descriptors need neither
        ``"extents"`` (principal frames) nor ``"hull"``.
    compute : callable or None
        ``compute(measures: Measures) -> (G,) array``; None for ``"sampling"`` descriptors,
        which the radial sampling fills in.
    ks : int or None
        Rank in the KS tables and studies (the paper's Tables 1-2 list surface, volume and mean
        radius first); None: not tested by default.
    summary : bool
        Row of the printed / report summary of a properties table.
    dependence : bool
        Part of the Kendall dependence comparison of descriptors.
    default : bool
        True: part of every properties table (the selectors return it). False: an opt-in
        descriptor, costly or needing an input the geometry does not have (a density),
        computed and written only when asked for by name (``extra=`` of the selectors and of
        :func:`~grainshape.geometry.descriptors`, ``descriptors=`` of
        :func:`~grainshape.geometry.radial_properties`).
    parameters : tuple of str
        Names of the parameters ``compute`` reads from ``Measures.parameters`` ("density");
        :func:`compute_all` refuses to compute it without them.
    fixed_unit : str
        Its unit when it does not follow the grains' length unit ("kg", "mm"; the compute
        function converts with ``Measures.unit``); "" for the usual rule of ``dimension``.
    """

    name: str
    label: str
    symbol: str
    dimension: int
    definition: str
    sources: tuple[str, ...] = ("mesh", "radial")
    needs: tuple[str, ...] = ()
    compute: Callable[[Measures], np.ndarray] | None = field(default=None, repr=False)
    ks: int | None = None
    summary: bool = False
    dependence: bool = False
    default: bool = True
    parameters: tuple[str, ...] = ()
    fixed_unit: str = ""

    def __post_init__(self):
        if not self.name.isidentifier():
            raise ParameterError(f"`name` must be an identifier, got {self.name!r}")
        bad = [s for s in self.sources if s not in SOURCES]
        if bad or not self.sources:
            raise ParameterError(f"`sources` must be among {SOURCES}, got {self.sources!r}")
        bad = [n for n in self.needs if n not in NEEDS]
        if bad:
            raise ParameterError(f"`needs` must be among {NEEDS}, got {bad[0]!r}")
        if (self.compute is None) != (self.sources == ("sampling",)):
            raise ParameterError(f"descriptor {self.name!r}: `compute` is required unless the "
                                 "only source is 'sampling'")

    @property
    def basic(self) -> bool:
        """Computable without principal frames or convex hulls."""
        return not ({"extents", "hull"} & set(self.needs))

    @property
    def unit_dimension(self) -> str:
        """``"length^3"``, ``"length"`` or ``"1"``."""
        return {0: "1", 1: "length"}.get(self.dimension, f"length^{self.dimension}")

    def unit(self, length_unit: str) -> str:
        """The unit for grains measured in ``length_unit`` ("cm^3"; "" for ratios; the fixed
        unit, "kg", of a descriptor that has one)."""
        if self.fixed_unit:
            return self.fixed_unit
        if self.dimension == 0 or not length_unit:
            return ""
        return length_unit if self.dimension == 1 else f"{length_unit}^{self.dimension}"


def _ratio(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return a / b


def _sphericity(m: Measures) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.cbrt(np.pi) * np.cbrt(6.0 * m.volume) ** 2 / m.area


def _mm_per_unit(m: Measures, what: str) -> float:
    return mm_per(m.unit, what=what)


def _mass(m: Measures) -> np.ndarray:
    """Mass in kg: density (kg/m^3) times the exact volume, converted from the grains' unit."""
    density = m.parameter("density", "the descriptor 'mass'")
    if isinstance(density, bool) or not np.isfinite(density) or density <= 0:
        raise ParameterError(f"`density` must be a positive number of kg/m^3, got {density!r}")
    metres = _mm_per_unit(m, "the grains (for their mass in kg)") * 1e-3
    return float(density) * m.volume * metres ** 3


def _sieve_size(m: Measures) -> np.ndarray:
    """Sieve size in mm (:func:`grainshape.geometry.sieve_size` of each grain's vertices)."""
    mm = _mm_per_unit(m, "the grains (for their sieve size in mm)")
    points = m.points()
    items = points if m.progress is None else m.progress(points)
    return np.array([sieve_size(p) for p in items], dtype=np.float64) * mm


def _angularity(m: Measures) -> np.ndarray:
    """Angularity in radians (:func:`grainshape.geometry.angularity`: difference of normals at
    0.1 and 0.2 ``d_eq``) of the meshes, or of the radial meshes ``r_i d_i`` on the direction
    set's triangulation."""
    from ..mesh import TriangleMesh
    from ._angularity import angularity

    if m.meshes is not None:
        meshes = list(m.meshes)
    elif m.radii is not None:
        d = np.asarray(m.directions.directions, dtype=np.float64)
        f = np.asarray(m.directions.faces)
        meshes = [TriangleMesh(r[:, None] * d, f) for r in np.asarray(m.radii, dtype=np.float64)]
    else:
        raise ParameterError("the descriptor 'angularity' needs the meshes or the radii")
    return angularity(meshes, progress=m.progress)


#: The registry, in the column order of every properties table (name -> Descriptor).
DESCRIPTORS: dict[str, Descriptor] = {}


def register_descriptor(descriptor: Descriptor, *, replace: bool = False) -> Descriptor:
    """Add ``descriptor`` to the registry (at the end of the column order) and return it."""
    if not isinstance(descriptor, Descriptor):
        raise ParameterError(f"`descriptor` must be a Descriptor, got {type(descriptor).__name__}")
    if descriptor.name in DESCRIPTORS and not replace:
        raise ParameterError(f"descriptor {descriptor.name!r} is already registered")
    DESCRIPTORS[descriptor.name] = descriptor
    return descriptor


for _d in (
    Descriptor("volume", "Volume", "V", 3, "exact sum over the signed tetrahedra of the "
               "triangles", needs=("volume",), compute=lambda m: m.volume, ks=2, summary=True,
               dependence=True),
    Descriptor("area", "Surface area", "S", 2, "sum of the triangle areas",
               needs=("area",), compute=lambda m: m.area, ks=1, summary=True, dependence=True),
    Descriptor("mean_radius", "Mean radius", "R_m", 1, "(1 / 4 pi) ∫ r(u) dΩ on the "
               "direction set, solid-angle weights", needs=("mean_radius",),
               compute=lambda m: m.mean_radius, ks=3, summary=True, dependence=True),
    Descriptor("equivalent_diameter", "Equivalent diameter", "d_eq", 1, "(6 V / pi)^(1/3)",
               needs=("volume",), compute=lambda m: np.cbrt(6.0 * m.volume / np.pi)),
    Descriptor("elongation", "Elongation I/L", "I/L", 0, "I / L of the principal-frame "
               "extents", needs=("extents",), compute=lambda m: _ratio(m.extents[:, 1],
                                                                       m.extents[:, 0]),
               ks=5, summary=True, dependence=True),
    Descriptor("flatness", "Flatness S/I", "S/I", 0, "S / I of the principal-frame extents",
               needs=("extents",), compute=lambda m: _ratio(m.extents[:, 2], m.extents[:, 1]),
               ks=6, summary=True, dependence=True),
    Descriptor("sphericity", "Sphericity", "Ψ", 0, "Wadell: pi^(1/3) (6 V)^(2/3) / A",
               needs=("volume", "area"), compute=_sphericity, ks=4, summary=True,
               dependence=True),
    Descriptor("convexity", "Convexity", "C", 0, "V / V_convex_hull",
               needs=("volume", "hull"), compute=lambda m: _ratio(m.volume, m.hull_volume),
               ks=7, summary=True, dependence=True),
    Descriptor("non_star_fraction", "Non-star fraction", "", 0, "share of the sampled "
               "directions whose ray crosses the surface more than once",
               sources=("sampling",)),
    Descriptor("L", "L", "", 1, "longest principal-frame extent", needs=("extents",),
               compute=lambda m: m.extents[:, 0]),
    Descriptor("I", "I", "", 1, "intermediate principal-frame extent", needs=("extents",),
               compute=lambda m: m.extents[:, 1]),
    Descriptor("S", "S", "", 1, "shortest principal-frame extent", needs=("extents",),
               compute=lambda m: m.extents[:, 2]),
    # opt-in (default=False): written by `grainshape specimen`, on request elsewhere
    Descriptor("mass", "Mass", "m", 3, "density x volume (kg; needs the density in kg/m^3)",
               needs=("volume",), compute=_mass, default=False, parameters=("density",),
               fixed_unit="kg"),
    Descriptor("sieve_size", "Sieve size", "s", 1, "side of the smallest square aperture the "
               "grain passes through (mm; docs/dem.md)", compute=_sieve_size, default=False,
               fixed_unit="mm"),
    # opt-in: a resampling of every surface, about 0.05 - 0.3 s a grain (docs/architecture.md)
    Descriptor("angularity", "Angularity", "", 0, "area mean of the angle between the normals "
               "smoothed at 0.1 and 0.2 d_eq (radians; docs/architecture.md)",
               compute=_angularity, ks=8, default=False, fixed_unit="rad"),
):
    register_descriptor(_d)
del _d


def optional_descriptors() -> tuple[str, ...]:
    """The opt-in descriptors (``default=False``), in column order."""
    return tuple(d.name for d in DESCRIPTORS.values() if not d.default)


def _requested(extra) -> set[str]:
    """Checked ``extra`` (names, or True for every opt-in descriptor) -> a set of names."""
    if extra is True:
        return set(optional_descriptors())
    if extra is None or extra is False:
        return set()
    items = (extra,) if isinstance(extra, str) else tuple(extra)
    unknown = [x for x in items if not isinstance(x, str) or x not in DESCRIPTORS]
    if unknown:
        raise ParameterError(f"`extra` must name registered descriptors ({', '.join(DESCRIPTORS)}), "
                             f"got {unknown[0]!r}")
    return set(items)


def _chosen(extra) -> list[Descriptor]:
    """Registered descriptors in column order: the default ones and those named in ``extra``."""
    asked = _requested(extra)
    return [d for d in DESCRIPTORS.values() if d.default or d.name in asked]


def descriptor_names(source: str | None = None, *, basic: bool | None = None,
                     extra=()) -> tuple[str, ...]:
    """Registered names in column order, those computable from ``source`` (``"mesh"``,
    ``"radial"``, ``"sampling"``; None: all), only the basic ones with ``basic=True``.
    Opt-in descriptors only when named in ``extra`` (``extra=True``: all of them)."""
    if source is not None and source not in SOURCES:
        raise ParameterError(f"`source` must be one of {SOURCES} or None, got {source!r}")
    return tuple(d.name for d in _chosen(extra)
                 if (source is None or source in d.sources)
                 and (basic is None or d.basic == basic))


def property_columns(extra=()) -> tuple[str, ...]:
    """Columns of every properties.csv after ``name``: the registered default descriptors,
    and the opt-in ones named in ``extra`` (e.g. ``("mass", "sieve_size")``), in registry
    order."""
    return tuple(d.name for d in _chosen(extra))


def ks_descriptors(extra=()) -> tuple[str, ...]:
    """Descriptors of the KS tables and studies, by their ``ks`` rank (opt-in ones only when
    named in ``extra``)."""
    ranked = [(d.ks, i, d.name) for i, d in enumerate(_chosen(extra)) if d.ks is not None]
    return tuple(name for *_, name in sorted(ranked))


def summary_descriptors(extra=()) -> tuple[str, ...]:
    """Rows of the summary of a properties table, in column order (opt-in ones only when
    named in ``extra``)."""
    return tuple(d.name for d in _chosen(extra) if d.summary)


def dependence_descriptors(extra=()) -> tuple[str, ...]:
    """Descriptors of the Kendall dependence comparison, in column order (opt-in ones only
    when named in ``extra``)."""
    return tuple(d.name for d in _chosen(extra) if d.dependence)


def needs_of(names) -> set[str]:
    """Measurements the descriptors ``names`` need (``"hull"`` implies ``"volume"``)."""
    out: set[str] = set()
    for name in names:
        out.update(DESCRIPTORS[name].needs)
    return out


def compute_all(names, measures: Measures) -> dict[str, np.ndarray]:
    """``{name: (G,) float64 array}`` of the registered descriptors ``names``.

    Raises ParameterError when a descriptor's declared parameter is missing from
    ``measures.parameters``."""
    n = len(measures)
    for name in names:
        for p in DESCRIPTORS[name].parameters:
            measures.parameter(p, f"the descriptor {name!r}")
    out = {}
    for name in names:
        value = np.asarray(DESCRIPTORS[name].compute(measures), dtype=np.float64)
        if value.shape != (n,):
            raise ParameterError(f"descriptor {name!r}: its compute function returned shape "
                                 f"{value.shape}, expected ({n},)")
        out[name] = value
    return out
