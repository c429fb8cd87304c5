"""Length units: the one table of every unit grainshape accepts, its size and its spellings.

A grain's coordinates are in the length unit of its file (``TriangleMesh.unit``: a header states
it, ``--unit`` gives it, ``""`` when unknown). Everything that turns coordinates into physical
sizes reads this table: the size check of the readers (:mod:`grainshape.scan`), the exporters'
SI scale (metres), the sieve sizes and masses of the descriptor registry and of specimens
(millimetres). So a unit that is read is also accepted by every consumer.

* :data:`LENGTH_UNITS`: canonical name -> :class:`LengthUnit` (millimetres per unit and the
  accepted spellings, matched without case and surrounding blanks).
* :func:`find_unit` -> the :class:`LengthUnit` of a spelling, or None (soft checks).
* :func:`mm_per` / :func:`metres_per` -> the factor, or a :class:`ParameterError` that names the
  unit, what it belongs to and the known units.
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import ParameterError

__all__ = ["LengthUnit", "LENGTH_UNITS", "find_unit", "mm_per", "metres_per", "known_units"]


@dataclass(frozen=True)
class LengthUnit:
    """One length unit: its canonical ``name``, ``mm`` millimetres and ``metres`` metres per
    unit, and its ``spellings`` (lower case; the canonical name first).

    Both factors are written as decimal literals (the nearest doubles of the exact values), so
    that a size converted to metres is not off by the last bit of a product ``mm * 1e-3``.
    """

    name: str
    mm: float
    metres: float
    spellings: tuple[str, ...]


def _table(*units: LengthUnit) -> dict[str, LengthUnit]:
    return {u.name: u for u in units}


#: Every length unit grainshape accepts, small to large. The factors are exact (the inch is
#: 25.4 mm by definition, the foot 12 inches).
LENGTH_UNITS: dict[str, LengthUnit] = _table(
    LengthUnit("nm", 1e-6, 1e-9, ("nm", "nanometre", "nanometer", "nanometres", "nanometers")),
    LengthUnit("um", 1e-3, 1e-6, ("um", "µm", "μm", "micron", "microns", "micrometre", "micrometer",
                            "micrometres", "micrometers")),
    LengthUnit("mm", 1.0, 1e-3, ("mm", "millimetre", "millimeter", "millimetres", "millimeters")),
    LengthUnit("cm", 10.0, 0.01, ("cm", "centimetre", "centimeter", "centimetres", "centimeters")),
    LengthUnit("dm", 100.0, 0.1, ("dm", "decimetre", "decimeter", "decimetres", "decimeters")),
    LengthUnit("m", 1000.0, 1.0, ("m", "metre", "meter", "metres", "meters")),
    LengthUnit("in", 25.4, 0.0254, ("in", "inch", "inches", '"')),
    LengthUnit("ft", 304.8, 0.3048, ("ft", "foot", "feet", "'")),
)

_BY_SPELLING = {s: u for u in LENGTH_UNITS.values() for s in u.spellings}


def known_units() -> str:
    """The canonical names, comma separated, for messages: ``"nm, um, mm, ..."``."""
    return ", ".join(LENGTH_UNITS)


def find_unit(unit: str | None) -> LengthUnit | None:
    """The :class:`LengthUnit` spelt ``unit`` (any case, blanks around ignored), or None."""
    if not isinstance(unit, str):
        return None
    return _BY_SPELLING.get(unit.strip().lower())


def _unit(unit: str | None, what: str, remedy: str) -> LengthUnit:
    found = find_unit(unit)
    if found is None:
        raise ParameterError(f"the length unit of {what} is {unit!r}, not one of "
                             f"{known_units()}: {remedy}")
    return found


def mm_per(unit: str | None, *, what: str = "the grains",
           remedy: str = "give it as `unit`") -> float:
    """Millimetres per one ``unit``.

    Raises
    ------
    ParameterError
        ``unit`` is unknown or empty; the message names it, ``what`` it is the unit of, the
        known units and ``remedy``.
    """
    return _unit(unit, what, remedy).mm


def metres_per(unit: str | None, *, what: str = "the grains",
               remedy: str = "give it as `unit`") -> float:
    """Metres per one ``unit`` (see :func:`mm_per`)."""
    return _unit(unit, what, remedy).metres
