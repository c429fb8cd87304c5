"""Whether the size of a grain read is plausible for the unit its coordinates are in."""

from __future__ import annotations

import math

from ..units import LENGTH_UNITS, find_unit

__all__ = ["plausible_size_warning", "UNIT_METRES", "PLAUSIBLE_SIZE"]

#: metres per unit of every spelling of grainshape's length units (grainshape.units), for the
#: size check
UNIT_METRES = {s: u.metres for u in LENGTH_UNITS.values() for s in u.spellings}
#: plausible equivalent diameters of a scanned grain, in metres: a sand grain to a block of rock
PLAUSIBLE_SIZE = (1e-4, 2.0)


def plausible_size_warning(d_eq: float, unit: str) -> str:
    """A warning when an equivalent diameter ``d_eq`` (in ``unit``) is outside 0.1 mm .. 2 m; else ""."""
    found = find_unit(unit)
    if found is None or not math.isfinite(d_eq):
        return ""
    size = d_eq * found.metres
    lo, hi = PLAUSIBLE_SIZE
    if lo <= size <= hi:
        return ""
    return (f"equivalent diameter {d_eq:.4g} {unit} ({size:.3g} m) is implausible for a grain "
            f"(expected {lo * 1e3:g} mm to {hi:g} m): check --unit and --scale")
