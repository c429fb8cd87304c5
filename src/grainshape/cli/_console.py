"""Where the command line prints: results to stdout, progress and errors to stderr."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Sequence

import numpy as np

__all__ = ["Console", "format_table", "print_files", "print_failures", "print_dataset_summary",
           "print_model_summary", "print_preset"]


class Console:
    """Where the command line prints: results to stdout, progress and errors to stderr."""

    def __init__(self, *, quiet: bool = False, verbose: bool = False):
        self.quiet = quiet
        self.verbose = verbose
        self.shown: Callable[[str], str] = str  # staging folder -> destination in messages

    def info(self, text: str = "") -> None:
        if not self.quiet:
            print(self.shown(text), flush=True)

    def detail(self, text: str) -> None:
        if self.verbose and not self.quiet:
            print(self.shown(text), flush=True)

    def warn(self, text: str) -> None:
        print(f"warning: {self.shown(text)}", file=sys.stderr, flush=True)

    def error(self, text: str) -> None:
        print(f"error: {self.shown(text)}", file=sys.stderr, flush=True)

    def progress(self, desc: str) -> Callable[[Iterable], Iterable] | None:
        """A function wrapping an iterable in a progress bar on stderr (None when quiet)."""
        if self.quiet:
            return None

        def wrap(iterable):
            if not self.verbose and not sys.stderr.isatty():
                return iterable          # what tqdm(disable=None) does, without importing it
            from tqdm import tqdm

            return tqdm(iterable, desc=desc, leave=False,
                        file=sys.stderr, dynamic_ncols=True, mininterval=0.3,
                        disable=None if not self.verbose else False)

        return wrap

    def table(self, headers: Sequence[str], rows: Sequence[Sequence], *, title: str = "") -> None:
        if self.quiet:
            return
        self.info(format_table(headers, rows, title=title))


def _cell(value) -> str:
    if isinstance(value, float):
        if value != value:
            return "nan"
        a = abs(value)
        if a != 0 and (a >= 1e5 or a < 1e-3):
            return f"{value:.3e}"
        return f"{value:.4g}"
    return str(value)


def format_table(headers: Sequence[str], rows: Sequence[Sequence], *, title: str = "") -> str:
    """Plain-text table with right-aligned numbers."""
    cells = [[_cell(v) for v in row] for row in rows]
    widths = [max([len(h)] + [len(r[i]) for r in cells]) for i, h in enumerate(headers)]
    numeric = [all(isinstance(row[i], (int, float)) for row in rows) if rows else False
               for i in range(len(headers))]

    def fmt(row):
        return "  ".join(c.rjust(w) if numeric[i] else c.ljust(w)
                         for i, (c, w) in enumerate(zip(row, widths, strict=True))).rstrip()

    out = []
    if title:
        out.append(title)
    out.append(fmt(list(headers)))
    out.append("  ".join("-" * w for w in widths))
    out.extend(fmt(r) for r in cells)
    return "\n".join(out)


def print_files(console: Console, files: dict, folder) -> None:
    console.info(f"\nwritten in {folder}:")
    for name in files:
        console.info(f"  {name}")


def print_failures(console: Console, failures, *, what: str = "could not be read") -> None:
    if not failures:
        return
    console.error(f"{len(failures)} input(s) {what}:")
    for failure in failures:
        print(f"  {failure.message}", file=sys.stderr)


def print_dataset_summary(console: Console, dataset, n_failed: int) -> None:
    from ..report._study import property_summary

    nsf = np.asarray(dataset.non_star_fraction)
    n = len(dataset.names)
    console.info(f"grains read: {n}" + (f" ({n_failed} failed)" if n_failed else ""))
    console.info(f"star-shaped from the centroid: {int((nsf == 0).sum())} of {n} "
                 f"({100.0 * (nsf == 0).mean():.1f} %); worst: {100.0 * nsf.max():.2f} % of "
                 f"directions cross the surface more than once")
    unit = dataset.unit
    units = {"volume": f"{unit}^3" if unit else "", "area": f"{unit}^2" if unit else "",
             "mean_radius": unit}
    rows = [(f"{k}" + (f" [{units[k]}]" if units.get(k) else ""), med, lo, hi)
            for k, med, lo, hi in property_summary(dataset.properties)]
    console.table(("descriptor", "median", "min", "max"), rows,
                  title="\nShape descriptors of the real grains (exact, original meshes)")


def print_model_summary(console: Console, analysis) -> None:
    model, study = analysis.model, analysis.study
    k90 = model.n_modes_for_error(0.10)
    k99 = model.n_modes_for_error(0.01)
    console.info(f"\nPOD shape model: {model.n_modes} modes on {model.n_directions} directions; "
                 f"mode 1 alone {100 * float(model.energy(1)):.1f} % of the energy, "
                 f"90 % at k = {k90}, 99 % at k = {k99}")
    for reference, label in (("radial", "radial meshes of all modes"),
                             ("original", "original meshes, exact")):
        headers, rows = study.summary_table(reference=reference)
        console.table(headers, rows,
                      title=f"\nReconstruction at POD error thresholds: KS p-values, real "
                            f"({label}) vs reconstructed grains, and relative errors")
    if analysis.harmonics is not None and console.verbose:
        rows = analysis.harmonics.rows()
        headers = list(rows[0].keys())
        console.table(headers, [[r[h] for h in headers] for r in rows],
                      title="\nPOD against spherical harmonics")


def print_preset(console: Console, preset) -> None:
    """What a preset could not apply (warnings), and for ``--preset auto`` what it picked and
    every candidate's score beside the oracle's."""
    if preset is None:
        return
    for note in preset.notes:
        console.warn(note)
    selection = preset.selection
    if selection is None:
        return
    folds = len(selection.oracle.get("fold_scores") or ()) or "the"
    console.info(f"--preset auto: {selection.reason}")
    rows = sorted(selection.rows, key=lambda r: r["score"])
    console.table(("candidate", "modes", f"worst held-out KS D (mean of {folds} folds)", "mostly"),
                  [(r["name"], r["n_modes"], f"{r['score']:.3f}", r["worst"]) for r in rows]
                  + [("oracle: the training grains resampled (the yardstick)", "",
                      f"{selection.oracle['score']:.3f}", "")],
                  title="\n--preset auto: candidates")
