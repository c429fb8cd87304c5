"""Exceptions raised by grainshape.

Every error that bad input can cause derives from :class:`GrainshapeError`, so that the command
line can report it in one line without a traceback. Errors about a file carry its path.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

__all__ = [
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
    these attributes: the message is never parsed.
    """

    parameter: str | None = None
    mentions: Mapping[str, str | None] = {}

    def worded(self, words: Mapping[str, str]) -> str:
        """The message with :attr:`parameter` and :attr:`mentions` said as ``words`` says them
        (``{"fmt": "--format"}``: ```fmt`='none'`` -> ``--format none``); names ``words`` does
        not hold stay as they are."""
        text = str(self)
        name = self.parameter
        if name is not None and name in words:
            head = f"`{name}`"
            at = text.find(head)
            if at >= 0:
                text = f"{text[:at]}{words[name]}{text[at + len(head):]}"
        for other, value in self.mentions.items():
            if other not in words:
                continue
            if value is not None:
                text = text.replace(f"`{other}`={value!r}", f"{words[other]} {value}")
            text = text.replace(f"`{other}`", words[other])
        return text


class _FileError(GrainshapeError):
    """An error about one file: the message always starts with the file's path."""

    def __init__(self, path: str | os.PathLike | None, problem: str, *,
                 mentions: Mapping[str, str | None] | None = None):
        self.path = None if path is None else os.fspath(path)
        self.problem = problem
        self.mentions = dict(mentions or {})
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
        self.mentions = dict(mentions or {})

    def __reduce__(self):
        return type(self), (str(self),), {"parameter": self.parameter,
                                          "mentions": self.mentions}

class InputError(GrainshapeError):
    """The inputs as a whole give nothing to work on: every file failed, none matched..."""


class DEMRunError(_FileError, RuntimeError):
    """A DEM program run on an export failed: its process stopped, crashed or timed out, the
    program refused the export (a release that cannot run it), or its result holds NaN. The path
    is the export (or the output file) the run is about."""
