"""Study configuration files (TOML): read the options of a run, write back the ones used.

A configuration file has one table per subcommand, whose keys are the long option names with
dashes or underscores (``max-vertices`` or ``max_vertices``)::

    [analyze]
    directions = 500
    scale = 1.0

    [generate]
    count = 10000
    seed = 42

Options given on the command line win over the file. Every run writes the options it used as
``grainshape-config.toml`` next to its results, so that ``--config`` on that file reruns the study.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from pathlib import Path

from ._files import atomic_write
from .errors import GrainReadError

__all__ = ["read_config", "write_config", "CONFIG_NAME"]

CONFIG_NAME = "grainshape-config.toml"


def read_config(path: str | os.PathLike, section: str) -> dict:
    """Return the table ``section`` of the TOML file at ``path`` (empty when absent).

    Keys are normalised to Python identifiers (``max-vertices`` -> ``max_vertices``).
    """
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            data = tomllib.load(handle)
    except FileNotFoundError as exc:
        raise GrainReadError(path, "configuration file not found") from exc
    except OSError as exc:
        raise GrainReadError(path, f"cannot read the configuration file ({exc.strerror})") from exc
    except tomllib.TOMLDecodeError as exc:
        raise GrainReadError(path, f"is not valid TOML ({exc})") from exc
    table = data.get(section, {})
    if not isinstance(table, dict):
        raise GrainReadError(path, f"[{section}] must be a table, got {type(table).__name__}")
    return {str(k).replace("-", "_"): v for k, v in table.items()}


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    text = str(value).replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{text}"'


def write_config(path: str | os.PathLike, sections: Mapping[str, Mapping]) -> Path:
    """Write ``{section: {key: value}}`` as TOML (``None`` values are left out)."""
    lines = ["# Options of this grainshape run; rerun with: grainshape <command> --config <this file>"]
    for section, table in sections.items():
        lines.append("")
        lines.append(f"[{section}]")
        for key, value in table.items():
            if value is None:
                continue
            lines.append(f"{key.replace('_', '-')} = {_toml_value(value)}")
    path = Path(path)
    with atomic_write(path) as handle:
        handle.write("\n".join(lines) + "\n")
    return path
