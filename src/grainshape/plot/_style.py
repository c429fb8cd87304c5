"""Shared machinery of the figures: headless figure creation, input checks, mesh shading, saving.

Every figure is a :class:`matplotlib.figure.Figure` bound to an Agg canvas, built without
:mod:`matplotlib.pyplot`, so no window can open and pyplot's list of figures, the backend and the
global ``rcParams`` are never touched. matplotlib is imported inside the functions only.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .._files import atomic_write
from .._params import check_array
from ..errors import ParameterError
from ..mesh import TriangleMesh

__all__ = ["save_figure"]

#: Colour of the real grains / real data in every figure.
REAL_COLOR = "#202020"
#: Colour of generated grains / generated data.
GENERATED_COLOR = "#d1495b"
#: Surface colours of shaded meshes.
REAL_SURFACE = "#9aa5b1"
GENERATED_SURFACE = "#e0a458"
MODEL_SURFACE = "#7fa7d1"
#: Colours of successive curves (thresholds, sample sizes...), colour-blind safe (Okabe-Ito).
CYCLE = ("#0072b2", "#e69f00", "#009e73", "#cc79a7", "#56b4e9", "#d55e00", "#f0e442", "#999999")

#: Default 3D view of grains: elevation and azimuth in degrees (matplotlib's convention).
VIEW = (22.0, -55.0)

_FORMATS = ("png", "svg", "pdf")

_FONT = {"title": 10.0, "label": 9.0, "tick": 8.0, "legend": 8.0, "small": 7.0}

#: What every figure function ``f(..., fig=None) -> (fig, axes)`` says of ``fig`` (numpydoc: the
#: last parameter and the first value returned), written into its docstring by
#: :func:`figure_docstring`.
FIGURE_DOC = """fig : matplotlib.figure.Figure, optional
    Figure to draw in (cleared first).

Returns
-------
fig : matplotlib.figure.Figure"""


def figure_docstring(func):
    """Decorator of a figure function: the line ``{figure}`` of its docstring (after the other
    parameters, before the ``axes`` it returns) becomes :data:`FIGURE_DOC`, at that line's
    indentation."""
    if func.__doc__:
        lines = []
        for line in func.__doc__.split("\n"):
            if line.strip() == "{figure}":
                indent = line[:len(line) - len(line.lstrip())]
                lines.extend(indent + x if x else x for x in FIGURE_DOC.split("\n"))
            else:
                lines.append(line)
        func.__doc__ = "\n".join(lines)
    return func


def descriptor_label(name: str) -> tuple[str, str, int]:
    """``(human name, symbol, power of the length unit)`` of a descriptor, from the registry
    (:data:`grainshape.geometry.DESCRIPTORS`); unregistered names get their own name, no
    symbol, power 1."""
    from ..geometry import DESCRIPTORS

    d = DESCRIPTORS.get(name)
    if d is None:
        return name.replace("_", " ").capitalize(), "", 1
    return d.label, d.symbol, d.dimension


# --------------------------------------------------------------------------------------------
# figure creation


def new_figure(figsize: tuple[float, float], *, fig=None):
    """Return ``fig`` (cleared) or a new headless Agg figure of ``figsize`` inches."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if fig is None:
        fig = Figure(figsize=figsize, dpi=100, layout="constrained")
        FigureCanvasAgg(fig)
        return fig
    if not isinstance(fig, Figure):
        raise ParameterError(
            f"`fig` must be a matplotlib.figure.Figure or None, got {type(fig).__name__}"
        )
    fig.clear()
    return fig


def axes_or_new(ax, figsize: tuple[float, float]):
    """``(fig, ax)`` for a one-panel figure: the given 2D axes or a new figure with one axes."""
    from matplotlib.axes import Axes

    if ax is None:
        fig = new_figure(figsize)
        return fig, fig.add_subplot()
    if not isinstance(ax, Axes) or getattr(ax, "name", "") == "3d":
        raise ParameterError(
            f"`ax` must be a 2D matplotlib Axes or None, got {type(ax).__name__}"
        )
    return ax.figure, ax


def style_axes(ax, *, xlabel: str = "", ylabel: str = "", title: str = "", grid: bool = True):
    """Labels, font sizes and a light grid on a 2D axes."""
    if xlabel:
        ax.set_xlabel(xlabel, fontsize=_FONT["label"])
    if ylabel:
        ax.set_ylabel(ylabel, fontsize=_FONT["label"])
    if title:
        ax.set_title(title, fontsize=_FONT["title"])
    ax.tick_params(labelsize=_FONT["tick"])
    if grid:
        ax.grid(True, color="#dddddd", linewidth=0.6)
        ax.set_axisbelow(True)
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)


def legend(ax, **kwargs):
    kwargs.setdefault("fontsize", _FONT["legend"])
    kwargs.setdefault("frameon", False)
    return ax.legend(**kwargs)


def font(kind: str) -> float:
    return _FONT[kind]


def unit_label(name: str, unit: str) -> str:
    """Axis label of descriptor ``name`` with its unit, e.g. ``"Volume V [cm³]"``."""
    human, symbol, power = descriptor_label(name)
    text = f"{human} ${_math_symbol(symbol)}$" if symbol else human
    if power and unit:
        sup = {1: "", 2: "²", 3: "³"}.get(power, f"^{power}")
        text += f" [{unit}{sup}]"
    elif power == 0:
        text += " [-]"
    return text


def _math_symbol(symbol: str) -> str:
    if "_" in symbol:
        base, sub = symbol.split("_", 1)
        return f"{base}_{{{sub}}}"
    if symbol == "Ψ":
        return r"\Psi"
    return symbol


# --------------------------------------------------------------------------------------------
# input checks


def as_vector(values, name: str, *, min_size: int = 1) -> np.ndarray:
    """``values`` as a finite 1D float64 array of at least ``min_size`` entries."""
    arr = check_array(values, name, ndim=1)
    if arr.size < min_size:
        raise ParameterError(f"`{name}` must have at least {min_size} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"`{name}` must be finite, got {np.count_nonzero(~np.isfinite(arr))} "
                             "NaN or infinite values")
    return arr


def as_matrix(values, name: str, *, columns: int | None = None, min_rows: int = 1) -> np.ndarray:
    """``values`` as a finite 2D float64 array (``columns`` wide when given)."""
    want = f"(N, {columns})" if columns else "2-D"
    arr = check_array(values, name, ndim=2, shape=want)
    if columns is not None and arr.shape[1] != columns:
        raise ParameterError(f"`{name}` must be a {want} array, got shape {arr.shape}")
    if arr.shape[0] < min_rows:
        raise ParameterError(f"`{name}` must have at least {min_rows} rows, got {arr.shape[0]}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"`{name}` must be finite, got {np.count_nonzero(~np.isfinite(arr))} "
                             "NaN or infinite values")
    return arr


def as_directions(values, name: str) -> np.ndarray:
    """``values`` as an (M, 3) array of unit vectors (normalised within 1e-6)."""
    arr = as_matrix(values, name, columns=3)
    norms = np.linalg.norm(arr, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-6):
        worst = float(norms[np.argmax(np.abs(norms - 1.0))])
        raise ParameterError(f"`{name}` must hold unit vectors, got a vector of norm {worst:.6g}")
    return arr


def as_mesh(obj, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (V, 3), faces (F, 3))`` of a TriangleMesh or a ``(vertices, faces)`` pair."""
    if isinstance(obj, TriangleMesh):
        v, f = obj.vertices, obj.faces
    elif isinstance(obj, Sequence) and not isinstance(obj, str) and len(obj) == 2:
        v = as_matrix(obj[0], f"{name} vertices", columns=3, min_rows=4)
        try:
            f = np.asarray(obj[1])
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"`{name}` faces must be an (F, 3) integer array") from exc
        if f.ndim != 2 or f.shape[1] != 3 or not np.issubdtype(f.dtype, np.integer):
            raise ParameterError(
                f"`{name}` faces must be an (F, 3) integer array, got shape {f.shape} "
                f"of dtype {f.dtype}"
            )
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise ParameterError(
                f"`{name}` faces index vertices 0..{len(v) - 1}, got {f.min()}..{f.max()}"
            )
    else:
        raise ParameterError(
            f"`{name}` must be a TriangleMesh or a (vertices, faces) pair, got {type(obj).__name__}"
        )
    if len(f) == 0:
        raise ParameterError(f"`{name}` has no faces")
    return np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)


def as_mesh_list(objs, name: str, *, min_size: int = 1) -> list[tuple[np.ndarray, np.ndarray]]:
    if isinstance(objs, TriangleMesh) or not isinstance(objs, Sequence) or isinstance(objs, str):
        raise ParameterError(
            f"`{name}` must be a list of meshes (TriangleMesh or (vertices, faces)), "
            f"got {type(objs).__name__}"
        )
    if len(objs) < min_size:
        raise ParameterError(f"`{name}` must hold at least {min_size} meshes, got {len(objs)}")
    return [as_mesh(m, f"{name}[{i}]") for i, m in enumerate(objs)]


def as_table(values, name: str, descriptors: Sequence[str]) -> dict[str, np.ndarray]:
    """A mapping descriptor -> 1D array holding at least ``descriptors``."""
    if not isinstance(values, Mapping):
        raise ParameterError(
            f"`{name}` must be a mapping of descriptor name -> array, got {type(values).__name__}"
        )
    out = {}
    for key in descriptors:
        if key not in values:
            raise ParameterError(
                f"`{name}` has no {key!r} values (it has {sorted(map(str, values))})"
            )
        out[key] = as_vector(values[key], f"{name}[{key!r}]")
    return out


def check_descriptors(descriptors, name: str = "descriptors") -> tuple[str, ...]:
    if isinstance(descriptors, str):
        descriptors = (descriptors,)
    descriptors = tuple(descriptors)
    if not descriptors or not all(isinstance(d, str) for d in descriptors):
        raise ParameterError(f"`{name}` must be a non-empty sequence of names, got {descriptors!r}")
    return descriptors


# --------------------------------------------------------------------------------------------
# 3D meshes


def view_vectors(elev: float, azim: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors (towards the eye, screen right, screen up) of a matplotlib 3D view."""
    e, a = np.deg2rad(elev), np.deg2rad(azim)
    eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    right = np.array([-np.sin(a), np.cos(a), 0.0])
    up = np.cross(eye, right)
    return eye, right, up


def add_axes3d(fig, spec, *, view=VIEW):
    """A 3D axes in ``spec`` (a subplot spec or ``(nrows, ncols, index)``), orthographic, no frame."""
    import mpl_toolkits.mplot3d  # noqa: F401  (registers the 3d projection)

    ax = fig.add_subplot(*spec, projection="3d") if isinstance(spec, tuple) else \
        fig.add_subplot(spec, projection="3d")
    ax.set_proj_type("ortho")
    ax.view_init(elev=view[0], azim=view[1])
    return ax


def set_cube_limits(ax, center: np.ndarray, half: float, *, axis: bool = False, zoom: float = 1.25):
    """Equal aspect: a cube of half-side ``half`` around ``center``; hide the frame unless ``axis``."""
    half = float(half) if half > 0 else 1.0
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_zlim(center[2] - half, center[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=zoom)
    if not axis:
        ax.set_axis_off()


def mesh_extent(meshes: Sequence[tuple[np.ndarray, np.ndarray]]) -> float:
    """Largest half-diagonal of the bounding boxes, about each box's centre (a common scale)."""
    half = 0.0
    for v, _ in meshes:
        lo, hi = v.min(axis=0), v.max(axis=0)
        half = max(half, float(np.max(hi - lo)) / 2.0)
    return half


def shaded_mesh(ax, vertices: np.ndarray, faces: np.ndarray, *, color, view=VIEW,
                ambient: float = 0.3, alpha: float = 1.0, light=(1.0, -0.5, 0.6),
                gain: float = 1.15):
    """Draw a closed mesh as a Lambert-shaded Poly3DCollection; return the collection.

    ``color`` is one matplotlib colour or an (F, 3|4) array of per-face RGB(A) values.

    Faces turned away from the eye are culled (they are hidden on a closed surface seen from
    outside with the orthographic projection), which halves the number of polygons to sort.
    The light comes from the upper left of the eye: ``light`` gives its direction as weights of
    (towards the eye, screen right, screen up). Flat (per-face Lambert) shading: a face's
    brightness is ``ambient + (1 - ambient) max(0, n . l)``, times ``gain``.
    """
    from matplotlib.colors import to_rgb
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    tri = vertices[faces]                                     # (F, 3, 3)
    if isinstance(color, np.ndarray) and color.ndim == 2:
        base = np.asarray(color, dtype=np.float64)[:, :3]    # (F, 3) per-face colours
    else:
        base = np.broadcast_to(np.asarray(to_rgb(color)), (len(tri), 3))
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(normals, axis=1)
    eye, right, up = view_vectors(*view)
    keep = norm > 0
    normals = normals[keep] / norm[keep, None]
    visible = normals @ eye > -1e-9
    tri, normals = tri[keep][visible], normals[visible]
    base = base[keep][visible]
    lw = np.asarray(light, dtype=np.float64)
    light = lw[0] * eye + lw[1] * right + lw[2] * up
    light /= np.linalg.norm(light)
    diffuse = np.clip(normals @ light, 0.0, 1.0)
    shade = ambient + (1.0 - ambient) * diffuse               # (F,)
    rgb = np.clip(base * shade[:, None] * gain, 0.0, 1.0)
    rgba = np.column_stack([rgb, np.full(len(rgb), alpha)])
    coll = Poly3DCollection(tri, facecolors=rgba, edgecolors=rgba, linewidths=0.25)
    ax.add_collection3d(coll)
    return coll


def mesh_grid(fig, meshes, *, titles, colors, ncols: int, view=VIEW, common_scale: bool = True,
              gridspec=None, half: float | None = None):
    """Draw ``meshes`` as shaded surfaces on a grid of 3D axes; return the list of axes.

    With ``common_scale`` every axes shows a cube of half-side ``half`` (by default the largest
    half-extent of the meshes) around its mesh's bounding-box centre.
    """
    n = len(meshes)
    nrows = -(-n // ncols)
    gs = gridspec if gridspec is not None else fig.add_gridspec(nrows, ncols)
    half = (mesh_extent(meshes) if half is None else float(half)) * 1.02
    axes = []
    for i, ((v, f), title, color) in enumerate(zip(meshes, titles, colors, strict=True)):
        ax = add_axes3d(fig, gs[i // ncols, i % ncols], view=view)
        shaded_mesh(ax, v, f, color=color, view=view)
        center = (v.min(axis=0) + v.max(axis=0)) / 2.0
        local = half if common_scale else float(np.max(v.max(axis=0) - v.min(axis=0))) / 2 * 1.02
        set_cube_limits(ax, center, local, zoom=1.55)
        if title:
            ax.set_title(title, fontsize=_FONT["small"] + 1, pad=0)
        axes.append(ax)
    return axes


# --------------------------------------------------------------------------------------------
# saving


def save_figure(fig, path: str | os.PathLike, fmt: str | None = None, *, dpi: float = 150) -> Path:
    """Write ``fig`` to ``path`` atomically as PNG (default), SVG or PDF.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure returned by one of the ``grainshape.plot`` functions (or any matplotlib figure).
    path : path-like
        Destination file. Its folder must exist.
    fmt : {"png", "svg", "pdf"}, optional
        Output format; by default taken from the suffix of ``path``, else PNG.
    dpi : float, keyword-only
        Resolution of raster output (PNG, and rasterised parts of PDF/SVG).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ParameterError
        Unknown format, or ``fig`` is not a matplotlib figure.
    OutputError
        The file cannot be written.
    """
    from matplotlib.figure import Figure

    if not isinstance(fig, Figure):
        raise ParameterError(f"`fig` must be a matplotlib.figure.Figure, got {type(fig).__name__}")
    path = Path(path)
    if fmt is None:
        suffix = path.suffix.lower().lstrip(".")
        fmt = suffix if suffix in _FORMATS else "png"
    if not isinstance(fmt, str) or fmt.lower() not in _FORMATS:
        raise ParameterError(f"`fmt` must be one of {', '.join(_FORMATS)}, got {fmt!r}")
    if not isinstance(dpi, (int, float)) or not np.isfinite(dpi) or dpi <= 0:
        raise ParameterError(f"`dpi` must be a positive number, got {dpi!r}")
    fmt = fmt.lower()
    ensure_canvas(fig)
    metadata = {"Creator": "grainshape"} if fmt in ("png", "pdf") else None
    with atomic_write(path, "wb") as handle:
        fig.savefig(handle, format=fmt, dpi=dpi, metadata=metadata)
    return path


def ensure_canvas(fig) -> None:
    """Bind ``fig`` to an Agg canvas if it has none (never a GUI canvas)."""
    from matplotlib.backend_bases import FigureCanvasBase
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if type(fig.canvas) is FigureCanvasBase:
        FigureCanvasAgg(fig)


def figure_bytes(fig, fmt: str = "png", *, dpi: float = 150) -> bytes:
    """The encoded image of ``fig`` in memory (used by the HTML report)."""
    import io

    ensure_canvas(fig)
    buffer = io.BytesIO()
    metadata = {"Creator": "grainshape"} if fmt in ("png", "pdf") else None
    fig.savefig(buffer, format=fmt, dpi=dpi, metadata=metadata)
    return buffer.getvalue()
