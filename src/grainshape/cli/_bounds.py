"""The physical range of every numeric option, checked before any work.

Each option (or ``--config`` value) is refused at once when it is not of its type (a config
file gives any TOML value: ``mass = "heavy"``), not finite, or outside the range that makes
sense for grains and DEM and that the machine can carry out (``--mass 1e300`` would ask for
more grains than memory holds; ``--density 1e-300`` overflows the grain counts). The refusal
names the option as typed on the command line, or the config file and its key, and says why.
The library checks its parameters again (:mod:`grainshape._params`); these bounds only make
the command line refuse sooner and in its own words.
"""

from __future__ import annotations

import argparse
import functools
import math
import numbers
from dataclasses import dataclass

from ..errors import ParameterError

__all__ = ["Bound", "bounds", "check_options"]


@dataclass(frozen=True)
class Bound:
    """``low <= value <= high`` (``low_open``: ``low < value``), an integer when ``integer``;
    ``why`` is said after the range; ``each``: a comma-separated list of such numbers."""

    low: float | None = None
    high: float | None = None
    integer: bool = False
    low_open: bool = False
    high_open: bool = False
    why: str = ""
    each: bool = False


@functools.cache
def bounds() -> dict[str, dict[str, Bound]]:
    """Option dest -> its bound, for every command (``"*"``) and per command (which wins);
    built at the first check, so that ``grainshape --help`` imports no numerical module."""
    from ..specimen._grading import SIEVE_RANGE_MM
    from ..specimen._specimen import MAX_GRAINS

    sieves = Bound(SIEVE_RANGE_MM[0], SIEVE_RANGE_MM[1], each=True,
                   why=" mm (sieve apertures from 1 micrometre to 10 m)")
    return {
        "*": {
            "count": Bound(1, None, integer=True),
            "seed": Bound(0, 2 ** 63 - 1, integer=True),
            "max_vertices": Bound(4, 100_000, integer=True, why=" (4: a tetrahedron)"),
            "max_hole": Bound(0.0, 1.0, why=" (a share of the surface)"),
            "scale": Bound(0.0, 1e9, low_open=True),
            "jobs": Bound(1, 4096, integer=True),
            "angularity": Bound(0, None, integer=True),
            "dem": Bound(0, None, integer=True),
            "modes": Bound(1, None, integer=True),
            "energy": Bound(0.0, 1.0, low_open=True, why=" (a share of the POD energy)"),
            "directions": Bound(4, None, integer=True),
            "sieves": sieves,
        },
        "specimen": {
            "count": Bound(1, MAX_GRAINS, integer=True,
                           why=f" (a specimen has at most {MAX_GRAINS} grains)"),
            "mass": Bound(0.0, 1e6, low_open=True,
                          why=" kg (a specimen of at most 1000 t)"),
            "density": Bound(1.0, 1e5,
                             why=" kg/m^3 (the particle density of a solid grain)"),
            "clump_error": Bound(0.0, 1.0, low_open=True, high_open=True,
                                 why=" (a relative volume and inertia error)"),
            "clump_spheres": Bound(1, 10_000, integer=True, why=" (spheres per grain)"),
        },
    }


def _is_number(value, integer: bool) -> bool:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    return isinstance(value, numbers.Integral) if integer else True


def _range(b: Bound) -> str:
    lo = None if b.low is None else f"{'>' if b.low_open else '>='} {b.low:g}"
    hi = None if b.high is None else f"{'<' if b.high_open else '<='} {b.high:g}"
    return " and ".join(x for x in (lo, hi) if x)


def _problem(value, b: Bound) -> str | None:
    """Why ``value`` is outside ``b`` (None when it is inside)."""
    kind = "an integer" if b.integer else "a finite number"
    if not _is_number(value, b.integer):
        return f"must be {kind} {_range(b)}{b.why}".rstrip()
    if not b.integer and not math.isfinite(float(value)):
        return f"must be {kind} {_range(b)}{b.why}".rstrip()
    x = float(value) if not b.integer else value
    if b.low is not None and (x <= b.low if b.low_open else x < b.low):
        return f"must be {kind} {_range(b)}{b.why}".rstrip()
    if b.high is not None and (x >= b.high if b.high_open else x > b.high):
        return f"must be {kind} {_range(b)}{b.why}".rstrip()
    return None


def _shown(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    return str(value) if isinstance(value, int) and not isinstance(value, bool) else repr(value)


def _values(text, b: Bound) -> list:
    """The numbers of a comma-separated list (or a config list); a word stays a word."""
    items = text if isinstance(text, (list, tuple)) else str(text).split(",")
    out = []
    for item in items:
        if isinstance(item, str):
            item = item.strip()
            if not item:
                continue
            try:
                item = float(item)
            except ValueError:
                pass
        out.append(item)
    return out


def _named(action) -> str:
    """What the command line calls an option: its longest flag, or a positional's metavar."""
    if action.option_strings:
        return max(action.option_strings, key=len)
    return str(action.metavar or action.dest.upper())


def _action_of(sub: argparse.ArgumentParser, dest: str):
    return next((a for a in sub._actions if a.dest == dest), None)


def _config_type(action, value) -> str | None:
    """Why a config value cannot stand for ``action`` (its type, choices, a flag), or None."""
    if isinstance(action, argparse._StoreTrueAction):
        return None if isinstance(value, bool) else "must be true or false"
    if action.choices is not None and value not in action.choices:
        listed = ", ".join(repr(c) for c in action.choices)
        return f"must be one of {listed}"
    if action.type is int and not _is_number(value, True):
        return "must be an integer"
    if action.type is float and not _is_number(value, False):
        return "must be a number"
    if action.type is None and action.nargs is None:
        if action.dest in _LISTS:
            return None if isinstance(value, (str, list)) else "must be a string or a list"
        return None if isinstance(value, str) else "must be a string"
    return None


#: String options a config file may also give as a TOML list.
_LISTS = ("sieves", "sizes", "calibrate")


def _typed_key(path, section: str, dest: str) -> str:
    """The key of option ``dest`` as the config file spells it (``max-hole`` or ``max_hole``)."""
    import tomllib

    try:
        with open(path, "rb") as handle:
            table = tomllib.load(handle).get(section, {})
    except (OSError, ValueError):
        table = {}
    return next((k for k in table if str(k).replace("-", "_") == dest), dest)


def check_options(args: argparse.Namespace, command: str,
                  parser: argparse.ArgumentParser) -> None:
    """Refuse at once an option (or config value) outside its type or physical range.

    Raises
    ------
    ParameterError
        "--mass must be a finite number > 0 and <= 1e+06 kg (...), got 1e+300", or for a
        config value "c.toml: [specimen] mass = 'heavy': must be a number".
    """
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    sp = sub.choices[command]
    from_config = {dest: _typed_key(args.config, command, dest)
                   for dest in getattr(args, "_from_config", None) or ()}
    for dest, key in from_config.items():
        action = _action_of(sp, dest)
        if action is None:
            continue
        why = _config_type(action, getattr(args, dest))
        if why is not None:
            raise ParameterError(f"{args.config}: [{command}] {key} = "
                                 f"{_shown(getattr(args, dest))}: {why} "
                                 f"(the value of {_named(action)})")
    table = bounds()
    for dest, b in {**table["*"], **table.get(command, {})}.items():
        value = getattr(args, dest, None)
        if value is None or isinstance(value, bool) and dest == "angularity":
            continue                        # not set, or analyze's --angularity flag
        action = _action_of(sp, dest)
        if action is None:
            continue
        values = _values(value, b) if b.each else [value]
        for v in values:
            why = _problem(v, b)
            if why is None:
                continue
            if dest in from_config:
                name = f"{args.config}: [{command}] {from_config[dest]}"
            else:
                name = _named(action)
            raise ParameterError(f"{name} {why}, got {_shown(v)}")
