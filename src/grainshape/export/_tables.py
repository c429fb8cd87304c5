"""One CSV writer for every per-grain table of grainshape (properties, reports, KS tables...)."""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .._files import atomic_write
from ..errors import OutputError, ParameterError

__all__ = ["write_properties_csv"]


def _column_strings(key: str, values: np.ndarray) -> list[str]:
    if values.dtype.kind == "f":
        # Shortest representation that reads back to the same float64 ("nan", "inf" included).
        return [repr(x) for x in values.astype(np.float64).tolist()]
    if values.dtype.kind in "iub":
        return [str(x) for x in values.tolist()]
    if values.dtype.kind in "US":
        return [str(x) for x in values.tolist()]
    raise ParameterError(
        f"`table[{key!r}]` must hold numbers, booleans or strings, got dtype {values.dtype}")


def write_properties_csv(table: Mapping[str, np.ndarray], names: Sequence[str],
                         path: str | os.PathLike, *, columns: Sequence[str] | None = None,
                         name_header: str = "name") -> Path:
    """Write a per-grain table as CSV: a ``name`` column, then the table's columns in order.

    Parameters
    ----------
    table : mapping of str to array
        Columns; each is (G,) or (G, k). A (G, k) column ``c`` becomes ``c_0 ... c_{k-1}``.
        Numbers are written with the shortest text that reads back to the same float64.
    names : sequence of str
        G row names (grain names).
    path : path-like
        Output file, replaced atomically. Its folder must exist.
    columns : sequence of str, optional
        Keys of ``table`` to write, in this order (default: all, in the mapping's order).
    name_header : str
        Header of the first column.

    Returns
    -------
    Path

    Raises
    ------
    ParameterError
        Unknown column, a column of another length than ``names``, arrays of more than 2
        dimensions or of objects.
    OutputError
        The file cannot be written.
    """
    if not isinstance(table, Mapping):
        raise ParameterError(f"`table` must be a mapping of column name to array, got "
                             f"{type(table).__name__}")
    if isinstance(names, str):
        raise ParameterError("`names` must be a sequence of strings, got one string")
    names = [str(n) for n in names]
    keys = list(table) if columns is None else list(columns)
    missing = [k for k in keys if k not in table]
    if missing:
        raise ParameterError(f"`columns` {missing} are not in `table` (it has {list(table)})")
    header = [name_header]
    cols: list[list[str]] = [names]
    for key in keys:
        values = np.asarray(table[key])
        if values.ndim == 0 or values.ndim > 2 or len(values) != len(names):
            raise ParameterError(
                f"`table[{key!r}]` must have shape ({len(names)},) or ({len(names)}, k) to match "
                f"`names`, got shape {values.shape}")
        if values.ndim == 1:
            header.append(str(key))
            cols.append(_column_strings(key, values))
        else:
            for j in range(values.shape[1]):
                header.append(f"{key}_{j}")
                cols.append(_column_strings(key, values[:, j]))
    path = Path(path)
    if not path.parent.is_dir():
        raise OutputError(path, "the folder of the output file does not exist")
    with atomic_write(path, "w") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(zip(*cols, strict=True))
    return path
