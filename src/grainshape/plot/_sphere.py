"""Figures of the direction sets and of the radial sampling of one grain (paper Fig. 3 and 4)."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from . import _style as st

__all__ = ["directions_figure", "radial_interpolation_figure"]


def _sphere_wire(ax, radius: float = 1.0):
    """A faint wireframe sphere (meridians every 30 deg, parallels every 30 deg)."""
    t = np.linspace(0.0, 2.0 * np.pi, 97)
    for lat in np.deg2rad(np.arange(-60, 61, 30)):
        ax.plot(radius * np.cos(lat) * np.cos(t), radius * np.cos(lat) * np.sin(t),
                np.full_like(t, radius * np.sin(lat)), color="#c8c8c8", linewidth=0.5, zorder=0)
    p = np.linspace(0.0, np.pi, 49)
    for lon in np.deg2rad(np.arange(0, 180, 30)):
        ax.plot(radius * np.sin(p) * np.cos(lon), radius * np.sin(p) * np.sin(lon),
                radius * np.cos(p), color="#c8c8c8", linewidth=0.5, zorder=0)


def _front_back_scatter(ax, points: np.ndarray, *, color, size: float, view):
    """Scatter points on the unit sphere: front hemisphere opaque, back hemisphere faint."""
    eye, _, _ = st.view_vectors(*view)
    front = points @ eye >= 0.0
    back = ax.scatter(*points[~front].T, s=size, color=color, alpha=0.18, linewidths=0,
                      depthshade=False)
    fore = ax.scatter(*points[front].T, s=size, color=color, alpha=0.95, linewidths=0,
                      depthshade=False)
    return back, fore


def directions_figure(b1, b2, *, fig=None, labels=("B1: constant angular step",
                                                   "B2: repulsion (uniform)"),
                      view=st.VIEW):
    """The two direction sets B1 and B2 on the unit sphere, side by side (paper Fig. 3).

    Parameters
    ----------
    b1 : (N, 3) array
        Unit directions of the constant-step set B1 (``DirectionSet.directions``).
    b2 : (M, 3) array
        Unit directions of the uniformly spread set B2.
    fig : matplotlib.figure.Figure, optional
        Figure to draw in (cleared first); a new headless figure by default.
    labels : (str, str)
        Panel titles; the number of directions is appended.
    view : (float, float)
        Elevation and azimuth of the view, in degrees.

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : tuple of two 3D axes
        ``(ax_b1, ax_b2)``; each holds two point collections (front and back hemispheres).

    Raises
    ------
    ParameterError
        A set is not an (N, 3) array of unit vectors.
    """
    b1 = st.as_directions(b1, "b1")
    b2 = st.as_directions(b2, "b2")
    if len(labels) != 2:
        raise ParameterError(f"`labels` must hold two titles, got {len(labels)}")
    fig = st.new_figure((8.0, 4.2), fig=fig)
    axes = []
    for i, (pts, label, color) in enumerate(zip((b1, b2), labels, st.CYCLE[:2], strict=True)):
        ax = st.add_axes3d(fig, (1, 2, i + 1), view=view)
        _sphere_wire(ax)
        size = float(np.clip(2400.0 / len(pts), 1.5, 14.0))
        _front_back_scatter(ax, pts, color=color, size=size, view=view)
        st.set_cube_limits(ax, np.zeros(3), 1.0, zoom=1.3)
        ax.set_title(f"{label}\n{len(pts)} directions", fontsize=st.font("title"))
        axes.append(ax)
    return fig, tuple(axes)


def _meridian_profile(ax, d1, r1, d2, r2):
    """Radii of the directions lying in (or near) the plane y = 0, against their angle in it.

    B1 directions within 1 deg of the plane are drawn as a line (a constant-step set has whole
    meridians there), B2 directions within 6 deg as dots: the interpolation must follow the line.
    """
    def angle(d):
        return np.rad2deg(np.mod(np.arctan2(d[:, 0], d[:, 2]), 2.0 * np.pi))

    on1 = np.abs(d1[:, 1]) < np.sin(np.deg2rad(1.0))
    on2 = np.abs(d2[:, 1]) < np.sin(np.deg2rad(6.0))
    if np.count_nonzero(on1) >= 3:
        a1 = angle(d1[on1])
        order = np.argsort(a1)
        ax.plot(a1[order], r1[on1][order], color="#7a7a7a", linewidth=1.2,
                label=f"B1 samples within 1° ({np.count_nonzero(on1)})")
    else:
        ax.scatter(angle(d1), r1, s=1.5, color="#b0b0b0", linewidths=0,
                   label=f"all B1 samples ({len(d1)})")
    ax.scatter(angle(d2[on2]), r2[on2], s=12.0, color=st.CYCLE[0], linewidths=0, zorder=3,
               label=f"B2 interpolated within 6° ({np.count_nonzero(on2)})")
    ax.set_xlim(0.0, 360.0)
    ax.set_xticks(np.arange(0, 361, 60))


def radial_interpolation_figure(vertices, faces, b1_directions, b1_radii, b2_directions,
                                b2_radii, *, b2_faces=None, unit: str = "", fig=None,
                                view=st.VIEW):
    """One grain: its surface, its radial function sampled on B1, and interpolated on B2 (Fig. 4).

    The mesh must already be centred on its centroid (radii are measured from the origin), as are
    the grains of a ``RadialDataset``. Four panels: (a) the real grain, (b) the B1 samples
    ``r(u) u``, (c) the B2 interpolation (a shaded surface when ``b2_faces`` is given, else points)
    and (d) the section by the plane y = 0: radius against the angle in that plane, B1 samples
    as a line and B2 values as dots, which shows the interpolation following the samples.

    Parameters
    ----------
    vertices : (V, 3) array
        Vertices of the real, centred grain.
    faces : (F, 3) int array
        Its triangles.
    b1_directions : (N, 3) array
        Unit directions of B1.
    b1_radii : (N,) array
        Radial distances along B1 (positive).
    b2_directions : (M, 3) array
        Unit directions of B2.
    b2_radii : (M,) array
        Radial distances interpolated on B2 (positive).
    b2_faces : (T, 3) int array, optional
        Triangulation of B2 (``DirectionSet.faces``) to draw the interpolated grain as a surface.
    unit : str
        Length unit for the axis labels.
    fig : matplotlib.figure.Figure, optional
        Figure to draw in (cleared first).
    view : (float, float)
        Elevation and azimuth of the 3D panels, in degrees.

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : tuple of four axes
        Three 3D axes (real, B1, B2) and one 2D axes (the y = 0 section).

    Raises
    ------
    ParameterError
        Mismatched shapes, non-unit directions, non-positive or non-finite radii.
    """
    v, f = st.as_mesh((vertices, faces), "mesh")
    d1 = st.as_directions(b1_directions, "b1_directions")
    d2 = st.as_directions(b2_directions, "b2_directions")
    r1 = st.as_vector(b1_radii, "b1_radii")
    r2 = st.as_vector(b2_radii, "b2_radii")
    for name, d, r in (("b1", d1, r1), ("b2", d2, r2)):
        if len(r) != len(d):
            raise ParameterError(f"`{name}_radii` must have one value per direction ({len(d)}), "
                                 f"got {len(r)}")
        if np.any(r <= 0):
            raise ParameterError(f"`{name}_radii` must be positive, got minimum {r.min():.6g}")
    if b2_faces is not None:
        _, t2 = st.as_mesh((d2, b2_faces), "b2_faces")
    fig = st.new_figure((13.0, 3.7), fig=fig)
    gs = fig.add_gridspec(1, 4, width_ratios=(1.0, 1.0, 1.0, 1.25))
    p1 = d1 * r1[:, None]
    p2 = d2 * r2[:, None]
    half = 1.04 * max(float(np.abs(v).max()), float(r1.max()), float(r2.max()))
    center = np.zeros(3)
    u = f" [{unit}]" if unit else ""

    ax_real = st.add_axes3d(fig, gs[0, 0], view=view)
    st.shaded_mesh(ax_real, v, f, color=st.REAL_SURFACE, view=view)
    st.set_cube_limits(ax_real, center, half)
    ax_real.set_title(f"(a) real grain\n{len(v)} vertices, {len(f)} faces",
                      fontsize=st.font("title"))

    from matplotlib.colors import Normalize

    norm = Normalize(vmin=min(r1.min(), r2.min()), vmax=max(r1.max(), r2.max()))
    ax_b1 = st.add_axes3d(fig, gs[0, 1], view=view)
    sc = ax_b1.scatter(*p1.T, c=r1, cmap="viridis", norm=norm, s=3.0, linewidths=0,
                       depthshade=True)
    cbar = fig.colorbar(sc, ax=ax_b1, shrink=0.6, pad=0.0, location="left")
    cbar.set_label(f"r{u}", fontsize=st.font("small"))
    cbar.ax.tick_params(labelsize=st.font("small"))
    st.set_cube_limits(ax_b1, center, half)
    ax_b1.set_title(f"(b) r(u) on B1\n{len(d1)} directions", fontsize=st.font("title"))

    ax_b2 = st.add_axes3d(fig, gs[0, 2], view=view)
    if b2_faces is not None:
        st.shaded_mesh(ax_b2, p2, t2, color=st.MODEL_SURFACE, view=view)
    else:
        ax_b2.scatter(*p2.T, c=r2, cmap="viridis", norm=norm, s=6.0, linewidths=0,
                      depthshade=True)
    st.set_cube_limits(ax_b2, center, half)
    ax_b2.set_title(f"(c) interpolated on B2\n{len(d2)} directions", fontsize=st.font("title"))

    ax_r = fig.add_subplot(gs[0, 3])
    _meridian_profile(ax_r, d1, r1, d2, r2)
    st.style_axes(ax_r, xlabel="angle ψ in the x-z plane, from +z towards +x [deg]",
                  ylabel=f"radial distance r{u}", title="(d) section y = 0")
    st.legend(ax_r, loc="best", markerscale=1.5)
    return fig, (ax_real, ax_b1, ax_b2, ax_r)
