"""Text point clouds: ``x y z`` per line in ``.xyz``, ``.txt`` or ``.csv`` files.

Separators: whitespace, commas or semicolons (the first data line decides). Leading header lines
(any line before the first one whose first three fields are numbers) and comment lines starting
with ``#`` or ``//`` are skipped; extra columns (normals, colours, intensities) are ignored.
Parsing uses numpy's C reader (``np.loadtxt``) on the whole block.
"""

from __future__ import annotations

import io
import os
import re

import numpy as np

from ..errors import GrainReadError
from ._raw import RawGrain, decode_text

__all__ = ["read_points"]

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|[-+]?(?:nan|inf|infinity)"
_DATA_LINE = re.compile(
    rf"^[ \t]*(?:{_NUMBER})[ \t]*[,; \t][ \t]*(?:{_NUMBER})[ \t]*[,; \t][ \t]*(?:{_NUMBER})(?:[,; \t]|$)",
    re.IGNORECASE)


def read_points(data: bytes, path: str | os.PathLike) -> RawGrain:
    """Parse a text point cloud.

    Returns
    -------
    RawGrain
        ``vertices (N, 3)`` and ``faces = None``.
    """
    text = decode_text(data, path).replace("\r", "\n")
    lines = text.split("\n")
    first = next((i for i, ln in enumerate(lines) if _DATA_LINE.match(ln)), None)
    if first is None:
        raise GrainReadError(path, "contains no point (no line starting with three numbers x y z)")
    body = [ln for ln in lines[first:] if ln.strip() and not ln.lstrip().startswith(("#", "//"))]
    sample = body[0]
    delimiter = "," if "," in sample else (";" if ";" in sample else None)
    try:
        points = np.loadtxt(io.StringIO("\n".join(body)), dtype=np.float64, delimiter=delimiter,
                            usecols=(0, 1, 2), ndmin=2, comments=None)
    except ValueError as exc:
        raise GrainReadError(path, f"bad point data (the data start at line {first + 1}; rows "
                                   f"counted from there): {exc}") from exc
    return RawGrain(points, None, "points")
