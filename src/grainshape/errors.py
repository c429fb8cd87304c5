"""Exceptions raised by grainshape.

Every error that bad input can cause derives from :class:`GrainshapeError`, so that the command
line can report it in one line without a traceback. Errors about a file carry its path.
"""

from __future__ import annotations

import os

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
    """Base class of all errors grainshape raises on bad input or impossible requests."""


class _FileError(GrainshapeError):
    """An error about one file: the message always starts with the file's path."""

    def __init__(self, path: str | os.PathLike | None, problem: str):
        self.path = None if path is None else os.fspath(path)
        self.problem = problem
        super().__init__(problem if self.path is None else f"{self.path}: {problem}")

    def __reduce__(self):
        # rebuilt from (path, problem), so the error crosses process boundaries intact
        return type(self), (self.path, self.problem)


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
    """A parameter is impossible: negative count, NaN, more modes than grains..."""


class InputError(GrainshapeError):
    """The inputs as a whole give nothing to work on: every file failed, none matched..."""


class DEMRunError(_FileError, RuntimeError):
    """A DEM program run on an export failed: its process stopped, crashed or timed out, the
    program refused the export (a release that cannot run it), or its result holds NaN. The path
    is the export (or the output file) the run is about."""
