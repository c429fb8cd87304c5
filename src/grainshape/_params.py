"""The one checker of parameters: integers and floats in a range, one of a set of strings, and
float arrays of a given number of dimensions.

Every public function converts and checks its scalar options at the boundary with these, so
that a bad value raises :class:`~grainshape.errors.ParameterError` with one message shape
(docs/architecture.md, "Conventions"): the parameter's name, what was expected and what was
received::

    `n_modes` must be an integer between 1 and 20, got 25
    `jobs` must be an integer >= 1, got 0
    `gap` must be a finite number >= 0, got -0.1
    `copula` must be one of 'gaussian', 'student', 'independence', got 'clayton'

Booleans are not integers here (``True`` is rejected where a count is expected); numpy integer
and float scalars are accepted and returned as Python ``int`` / ``float``.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable

import numpy as np

from .errors import ParameterError

__all__ = ["check_int", "check_float", "check_choice", "check_array"]


def _is_bool(value) -> bool:
    return isinstance(value, bool | np.bool_)


def _shown(value) -> str:
    """The received value as the message shows it: numbers plainly (``3``, not ``np.int64(3)``),
    anything else by its repr."""
    if isinstance(value, numbers.Number) and not _is_bool(value):
        return str(value)
    return repr(value)


def _int_range(low, high) -> str:
    if low is not None and high is not None:
        return f" between {low} and {high}"
    if low is not None:
        return f" >= {low}"
    if high is not None:
        return f" <= {high}"
    return ""


def check_int(value, name: str, *, low: int | None = None, high: int | None = None,
              none: bool = False, what: str = "") -> int | None:
    """``value`` as an ``int`` in ``[low, high]`` (either bound optional).

    Parameters
    ----------
    value : object
        The value received.
    name : str
        The parameter's name, as the caller's signature spells it.
    low, high : int, optional
        Inclusive bounds.
    none : bool
        Accept ``None`` (returned as is); the message then says "or None".
    what : str
        Extra words after the expectation, e.g. ``" (a tetrahedron)"``.

    Raises
    ------
    ParameterError
        "`name` must be an integer >= low, got value" (or "between low and high", "<= high").
    """
    if value is None and none:
        return None
    ok = (not _is_bool(value) and isinstance(value, numbers.Integral)
          and (low is None or value >= low) and (high is None or value <= high))
    if not ok:
        tail = " or None" if none else ""
        raise ParameterError(f"`{name}` must be an integer{_int_range(low, high)}{what}{tail}, "
                             f"got {_shown(value)}", parameter=name)
    return int(value)


def _float_range(low, high, low_open: bool, high_open: bool) -> str:
    lo = None if low is None else f"{'>' if low_open else '>='} {low:g}"
    hi = None if high is None else f"{'<' if high_open else '<='} {high:g}"
    if lo and hi:
        if low_open and high_open:
            return f" in ({low:g}, {high:g})"
        left, right = "(" if low_open else "[", ")" if high_open else "]"
        return f" in {left}{low:g}, {high:g}{right}"
    return f" {lo or hi}" if (lo or hi) else ""


def check_float(value, name: str, *, low: float | None = None, high: float | None = None,
                low_open: bool = False, high_open: bool = False, none: bool = False,
                finite: bool = True, what: str = "") -> float | None:
    """``value`` as a ``float`` in the interval from ``low`` to ``high``.

    Parameters
    ----------
    value : object
        A real number (``int``, ``float``, numpy scalar; not ``bool``, not a string).
    name : str
        The parameter's name.
    low, high : float, optional
        Bounds; inclusive unless ``low_open`` / ``high_open``.
    none : bool
        Accept ``None`` (returned as is).
    finite : bool
        Reject NaN and infinities (default). With ``finite=False`` infinities within the bounds
        pass; NaN never does.
    what : str
        Extra words after the expectation.

    Raises
    ------
    ParameterError
        "`name` must be a finite number > 0, got value" (or "in [0, 1)", ...).
    """
    if value is None and none:
        return None
    x = None
    if not _is_bool(value) and isinstance(value, numbers.Real):
        x = float(value)
    ok = x is not None and not math.isnan(x) and (not finite or math.isfinite(x))
    if ok and low is not None:
        ok = x > low if low_open else x >= low
    if ok and high is not None:
        ok = x < high if high_open else x <= high
    if not ok:
        bounded = low is not None and high is not None      # finite anyway: say less
        kind = "a finite number" if finite and not bounded else "a number"
        tail = " or None" if none else ""
        raise ParameterError(f"`{name}` must be {kind}"
                             f"{_float_range(low, high, low_open, high_open)}{what}{tail}, "
                             f"got {_shown(value)}", parameter=name)
    return x


def check_choice(value, name: str, choices: Iterable[str], *, none: bool = False) -> str | None:
    """``value`` if it is one of the strings ``choices``.

    Raises
    ------
    ParameterError
        "`name` must be one of 'a', 'b', got value".
    """
    choices = tuple(choices)
    if value is None and none:
        return None
    if not isinstance(value, str) or value not in choices:
        listed = ", ".join(repr(c) for c in choices) + (" or None" if none else "")
        raise ParameterError(f"`{name}` must be one of {listed}, got {value!r}", parameter=name)
    return value


def check_array(values, name: str, *, ndim: int, shape: str | None = None,
                finite: bool = False) -> np.ndarray:
    """``values`` as a float64 array with ``ndim`` dimensions.

    Parameters
    ----------
    values : array_like
        Numbers.
    name : str
        The parameter's name.
    ndim : int
        Required number of dimensions.
    shape : str, optional
        How the message names the expected shape, e.g. ``"(G, K)"`` (default ``"1-D"``, ...).
    finite : bool
        Reject NaN and infinities (the message counts them).

    Raises
    ------
    ParameterError
        "`name` must be a 1-D array of numbers, got str", "`name` must be a (G, K) array, got
        shape (3,)", "`name` must be finite, got 2 NaN or infinite values".
    """
    want = shape or f"{ndim}-D"
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`{name}` must be a {want} array of numbers, got "
                             f"{type(values).__name__}", parameter=name) from exc
    if arr.ndim != ndim:
        raise ParameterError(f"`{name}` must be a {want} array, got shape {arr.shape}",
                             parameter=name)
    if finite and not np.isfinite(arr).all():
        raise ParameterError(f"`{name}` must be finite, got {np.count_nonzero(~np.isfinite(arr))} "
                             "NaN or infinite values", parameter=name)
    return arr
