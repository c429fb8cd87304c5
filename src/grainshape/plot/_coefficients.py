"""Distributions of the POD coefficients (paper Fig. 7 and 8)."""

from __future__ import annotations

import numpy as np

from .._params import check_int
from . import _style as st

__all__ = ["coefficient_histograms_figure", "coefficient_cdf_figure"]


@st.figure_docstring
def coefficient_histograms_figure(coefficients, *, n: int = 8, bins="auto", ncols: int = 4,
                                  unit: str = "", fig=None):
    """Histograms of the first ``n`` POD coefficients, one panel each (paper Fig. 7).

    Parameters
    ----------
    coefficients : (G, K) array
        POD coefficients of the grains (``ShapeModel.coefficients_``), column ``j`` for mode
        ``j + 1``.
    n : int
        Number of coefficients to show, 1 <= n <= K.
    bins : int, sequence or str
        Histogram bins (numpy's rules), per coefficient.
    ncols : int
        Panels per row.
    unit : str
        Unit of the coefficients (the length unit of the radii for an orthonormal basis).
    {figure}
    axes : tuple of n 2D axes

    Raises
    ------
    ParameterError
        Not a finite 2D array, fewer than 2 grains, ``n`` or ``ncols`` out of range.
    """
    from matplotlib.ticker import MaxNLocator

    c = st.as_matrix(coefficients, "coefficients", min_rows=2)
    n = check_int(n, "n", low=1, high=c.shape[1], what=" (the number of coefficients)")
    ncols = check_int(ncols, "ncols", low=1)
    ncols = min(int(ncols), int(n))
    nrows = -(-int(n) // ncols)
    fig = st.new_figure((2.6 * ncols + 0.4, 2.3 * nrows + 0.5), fig=fig)
    gs = fig.add_gridspec(nrows, ncols)
    axes = []
    u = f" [{unit}]" if unit else ""
    for j in range(int(n)):
        ax = fig.add_subplot(gs[j // ncols, j % ncols])
        values = c[:, j]
        ax.hist(values, bins=bins, color=st.CYCLE[0], alpha=0.85, edgecolor="white",
                linewidth=0.5)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        sd = values.std(ddof=1)
        mean = values.mean()
        mean = 0.0 if abs(mean) <= 1e-9 * max(sd, np.finfo(float).tiny) else mean
        st.style_axes(ax, xlabel=f"$a_{{{j + 1}}}${u}", ylabel="grains" if j % ncols == 0 else "")
        ax.set_title(f"coefficient {j + 1}", fontsize=st.font("title"), loc="left")
        ax.set_title(f"mean {mean:.3g}, sd {sd:.3g}", fontsize=st.font("small"), loc="right",
                     color="#555555")
        axes.append(ax)
    fig.suptitle(f"First {n} POD coefficients of {c.shape[0]} grains",
                 fontsize=st.font("title") + 1)
    return fig, tuple(axes)


def coefficient_cdf_figure(values, *, index: int = 1, unit: str = "", ax=None):
    """Exact empirical CDF of one POD coefficient, as a step function (paper Fig. 8).

    ``F(x) = #{a_i <= x} / G``: it jumps by ``1/G`` at every observed value and is the marginal
    the generator samples with ``marginal="exact"``.

    Parameters
    ----------
    values : (G,) array
        The coefficient of every grain (e.g. ``coefficients[:, 0]``).
    index : int
        Mode number for the labels (1 for the first coefficient).
    unit : str
        Unit of the coefficient.
    ax : matplotlib.axes.Axes, optional
        2D axes to draw in; a new headless figure by default.

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : tuple
        ``(ax,)``.

    Raises
    ------
    ParameterError
        Fewer than 2 values, non-finite values, bad ``index``.
    """
    x = st.as_vector(values, "values", min_size=2)
    index = check_int(index, "index", low=1, what=" (a mode number)")
    fig, ax = st.axes_or_new(ax, (5.0, 3.6))
    xs = np.sort(x)
    ys = np.arange(1, len(xs) + 1) / len(xs)
    pad = 0.05 * (xs[-1] - xs[0] or 1.0)
    ax.step(np.r_[xs[0] - pad, xs, xs[-1] + pad], np.r_[0.0, ys, 1.0], where="post",
            color=st.CYCLE[0], linewidth=1.5, label=f"empirical CDF ({len(xs)} grains)")
    ax.plot(xs, ys, "o", color=st.CYCLE[0], markersize=2.5)
    u = f" [{unit}]" if unit else ""
    st.style_axes(ax, xlabel=f"$a_{{{index}}}${u}", ylabel=f"$F(a_{{{index}}})$ [-]",
                  title=f"CDF of coefficient {index}")
    ax.set_ylim(-0.02, 1.02)
    st.legend(ax, loc="upper left")
    return fig, (ax,)
