"""Rebuild the embedded copy of the 132 stones (src/grainshape/datasets/data/stones.npz).

Usage::

    .venv/bin/python tools/build_dataset.py [SOURCE_FOLDER]

SOURCE_FOLDER defaults to /work/shared/data/stones-epfl-132 (stone_000.obj ... stone_131.obj, with
LICENSE and PROVENANCE.md). The copy is lossless with respect to the OBJ text: every coordinate
is stored as its decimal digits (int32 "mantissa") and its number of decimals (int8), so
``mantissa / 10**decimals`` gives back exactly the float64 that parsing the text gives; the
faces are stored as 0-based uint16 indices local to each stone. ``v`` and ``f`` records are kept
in file order (including vertices no face uses); normals (``vn``) and comments are dropped.
The script checks the round trip before writing, then copies LICENSE and PROVENANCE.md (with
a line saying how the copy was made).
"""

from __future__ import annotations

import hashlib
import re
import sys
from pathlib import Path

import numpy as np

from grainshape._files import atomic_write, save_archive
from grainshape.io._obj import read_obj

ROOT = Path(__file__).resolve().parents[1]
DEST = ROOT / "src" / "grainshape" / "datasets" / "data"
DEFAULT_SOURCE = Path("/work/shared/data/stones-epfl-132")
_V = re.compile(r"^v[ \t]+(\S+)[ \t]+(\S+)[ \t]+(\S+)[ \t]*$", re.MULTILINE)
_DECIMAL = re.compile(r"^-?\d+(\.\d+)?$")


def _fixed_point(tokens: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Decimal strings -> (mantissa int64, decimals int8), exactly."""
    bad = [t for t in tokens if not _DECIMAL.match(t)]
    if bad:
        raise SystemExit(f"coordinate {bad[0]!r} is not a plain decimal; the fixed-point copy "
                         "would not be exact")
    decimals = np.array([len(t) - t.index(".") - 1 if "." in t else 0 for t in tokens], np.int8)
    mantissa = np.array([int(t.replace(".", "")) for t in tokens], dtype=np.int64)
    return mantissa, decimals


def build(source: Path = DEFAULT_SOURCE, dest: Path = DEST) -> Path:
    files = sorted(source.glob("stone_*.obj"))
    if len(files) != 132:
        raise SystemExit(f"{source}: expected 132 stone_*.obj files, found {len(files)}")
    mant, dec, faces, v_off, f_off, names, digests = [], [], [], [0], [0], [], []
    for path in files:
        data = path.read_bytes()
        text = data.decode("utf-8")
        tokens = [t for row in _V.findall(text) for t in row]
        m, d = _fixed_point(tokens)
        raw = read_obj(data, str(path))
        if len(tokens) != 3 * len(raw.vertices):
            raise SystemExit(f"{path}: some 'v' lines are not 'v x y z'")
        values = (m / 10.0 ** d.astype(np.float64)).reshape(-1, 3)
        if not np.array_equal(values, raw.vertices):
            raise SystemExit(f"{path}: the fixed-point copy differs from the parsed text")
        if len(raw.vertices) > np.iinfo(np.uint16).max or np.abs(m).max() > np.iinfo(np.int32).max:
            raise SystemExit(f"{path}: too large for the compact copy")
        mant.append(m.reshape(-1, 3).astype(np.int32))
        dec.append(d.reshape(-1, 3))
        faces.append(raw.faces.astype(np.uint16))
        v_off.append(v_off[-1] + len(raw.vertices))
        f_off.append(f_off[-1] + len(raw.faces))
        names.append(path.stem)
        digests.append(hashlib.sha256(data).hexdigest())
    dest.mkdir(parents=True, exist_ok=True)
    out = dest / "stones.npz"
    save_archive(out, kind="stones-dataset", format_version=1, arrays={
        "mantissa": np.concatenate(mant), "decimals": np.concatenate(dec),
        "faces": np.concatenate(faces), "vertex_offsets": np.array(v_off, np.int64),
        "face_offsets": np.array(f_off, np.int64)},
        meta={"names": names, "unit": "cm", "sha256_of_obj_files": digests,
              "source": "qianqing-wanggg/StonePacking-3D@076e2e33ceec5617daf6230dc9bdd6ebd6edfe21:"
                        "data/example19/available_stones"})
    with atomic_write(dest / "LICENSE") as fh:
        fh.write((source / "LICENSE").read_text(encoding="utf-8"))
    provenance = (source / "PROVENANCE.md").read_text(encoding="utf-8").rstrip("\n")
    provenance += (
        "\n- Embedded copy (grainshape/datasets/data/stones.npz): made by tools/build_dataset.py from the 132 "
        "OBJ files; keeps the `v` and `f` records exactly (coordinates as decimal digits + number of "
        "decimals, faces as 0-based uint16 indices, in file order), drops normals (`vn`) and comments; "
        "the SHA-256 of every source file is stored in the archive header.\n")
    with atomic_write(dest / "PROVENANCE.md") as fh:
        fh.write(provenance)
    return out


if __name__ == "__main__":
    src = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_SOURCE
    path = build(src)
    print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KiB)")
