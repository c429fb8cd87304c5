"""How grainshape compiles its plain-loop kernels with numba, an optional dependency.

Every kernel has a numpy twin that gives the same results within a few ulps. The compiled loops
are used when numba is installed, unless the environment variable ``GRAINSHAPE_NO_NUMBA`` is
set to a non-empty value other than ``0``.
"""

from __future__ import annotations

import os
from collections.abc import Callable

__all__ = ["numba_disabled", "compile_loops"]


def numba_disabled() -> bool:
    """True when ``GRAINSHAPE_NO_NUMBA`` asks for the numpy paths."""
    return os.environ.get("GRAINSHAPE_NO_NUMBA", "0") not in ("", "0")


def compile_loops(func: Callable) -> Callable | None:
    """``func`` compiled by numba (``nogil``, no bounds checks, no fastmath: IEEE sums), or None
    when numba is not installed or is disabled.

    Compiling takes a second or two: the machine code is cached on disk (next to the kernel's
    module, or in the user's cache directory when that is read-only), so that only the first
    process pays it; where no cache location is writable, every process compiles it.
    """
    if numba_disabled():
        return None
    try:
        import numba
    except ImportError:
        return None
    try:
        return numba.njit(nogil=True, boundscheck=False, cache=True)(func)
    except RuntimeError:        # no writable cache location
        return numba.njit(nogil=True, boundscheck=False)(func)
