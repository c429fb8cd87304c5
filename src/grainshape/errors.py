"""Exceptions raised by grainshape.

Every error that bad input can cause derives from :class:`GrainshapeError`, so that the command
line can report it in one line without a traceback. Errors about a file carry its path.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

__all__ = [
    "named_parameters",
    "worded",
    "GrainshapeError",
    "GrainReadError",
    "MeshQualityError",
    "StarShapeError",
    "ModelFileError",
    "ParameterError",
    "OutputError",
    "InputError",
    "DEMRunError",
]


class GrainshapeError(Exception):
    """Base class of all errors grainshape raises on bad input or impossible requests.

    Attributes
    ----------
    parameter : str or None
        The parameter the error is about (its message starts with it in backticks), or None.
    mentions : dict of str to (str or None)
        Other parameters the message names, each with the value it suggests (written
        as `` `name`='value' `` in the message) or None (written `` `name` ``).

    :meth:`worded` gives the message in another vocabulary (the command line's options), by
    these attributes. An error raised without ``mentions`` has those its message names by the
    convention of docs/architecture.md (every parameter in backticks, a suggested value right
    after it as ``='value'``), read once by :func:`named_parameters`.
    """

    parameter: str | None = None
    mentions: Mapping[str, str | None] | None = None

    def worded(self, words: Mapping[str, str]) -> str:
        """The message with :attr:`parameter` and :attr:`mentions` said as ``words`` says them
        (``{"fmt": "--format"}``: ```fmt`='none'`` -> ``--format none``); names ``words`` does
        not hold stay as they are."""
        text = str(self)
        mentions = self.mentions
        if mentions is None:
            mentions = named_parameters(text)
        return worded(text, words, {**({self.parameter: None} if self.parameter else {}),
                                    **mentions})


def named_parameters(text: str) -> dict[str, str | None]:
    """The parameters a message names in backticks, in order, each with the value suggested
    right after it (```fmt`='none'`` -> ``{"fmt": "none"}``) or None."""
    out: dict[str, str | None] = {}
    at = 0
    while (start := text.find("`", at)) >= 0 and (end := text.find("`", start + 1)) > 0:
        name, at = text[start + 1:end], end + 1
        if not name.isidentifier():
            at = start + 1
            continue
        value = None
        if text.startswith("='", end + 1):
            close = text.find("'", end + 3)
            value = text[end + 3:close] if close > 0 else None
        out.setdefault(name, value)
    return out


def worded(text: str, words: Mapping[str, str],
           names: Mapping[str, str | None] | None = None) -> str:
    """``text`` with the parameters ``names`` (default: :func:`named_parameters` of ``text``,
    a warning's) said as ``words`` says them: ```name`='value'`` -> ``word value``,
    ```name``` -> ``word``."""
    for name, value in (named_parameters(text) if names is None else names).items():
        if name not in words:
            continue
        if value is not None:
            text = text.replace(f"`{name}`={value!r}", f"{words[name]} {value}")
        text = text.replace(f"`{name}`", words[name])
    return text


class _FileError(GrainshapeError):
    """An error about one file: the message always starts with the file's path."""

    def __init__(self, path: str | os.PathLike | None, problem: str, *,
                 mentions: Mapping[str, str | None] | None = None):
        self.path = None if path is None else os.fspath(path)
        self.problem = problem
        self.mentions = None if mentions is None else dict(mentions)
        super().__init__(problem if self.path is None else f"{self.path}: {problem}")

    def __reduce__(self):
        # rebuilt from (path, problem), so the error crosses process boundaries intact
        return type(self), (self.path, self.problem), {"mentions": self.mentions}


class GrainReadError(_FileError, ValueError):
    """A grain file cannot be read: missing, unreadable, empty, truncated, unknown format, NaN..."""


class MeshQualityError(_FileError, ValueError):
    """A grain was read but its surface cannot be measured: open, zero volume, too few points..."""


class StarShapeError(_FileError, ValueError):
    """The radial description fails: the centre is outside the grain, or a ray misses the surface."""


class ModelFileError(_FileError, ValueError):
    """A saved dataset, model or generator file is truncated, corrupt, foreign or of a newer version."""


class OutputError(_FileError, OSError):
    """An output cannot be written (folder not writable, disk full...)."""


class ParameterError(GrainshapeError, ValueError):
    """A parameter is impossible: negative count, NaN, more modes than grains...

    ``parameter`` is the parameter's name, as the raising function's signature spells it; when
    it is not given, the message names it by starting with it in backticks (``"`n_modes` must
    be ..."``, the convention of docs/architecture.md). ``mentions``: other parameters the
    message names (see :class:`GrainshapeError`).
    """

    def __init__(self, message: str, *, parameter: str | None = None,
                 mentions: Mapping[str, str | None] | None = None):
        super().__init__(message)
        if parameter is None and message.startswith("`"):
            end = message.find("`", 1)
            if end > 1 and message[1:end].isidentifier():
                parameter = message[1:end]
        self.parameter = parameter
        self.mentions = None if mentions is None else dict(mentions)

    def __reduce__(self):
        return type(self), (str(self),), {"parameter": self.parameter,
                                          "mentions": self.mentions}

class InputError(GrainshapeError):
    """The inputs as a whole give nothing to work on: every file failed, none matched..."""


class DEMRunError(_FileError, RuntimeError):
    """A DEM program run on an export failed: its process stopped, crashed or timed out, the
    program refused the export (a release that cannot run it), or its result holds NaN. The path
    is the export (or the output file) the run is about."""
