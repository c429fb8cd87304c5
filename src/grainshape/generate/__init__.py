"""Generation of virtual grains: empirical marginals and copulas of the POD coefficients.

* :class:`EmpiricalMarginal` -- "exact" (the discrete ECDF of the paper), "interpolated", "kde".
* :class:`GaussianCopula` (the method), :class:`StudentTCopula`, :class:`IndependenceCopula`,
  :class:`MultivariateNormalModel` (no copula, for comparison); :func:`nearest_correlation`.
* :class:`GrainGenerator` -- fit on a :class:`~grainshape.pod.ShapeModel` (default: the paper's
  method; options ``normalize="mean_radius"``, ``transform="log"``, ``energy=``, ``calibrate=``
  -- see docs/generator.md; ``GrainGenerator(**CALIBRATED_OPTIONS)`` is the command line's
  default), ``sample`` / ``sample_iter`` / ``sample_block``: one seeded stream
  (:func:`stream_blocks`: blocks of ``STREAM_BLOCK`` grains on spawned seeds), the same in the
  library, ``grainshape generate`` and the report; ``meshes``, ``save`` / ``load``;
  :func:`open_generator` accepts a generator file or a shape-model file.
* :func:`resolve_preset` -- a preset name (calibrated, paper, recommended, auto) -> generator
  options, the one meaning of ``--preset`` in every command (``_presets``).
"""

from ._copulas import (
    COPULAS,
    GaussianCopula,
    IndependenceCopula,
    MultivariateNormalModel,
    StudentTCopula,
    kendall_tau_matrix,
    nearest_correlation,
    normal_scores,
    pseudo_observations,
)
from ._generator import (
    BATCH,
    CALIBRATED_OPTIONS,
    DEFAULT_FLOOR_FRACTION,
    MAX_REJECTION,
    NORMALIZE_OPTIONS,
    RECOMMENDED_OPTIONS,
    STREAM_BLOCK,
    TRANSFORMS,
    GeneratedGrains,
    GrainGenerator,
    open_generator,
    stream_blocks,
)
from ._marginals import MARGINAL_KINDS, EmpiricalMarginal
from ._presets import DEFAULT_PRESET, PRESET_NAMES, Preset, options_text, resolve_preset

__all__ = [
    "EmpiricalMarginal",
    "MARGINAL_KINDS",
    "GaussianCopula",
    "StudentTCopula",
    "IndependenceCopula",
    "MultivariateNormalModel",
    "COPULAS",
    "nearest_correlation",
    "normal_scores",
    "pseudo_observations",
    "kendall_tau_matrix",
    "GrainGenerator",
    "GeneratedGrains",
    "open_generator",
    "stream_blocks",
    "STREAM_BLOCK",
    "CALIBRATED_OPTIONS",
    "RECOMMENDED_OPTIONS",
    "DEFAULT_FLOOR_FRACTION",
    "MAX_REJECTION",
    "BATCH",
    "NORMALIZE_OPTIONS",
    "TRANSFORMS",
    "resolve_preset",
    "Preset",
    "PRESET_NAMES",
    "DEFAULT_PRESET",
    "options_text",
]
