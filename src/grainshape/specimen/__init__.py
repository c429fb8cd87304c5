"""Ballast specimens for DEM: sieve size, grading curves by mass, standard shape indices.

* :func:`sieve_size`, :func:`sieve_sizes`, :func:`caliper_dimensions` - the smallest square
  aperture a grain passes, its maximum length and minimum thickness (geometric quantities of a
  grain, from :mod:`grainshape.geometry`; definitions in docs/dem.md).
* :class:`Grading`, :func:`read_grading`, :func:`grading_of`, :func:`passing_percent` - grading
  curves (``sieve_mm,passing_percent`` CSV files).
* :func:`shape_indices` - flakiness index (EN 933-3), shape index (EN 933-4), Zingg classes,
  share of grains 100 mm or longer.
* :func:`draw_specimen` - grains to a grading curve by mass; shapes per size class drawn
  conditionally on relative size (:func:`relative_size`, :func:`relative_classes`) or
  independently. The ``grainshape sieve`` and ``grainshape specimen`` runs (files, DEM exports,
  rigid-body data) are :func:`grainshape.commands.sieve_analysis` and
  :func:`grainshape.commands.specimen`.
* :func:`draw_originals`, :func:`original_grains` - a specimen of the real grains themselves.

User documentation: docs/dem.md.
"""

from ..geometry import caliper_dimensions, sieve_size, sieve_sizes
from ._grading import (
    DEFAULT_SIEVES_MM,
    PRESETS,
    Grading,
    grading_of,
    passing_percent,
    read_grading,
    unit_to_mm,
)
from ._indices import FLAKINESS_SIEVES_MM, ZINGG_CLASSES, shape_indices
from ._originals import draw_originals, original_grains
from ._specimen import SHAPE_MODES, Specimen, draw_specimen, relative_classes, relative_size

__all__ = [
    "sieve_size",
    "sieve_sizes",
    "caliper_dimensions",
    "Grading",
    "read_grading",
    "grading_of",
    "passing_percent",
    "unit_to_mm",
    "DEFAULT_SIEVES_MM",
    "PRESETS",
    "Specimen",
    "draw_specimen",
    "draw_originals",
    "original_grains",
    "SHAPE_MODES",
    "relative_size",
    "relative_classes",
    "shape_indices",
    "FLAKINESS_SIEVES_MM",
    "ZINGG_CLASSES",
]
