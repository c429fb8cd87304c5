"""PLY reader: ASCII, binary little endian and binary big endian.

The ``vertex`` element must have ``x``, ``y``, ``z`` properties; ``nx``, ``ny``, ``nz`` are read as
point normals when all three are there (others, such as colours, are ignored); the ``face``
element a list property ``vertex_indices`` (or ``vertex_index``). Other elements (edges,
materials...) are skipped. Polygons are fan-triangulated. A file without a ``face`` element (or
with 0 faces) is a point cloud: its ``faces`` are ``None``.

Binary bodies are read with ``np.frombuffer`` on structured dtypes; a face element whose lists all
have the same length (the usual all-triangle case) is read in one call. Mixed polygon sizes in a
binary file fall back to a per-record walk.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field

import numpy as np

from ..errors import GrainReadError
from ._raw import RawGrain, fan_triangulate, split_ragged, stated_unit

__all__ = ["read_ply"]

_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_FACE_LISTS = ("vertex_indices", "vertex_index")
_VERTEX_COLUMNS = ("x", "y", "z", "nx", "ny", "nz")


@dataclass
class _Prop:
    name: str
    dtype: str                    # item type
    count_dtype: str | None = None  # None for a scalar property


@dataclass
class _Element:
    name: str
    count: int
    props: list[_Prop] = field(default_factory=list)

    @property
    def has_list(self) -> bool:
        return any(p.count_dtype for p in self.props)


def _parse_header(data: bytes, path):
    if not data.startswith(b"ply"):
        raise GrainReadError(path, "not a PLY file (does not start with 'ply')")
    end = data.find(b"end_header")
    if end < 0:
        raise GrainReadError(path, "truncated PLY header (no 'end_header' line)")
    nl = data.find(b"\n", end)
    body_start = len(data) if nl < 0 else nl + 1
    header = data[:end].decode("latin-1").replace("\r", "").splitlines()
    fmt, elements, comments = None, [], []
    for line in header[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            if words and words[0] == "comment":
                comments.append(line.split(None, 1)[1] if len(words) > 1 else "")
            continue
        if words[0] == "format":
            if len(words) < 2 or words[1] not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise GrainReadError(path, f"unknown PLY format line {line!r}")
            fmt = words[1]
        elif words[0] == "element":
            try:
                elements.append(_Element(words[1], int(words[2])))
            except (IndexError, ValueError) as exc:
                raise GrainReadError(path, f"bad PLY element line {line!r}") from exc
            if elements[-1].count < 0:
                raise GrainReadError(path, f"negative element count in PLY line {line!r}")
        elif words[0] == "property":
            if not elements:
                raise GrainReadError(path, f"PLY property before any element: {line!r}")
            try:
                if words[1] == "list":
                    prop = _Prop(words[4], _TYPES[words[3]], _TYPES[words[2]])
                else:
                    prop = _Prop(words[2], _TYPES[words[1]])
            except (IndexError, KeyError) as exc:
                raise GrainReadError(path, f"bad PLY property line {line!r}") from exc
            elements[-1].props.append(prop)
        else:
            raise GrainReadError(path, f"unknown PLY header line {line!r}")
    if fmt is None:
        raise GrainReadError(path, "PLY header without a 'format' line")
    return fmt, elements, body_start, stated_unit(comments)


def read_ply(data: bytes, path: str | os.PathLike) -> RawGrain:
    """Parse the bytes of a PLY file.

    Returns
    -------
    RawGrain
        ``vertices (N, 3)``; ``faces (F, 3)`` 0-based, or ``None`` for a point cloud.
    """
    fmt, elements, start, unit = _parse_header(data, path)
    names = [e.name for e in elements]
    if "vertex" not in names:
        raise GrainReadError(path, "PLY file without a 'vertex' element")
    vert = elements[names.index("vertex")]
    vnames = [p.name for p in vert.props]
    missing = [c for c in "xyz" if c not in vnames]
    if missing:
        raise GrainReadError(path, f"PLY vertex element lacks propert{'y' if len(missing) == 1 else 'ies'} "
                                   f"{', '.join(missing)}")
    face = elements[names.index("face")] if "face" in names else None
    if face is not None and face.count:
        lists = [p for p in face.props if p.count_dtype and p.name in _FACE_LISTS]
        if not lists:
            raise GrainReadError(path, "PLY face element without a 'vertex_indices' list property")
    reader = _ascii_body if fmt == "ascii" else _binary_body
    parsed = reader(data[start:], elements, ">" if fmt == "binary_big_endian" else "<", path)
    v = parsed["vertex"]
    vertices = np.stack([np.asarray(v[c], dtype=np.float64) for c in "xyz"], axis=1)
    normals = None
    if all(c in v for c in ("nx", "ny", "nz")):
        normals = np.stack([np.asarray(v[c], dtype=np.float64) for c in ("nx", "ny", "nz")], axis=1)
    if face is None or face.count == 0:
        return RawGrain(vertices, None, "ply", normals=normals, unit=unit)
    idx, counts = parsed["face"]
    if counts.size and counts.min() < 3:
        bad = int(np.argmin(counts))
        raise GrainReadError(path, f"PLY face {bad} has {counts[bad]} vertices, a face needs at least 3")
    return RawGrain(vertices, fan_triangulate(idx, counts), "ply", unit=unit)


def _truncated(path, el: _Element, found: int):
    return GrainReadError(path, f"truncated PLY: header declares {el.count} {el.name} elements, "
                                f"found only {found}")


def _ascii_body(body: bytes, elements, _endian, path):
    lines = [ln for ln in body.decode("latin-1").splitlines() if ln.strip()]
    out, pos = {}, 0
    for el in elements:
        chunk = lines[pos:pos + el.count]
        if len(chunk) < el.count:
            raise _truncated(path, el, len(chunk))
        pos += el.count
        if el.name == "vertex":
            if el.has_list:
                raise GrainReadError(path, "PLY vertex element with list properties is not supported")
            cols = tuple(i for i, p in enumerate(el.props) if p.name in _VERTEX_COLUMNS)
            order = [p.name for p in el.props if p.name in _VERTEX_COLUMNS]
            if not chunk:  # `element vertex 0`: nothing for numpy's reader (it would warn)
                out["vertex"] = {name: np.zeros(0) for name in order}
                continue
            try:
                arr = np.loadtxt(io.StringIO("\n".join(chunk)), dtype=np.float64, usecols=cols,
                                 ndmin=2, comments=None)
            except ValueError as exc:
                raise GrainReadError(path, f"bad PLY vertex line ({exc})") from exc
            out["vertex"] = {name: arr[:, k] for k, name in enumerate(order)}
        elif el.name == "face" and el.count:
            out["face"] = _ascii_faces(chunk, el, path)
    if pos < len(lines) and elements:
        _too_many(path, elements, f"{len(lines) - pos} more lines")
    return out


def _too_many(path, elements, what: str):
    """The body holds more data than the header declares: an element count is too low."""
    counts = ", ".join(f"{e.count} {e.name}" for e in elements)
    raise GrainReadError(path, f"PLY body holds {what} than its header declares ({counts}): an "
                               "element count in the header is too low")


def _ascii_faces(chunk, el: _Element, path):
    li = next(i for i, p in enumerate(el.props) if p.count_dtype and p.name in _FACE_LISTS)
    if any(p.count_dtype for p in el.props[:li]):
        raise GrainReadError(path, "PLY face element with a list before 'vertex_indices' is not supported")
    tokens, counts = split_ragged(chunk)
    starts = np.concatenate(([0], np.cumsum(counts)[:-1])) + li
    if np.any(counts <= li):
        raise GrainReadError(path, "PLY face line without its vertex count")
    try:
        k = np.array([tokens[s] for s in starts.tolist()], dtype=np.int64)
    except ValueError as exc:
        raise GrainReadError(path, f"bad PLY face vertex count ({exc})") from exc
    if np.any(k < 0) or np.any(counts < li + 1 + k):
        bad = int(np.argmax((k < 0) | (counts < li + 1 + k)))
        raise GrainReadError(path, f"truncated PLY face {bad}: announces {k[bad]} vertices")
    pos = np.repeat(starts + 1, k) + (np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k))
    try:
        idx = np.array(np.asarray(tokens, dtype=object)[pos].tolist(), dtype=np.int64)
    except ValueError as exc:
        raise GrainReadError(path, f"bad PLY face index ({exc})") from exc
    return idx, k


def _binary_body(body: bytes, elements, endian, path):
    out, offset = {}, 0
    for el in elements:
        if not el.has_list:
            dt = np.dtype([(p.name, endian + p.dtype) for p in el.props])
            need = dt.itemsize * el.count
            if len(body) - offset < need:
                raise _truncated(path, el, (len(body) - offset) // max(dt.itemsize, 1))
            rec = np.frombuffer(body, dtype=dt, count=el.count, offset=offset)
            offset += need
            if el.name == "vertex":
                out["vertex"] = {c: rec[c] for c in _VERTEX_COLUMNS if c in rec.dtype.names}
            continue
        if el.name == "vertex":
            raise GrainReadError(path, "PLY vertex element with list properties is not supported")
        rec, offset = _binary_lists(body, offset, el, endian, path)
        if el.name == "face" and el.count:
            out["face"] = rec
    last = elements[-1] if elements else None
    if last is not None and last.count and len(body) - offset > 2:
        # a record's worth of bytes (beyond a final newline) after the declared elements
        per = offset / max(sum(e.count for e in elements), 1)
        if len(body) - offset >= min(per, 12):
            _too_many(path, elements, f"{len(body) - offset} more bytes")
    return out


def _binary_lists(body: bytes, offset: int, el: _Element, endian: str, path):
    """Read an element with list properties; return ((idx, counts) of vertex_indices, new offset)."""
    if el.count == 0:
        return (np.zeros(0, np.int64), np.zeros(0, np.int64)), offset
    # guess a uniform list length from the first record, then verify
    lengths, probe = [], offset
    for p in el.props:
        if p.count_dtype:
            if len(body) - probe < np.dtype(p.count_dtype).itemsize:
                raise _truncated(path, el, 0)
            n = int(np.frombuffer(body, dtype=endian + p.count_dtype, count=1, offset=probe)[0])
            lengths.append(n)
            probe += np.dtype(p.count_dtype).itemsize + n * np.dtype(p.dtype).itemsize
        else:
            probe += np.dtype(p.dtype).itemsize
    fields, li, k = [], None, 0
    for p in el.props:
        if p.count_dtype:
            n = lengths[k]
            fields.append((f"n_{p.name}", endian + p.count_dtype))
            fields.append((p.name, endian + p.dtype, (n,)))
            if p.name in _FACE_LISTS and li is None:
                li = p.name
            k += 1
        else:
            fields.append((p.name, endian + p.dtype))
    dt = np.dtype(fields)
    available = (len(body) - offset) // dt.itemsize
    if available >= el.count:
        rec = np.frombuffer(body, dtype=dt, count=el.count, offset=offset)
        uniform = all(np.all(rec[f"n_{p.name}"] == lengths[i])
                      for i, p in enumerate([q for q in el.props if q.count_dtype]))
        if uniform:
            offset += dt.itemsize * el.count
            if li is None:
                return None, offset
            idx = rec[li].astype(np.int64).ravel()
            return (idx, np.full(el.count, rec[li].shape[1], dtype=np.int64)), offset
    return _walk_lists(body, offset, el, endian, path, li)


def _walk_lists(body, offset, el, endian, path, li):
    """Slow path: records of different lengths (mixed polygon sizes), read one by one."""
    idx_parts, counts = [], np.empty(el.count, dtype=np.int64)
    for r in range(el.count):
        for p in el.props:
            size = np.dtype(p.count_dtype or p.dtype).itemsize
            if len(body) - offset < size:
                raise _truncated(path, el, r)
            if p.count_dtype:
                n = int(np.frombuffer(body, dtype=endian + p.count_dtype, count=1, offset=offset)[0])
                offset += size
                isz = np.dtype(p.dtype).itemsize
                if len(body) - offset < n * isz:
                    raise _truncated(path, el, r)
                if p.name == li:
                    idx_parts.append(np.frombuffer(body, dtype=endian + p.dtype, count=n, offset=offset))
                    counts[r] = n
                offset += n * isz
            else:
                offset += size
    if li is None:
        return None, offset
    return (np.concatenate(idx_parts).astype(np.int64), counts), offset
