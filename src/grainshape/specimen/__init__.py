"""Ballast specimens for DEM: sieve size, grading curves by mass, standard shape indices.

* :func:`sieve_size`, :func:`sieve_sizes`, :func:`caliper_dimensions` - the smallest square
  aperture a grain passes, its maximum length and minimum thickness (definitions in the module
  ``_sieve`` and docs/dem.md).
* :class:`Grading`, :func:`read_grading`, :func:`grading_of`, :func:`passing_percent` - grading
  curves (``sieve_mm,passing_percent`` CSV files).
* :func:`shape_indices` - flakiness index (EN 933-3), shape index (EN 933-4), Zingg classes,
  share of grains 100 mm or longer.
* :func:`sieve_analysis`, :func:`write_sieve_analysis` - ``grainshape sieve``.
* :func:`draw_specimen`, :func:`specimen` - grains to a grading curve by mass (``grainshape
  specimen``), with rigid-body data and DEM exports; shapes per size class drawn conditionally
  on relative size (:func:`relative_size`, :func:`relative_classes`) or independently;
  :func:`draw_originals` / :func:`original_grains`: a specimen of the real grains themselves.

User documentation: docs/dem.md.
"""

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
from ._run import (
    SPECIMEN_FORMATS,
    SieveAnalysis,
    SpecimenRun,
    read_grain_set,
    sieve_analysis,
    specimen,
    staged_output,
    write_sieve_analysis,
)
from ._sieve import caliper_dimensions, sieve_size, sieve_sizes
from ._specimen import (
    SHAPE_MODES,
    Specimen,
    draw_originals,
    draw_specimen,
    original_grains,
    relative_classes,
    relative_size,
)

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
    "SieveAnalysis",
    "sieve_analysis",
    "write_sieve_analysis",
    "read_grain_set",
    "staged_output",
    "Specimen",
    "draw_specimen",
    "draw_originals",
    "original_grains",
    "SHAPE_MODES",
    "relative_size",
    "relative_classes",
    "specimen",
    "SpecimenRun",
    "SPECIMEN_FORMATS",
    "shape_indices",
    "FLAKINESS_SIEVES_MM",
    "ZINGG_CLASSES",
]
