"""Study configuration files (TOML): read the options of a run, write back the ones used.

A configuration file has one table per subcommand, whose keys are the long option names with
dashes or underscores (``max-vertices`` or ``max_vertices``)::

    [analyze]
    directions = 500
    scale = 1.0

    [generate]
    count = 10000
    seed = 42

Options given on the command line win over the file. Every run writes the effective value of
every option (defaults of :mod:`grainshape._defaults` included) as ``grainshape-config.toml``
next to its results, with tomli-w, so that ``--config`` on that file reruns the study exactly even
after a default changes.
"""

from __future__ import annotations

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
    except UnicodeDecodeError as exc:
        raise GrainReadError(path, f"is not a text (UTF-8) TOML file: byte {exc.start} cannot "
                                   "be decoded") from exc
    table = data.get(section, {})
    if not isinstance(table, dict):
        raise GrainReadError(path, f"[{section}] must be a table, got {type(table).__name__}")
    return {str(k).replace("-", "_"): v for k, v in table.items()}


def write_config(path: str | os.PathLike, sections: Mapping[str, Mapping], *,
                 note: str = "") -> Path:
    """Write ``{section: {key: value}}`` as TOML with tomli-w (keys with dashes; ``None`` values,
    i.e. options not set, are listed in a comment instead, TOML having no null)."""
    import tomli_w

    lines = ["# Options of this grainshape run; rerun with: grainshape <command> --config <this file>"]
    if note:
        lines.append(f"# {note}")
    data = {}
    for section, table in sections.items():
        unset = sorted(k.replace("_", "-") for k, v in table.items() if v is None)
        if unset:
            lines.append(f"# [{section}] not set (their defaults): {', '.join(unset)}")
        data[section] = {k.replace("_", "-"): list(v) if isinstance(v, tuple) else v
                         for k, v in table.items() if v is not None}
    text = "\n".join(lines) + "\n\n" + tomli_w.dumps(data)
    path = Path(path)
    with atomic_write(path) as handle:
        handle.write(text)
    return path
