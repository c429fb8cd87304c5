"""Resource guards: a request whose arrays or files cannot fit is refused before any work."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import ParameterError

__all__ = ["check_memory", "check_disk", "check_study_sizes"]


def check_memory(n_bytes: float, what: str) -> None:
    """Refuse at once a request whose arrays would not fit in memory (RAM + swap).

    ``n_bytes`` is an estimate of the largest working set of the request.
    """
    available = _memory_available()
    if available is not None and n_bytes > available:
        raise ParameterError(f"{what} would need about {_bytes(n_bytes)} of memory, more than "
                             f"the {_bytes(available)} this machine has")


def check_disk(n_bytes: float, folder, what: str) -> None:
    """Refuse at once a request whose files would not fit on the disk of ``folder``."""
    import shutil

    probe = Path(os.path.abspath(os.fspath(folder)))
    while not probe.exists() and probe.parent != probe:
        probe = probe.parent
    try:
        free = shutil.disk_usage(probe).free
    except OSError:
        return
    if n_bytes > free:
        from .._files import destination_of

        raise ParameterError(f"{what} would need about {_bytes(n_bytes)} of disk, more than the "
                             f"{_bytes(free)} free at {destination_of(probe)}")


def check_study_sizes(sizes, n_directions: int) -> None:
    """Refuse at once validation-study set sizes whose grains would not fit in memory."""
    if sizes:
        largest = max(int(n) for n in sizes)
        # radii, transformed radii, coefficients and descriptors of one set: ~8 arrays of M floats
        check_memory(64.0 * n_directions * largest,
                     f"`sizes` up to {largest} grains on {n_directions} directions")


def _memory_available() -> float | None:
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None
    swap = 0
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("SwapTotal:"):
                    swap = int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    return float(pages) * float(size) + swap


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"
