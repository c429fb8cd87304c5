"""Distributions of grain descriptors: real against reconstructed (Fig. 6), against generated (Fig. 9)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..errors import ParameterError
from . import _style as st

__all__ = ["reconstruction_distributions_figure", "generated_distributions_figure",
           "original_distributions_figure"]

_KINDS = ("ecdf", "histogram")


def _ecdf_xy(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Step coordinates of the empirical CDF: F jumps by 1/n at each sorted value."""
    x = np.sort(values)
    y = np.arange(1, len(x) + 1) / len(x)
    return x, y


def _draw(ax, values: np.ndarray, *, kind: str, bins, color, label: str, lw: float,
          fill: bool = False):
    if kind == "ecdf":
        x, y = _ecdf_xy(values)
        (line,) = ax.step(np.r_[x[0], x], np.r_[0.0, y], where="post", color=color,
                          linewidth=lw, label=label)
        return line
    if fill:
        _, _, patches = ax.hist(values, bins=bins, density=True, color=color, alpha=0.35,
                                label=label)
        return patches
    _, _, patches = ax.hist(values, bins=bins, density=True, histtype="step", color=color,
                            linewidth=lw, label=label)
    return patches


def _figure_legend(fig, ax):
    """One legend for all panels, below them (it never hides data)."""
    handles, labels = ax.get_legend_handles_labels()
    return fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 6),
                      fontsize=st.font("legend"), frameon=False)


def _check_kind(kind):
    if kind not in _KINDS:
        raise ParameterError(f"`kind` must be one of {', '.join(_KINDS)}, got {kind!r}")


def _threshold_label(t) -> str:
    if isinstance(t, str):
        return t
    t = float(t)
    return f"ε = {100.0 * t:g} %"


def _panel_grid(fig, n: int):
    ncols = min(n, 3)
    nrows = -(-n // ncols)
    gs = fig.add_gridspec(nrows, ncols)
    return [fig.add_subplot(gs[i // ncols, i % ncols]) for i in range(n)]


@st.figure_docstring
def reconstruction_distributions_figure(real, reconstructed, *,
                                        descriptors=("area", "volume", "mean_radius"),
                                        kind: str = "ecdf", bins="auto", unit: str = "",
                                        fig=None):
    """Descriptor distributions of the real grains and of their POD reconstructions.

    One panel per descriptor; in each, the real distribution (black) and one curve per error
    threshold of the reconstruction (paper Fig. 6).

    Parameters
    ----------
    real : mapping of str to (G,) array
        Descriptors of the real grains (e.g. ``ShapeDescriptors.table()``).
    reconstructed : mapping of threshold to (mapping of str to (G',) array)
        For each error threshold (a fraction such as 0.01, shown as "ε = 1 %", or a label string),
        the descriptors of the grains reconstructed with the modes that reach it.
    descriptors : sequence of str
        Names to plot, keys of every mapping.
    kind : {"ecdf", "histogram"}
        Empirical cumulative distributions (step curves, exact) or density histograms.
    bins : int, sequence or str
        Histogram bins (numpy's rules), shared per panel; ignored for ECDFs.
    unit : str
        Length unit of the grains ("cm"): areas are labelled in unit², volumes in unit³.
    {figure}
    axes : tuple of 2D axes
        One per descriptor, in order.

    Raises
    ------
    ParameterError
        A descriptor is missing, arrays are not finite 1D, no threshold given, unknown ``kind``.
    """
    descriptors = st.check_descriptors(descriptors)
    _check_kind(kind)
    ref = st.as_table(real, "real", descriptors)
    if not isinstance(reconstructed, Mapping) or not reconstructed:
        raise ParameterError("`reconstructed` must be a non-empty mapping threshold -> "
                             f"descriptors, got {type(reconstructed).__name__}")
    rec = {}
    for t, table in reconstructed.items():
        if not isinstance(t, str):
            try:
                tf = float(t)
            except (TypeError, ValueError) as exc:
                raise ParameterError(f"`reconstructed` keys must be error thresholds, got {t!r}"
                                     ) from exc
            if not np.isfinite(tf) or not 0.0 <= tf <= 1.0:
                raise ParameterError(f"`reconstructed` thresholds must be fractions in [0, 1], "
                                     f"got {t!r}")
        rec[t] = st.as_table(table, f"reconstructed[{t!r}]", descriptors)
    order = sorted(rec, key=lambda t: (isinstance(t, str), t if not isinstance(t, str) else 0))
    fig = st.new_figure((4.0 * min(len(descriptors), 3) + 0.5,
                         3.5 * -(-len(descriptors) // 3)), fig=fig)
    axes = _panel_grid(fig, len(descriptors))
    for ax, name in zip(axes, descriptors, strict=True):
        pooled = np.concatenate([ref[name]] + [rec[t][name] for t in order])
        edges = np.histogram_bin_edges(pooled, bins=bins) if kind == "histogram" else None
        _draw(ax, ref[name], kind=kind, bins=edges, color=st.REAL_COLOR,
              label=f"real ({len(ref[name])})", lw=2.2, fill=True)
        for i, t in enumerate(order):
            _draw(ax, rec[t][name], kind=kind, bins=edges, color=st.CYCLE[i % len(st.CYCLE)],
                  label=_threshold_label(t), lw=1.3)
        st.style_axes(ax, xlabel=st.unit_label(name, unit),
                      ylabel="cumulative fraction [-]" if kind == "ecdf" else "density",
                      title=st.descriptor_label(name)[0])
        if kind == "ecdf":
            ax.set_ylim(0.0, 1.02)
    _figure_legend(fig, axes[0])
    fig.suptitle("Real grains and POD reconstructions at several error thresholds",
                 fontsize=st.font("title") + 1)
    return fig, tuple(axes)


@st.figure_docstring
def generated_distributions_figure(real, generated, *,
                                   descriptors=("area", "volume", "mean_radius"),
                                   kind: str = "histogram", bins="auto", ks=None,
                                   ks_label: str = "KS", unit: str = "", fig=None):
    """Descriptor distributions of the real grains against a generated set (paper Fig. 9).

    Parameters
    ----------
    real : mapping of str to (G,) array
        Descriptors of the real grains.
    generated : mapping of str to (n,) array
        The same descriptors of the generated grains (e.g. 10,000 of them).
    descriptors : sequence of str
        Names to plot.
    kind : {"histogram", "ecdf"}
        Density histograms on shared bins (default) or empirical CDFs.
    bins : int, sequence or str
        Histogram bins (numpy's rules, computed on the real values), for ``kind="histogram"``.
    ks : mapping of str to float, optional
        A Kolmogorov-Smirnov result per descriptor (from ``grainshape.validate``), written in the
        panel; this function computes no statistics itself.
    ks_label : str
        What the ``ks`` values are, written before them ("KS p" for p-values).
    unit : str
        Length unit of the grains.
    {figure}
    axes : tuple of 2D axes
        One per descriptor.

    Raises
    ------
    ParameterError
        Missing descriptor, non-finite values, unknown ``kind``, a ``ks`` value that is not a number.
    """
    descriptors = st.check_descriptors(descriptors)
    _check_kind(kind)
    ref = st.as_table(real, "real", descriptors)
    gen = st.as_table(generated, "generated", descriptors)
    if ks is not None:
        if not isinstance(ks, Mapping):
            raise ParameterError(f"`ks` must be a mapping descriptor -> value, got "
                                 f"{type(ks).__name__}")
        for key, value in ks.items():
            if not isinstance(value, (int, float, np.floating)) or not np.isfinite(value):
                raise ParameterError(f"`ks[{key!r}]` must be a finite number, got {value!r}")
    fig = st.new_figure((4.0 * min(len(descriptors), 3) + 0.5,
                         3.5 * -(-len(descriptors) // 3)), fig=fig)
    axes = _panel_grid(fig, len(descriptors))
    for ax, name in zip(axes, descriptors, strict=True):
        if kind == "histogram":
            lo = min(ref[name].min(), np.quantile(gen[name], 0.001))
            hi = max(ref[name].max(), np.quantile(gen[name], 0.999))
            n_bins = len(np.histogram_bin_edges(ref[name], bins=bins)) - 1 \
                if isinstance(bins, str) else bins
            edges = np.histogram_bin_edges(ref[name], bins=n_bins, range=(lo, hi)) \
                if np.ndim(n_bins) == 0 else np.asarray(n_bins, dtype=np.float64)
        else:
            edges = None
        _draw(ax, ref[name], kind=kind, bins=edges, color=st.REAL_COLOR,
              label=f"real ({len(ref[name])})", lw=2.2, fill=kind == "histogram")
        _draw(ax, gen[name], kind=kind, bins=edges, color=st.GENERATED_COLOR,
              label=f"generated ({len(gen[name]):,})", lw=1.6)
        st.style_axes(ax, xlabel=st.unit_label(name, unit),
                      ylabel="cumulative fraction [-]" if kind == "ecdf" else "density",
                      title=st.descriptor_label(name)[0])
        if ks is not None and name in ks:
            ax.text(0.97, 0.95, f"{ks_label}: {float(ks[name]):.3f}", transform=ax.transAxes,
                    ha="right", va="top", fontsize=st.font("legend"),
                    bbox={"boxstyle": "round,pad=0.3", "fc": "white", "ec": "#cccccc"})
    _figure_legend(fig, axes[0])
    fig.suptitle("Real and generated grains", fontsize=st.font("title") + 1)
    return fig, tuple(axes)


def _ks_pair(value, where: str) -> tuple[float, float]:
    """``(D, p)`` of a KS result: a KSRow-like object or a ``(statistic, pvalue)`` pair."""
    if hasattr(value, "statistic") and hasattr(value, "pvalue"):
        pair = (value.statistic, value.pvalue)
    else:
        try:
            pair = tuple(value)
        except TypeError:
            pair = ()
    if len(pair) != 2 or not all(isinstance(v, (int, float, np.floating)) and np.isfinite(v)
                                 for v in pair):
        raise ParameterError(f"`{where}` must be a (statistic, pvalue) pair of finite numbers or "
                             f"a KS row, got {value!r}")
    return float(pair[0]), float(pair[1])


def _ks_mapping(ks, name: str) -> dict[str, tuple[float, float]]:
    if ks is None:
        return {}
    if not isinstance(ks, Mapping):
        raise ParameterError(f"`{name}` must be a mapping descriptor -> (D, p), got "
                             f"{type(ks).__name__}")
    return {str(k): _ks_pair(v, f"{name}[{k!r}]") for k, v in ks.items()}


def _format_p(p: float) -> str:
    return f"{p:.2g}" if p < 0.01 else f"{p:.2f}"


@st.figure_docstring
def original_distributions_figure(originals, generated, *, radial=None, descriptors=None,
                                  ks=None, radial_ks=None, kind: str = "ecdf", bins="auto",
                                  unit: str = "", fig=None):
    """Every descriptor of the real grains' ORIGINAL meshes against generated grains.

    One panel per descriptor: the original meshes (exact descriptors, black), the generated
    grains (red) and, when given, the real grains' radial meshes (dashed blue: what the model
    was fitted on). Each panel states the KS statistic D and p-value of generated against
    originals (``ks``) and against the radial meshes (``radial_ks``), and how many grains
    each curve holds when a descriptor was computed on a subset (angularity).

    Parameters
    ----------
    originals : mapping of str to (G,) array
        Exact descriptors of the original meshes.
    generated : mapping of str to (n,) array
        The same descriptors of generated grains (arrays may differ in length per descriptor).
    radial : mapping of str to (G,) array, optional
        The real grains' radial meshes.
    descriptors : sequence of str, optional
        Default: the registry's KS descriptors (:func:`grainshape.geometry.ks_descriptors`)
        present in ``originals`` and ``generated``, then ``angularity`` if both have it.
    ks, radial_ks : mapping of str to (D, p) or KS row, optional
        KS results written in the panels; this function computes no statistics itself.
    kind : {"ecdf", "histogram"}
    bins : int, sequence or str
        Histogram bins (numpy's rules on the pooled values).
    unit : str
        Length unit of the grains.
    {figure}
    axes : tuple of 2D axes, one per descriptor

    Raises
    ------
    ParameterError
        A descriptor missing from a table, non-finite values, bad ``ks`` entries, unknown kind.
    """
    _check_kind(kind)
    if not isinstance(originals, Mapping) or not isinstance(generated, Mapping):
        raise ParameterError("`originals` and `generated` must be mappings of descriptor name "
                             "-> array")
    if descriptors is None:
        from ..geometry import ks_descriptors

        names = [d for d in ks_descriptors() if d in originals and d in generated]
        names += [d for d in ("angularity",) if d in originals and d in generated
                  and d not in names]
        descriptors = tuple(names)
    descriptors = st.check_descriptors(descriptors)
    ref = {k: _finite(originals, k, "originals") for k in descriptors}
    gen = {k: _finite(generated, k, "generated") for k in descriptors}
    rad = ({k: _finite(radial, k, "radial") for k in descriptors if k in radial}
           if radial is not None else {})
    ks, radial_ks = _ks_mapping(ks, "ks"), _ks_mapping(radial_ks, "radial_ks")
    ncols = min(len(descriptors), 4)
    nrows = -(-len(descriptors) // ncols)
    fig = st.new_figure((3.4 * ncols + 0.4, 3.1 * nrows + 0.6), fig=fig)
    gs = fig.add_gridspec(nrows, ncols)
    axes = [fig.add_subplot(gs[i // ncols, i % ncols]) for i in range(len(descriptors))]
    n_ref = len(next(iter(ref.values())))
    n_gen = max(len(v) for v in gen.values())
    for ax, name in zip(axes, descriptors, strict=True):
        curves = [ref[name], gen[name]] + ([rad[name]] if name in rad else [])
        edges = (np.histogram_bin_edges(np.concatenate(curves), bins=bins)
                 if kind == "histogram" else None)
        _draw(ax, ref[name], kind=kind, bins=edges, color=st.REAL_COLOR,
              label=f"real stones, original meshes ({n_ref})", lw=2.2, fill=kind == "histogram")
        if name in rad and kind == "ecdf":
            ax.step(*_step(rad[name]), where="post", color=st.CYCLE[0], lw=1.2, ls="--",
                    label="real stones, radial meshes")
        elif name in rad:
            ax.hist(rad[name], bins=edges, density=True, histtype="step", color=st.CYCLE[0],
                    linewidth=1.2, linestyle="--", label="real stones, radial meshes")
        _draw(ax, gen[name], kind=kind, bins=edges, color=st.GENERATED_COLOR,
              label=f"generated ({n_gen:,})", lw=1.6)
        st.style_axes(ax, xlabel=st.unit_label(name, unit),
                      ylabel="cumulative fraction [-]" if kind == "ecdf" else "density",
                      title=st.descriptor_label(name)[0])
        if kind == "ecdf":
            ax.set_ylim(0.0, 1.02)
        lines = []
        if name in ks:
            d, p = ks[name]
            lines.append(f"vs originals: D {d:.3f}, p {_format_p(p)}")
        if name in radial_ks:
            d, p = radial_ks[name]
            lines.append(f"vs radial: D {d:.3f}, p {_format_p(p)}")
        if len(gen[name]) != n_gen or len(ref[name]) != n_ref:
            lines.append(f"on {len(ref[name])} real, {len(gen[name]):,} generated")
        if lines:
            ax.text(0.03 if kind == "ecdf" else 0.97, 0.97, "\n".join(lines),
                    transform=ax.transAxes, ha="left" if kind == "ecdf" else "right", va="top",
                    fontsize=st.font("small"),
                    bbox={"boxstyle": "round,pad=0.3", "fc": "white", "ec": "#cccccc"})
    _figure_legend(fig, axes[0])
    fig.suptitle("Generated grains against the real stones' original meshes",
                 fontsize=st.font("title") + 1)
    return fig, tuple(axes)


def _finite(table, key: str, name: str) -> np.ndarray:
    if key not in table:
        raise ParameterError(f"`{name}` has no {key!r} values (it has {sorted(map(str, table))})")
    values = np.asarray(table[key], dtype=np.float64)
    if values.ndim != 1:
        raise ParameterError(f"`{name}[{key!r}]` must be 1-D, got shape {values.shape}")
    values = values[np.isfinite(values)]
    if values.size == 0:
        raise ParameterError(f"`{name}[{key!r}]` has no finite value")
    return values


def _step(values: np.ndarray):
    x, y = _ecdf_xy(values)
    return np.r_[x[0], x], np.r_[0.0, y]
