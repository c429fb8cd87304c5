"""What each ``grainshape`` subcommand runs, as library calls returning result objects.

One module per command's pipeline; the command line (:mod:`grainshape.cli`) only parses
options, calls these and prints:

* :func:`analyze`, :func:`write_analysis` (``_analyze``): meshes -> radial dataset -> POD shape
  model, its reconstruction study and comparisons -> :class:`Analysis`.
* :func:`generate` (``_generate``): a model or generator -> written virtual grains ->
  :class:`Generation`; :func:`open_model_generator`, :func:`default_generator`.
* :func:`export_meshes` (``_export``), :func:`validate` (``_validate``), :func:`report`
  (``_report``), :func:`demo` (``_demo``), :func:`sieve_analysis` /
  :func:`write_sieve_analysis` (``_sieve``), :func:`specimen` (``_specimen``).
* ``_layout``: the file names of a result folder and its readers (:func:`load_analysis`,
  :func:`find_model_file`, :func:`unit_of_result`, ...); ``_guards``: resource checks
  (:func:`check_memory`, :func:`check_disk`); ``_angularity``: the opt-in angularity added to
  compared tables.

Heavy modules (scipy, matplotlib, the pipelines' subpackages) are imported inside the functions
that need them.
"""

from ..report._study import property_summary
from ._analyze import DEFAULT_THRESHOLDS, SCALE_OUTLIER_FACTOR, Analysis, analyze, write_analysis
from ._demo import Demo, demo
from ._export import export_meshes
from ._generate import (
    Generation,
    auto_selection,
    default_generator,
    generate,
    generated_properties,
    generated_sample,
    open_model_generator,
    preset_generator,
    preset_of,
)
from ._guards import check_disk, check_memory, check_study_sizes
from ._layout import find_model_file, load_analysis, model_grains, unit_of_result
from ._report import report
from ._sieve import SieveAnalysis, read_grain_set, sieve_analysis, write_sieve_analysis
from ._specimen import SPECIMEN_FORMATS, SpecimenRun, specimen
from ._validate import Validation, study_options, validate

__all__ = [
    "Analysis",
    "analyze",
    "write_analysis",
    "DEFAULT_THRESHOLDS",
    "SCALE_OUTLIER_FACTOR",
    "Generation",
    "generate",
    "open_model_generator",
    "default_generator",
    "preset_generator",
    "preset_of",
    "auto_selection",
    "generated_properties",
    "generated_sample",
    "export_meshes",
    "Validation",
    "validate",
    "study_options",
    "report",
    "Demo",
    "demo",
    "SieveAnalysis",
    "sieve_analysis",
    "write_sieve_analysis",
    "read_grain_set",
    "SpecimenRun",
    "specimen",
    "SPECIMEN_FORMATS",
    "load_analysis",
    "find_model_file",
    "model_grains",
    "unit_of_result",
    "check_memory",
    "check_disk",
    "check_study_sizes",
    "property_summary",
]
