"""The "Mechanics" section of the HTML report, as plain data: the measures of one or more
mechanical-test results (``mechanics.csv`` files, or folders holding them).

Results whose folder names differ only by a seed (``real_s0_repose_liggghts``,
``real_s1_repose_liggghts``, ... as ``benchmarks/dem_equivalence.py`` names its runs) form one
group, shown as mean ± s.d. over its seeds; any other result is a group of its own.
"""

from __future__ import annotations

import csv
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import GrainReadError
from ._run import MECHANICS_COLUMNS

__all__ = ["MechanicsSummary", "mechanics_summary", "read_mechanics_csv"]

#: The measures that describe a run rather than the specimen's behaviour.
_BOOKKEEPING = {"n_grains", "n_central", "porosity_stderr", "d_max"}
_SEED = re.compile(r"_s\d+(?=_|$)")


@dataclass(frozen=True)
class MechanicsSummary:
    """``title``, ``text`` (paragraphs), the table (``columns``, ``rows``, ``caption``) and the
    figure files of the results (``figures``: (path, caption) pairs)."""

    title: str
    text: tuple
    columns: tuple
    rows: list
    caption: str
    figures: list


def read_mechanics_csv(path: str | os.PathLike) -> list[dict]:
    """The rows of one ``mechanics.csv`` (``value`` a float). Raises GrainReadError naming
    the file when it is not one grainshape wrote (other columns, a value that is not a
    number)."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            if tuple(reader.fieldnames or ()) != MECHANICS_COLUMNS:
                raise GrainReadError(path, f"columns {reader.fieldnames}, expected "
                                           f"{','.join(MECHANICS_COLUMNS)} (grainshape "
                                           "mechanics writes them)")
            rows = list(reader)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise GrainReadError(path, f"cannot be read ({exc})") from None
    if not rows:
        raise GrainReadError(path, "holds no measure")
    for k, row in enumerate(rows, start=2):
        try:
            row["value"] = float(row["value"])
        except (TypeError, ValueError):
            raise GrainReadError(path, f"line {k}: value {row['value']!r} is not a "
                                       "number") from None
    return rows


def _result_files(paths) -> list[Path]:
    files = []
    for p in map(Path, paths):
        if p.is_file():
            files.append(p)
        elif (p / "mechanics.csv").is_file():
            files.append(p / "mechanics.csv")
        elif p.is_dir():
            found = sorted(p.glob("*/mechanics.csv")) or sorted(p.glob("*/*/mechanics.csv"))
            if not found:
                raise GrainReadError(p, "holds no mechanics.csv (a result folder of grainshape "
                                        "mechanics, or a folder of such folders)")
            files += found
        else:
            raise GrainReadError(p, "no such file or folder")
    return files


def _cell(values) -> str:
    v = np.asarray(values, dtype=float)
    if len(v) == 1:
        return f"{v[0]:.4g}"
    return f"{v.mean():.4g} ± {v.std(ddof=1):.2g} ({len(v)})"


def mechanics_summary(paths) -> MechanicsSummary:
    """The summary of the results at ``paths`` (see the module documentation)."""
    groups: dict = {}
    units: dict = {}
    figures = []
    files = _result_files(paths)
    for f in files:
        label = _SEED.sub("", f.parent.name) or f.parent.name
        for row in read_mechanics_csv(f):
            key = (row["test"], row["engine"], row["measure"])
            if row["measure"] in _BOOKKEEPING and row["measure"] != "n_grains":
                continue
            units[key] = row["unit"]
            groups.setdefault(label, {}).setdefault(key, []).append(row["value"])
        if (f.parent / "mechanics.png").is_file():
            figures.append((f.parent / "mechanics.png", f.parent.name))
    labels = list(groups)
    keys = sorted({k for g in groups.values() for k in g})
    rows = []
    for key in keys:
        cells = [_cell(groups[g][key]) if key in groups[g] else "–" for g in labels]
        rows.append([*key, units[key], *cells])
    n_runs = len(files)
    seeds = max((len(v) for g in groups.values() for v in g.values()), default=1)
    text = (f"{n_runs} mechanical test results in {len(labels)} group(s)"
            + (" (mean ± s.d. over the seeds of a group, their number in brackets). "
               if seeds > 1 else ". ")
            + "Definitions of the tests and their measures: docs/dem.md, section 11; every "
              "parameter of a run, with its reason, is in its parameters.csv.",)
    caption = "Measures of the DEM tests (SI units; angles in degrees)"
    return MechanicsSummary(title="Mechanics", text=text,
                            columns=("test", "engine", "measure", "unit", *labels), rows=rows,
                            caption=caption, figures=figures if len(figures) <= 6 else [])
