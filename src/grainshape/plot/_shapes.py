"""Grain shapes from the POD: progressive reconstruction (Fig. 11), modes (Fig. 12), mode 1 (Fig. 13)."""

from __future__ import annotations

import numpy as np

from .._params import check_int
from ..errors import ParameterError
from . import _style as st

__all__ = ["progressive_reconstruction_figure", "modes_figure", "mode1_grains_figure"]


@st.figure_docstring
def progressive_reconstruction_figure(reconstructions, real, *, n_modes=None, energies=None,
                                      ncols: int = 7, view=st.VIEW, fig=None):
    """One grain rebuilt with 1, 2, ... modes, followed by the real grain (paper Fig. 11).

    All panels share one scale, so the growth of details and size reads directly.

    Parameters
    ----------
    reconstructions : sequence of meshes
        The reconstructions, each a ``TriangleMesh`` or a ``(vertices (V, 3), faces (F, 3))``
        pair (e.g. ``radial_mesh`` of ``model.reconstruct(c, k)`` for k = 1..20).
    real : mesh
        The real grain (aligned the same way).
    n_modes : sequence of int, optional
        Number of modes of each reconstruction; 1, 2, ... by default.
    energies : sequence of float, optional
        Energy fraction captured by each reconstruction, shown in the titles.
    ncols : int
        Panels per row.
    view : (float, float)
        Elevation and azimuth of the view, in degrees.
    {figure}
    axes : tuple of 3D axes
        ``len(reconstructions) + 1`` axes, the real grain last.

    Raises
    ------
    ParameterError
        Bad meshes, or ``n_modes`` / ``energies`` not one per reconstruction.
    """
    recs = st.as_mesh_list(reconstructions, "reconstructions")
    ref = st.as_mesh(real, "real")
    ncols = check_int(ncols, "ncols", low=1)
    if n_modes is None:
        n_modes = list(range(1, len(recs) + 1))
    n_modes = [check_int(k, "n_modes", low=1) for k in n_modes]
    if len(n_modes) != len(recs):
        raise ParameterError(f"`n_modes` must give one count per reconstruction ({len(recs)}), "
                             f"got {len(n_modes)}")
    if energies is not None:
        energies = st.as_vector(energies, "energies")
        if len(energies) != len(recs):
            raise ParameterError(f"`energies` must give one value per reconstruction "
                                 f"({len(recs)}), got {len(energies)}")
    titles = [f"k = {k}" + ("" if energies is None else f" ({100 * e:.0f} %)")
              for k, e in zip(n_modes, energies if energies is not None else n_modes,
                              strict=True)]
    titles.append("real grain")
    colors = [st.MODEL_SURFACE] * len(recs) + [st.REAL_SURFACE]
    meshes = recs + [ref]
    ncols = min(ncols, len(meshes))
    nrows = -(-len(meshes) // ncols)
    fig = st.new_figure((1.6 * ncols + 0.3, 1.45 * nrows + 0.4), fig=fig)
    axes = st.mesh_grid(fig, meshes, titles=titles, colors=colors, ncols=ncols, view=view)
    fig.suptitle("Reconstruction with an increasing number of POD modes",
                 fontsize=st.font("title") + 1)
    return fig, tuple(axes)


@st.figure_docstring
def modes_figure(directions, faces, modes, *, style: str = "lobes", energies=None,
                 view=st.VIEW, fig=None):
    """POD modes drawn as shapes on the sphere (paper Fig. 12).

    With ``style="lobes"`` each mode ``phi`` is drawn as the surface ``|phi(u)| u`` coloured by
    the sign of ``phi`` (red positive, blue negative): the first mode of an uncentred model,
    positive everywhere, looks like a grain; the next ones show the details they add. With
    ``style="sphere"`` the unit sphere is coloured by ``phi`` on a diverging scale.

    Parameters
    ----------
    directions : (M, 3) array
        Unit directions the modes are sampled on (B2).
    faces : (F, 3) int array
        Triangulation of the directions (``DirectionSet.faces``).
    modes : (n, M) array
        The modes to draw (e.g. ``model.modes_[:4]``).
    style : {"lobes", "sphere"}
        Drawing style.
    energies : (n,) array, optional
        Share of the energy of each mode (``eigenvalue / sum``), written in the titles.
    view : (float, float)
        Elevation and azimuth of the view, in degrees.
    {figure}
    axes : tuple of n 3D axes

    Raises
    ------
    ParameterError
        Shapes do not match, unknown style, a mode that is zero everywhere.
    """
    from matplotlib import colormaps
    from matplotlib.colors import TwoSlopeNorm

    d = st.as_directions(directions, "directions")
    _, f = st.as_mesh((d, faces), "faces")
    m = st.as_matrix(modes, "modes")
    if m.shape[1] != len(d):
        raise ParameterError(f"`modes` must have one value per direction ({len(d)} columns), "
                             f"got shape {m.shape}")
    if style not in ("lobes", "sphere"):
        raise ParameterError(f"`style` must be 'lobes' or 'sphere', got {style!r}")
    scale = np.abs(m).max(axis=1)
    if np.any(scale == 0):
        raise ParameterError(f"`modes` row {int(np.argmin(scale))} is zero everywhere")
    if energies is not None:
        energies = st.as_vector(energies, "energies")
        if len(energies) != len(m):
            raise ParameterError(f"`energies` must give one value per mode ({len(m)}), "
                                 f"got {len(energies)}")
    n = len(m)
    fig = st.new_figure((2.6 * n + 0.3, 3.0), fig=fig)
    gs = fig.add_gridspec(1, n)
    cmap = colormaps["RdBu_r"]
    axes = []
    for i, phi in enumerate(m):
        ax = st.add_axes3d(fig, gs[0, i], view=view)
        face_value = phi[f].mean(axis=1)
        if style == "lobes":
            pts = d * np.abs(phi)[:, None]
            colors = np.where((face_value >= 0)[:, None], np.array([0.84, 0.30, 0.27]),
                              np.array([0.26, 0.45, 0.75]))
            half = float(np.abs(phi).max()) * 1.02
        else:
            pts = d
            norm = TwoSlopeNorm(vcenter=0.0, vmin=-scale[i], vmax=scale[i])
            colors = cmap(norm(face_value))[:, :3]
            half = 1.02
        st.shaded_mesh(ax, pts, f, color=colors, view=view, ambient=0.45)
        st.set_cube_limits(ax, np.zeros(3), half)
        title = f"mode {i + 1}"
        if energies is not None:
            title += f"\n{100 * energies[i]:.1f} % of the energy"
        ax.set_title(title, fontsize=st.font("title"))
        axes.append(ax)
    caption = ("surface |φ(u)| u, red where φ > 0, blue where φ < 0" if style == "lobes"
               else "unit sphere coloured by φ(u) (red > 0, blue < 0)")
    fig.suptitle(f"First {n} POD modes: {caption}", fontsize=st.font("title"))
    return fig, tuple(axes)


@st.figure_docstring
def mode1_grains_figure(grains, *, names=None, ncols: int = 4, view=st.VIEW, fig=None):
    """Grains rebuilt from the first mode alone (paper Fig. 13), on one common scale.

    Parameters
    ----------
    grains : sequence of meshes
        ``TriangleMesh`` or ``(vertices, faces)`` pairs of the one-mode reconstructions.
    names : sequence of str, optional
        Panel titles (the grain names).
    ncols : int
        Panels per row.
    view : (float, float)
        Elevation and azimuth of the view, in degrees.
    {figure}
    axes : tuple of 3D axes, one per grain

    Raises
    ------
    ParameterError
        Bad meshes or ``names`` of another length.
    """
    meshes = st.as_mesh_list(grains, "grains")
    ncols = min(check_int(ncols, "ncols", low=1), len(meshes))
    if names is None:
        names = [getattr(g, "name", "") or f"grain {i + 1}" for i, g in enumerate(grains)]
    names = [str(s) for s in names]
    if len(names) != len(meshes):
        raise ParameterError(f"`names` must give one name per grain ({len(meshes)}), "
                             f"got {len(names)}")
    nrows = -(-len(meshes) // ncols)
    fig = st.new_figure((2.0 * ncols + 0.3, 1.7 * nrows + 0.4), fig=fig)
    axes = st.mesh_grid(fig, meshes, titles=names, colors=[st.MODEL_SURFACE] * len(meshes),
                        ncols=ncols, view=view)
    fig.suptitle("Grains reconstructed from the first POD mode only",
                 fontsize=st.font("title") + 1)
    return fig, tuple(axes)
