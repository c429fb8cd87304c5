"""Grading curves: the percentage by mass passing each sieve, read, checked and computed.

A grading curve is a list of sieve apertures (mm, increasing) with the cumulative percentage by
mass passing each (non-decreasing, 0 to 100). A grain passes a sieve when its sieve size
(:func:`grainshape.specimen.sieve_size`) is at most the aperture.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import atomic_write
from ..errors import GrainReadError, ParameterError
from ..units import mm_per as unit_to_mm

__all__ = ["Grading", "read_grading", "passing_percent", "DEFAULT_SIEVES_MM",
           "unit_to_mm", "PRESETS", "grading_of", "SIEVE_RANGE_MM"]

#: Default sieve series for a sieve analysis: apertures in a ratio of about sqrt(2) (mm).
DEFAULT_SIEVES_MM = (1.0, 1.4, 2.0, 2.8, 4.0, 5.6, 8.0, 11.2, 16.0, 22.4, 31.5, 45.0, 63.0, 90.0,
                     125.0, 180.0, 250.0, 355.0, 500.0, 710.0, 1000.0)

#: Named gradings. Empty: the limits of EN 13450 could not be read from a public text of the
#: standard (docs/dem.md says which sources were found), so none is hard-coded from memory; give
#: the curve of your specification as a CSV file.
PRESETS: dict[str, tuple[tuple[float, float], ...]] = {}

#: The sieve apertures a grading may have (mm): from 1 micrometre to 10 m. Beyond, sizes and
#: masses of grains leave what floating point and DEM codes carry (1e100 mm overflows a mass).
SIEVE_RANGE_MM = (1e-3, 1e4)


@dataclass(frozen=True)
class Grading:
    """A grading curve: ``sieves_mm`` (n,) increasing, ``passing`` (n,) percent, non-decreasing."""

    sieves_mm: np.ndarray
    passing: np.ndarray
    source: str = ""

    def classes(self) -> list[tuple[float, float, float]]:
        """``(lower mm, upper mm, mass fraction)`` of each size class with mass."""
        f = np.diff(self.passing) / 100.0
        return [(float(self.sieves_mm[i]), float(self.sieves_mm[i + 1]), float(f[i]))
                for i in range(len(f)) if f[i] > 0]

    def check_complete(self) -> None:
        """Refuse a curve that does not define the size of every grain (0 % at the smallest
        sieve, 100 % at the largest)."""
        where = f"{self.source}: " if self.source else ""
        if self.passing[0] > 0:
            raise ParameterError(
                f"{where}the smallest sieve ({_mm(self.sieves_mm[0])} mm) passes "
                f"{self.passing[0]:g} %: the size of the grains below it is not defined; add a "
                "smaller sieve with 0 % passing")
        if self.passing[-1] < 100:
            raise ParameterError(
                f"{where}the largest sieve ({_mm(self.sieves_mm[-1])} mm) passes "
                f"{self.passing[-1]:g} %, not 100 %: the size of the grains above it is not "
                "defined; add a larger sieve with 100 % passing")


def _mm(x: float) -> str:
    return f"{x:g}"


def _check(sieves, passing, where: str) -> Grading:
    sieves = np.asarray(sieves, dtype=np.float64)
    passing = np.asarray(passing, dtype=np.float64)
    if sieves.size < 2:
        raise ParameterError(f"{where}a grading curve needs at least 2 sieves, got {sieves.size}")
    if not (np.all(np.isfinite(sieves)) and np.all(np.isfinite(passing))):
        raise ParameterError(f"{where}sieve sizes and percentages must be finite numbers")
    if np.any(sieves <= 0):
        raise ParameterError(f"{where}sieve sizes must be positive, got {_mm(sieves.min())} mm")
    lo, hi = SIEVE_RANGE_MM
    if sieves.min() < lo or sieves.max() > hi:
        bad = sieves.min() if sieves.min() < lo else sieves.max()
        raise ParameterError(f"{where}the sieve {_mm(bad)} mm is outside the apertures of "
                             f"grains, {lo:g} to {hi:g} mm")
    order = np.argsort(sieves, kind="stable")
    sieves, passing = sieves[order], passing[order]
    dup = np.flatnonzero(np.diff(sieves) == 0)
    if dup.size:
        raise ParameterError(f"{where}the sieve {_mm(sieves[dup[0]])} mm is given twice")
    if np.any(passing < 0) or np.any(passing > 100):
        bad = passing[(passing < 0) | (passing > 100)][0]
        raise ParameterError(f"{where}passing percentages must be between 0 and 100, got {bad:g}")
    drop = np.flatnonzero(np.diff(passing) < 0)
    if drop.size:
        i = int(drop[0])
        raise ParameterError(
            f"{where}the curve is not monotone: {passing[i]:g} % passes {_mm(sieves[i])} mm but "
            f"only {passing[i + 1]:g} % passes the larger {_mm(sieves[i + 1])} mm")
    return Grading(sieves_mm=sieves, passing=passing, source=where.rstrip(": "))


def read_grading(path: str | os.PathLike) -> Grading:
    """Read a grading CSV with the header ``sieve_mm,passing_percent`` (one row per sieve)."""
    path = Path(path)
    if not path.is_file():
        raise GrainReadError(path, "no such grading file" if not path.exists()
                             else "is not a regular file")
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:
            rows = [r for r in csv.reader(handle) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as exc:
        raise GrainReadError(path, f"cannot be read as a text CSV file ({exc})") from exc
    if not rows:
        raise GrainReadError(path, "is empty (expected the header sieve_mm,passing_percent)")
    header = [c.strip().lower() for c in rows[0]]
    if "sieve_mm" not in header or "passing_percent" not in header:
        raise GrainReadError(path, f"has the header {','.join(rows[0])!r}; expected "
                                   "'sieve_mm,passing_percent'")
    i, j = header.index("sieve_mm"), header.index("passing_percent")
    sieves, passing = [], []
    for line, row in enumerate(rows[1:], start=2):
        try:
            sieves.append(float(row[i]))
            passing.append(float(row[j]))
        except (ValueError, IndexError):
            raise GrainReadError(path, f"line {line}: expected two numbers, got "
                                       f"{','.join(row)!r}") from None
    return _check(sieves, passing, f"{path}: ")


def grading_of(spec) -> Grading:
    """A :class:`Grading` from a CSV path, a preset name, a Grading or ``(sieves, passing)``."""
    if isinstance(spec, Grading):
        return _check(spec.sieves_mm, spec.passing, f"{spec.source}: " if spec.source else "")
    if isinstance(spec, tuple) and len(spec) == 2:
        return _check(spec[0], spec[1], "")
    text = os.fspath(spec)
    if text in PRESETS:
        s, p = zip(*PRESETS[text], strict=True)
        return _check(s, p, f"preset {text}: ")
    if not Path(text).exists() and not text.lower().endswith(".csv"):
        known = ", ".join(PRESETS) or "none is defined"
        raise ParameterError(f"`grading` {text!r} is neither a CSV file nor a named preset "
                             f"(presets: {known})")
    return read_grading(text)


def passing_percent(sizes_mm, masses, sieves_mm) -> np.ndarray:
    """Cumulative percentage by mass of the grains whose sieve size is at most each sieve."""
    sizes = np.asarray(sizes_mm, dtype=np.float64)
    masses = np.asarray(masses, dtype=np.float64)
    sieves = np.asarray(sieves_mm, dtype=np.float64)
    if sizes.shape != masses.shape or sizes.ndim != 1 or sizes.size == 0:
        raise ParameterError(f"`sizes_mm` and `masses` must be two (G,) arrays of the same length, "
                             f"got {sizes.shape} and {masses.shape}")
    order = np.argsort(sizes)
    cum = np.concatenate([[0.0], np.cumsum(masses[order])])
    k = np.searchsorted(sizes[order], sieves, side="right")
    return 100.0 * cum[k] / cum[-1]


def write_grading_csv(path, sieves_mm, columns: dict[str, np.ndarray]) -> Path:
    """Write ``sieve_mm`` and the given percentage columns."""
    path = Path(path)
    with atomic_write(path) as handle:
        w = csv.writer(handle)
        w.writerow(["sieve_mm", *columns])
        for i, s in enumerate(np.asarray(sieves_mm, dtype=np.float64)):
            w.writerow([repr(float(s)), *(repr(float(c[i])) for c in columns.values())])
    return path
