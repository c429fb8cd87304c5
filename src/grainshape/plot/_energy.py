"""POD energy and error curves (paper Fig. 5)."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from . import _style as st

__all__ = ["energy_figure"]


def energy_figure(energy, error, *, marks=(0.90, 0.99), log_error: bool = False, ax=None):
    """Energy ``e(k)`` and error ``eps(k)`` of the POD against the number of modes kept.

    ``energy[k-1]`` and ``error[k-1]`` are the values for the first ``k`` modes (see
    ``docs/architecture.md``, *POD error*). For every mark (an energy level), a dashed guide shows
    the smallest number of modes reaching it, written in the legend.

    Parameters
    ----------
    energy : (K,) array
        Captured energy fractions, non-decreasing, in [0, 1].
    error : (K,) array
        Error fractions ``1 - energy`` (given separately: an uncentred model may differ).
    marks : sequence of float
        Energy levels in (0, 1] to mark, by default 90 % and 99 %.
    log_error : bool
        Draw the error on a logarithmic right-hand axis instead of the shared linear one.
    ax : matplotlib.axes.Axes, optional
        2D axes to draw in; a new headless figure by default.

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : tuple of axes
        ``(ax,)``, or ``(ax, ax_error)`` with ``log_error``.

    Raises
    ------
    ParameterError
        Different lengths, values outside [0, 1], decreasing energy, marks outside (0, 1].
    """
    e = st.as_vector(energy, "energy")
    r = st.as_vector(error, "error")
    if len(e) != len(r):
        raise ParameterError(f"`energy` and `error` must have the same length, got {len(e)} "
                             f"and {len(r)}")
    tol = 1e-9
    for name, arr in (("energy", e), ("error", r)):
        if arr.min() < -tol or arr.max() > 1.0 + tol:
            raise ParameterError(f"`{name}` must lie in [0, 1], got values in "
                                 f"[{arr.min():.6g}, {arr.max():.6g}]")
    if np.any(np.diff(e) < -1e-9):
        raise ParameterError("`energy` must be non-decreasing in the number of modes")
    marks = tuple(float(m) for m in np.atleast_1d(np.asarray(marks, dtype=np.float64)))
    if any(not (0.0 < m <= 1.0) for m in marks):
        raise ParameterError(f"`marks` must be energy levels in (0, 1], got {marks}")
    fig, ax = st.axes_or_new(ax, (6.0, 3.8))
    k = np.arange(1, len(e) + 1)
    ax.plot(k, 100.0 * e, color=st.CYCLE[0], linewidth=1.8, label="energy e(k)")
    ax_err = ax
    if log_error:
        ax_err = ax.twinx()
        positive = r > 0
        ax_err.semilogy(k[positive], r[positive], color=st.CYCLE[5], linewidth=1.8,
                        label="error ε(k)")
        ax_err.set_ylabel("error ε(k) [-]", fontsize=st.font("label"))
        ax_err.tick_params(labelsize=st.font("tick"))
    else:
        ax.plot(k, 100.0 * r, color=st.CYCLE[5], linewidth=1.8, label="error ε(k)")
    for mark, color in zip(marks, ("#555555", "#888888", "#aaaaaa", "#bbbbbb") * 4,
                           strict=False):
        reached = np.flatnonzero(e >= mark - 1e-12)
        if reached.size == 0:
            label = f"{100 * mark:g} % not reached ({len(e)} modes)"
            ax.axhline(100.0 * mark, color=color, linestyle=":", linewidth=1.0, label=label)
            continue
        n = int(k[reached[0]])
        ax.plot([k[0], n, n], [100.0 * mark, 100.0 * mark, 0.0], color=color, linestyle="--",
                linewidth=1.0, label=f"{100 * mark:g} % energy: {n} modes")
        ax.plot([n], [100.0 * mark], "o", color=color, markersize=4)
    ax.set_xlim(0.0, len(e) + 1)
    ax.set_ylim(0.0, 101.0)
    st.style_axes(ax, xlabel="number of POD modes k", ylabel="energy / error [%]" if not log_error
                  else "energy e(k) [%]", title="POD energy and error")
    handles, labels = ax.get_legend_handles_labels()
    if log_error:
        h2, l2 = ax_err.get_legend_handles_labels()
        handles, labels = handles + h2, labels + l2
    ax.legend(handles, labels, loc="center right", fontsize=st.font("legend"), frameon=False)
    return fig, ((ax, ax_err) if log_error else (ax,))
