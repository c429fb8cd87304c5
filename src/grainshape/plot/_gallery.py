"""Gallery of real and generated grains as shaded surfaces, side by side."""

from __future__ import annotations

from .._params import check_int
from ..errors import ParameterError
from . import _style as st

__all__ = ["gallery_figure", "faceted_gallery_figure", "FACET_LIGHT"]



def _grain_names(given, objs, prefix: str, label: str) -> list[str]:
    """The panel titles: ``given`` (one per grain, checked) or each grain's name."""
    if given is None:
        return [getattr(o, "name", "") or f"{prefix} {i + 1}" for i, o in enumerate(objs)]
    given = [str(s) for s in given]
    if len(given) != len(objs):
        raise ParameterError(f"`{label}` must give one name per grain ({len(objs)}), "
                             f"got {len(given)}")
    return given

@st.figure_docstring
def gallery_figure(real, generated, *, ncols: int = 4, common_scale: bool = True,
                   real_names=None, generated_names=None, unit: str = "", view=st.VIEW,
                   fig=None):
    """Real grains (left block, grey) beside generated grains (right block, orange).

    Each grain is a Lambert-shaded surface (``Poly3DCollection``, faces turned away culled) in an
    orthographic 3D axes with equal aspect. With ``common_scale`` every panel of both blocks uses
    the same length scale, so sizes compare at a glance.

    Parameters
    ----------
    real : sequence of meshes
        ``TriangleMesh`` or ``(vertices (V, 3), faces (F, 3))`` pairs.
    generated : sequence of meshes
        The same, for generated grains (at least one each).
    ncols : int
        Panels per row in each block.
    common_scale : bool
        One scale for all panels (default) or each grain filling its panel.
    real_names, generated_names : sequence of str, optional
        Panel titles; the mesh names (or "real 1", "generated 1"...) by default.
    unit : str
        Length unit, stated in the caption with the scale.
    view : (float, float)
        Elevation and azimuth, degrees.
    {figure}
    axes : tuple of 3D axes
        The real grains' axes, then the generated grains'.

    Raises
    ------
    ParameterError
        Empty or malformed mesh lists, names of the wrong length, bad ``ncols``.
    """
    reals = st.as_mesh_list(real, "real")
    gens = st.as_mesh_list(generated, "generated")
    ncols = check_int(ncols, "ncols", low=1)

    rn = _grain_names(real_names, real, "real", "real_names")
    gn = _grain_names(generated_names, generated, "generated", "generated_names")
    cols = min(int(ncols), max(len(reals), len(gens)))
    nrows = max(-(-len(reals) // cols), -(-len(gens) // cols))
    fig = st.new_figure((2.0 * 2 * cols + 0.6, 1.7 * nrows + 0.7), fig=fig)
    left, right = fig.subfigures(1, 2, wspace=0.02)
    half = st.mesh_extent(reals + gens)
    axes = []
    for sub, meshes, names, color, heading in (
            (left, reals, rn, st.REAL_SURFACE, f"Real grains ({len(reals)})"),
            (right, gens, gn, st.GENERATED_SURFACE, f"Generated grains ({len(gens)})")):
        gs = sub.add_gridspec(nrows, cols)
        sub_axes = st.mesh_grid(sub, meshes, titles=names, colors=[color] * len(meshes),
                                ncols=cols, view=view, common_scale=common_scale, gridspec=gs,
                                half=half)
        sub.suptitle(heading, fontsize=st.font("title") + 1)
        axes.extend(sub_axes)
    if common_scale:
        u = f" {unit}" if unit else ""
        fig.supxlabel(f"all panels at one scale: each cube has a side of {2 * half * 1.02:.3g}{u}",
                      fontsize=st.font("small"))
    return fig, tuple(axes)


#: Light of the faceted gallery: weights of (towards the eye, screen right, screen up): a key
#: light from the upper left, oblique enough that neighbouring facets differ in brightness.
FACET_LIGHT = (0.55, -0.6, 0.75)


def _nice_length(x: float) -> float:
    """The largest 1, 2 or 5 times a power of ten that is at most ``x`` (> 0)."""
    import math

    power = 10.0 ** math.floor(math.log10(x))
    for step in (5.0, 2.0, 1.0):
        if step * power <= x:
            return step * power
    return power


@st.figure_docstring
def faceted_gallery_figure(real, generated, *, ncols: int | None = None, unit: str = "",
                           scale_bar: float | None = None, real_names=None,
                           generated_names=None, view=st.VIEW, light=FACET_LIGHT,
                           ambient: float = 0.12, fig=None):
    """Real grains (top row, grey) above generated grains (bottom row, orange), at one scale,
    lit so that facets and edges show.

    Every panel has the same axis limits in physical units: each grain is translated so that
    the centre of its bounding box is at the origin (no rotation, no scaling: pass grains in
    their principal frame, :func:`grainshape.geometry.align`), and every axes shows the cube
    ``[-h, h]^3``, ``h`` the largest half-extent of all grains. A scale bar of ``scale_bar``
    length units (default: a round length near 40 % of ``h``) is drawn in the first panel of
    each row. Shading is flat: one colour per triangle, Lambert reflection of one oblique light
    of the face normals (``ambient + (1 - ambient) max(0, n . l)``), with a low ambient so that
    two planar facets meeting at an edge differ in brightness; faces turned away are culled.

    Parameters
    ----------
    real, generated : sequence of meshes
        ``TriangleMesh`` or ``(vertices, faces)`` pairs (at least one each).
    ncols : int, optional
        Panels per row (default: the longer of the two lists, rows wrap beyond it).
    unit : str
        Length unit, written on the scale bar.
    scale_bar : float, optional
        Length of the scale bar in length units.
    real_names, generated_names : sequence of str, optional
        Panel titles (default: the mesh names, else "real 1", "generated 1", ...).
    view : (float, float)
        Elevation and azimuth, degrees.
    light : (float, float, float)
        Direction of the light as weights of (towards the eye, screen right, screen up).
    ambient : float
        Share of the brightness that does not depend on the light, in [0, 1).
    {figure}
    axes : tuple of 3D axes
        As :func:`gallery_figure`.

    Raises
    ------
    ParameterError
        As :func:`gallery_figure`; also a bad ``scale_bar`` or ``ambient``.
    """
    import numpy as np

    reals = st.as_mesh_list(real, "real")
    gens = st.as_mesh_list(generated, "generated")
    if not (isinstance(ambient, (int, float)) and 0.0 <= ambient < 1.0):
        raise ParameterError(f"`ambient` must be in [0, 1), got {ambient!r}")
    ncols = max(len(reals), len(gens)) if ncols is None else check_int(ncols, "ncols", low=1)
    cols = min(ncols, max(len(reals), len(gens)))

    rn = _grain_names(real_names, real, "real", "real_names")
    gn = _grain_names(generated_names, generated, "generated", "generated_names")
    centred = [(v - (v.min(axis=0) + v.max(axis=0)) / 2.0, f) for v, f in reals + gens]
    half = st.mesh_extent(centred) * 1.02
    if scale_bar is None:
        scale_bar = _nice_length(0.8 * half)
    elif not (isinstance(scale_bar, (int, float)) and np.isfinite(scale_bar) and scale_bar > 0):
        raise ParameterError(f"`scale_bar` must be a positive length, got {scale_bar!r}")
    rows_real, rows_gen = -(-len(reals) // cols), -(-len(gens) // cols)
    fig = st.new_figure((1.9 * cols + 0.4, 2.0 * (rows_real + rows_gen) + 0.9), fig=fig)
    top, bottom = fig.subfigures(2, 1, height_ratios=(rows_real, rows_gen), hspace=0.02)
    eye, right, up = st.view_vectors(*view)
    u = f" {unit}" if unit else ""
    axes = []
    blocks = ((top, centred[:len(reals)], rn, st.REAL_SURFACE,
               f"Real grains: the original scans ({len(reals)})"),
              (bottom, centred[len(reals):], gn, st.GENERATED_SURFACE,
               f"Generated grains ({len(gens)})"))
    for sub, meshes, names, color, heading in blocks:
        nrows = -(-len(meshes) // cols)
        gs = sub.add_gridspec(nrows, cols)
        for i, ((v, f), title) in enumerate(zip(meshes, names, strict=True)):
            ax = st.add_axes3d(sub, gs[i // cols, i % cols], view=view)
            st.shaded_mesh(ax, v, f, color=color, view=view, ambient=float(ambient),
                           light=light, gain=1.1)
            st.set_cube_limits(ax, np.zeros(3), half, zoom=1.7)
            if title:
                ax.set_title(title, fontsize=st.font("small") + 1, pad=0)
            if i == 0:
                start = -0.85 * half * right - 0.75 * half * up
                end = start + scale_bar * right
                ax.plot(*np.stack([start, end]).T, color="black", linewidth=2.0,
                        solid_capstyle="butt", label="scale bar")
                mid = (start + end) / 2.0 - 0.12 * half * up
                ax.text(*mid, f"{scale_bar:g}{u}", ha="center", va="top",
                        fontsize=st.font("small"))
            axes.append(ax)
        sub.suptitle(heading, fontsize=st.font("title") + 1)
    fig.supxlabel(f"all panels at one scale (each cube has a side of {2 * half:.3g}{u}); "
                  "flat shading, one light", fontsize=st.font("small"))
    return fig, tuple(axes)
