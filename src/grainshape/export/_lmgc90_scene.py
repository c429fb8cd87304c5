"""The scene of an LMGC90 settling: the grains of a ``--format lmgc90`` export read and checked,
and the column they are stacked in (cells of :func:`~grainshape.export._common.column_side` per
side, layers by the grains' own heights, a fixed floor and walls of panels, open top)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import GrainReadError
from ._common import column_side

__all__: list[str] = []


def _index_path(source) -> Path:
    p = Path(source)
    for cand in (p, p / "index.json", p / "lmgc90" / "index.json"):
        if cand.is_file():
            return cand
    raise GrainReadError(p, "holds no LMGC90 export (index.json, or lmgc90/index.json)")


def _read_export(index_path: Path):
    """The index and the grains ``(name, vertices, 0-based faces)`` of an LMGC90 export; a
    :class:`GrainReadError` naming the file for anything that is not a complete export."""
    import zipfile

    try:
        index = json.loads(index_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise GrainReadError(index_path, "cannot be read as the JSON index of an LMGC90 export "
                                         f"({getattr(exc, 'strerror', None) or exc})") from None
    found = index.get("format") if isinstance(index, dict) else type(index).__name__
    if found != "grainshape-lmgc90":
        raise GrainReadError(index_path, f"is not a grainshape LMGC90 index: {found!r}")
    entries = index.get("grains")
    if not isinstance(entries, list) or not entries:
        raise GrainReadError(index_path, "lists no grains (its 'grains' list is missing or empty)")
    one = 1 if index.get("faces_are_one_based") else 0
    grains = []
    for k, g in enumerate(entries):
        if not isinstance(g, dict) or not isinstance(g.get("file"), str) or "name" not in g:
            raise GrainReadError(index_path, f"grain entry {k} has no 'name' and 'file'")
        path = index_path.parent / g["file"]
        try:
            # opened here: np.load leaves a path it opened open when the archive is broken
            with open(path, "rb") as handle, np.load(handle, allow_pickle=False) as data:
                v = np.asarray(data["vertices"], dtype=np.float64)
                f = np.asarray(data["faces"], dtype=np.int64) - one
        except FileNotFoundError:
            raise GrainReadError(path, f"missing (grain {g['name']!r} of {index_path.name})") \
                from None
        except (OSError, ValueError, TypeError, AttributeError, KeyError, EOFError,
                zipfile.BadZipFile) as exc:
            # truncated or foreign file, an array missing, pickled objects (never loaded)
            raise GrainReadError(path, "cannot be read as a grain of an LMGC90 export (an .npz "
                                       f"of 'vertices' and 'faces'): {exc}") from None
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4:
            raise GrainReadError(path, f"'vertices' must be 4 or more rows of x y z, got shape "
                                       f"{v.shape}")
        if not np.isfinite(v).all():
            raise GrainReadError(path, f"'vertices' hold {int(np.isnan(v).sum())} NaN and "
                                       f"{int(np.isinf(v).sum())} infinite values")
        if f.ndim != 2 or f.shape[1] != 3 or len(f) < 4 or f.min() < 0 or f.max() >= len(v):
            raise GrainReadError(path, f"'faces' must be 4 or more triangles of indices of its "
                                       f"{len(v)} vertices")
        grains.append((str(g["name"]), v, f))
    return index, grains


def _slab(lo, hi):
    """A box from corner ``lo`` to ``hi``: 8 vertices and 12 outward triangles."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    v = np.array([[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0],
                  [x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]], dtype=np.float64)
    f = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])
    return v, f


def _layout(grains, gap: float, box_margin: float, wall_thickness: float | None,
            width: float | None = None):
    """Column layout: centroids at the cells of a side x side x layers grid, walls around.
    ``width``: inner width of a square footprint, in largest grain sizes (default: the YADE
    deposition's box, the grains' vertex bounds with ``box_margin`` around)."""
    n = len(grains)
    radius = np.array([np.linalg.norm(v, axis=1).max() for _, v, _ in grains])
    size = 2.0 * float(radius.max())
    spacing = size * (1.0 + gap)
    side = column_side(n)
    layers = int(np.ceil(n / side ** 2))
    k = np.arange(n)
    cells = np.stack([k % side, (k // side) % side, k // side ** 2], axis=1)
    positions = (cells + 0.5) * spacing
    # Layers stacked by the grains' own heights (a gap of `gap` x size / 2 under each grain),
    # not on a grid of the largest grain's size: half the drop height, hence slower impacts
    # (LMGC90 never undoes an interpenetration made within one step).
    clearance = 0.5 * gap * size
    base = 0.0
    for layer in range(layers):
        sel = np.flatnonzero(cells[:, 2] == layer)
        low = np.array([grains[i][1][:, 2].min() for i in sel])
        high = np.array([grains[i][1][:, 2].max() for i in sel])
        positions[sel, 2] = base + clearance - low
        base = float((positions[sel, 2] + high).max())
    # the box of the YADE deposition: the grains' vertex bounds, box_margin x size around
    vert = np.concatenate([v + p for (_, v, _), p in zip(grains, positions, strict=True)])
    margin = box_margin * size
    shift = margin - vert.min(axis=0)                 # lower corner of the box at 0
    positions = positions + shift
    lower = np.zeros(3)
    upper = vert.max(axis=0) - vert.min(axis=0) + 2.0 * margin
    if width is not None:
        w = max(width * size, float(upper[:2].max()))
        positions[:, :2] += 0.5 * (w - upper[:2])      # the column in the middle
        upper[:2] = w
    t = size if wall_thickness is None else wall_thickness
    (x1, y1, z1) = upper
    # Fixed bodies are kept `sep` apart, more than the 1 mm alert distance: touching fixed
    # bodies would be contacts solved at every step for nothing (25 times slower, measured).
    # The floor sits between the walls, whose panels reach below its top face: no horizontal
    # slot at floor level that a grain resting on the floor could slide into.
    sep = 2e-3
    walls = [_slab((sep, sep, -t), (x1 - sep, y1 - sep, 0.0))]    # floor, top face at z = 0
    # Side walls as stacks of panels about as tall as the box is wide: one tall slab per side
    # lets grains through (LMGC90's common-plane detection between a small polyhedron and a
    # far larger, elongated one; docs/dem.md section 10).
    rows = max(1, int(np.ceil(z1 / max(x1, y1))))
    edges = np.linspace(0.0, z1, rows + 1)
    bottoms = np.concatenate([[-t], edges[1:-1] + sep])
    for z_a, z_b in zip(bottoms, edges[1:], strict=True):
        walls += [_slab((-t, -t, z_a), (0.0, y1 + t, z_b)),                  # x = 0
                  _slab((x1, -t, z_a), (x1 + t, y1 + t, z_b)),               # x = x1
                  _slab((sep, -t, z_a), (x1 - sep, 0.0, z_b)),               # y = 0
                  _slab((sep, y1, z_a), (x1 - sep, y1 + t, z_b))]            # y = y1
    return positions, lower, upper, walls, spacing, (side, side, layers)
