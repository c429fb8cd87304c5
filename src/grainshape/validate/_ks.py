"""Two-sample comparisons of grain sets: Kolmogorov-Smirnov tables and Kendall dependence.

The paper validates generated sets by two-sample Kolmogorov-Smirnov tests of their surface,
volume and mean-radius distributions against the real grains (its Tables 1 and 2 report the
p-values). :func:`ks_table` does this for any descriptors with :func:`grainshape._kstest.ks_2samp`
(two-sided; the exact p-value for samples of up to 10,000 values, as ``scipy.stats.ks_2samp``'s
``method="auto"``, scipy's asymptotic one beyond). A high p-value means
the test finds no difference; with 132 real grains the test cannot see differences smaller than
about ``1.36 / sqrt(132) = 0.12`` in CDF, whatever the size of the generated set.

Marginals are not everything: :func:`kendall_comparison` and :func:`descriptor_dependence` compare
the Kendall rank-correlation matrices of two sets (POD coefficients, or descriptors such as volume
vs elongation), summarised by the largest and mean absolute difference of their off-diagonal
entries.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import atomic_write
from .._params import check_array, check_int
from ..errors import GrainReadError, ParameterError

__all__ = [
    "KSRow",
    "KSTable",
    "ks_table",
    "compare_sets",
    "read_property_csv",
    "DependenceComparison",
    "kendall_comparison",
    "descriptor_dependence",
    "default_descriptors",
    "KS_HEADERS",
]

#: Columns of the printed KS tables (:meth:`KSTable.summary_table`).
KS_HEADERS = ("descriptor", "statistic", "pvalue", "n_real", "n_other", "real_median",
              "other_median")


def default_descriptors() -> tuple[str, ...]:
    """The descriptors KS tables test by default, from the registry
    (:func:`grainshape.geometry.ks_descriptors`: area, volume, mean_radius, sphericity,
    elongation, flatness, convexity, then any registered with a ``ks`` rank)."""
    from ..geometry import ks_descriptors

    return ks_descriptors()


def _sample(values, name: str, source: str = "", column: str = "") -> np.ndarray:
    """Finite values of a 1-D sample (non-finite entries are dropped: counts show it); ``source``,
    the file the values come from, is named when there are too few."""
    a = check_array(values, name, ndim=1)
    a = a[np.isfinite(a)]
    if a.size < 2 and source:
        raise GrainReadError(source, f"has {a.size} grain(s) with a value of {column}: comparing "
                                     "two sets of grains needs at least 2 grains in each")
    if a.size < 2:
        raise ParameterError(f"`{name}` needs at least 2 finite values, got {a.size}")
    return a


class PropertyTable(dict):
    """The numeric columns of a property CSV file (:func:`read_property_csv`); ``source``: the file."""

    def __init__(self, columns, source: str = ""):
        super().__init__(columns)
        self.source = str(source)


@dataclass(frozen=True)
class KSRow:
    """One two-sample Kolmogorov-Smirnov test.

    Attributes
    ----------
    descriptor : str
    statistic : float
        Largest distance between the two empirical CDFs, in ``[0, 1]``.
    pvalue : float
        Two-sided p-value (:func:`grainshape._kstest.ks_2samp`).
    n_real, n_other : int
        Finite values compared.
    real_median, other_median : float
    """

    descriptor: str
    statistic: float
    pvalue: float
    n_real: int
    n_other: int
    real_median: float
    other_median: float

    def to_dict(self) -> dict:
        return {"descriptor": self.descriptor, "statistic": self.statistic, "pvalue": self.pvalue,
                "n_real": self.n_real, "n_other": self.n_other, "real_median": self.real_median,
                "other_median": self.other_median}


@dataclass(frozen=True)
class KSTable:
    """Kolmogorov-Smirnov tests of several descriptors between two sets.

    Attributes
    ----------
    rows : tuple of KSRow
        One per descriptor, in the order asked.
    label : str
        What was compared ("generated 1000 vs real radial", ...).
    """

    rows: tuple[KSRow, ...]
    label: str = ""

    def __post_init__(self):
        object.__setattr__(self, "rows", tuple(self.rows))

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self):
        return iter(self.rows)

    @property
    def descriptors(self) -> tuple[str, ...]:
        return tuple(r.descriptor for r in self.rows)

    def row(self, descriptor: str) -> KSRow:
        for r in self.rows:
            if r.descriptor == descriptor:
                return r
        raise ParameterError(f"`descriptor` must be one of {self.descriptors}, got {descriptor!r}")

    def statistic(self, descriptor: str) -> float:
        return self.row(descriptor).statistic

    def pvalue(self, descriptor: str) -> float:
        return self.row(descriptor).pvalue

    @property
    def mean_statistic(self) -> float:
        """Mean KS statistic over the descriptors (lower is closer)."""
        return float(np.mean([r.statistic for r in self.rows]))

    @property
    def min_pvalue(self) -> float:
        return float(min(r.pvalue for r in self.rows))

    def to_dict(self) -> dict:
        return {"label": self.label, "rows": [r.to_dict() for r in self.rows],
                "mean_statistic": self.mean_statistic, "min_pvalue": self.min_pvalue}

    def summary_table(self) -> tuple[tuple[str, ...], list[tuple]]:
        """Printable ``(headers, rows)``: one row per descriptor with the :data:`KS_HEADERS`."""
        return KS_HEADERS, [tuple(r.to_dict()[h] for h in KS_HEADERS) for r in self.rows]

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the rows (one per descriptor) as CSV, atomically."""
        fields = list(KSRow.__dataclass_fields__)
        with atomic_write(path, "w") as handle:
            writer = csv.DictWriter(handle, fieldnames=["label", *fields])
            writer.writeheader()
            for r in self.rows:
                writer.writerow({"label": self.label, **r.to_dict()})
        return Path(path)


def ks_table(real: Mapping[str, np.ndarray], other: Mapping[str, np.ndarray], *,
             descriptors: Sequence[str] | None = None, label: str = "") -> KSTable:
    """Two-sample KS test of each descriptor between two sets of grains.

    Parameters
    ----------
    real : mapping of str to (n,) array
        Descriptor values of the reference set (e.g. ``ShapeDescriptors.table()`` of real grains).
    other : mapping of str to (m,) array
        Descriptor values of the compared set (generated, reconstructed...).
    descriptors : sequence of str, optional
        Keys to compare (default: :func:`default_descriptors`, from the registry); each must be
        present in both. Non-finite values are dropped (the row's
        ``n_real`` / ``n_other`` count the values used).
    label : str

    Returns
    -------
    KSTable

    Raises
    ------
    ParameterError
        A descriptor missing from one of the sets, fewer than 2 finite values, no descriptors.
    """
    from .._kstest import ks_2samp

    if descriptors is None:
        descriptors = default_descriptors()
    if isinstance(descriptors, str):
        descriptors = (descriptors,)
    descriptors = tuple(descriptors)
    if not descriptors:
        raise ParameterError("`descriptors` must name at least one descriptor, got none")
    rows = []
    for name in descriptors:
        for which, table in (("real", real), ("other", other)):
            if name not in table:
                raise ParameterError(f"`{which}` has no descriptor {name!r} (it has "
                                     f"{sorted(table)})")
        a = _sample(real[name], f"real[{name!r}]", getattr(real, "source", ""), name)
        b = _sample(other[name], f"other[{name!r}]", getattr(other, "source", ""), name)
        statistic, pvalue = ks_2samp(a, b)
        rows.append(KSRow(name, statistic, pvalue, int(a.size), int(b.size),
                          float(np.median(a)), float(np.median(b))))
    return KSTable(tuple(rows), label)


def read_property_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Numeric columns of a CSV file with a header row (one row per grain).

    Columns whose values are not all numbers (names, paths) are left out; empty cells are NaN. A
    descriptor column (:func:`grainshape.geometry.property_columns`) with a cell that is not a
    number is an error naming the column and the line.

    Raises
    ------
    GrainReadError
        Missing or unreadable file, no header, no numeric column.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise GrainReadError(path, "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GrainReadError(path, f"cannot be read as a CSV table ({exc})") from None
    reader = csv.reader(io.StringIO(text))
    try:
        header = next(reader)
    except StopIteration:
        raise GrainReadError(path, "is empty (expected a CSV header row)") from None
    except csv.Error as exc:
        raise GrainReadError(path, f"is not a valid CSV table ({exc})") from None
    rows = [r for r in reader if r]
    from ..geometry import property_columns

    numeric = set(property_columns())
    out = {}
    for j, name in enumerate(header):
        name = name.strip()
        try:
            values = [float(r[j]) if r[j].strip() else np.nan for r in rows]
        except (ValueError, IndexError):
            if name in numeric:  # a descriptor column must hold numbers: never dropped silently
                raise GrainReadError(path, _bad_cell(rows, j, name)) from None
            continue
        out[name] = np.asarray(values, dtype=np.float64)
    if not out or not rows:
        raise GrainReadError(path, "has no numeric column with values (expected one row per grain "
                                   "under a header such as volume,area,...)")
    return PropertyTable(out, path)


def _bad_cell(rows, j: int, name: str) -> str:
    """Where the first cell of column ``j`` that is not a number is (error path only)."""
    for i, r in enumerate(rows):
        if j >= len(r):
            return f"column {name!r}, line {i + 2}: the cell is missing"
        try:
            float(r[j]) if r[j].strip() else None
        except ValueError:
            return f"column {name!r}, line {i + 2}: {r[j]!r} is not a number"
    return f"column {name!r}: a cell is not a number"


def compare_sets(real_table, other_table, *, descriptors: Sequence[str] | None = None,
                 label: str = "") -> KSTable:
    """KS table between two property tables (mappings, or paths of CSV files).

    For ``grainshape validate``: real vs generated, or real vs reconstructed, property CSVs.

    Parameters
    ----------
    real_table, other_table : mapping of str to array, or path-like of a CSV file
    descriptors : sequence of str, optional
        Default: those of :func:`default_descriptors` present in both tables.

    Raises
    ------
    ParameterError
        No descriptor in common, or one asked that a table lacks.
    GrainReadError
        A CSV file that cannot be read.
    """
    tables = []
    for t in (real_table, other_table):
        tables.append(read_property_csv(t) if isinstance(t, str | os.PathLike) else
                      t if isinstance(t, PropertyTable) else dict(t))
    real, other = tables
    if descriptors is None:
        wanted = default_descriptors()
        descriptors = tuple(d for d in wanted if d in real and d in other)
        if not descriptors:
            raise ParameterError(
                f"the two tables have no descriptor of {wanted} in common "
                f"(real has {sorted(real)}, other has {sorted(other)})")
    return ks_table(real, other, descriptors=descriptors, label=label)


# --------------------------------------------------------------------------- dependence
@dataclass(frozen=True, eq=False)
class DependenceComparison:
    """Kendall tau matrices of two sets and their difference.

    Attributes
    ----------
    names : tuple of str
        What the rows / columns are ("a1".."a8" for coefficients, descriptor names).
    tau_real : (k, k) float64 array
    tau_other : (k, k) float64 array
    max_abs_diff : float
        Largest ``|tau_real - tau_other|`` over the off-diagonal entries.
    mean_abs_diff : float
        Mean of the same over the ``k (k - 1) / 2`` pairs.
    n_real, n_other : int
    label : str
    """

    names: tuple[str, ...]
    tau_real: np.ndarray
    tau_other: np.ndarray
    max_abs_diff: float
    mean_abs_diff: float
    n_real: int
    n_other: int
    label: str = ""

    def to_dict(self) -> dict:
        return {"label": self.label, "names": list(self.names),
                "tau_real": self.tau_real.tolist(), "tau_other": self.tau_other.tolist(),
                "max_abs_diff": self.max_abs_diff, "mean_abs_diff": self.mean_abs_diff,
                "n_real": self.n_real, "n_other": self.n_other}


def _compare_tau(names, a: np.ndarray, b: np.ndarray, label: str) -> DependenceComparison:
    from ..generate._copulas import kendall_tau_matrix

    ta, tb = kendall_tau_matrix(a), kendall_tau_matrix(b)
    iu = np.triu_indices(len(names), 1)
    diff = np.abs(ta - tb)[iu]
    diff = diff[np.isfinite(diff)]
    return DependenceComparison(tuple(names), ta, tb,
                                float(diff.max()) if diff.size else 0.0,
                                float(diff.mean()) if diff.size else 0.0,
                                int(len(a)), int(len(b)), label)


def kendall_comparison(real_coeffs, gen_coeffs, k: int = 8, *, label: str = ""
                       ) -> DependenceComparison:
    """Kendall tau matrices of the first ``k`` POD coefficients of two sets.

    Parameters
    ----------
    real_coeffs : (G, K) array_like
    gen_coeffs : (n, K') array_like
    k : int
        Number of leading modes compared (``1 <= k <= min(K, K')``).
    """
    arrays = []
    for name, c in (("real_coeffs", real_coeffs), ("gen_coeffs", gen_coeffs)):
        a = np.asarray(c, dtype=np.float64)
        if a.ndim != 2 or a.shape[0] < 2:
            raise ParameterError(f"`{name}` must be a (n, K) array with n >= 2, got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ParameterError(f"`{name}` must be finite, got NaN or infinite values")
        arrays.append(a)
    kmax = min(arrays[0].shape[1], arrays[1].shape[1])
    k = check_int(k, "k", low=1, high=kmax)
    k = int(k)
    return _compare_tau([f"a{i + 1}" for i in range(k)], arrays[0][:, :k], arrays[1][:, :k],
                        label)


def descriptor_dependence(real: Mapping[str, np.ndarray], other: Mapping[str, np.ndarray], *,
                          descriptors: Sequence[str] | None = None,
                          label: str = "") -> DependenceComparison:
    """Kendall tau matrices between descriptors (volume vs elongation, ...) of two sets.

    ``descriptors`` default: the registry's (:func:`grainshape.geometry.dependence_descriptors`).
    Grains with a non-finite value of any of the descriptors are left out.
    """
    if descriptors is None:
        from ..geometry import dependence_descriptors

        descriptors = dependence_descriptors()
    descriptors = tuple(descriptors)
    if len(descriptors) < 2:
        raise ParameterError(f"`descriptors` must name at least 2 descriptors, got {descriptors}")
    mats = []
    for which, table in (("real", real), ("other", other)):
        missing = [d for d in descriptors if d not in table]
        if missing:
            raise ParameterError(f"`{which}` has no descriptor {missing[0]!r} (it has {sorted(table)})")
        m = np.column_stack([np.asarray(table[d], dtype=np.float64) for d in descriptors])
        m = m[np.all(np.isfinite(m), axis=1)]
        if len(m) < 2:
            raise ParameterError(f"`{which}` needs at least 2 grains with finite descriptors, got {len(m)}")
        mats.append(m)
    return _compare_tau(descriptors, mats[0], mats[1], label)
