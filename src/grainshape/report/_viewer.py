"""The interactive 3D viewer of the report: mesh data as inline JSON plus a small plain-JS viewer.

The JavaScript (``assets/viewer.js``, written for grainshape, no library) draws with WebGL when
the browser offers it and falls back to a canvas-2D painter's algorithm otherwise; drag rotates,
the wheel zooms, double-click resets, a selector picks the grain.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from importlib import resources

import numpy as np

from ..errors import ParameterError
from ..mesh import TriangleMesh

__all__ = ["viewer_payload", "viewer_html", "asset", "json_for_script"]

#: Limits that keep the page light: grains in the viewer and faces over all of them.
MAX_GRAINS = 200
MAX_FACES = 1_000_000

_GROUP_COLORS = {
    "real": (0.60, 0.65, 0.69),
    "generated": (0.88, 0.64, 0.35),
    "reconstructed": (0.50, 0.65, 0.82),
}
_OTHER_COLORS = ((0.40, 0.62, 0.45), (0.70, 0.50, 0.70), (0.55, 0.55, 0.55))


def asset(name: str) -> str:
    """Text of a file in ``grainshape/report/assets``."""
    return resources.files(__package__).joinpath("assets", name).read_text(encoding="utf-8")


def json_for_script(obj) -> str:
    """JSON safe to place inside a ``<script>`` element (no ``</script>``, no ``<!--``)."""
    text = json.dumps(obj, separators=(",", ":"), allow_nan=False, ensure_ascii=False)
    return (text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")
            .replace("\u2028", "\\u2028").replace("\u2029", "\\u2029"))


def _mesh_arrays(obj, where: str) -> tuple[np.ndarray, np.ndarray, str, str]:
    if isinstance(obj, TriangleMesh):
        return obj.vertices, obj.faces, obj.name, obj.unit
    if isinstance(obj, Sequence) and not isinstance(obj, str) and len(obj) == 2:
        try:
            mesh = TriangleMesh(obj[0], obj[1])
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"`viewer_grains` {where}: {exc}") from exc
        return mesh.vertices, mesh.faces, "", ""
    raise ParameterError(f"`viewer_grains` {where} must be a TriangleMesh or a (vertices, faces) "
                         f"pair, got {type(obj).__name__}")


def viewer_payload(viewer_grains) -> dict:
    """The JSON object the viewer reads, from ``viewer_grains``.

    ``viewer_grains`` is a mapping ``group -> sequence of meshes`` (e.g. ``{"real": [...],
    "generated": [...]}``) or a plain sequence of meshes (group "grains"). Meshes are
    ``TriangleMesh`` or ``(vertices (V, 3), faces (F, 3))`` pairs. Coordinates are rounded to
    1e-5 of each grain's size, which keeps the page small and is invisible on screen.
    """
    if isinstance(viewer_grains, Mapping):
        groups = list(viewer_grains.items())
    elif isinstance(viewer_grains, Sequence) and not isinstance(viewer_grains, str):
        groups = [("grains", viewer_grains)]
    else:
        raise ParameterError("`viewer_grains` must be a mapping group -> meshes or a sequence of "
                             f"meshes, got {type(viewer_grains).__name__}")
    grains, total_faces, other = [], 0, 0
    for group, meshes in groups:
        if isinstance(meshes, (TriangleMesh, str)) or not isinstance(meshes, Sequence):
            raise ParameterError(f"`viewer_grains[{group!r}]` must be a sequence of meshes, got "
                                 f"{type(meshes).__name__}")
        group = str(group)
        color = _GROUP_COLORS.get(group.lower())
        if color is None:
            color = _OTHER_COLORS[other % len(_OTHER_COLORS)]
            other += 1
        for i, obj in enumerate(meshes):
            v, f, name, unit = _mesh_arrays(obj, f"[{group!r}][{i}]")
            if not np.all(np.isfinite(v)):
                raise ParameterError(f"`viewer_grains[{group!r}][{i}]` has non-finite vertices")
            if len(f) == 0:
                raise ParameterError(f"`viewer_grains[{group!r}][{i}]` has no faces")
            size = float(np.ptp(v, axis=0).max()) or 1.0
            decimals = int(np.clip(5 - np.floor(np.log10(size)), 0, 12))
            total_faces += len(f)
            grains.append({
                "label": name or f"{group} {i + 1}",
                "group": group,
                "color": list(color),
                "unit": unit,
                "vertices": np.round(v, decimals).ravel().tolist(),
                "faces": f.ravel().tolist(),
            })
    if not grains:
        raise ParameterError("`viewer_grains` holds no mesh")
    if len(grains) > MAX_GRAINS:
        raise ParameterError(f"`viewer_grains` must hold at most {MAX_GRAINS} grains, "
                             f"got {len(grains)}")
    if total_faces > MAX_FACES:
        raise ParameterError(f"`viewer_grains` must hold at most {MAX_FACES:,} faces in all, "
                             f"got {total_faces:,}")
    return {"grains": grains}


def viewer_html(payload: dict) -> str:
    """The viewer block: canvas, selector, inline data and script."""
    return (
        '<div id="grainshape-viewer">\n'
        '<div class="viewer-bar"><label>Grain <select aria-label="grain"></select></label>\n'
        '<span class="viewer-help">drag to rotate, wheel to zoom, double-click to reset</span>'
        '</div>\n'
        '<canvas width="720" height="480"></canvas>\n'
        '<div class="viewer-info"></div>\n'
        '</div>\n'
        '<script type="application/json" id="grainshape-viewer-data">'
        f"{json_for_script(payload)}</script>\n"
        f"<script>\n{asset('viewer.js')}\n</script>\n"
    )
