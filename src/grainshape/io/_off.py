"""OFF (Object File Format) reader.

Header keyword ``OFF`` (also ``COFF``, ``NOFF``, ``CNOFF``, ``STOFF``... whose extra vertex columns
are ignored), optionally followed on the same line by the counts; then ``n_vertices n_faces
n_edges``; ``n_vertices`` lines ``x y z ...``; ``n_faces`` lines ``k i_1 ... i_k [colour]`` with
0-based indices. Comments (``#``) and blank lines are skipped. Polygons are fan-triangulated.
"""

from __future__ import annotations

import os
import re

import numpy as np

from ..errors import GrainReadError
from ._raw import RawGrain, decode_text, fan_triangulate, parse_floats, parse_ints, split_ragged

__all__ = ["read_off"]

_KEYWORD = re.compile(r"^(ST)?(C)?(N)?(4)?(n)?OFF$")


def read_off(data: bytes, path: str | os.PathLike) -> RawGrain:
    """Parse the bytes of an ASCII OFF file.

    Returns
    -------
    RawGrain
        ``vertices (N, 3)``, ``faces (F, 3)`` (``None`` when the file declares no face).
    """
    text = decode_text(data, path)
    lines = [ln for ln in (raw.split("#", 1)[0].strip() for raw in text.splitlines()) if ln]
    if not lines:
        raise GrainReadError(path, "is empty (no OFF header)")
    first = lines[0].split()
    if not _KEYWORD.match(first[0]):
        raise GrainReadError(path, f"not an OFF file: first word is {first[0][:20]!r}, expected 'OFF'")
    if "4" in first[0] or first[0].endswith("nOFF"):
        raise GrainReadError(path, f"{first[0]} (not 3D) OFF files are not supported")
    if len(first) > 1:
        counts_line, body = first[1:], lines[1:]
    else:
        if len(lines) < 2:
            raise GrainReadError(path, "truncated OFF file: no counts line after the header")
        counts_line, body = lines[1].split(), lines[2:]
    if len(counts_line) < 2:
        raise GrainReadError(path, f"bad OFF counts line {' '.join(counts_line)!r}: expected 'n_vertices n_faces n_edges'")
    n_v, n_f = (int(x) for x in parse_ints(counts_line[:2], path, "bad OFF counts line"))
    if n_v < 0 or n_f < 0:
        raise GrainReadError(path, f"negative counts in the OFF header ({n_v} vertices, {n_f} faces)")
    if len(body) < n_v + n_f:
        raise GrainReadError(
            path, f"truncated OFF file: header declares {n_v} vertices and {n_f} faces, "
                  f"found {len(body)} data lines")
    tokens, counts = split_ragged(body[:n_v])
    if n_v and counts.min() < 3:
        bad = int(np.argmin(counts))
        raise GrainReadError(path, f"OFF vertex {bad} has {counts[bad]} coordinates, expected 3")
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    values = parse_floats(tokens, path, "bad OFF vertex coordinate") if n_v else np.zeros(0)
    vertices = values[starts[:, None] + np.arange(3)] if n_v else np.zeros((0, 3))
    if n_f == 0:
        return RawGrain(vertices, None, "off")
    ftok, fcounts = split_ragged(body[n_v:n_v + n_f])
    fvals = _faces(ftok, fcounts, path)
    return RawGrain(vertices, fvals, "off")


def _faces(tokens: list[str], counts: np.ndarray, path) -> np.ndarray:
    """Faces ``k i_1 .. i_k [extra]`` -> fan-triangulated (T, 3) indices."""
    starts = np.concatenate(([0], np.cumsum(counts)[:-1]))
    k = parse_ints([tokens[s] for s in starts.tolist()], path, "bad OFF face size")
    if np.any(k < 3):
        bad = int(np.argmax(k < 3))
        raise GrainReadError(path, f"OFF face {bad} has {k[bad]} vertices, a face needs at least 3")
    if np.any(counts < k + 1):
        bad = int(np.argmax(counts < k + 1))
        raise GrainReadError(path, f"truncated OFF face {bad}: announces {k[bad]} vertices, "
                                   f"lists {counts[bad] - 1}")
    # positions of the k indices after each face size
    pos = np.repeat(starts + 1, k) + (np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k))
    flat = np.asarray(tokens, dtype=object)[pos].tolist()
    idx = parse_ints(flat, path, "bad OFF face index")
    return fan_triangulate(idx, k)
