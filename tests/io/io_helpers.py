"""Small writers and formulas for the io tests, independent of grainshape's own code."""

from __future__ import annotations

import struct

import numpy as np


def exact_volume(vertices, faces) -> float:
    """Signed-tetrahedra volume, written independently of grainshape's helper."""
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.sum(a * np.cross(b, c)) / 6.0)


def write_ply(path, vertices, faces=None, *, fmt="binary_little_endian", index_type="i4",
              count_type="u1"):
    """Write a PLY file (faces: list of index sequences, any polygon sizes)."""
    names = {"i4": "int", "u4": "uint", "i2": "short", "u1": "uchar", "u2": "ushort"}
    lines = ["ply", f"format {fmt} 1.0", "comment written by the grainshape tests",
             f"element vertex {len(vertices)}", "property double x", "property double y",
             "property double z", "property uchar red"]
    if faces is not None:
        lines += [f"element face {len(faces)}",
                  f"property list {names[count_type]} {names[index_type]} vertex_indices"]
    lines.append("end_header")
    head = ("\n".join(lines) + "\n").encode()
    if fmt == "ascii":
        body = "".join(f"{x!r} {y!r} {z!r} 7\n" for x, y, z in np.asarray(vertices).tolist())
        if faces is not None:
            body += "".join(f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in faces)
        data = head + body.encode()
    else:
        e = "<" if fmt == "binary_little_endian" else ">"
        body = b"".join(struct.pack(e + "dddB", *p, 7) for p in np.asarray(vertices).tolist())
        if faces is not None:
            body += b"".join(struct.pack(_count_fmt(e, count_type), len(f))
                             + struct.pack(e + _idx_fmt(index_type) * len(f), *f) for f in faces)
        data = head + body
    with open(path, "wb") as fh:
        fh.write(data)
    return path


def _count_fmt(e, t):
    return e + {"u1": "B", "u2": "H", "i4": "i", "u4": "I"}[t]


def _idx_fmt(t):
    return {"i4": "i", "u4": "I", "i2": "h", "u2": "H"}[t]
