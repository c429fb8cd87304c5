"""Mechanical tests of specimens in real DEM engines: settle, repose, shear.

* :func:`run_test` (``grainshape mechanics SPECIMEN --test ... --engine ...``): one test of a
  specimen folder in one engine, written to a result folder (``mechanics.csv``,
  ``parameters.csv``, ``state.json``, ``mechanics.png``, the engine's input and log files);
  :class:`MechanicsResult`.
* The tests (definitions of the measures: module ``_measures``): **settle** (porosity of the
  central region, mean coordination number), **repose** (angle of repose of a heap left by a
  slowly lifted cylinder, fitted on its free surface; also the porosity and coordination of the
  column in the cylinder before the lift), **shear** (direct shear at two normal stresses: peak
  and residual friction angles, dilatancy angle).
* Engines (:data:`ENGINES_OF`): LMGC90 (``compas-lmgc90``, rigid convex polyhedra,
  non-smooth contact dynamics) for settle and shear; LIGGGHTS (multi-sphere clumps, Hertz) for
  all three (shear: a servo lid, module ``_liggghts_shear``).
* :func:`mechanics_summary`: the measures of results (one or many seeds) for the report's
  "Mechanics" section (``grainshape report --mechanics``).
* :class:`MechanicsError`: a test that cannot run or failed, naming engine, test, specimen.

User documentation: docs/dem.md, section 11.
"""

from ._measures import central_coordination, central_porosity, repose_angle, shear_measures
from ._run import MECHANICS_COLUMNS, MechanicsResult, run_test
from ._setup import (
    ENGINES,
    ENGINES_OF,
    TESTS,
    MechanicsError,
    Parameter,
    default_parameters,
    read_specimen,
)
from ._summary import MechanicsSummary, mechanics_summary, read_mechanics_csv

__all__ = [
    "run_test",
    "MechanicsResult",
    "MECHANICS_COLUMNS",
    "MechanicsError",
    "Parameter",
    "TESTS",
    "ENGINES",
    "ENGINES_OF",
    "default_parameters",
    "read_specimen",
    "central_porosity",
    "central_coordination",
    "repose_angle",
    "shear_measures",
    "mechanics_summary",
    "MechanicsSummary",
    "read_mechanics_csv",
]
