"""Rebuild the embedded copy of the 132 stones (src/grainshape/datasets/data/stones.npz).

Usage::

    .venv/bin/python tools/build_dataset.py [SOURCE_FOLDER]

SOURCE_FOLDER defaults to /work/shared/data/stones-epfl-132 (stone_000.obj ... stone_131.obj, with
LICENSE and PROVENANCE.md). Every file is read with :func:`grainshape.io.load_grain` (unit cm), so
the archive holds the meshes **after** the checks and repairs (unused vertices dropped, faces
oriented outward, largest component kept) together with the repair notes; the loader then only
verifies a SHA-256 checksum of the decoded arrays instead of repeating the repairs.

The copy is lossless: every coordinate is stored as the digits of its shortest decimal form (int32
"mantissa") and its number of decimals (int8), so ``mantissa / 10**decimals`` gives back exactly
the float64 that reading the OBJ text gives (checked before writing); the faces are stored as
0-based uint16 indices local to each stone. The script then copies LICENSE and PROVENANCE.md (with
a line saying how the copy was made).
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np

from grainshape._files import atomic_write, save_archive
from grainshape.datasets import _checksum, _decode
from grainshape.io import load_grain

ROOT = Path(__file__).resolve().parents[1]
DEST = ROOT / "src" / "grainshape" / "datasets" / "data"
DEFAULT_SOURCE = Path("/work/shared/data/stones-epfl-132")
FORMAT_VERSION = 2


def _fixed_point(values: np.ndarray, where: str) -> tuple[np.ndarray, np.ndarray]:
    """(V, 3) float64 -> (mantissa int32, decimals int8), both (V, 3), exact or SystemExit."""
    flat = values.ravel()
    texts = [np.format_float_positional(x, unique=True, trim="-") for x in flat]
    decimals = np.array([len(t) - t.index(".") - 1 if "." in t else 0 for t in texts], np.int64)
    mantissa = np.array([int(t.replace(".", "")) for t in texts], dtype=np.int64)
    if decimals.max() > 22 or np.abs(mantissa).max() > np.iinfo(np.int32).max:
        raise SystemExit(f"{where}: coordinates too long for the compact copy")
    back = _decode(mantissa, decimals)
    if not np.array_equal(back, flat):
        raise SystemExit(f"{where}: the fixed-point copy differs from the coordinates read")
    return mantissa.astype(np.int32).reshape(-1, 3), decimals.astype(np.int8).reshape(-1, 3)


def build(source: Path = DEFAULT_SOURCE, dest: Path = DEST) -> Path:
    files = sorted(source.glob("stone_*.obj"))
    if len(files) != 132:
        raise SystemExit(f"{source}: expected 132 stone_*.obj files, found {len(files)}")
    mant, dec, faces, v_off, f_off, names, notes, digests = [], [], [], [0], [0], [], [], []
    for path in files:
        mesh = load_grain(path, unit="cm")
        if len(mesh.vertices) > np.iinfo(np.uint16).max:
            raise SystemExit(f"{path}: too many vertices for the compact copy")
        m, d = _fixed_point(mesh.vertices, str(path))
        mant.append(m)
        dec.append(d)
        faces.append(mesh.faces.astype(np.uint16))
        v_off.append(v_off[-1] + len(mesh.vertices))
        f_off.append(f_off[-1] + len(mesh.faces))
        names.append(mesh.name)
        notes.append(list(mesh.notes))
        digests.append(hashlib.sha256(path.read_bytes()).hexdigest())
    arrays = {"mantissa": np.concatenate(mant), "decimals": np.concatenate(dec),
              "faces": np.concatenate(faces), "vertex_offsets": np.array(v_off, np.int64),
              "face_offsets": np.array(f_off, np.int64)}
    vertices = _decode(arrays["mantissa"], arrays["decimals"])
    checksum = _checksum(vertices, arrays["faces"], arrays["vertex_offsets"],
                                arrays["face_offsets"], names, notes)
    dest.mkdir(parents=True, exist_ok=True)
    out = dest / "stones.npz"
    save_archive(out, kind="stones-dataset", format_version=FORMAT_VERSION, arrays=arrays,
                 meta={"names": names, "unit": "cm", "notes": notes, "checked": True,
                       "sha256_of_checked_meshes": checksum, "sha256_of_obj_files": digests,
                       "source": "qianqing-wanggg/StonePacking-3D@076e2e33ceec5617daf6230dc9bdd6ebd6edfe21:"
                                 "data/example19/available_stones"})
    with atomic_write(dest / "LICENSE") as fh:
        fh.write((source / "LICENSE").read_text(encoding="utf-8"))
    provenance = (source / "PROVENANCE.md").read_text(encoding="utf-8").rstrip("\n")
    repaired = sum(1 for n in notes if n)
    provenance += (
        "\n- Embedded copy (grainshape/datasets/data/stones.npz): made by tools/build_dataset.py from the 132 "
        "OBJ files read with grainshape.io.load_grain, i.e. after the mesh checks and repairs "
        f"({repaired} stones were repaired; their notes are kept in the archive header), coordinates "
        "stored exactly as decimal digits + number of decimals, faces as 0-based uint16 indices; "
        "normals (`vn`) and comments dropped. The SHA-256 of every source file and of the checked "
        "meshes is stored in the archive header; the loader verifies the latter instead of "
        "re-running the repairs.\n")
    with atomic_write(dest / "PROVENANCE.md") as fh:
        fh.write(provenance)
    return out


if __name__ == "__main__":
    src = Path(sys.argv[1]) if len(sys.argv) > 1 else DEFAULT_SOURCE
    path = build(src)
    print(f"wrote {path} ({path.stat().st_size / 1024:.0f} KiB)")
