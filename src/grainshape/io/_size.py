"""Whether the size of a grain read is plausible for the unit its coordinates are in."""

from __future__ import annotations

import math

__all__ = ["plausible_size_warning", "UNIT_METRES", "PLAUSIBLE_SIZE"]

#: metres per unit, for the size check
UNIT_METRES = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 1e-3, "um": 1e-6, "µm": 1e-6,
               "in": 0.0254, "ft": 0.3048}
#: plausible equivalent diameters of a scanned grain, in metres: a sand grain to a block of rock
PLAUSIBLE_SIZE = (1e-4, 2.0)


def plausible_size_warning(d_eq: float, unit: str) -> str:
    """A warning when an equivalent diameter ``d_eq`` (in ``unit``) is outside 0.1 mm .. 2 m; else ""."""
    k = UNIT_METRES.get(unit.strip().lower() if unit else "")
    if k is None or not math.isfinite(d_eq):
        return ""
    size = d_eq * k
    lo, hi = PLAUSIBLE_SIZE
    if lo <= size <= hi:
        return ""
    return (f"equivalent diameter {d_eq:.4g} {unit} ({size:.3g} m) is implausible for a grain "
            f"(expected {lo * 1e3:g} mm to {hi:g} m): check --unit and --scale")
