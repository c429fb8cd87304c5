"""The shape model: proper orthogonal decomposition (POD) of the radial functions of grains.

* :class:`ShapeModel` - fit, energy / error curve, projection, reconstruction, save / load.
* :func:`reconstruction_study`, :func:`heldout_study` - how many modes the grains need, judged by
  Kolmogorov-Smirnov tests of their descriptors and by the error on grains left out of the fit.
* :func:`harmonics_comparison` - the POD basis against real spherical harmonics at equal numbers of
  coefficients per grain.

The POD error and energy are defined in ``docs/architecture.md``.
"""

from ._harmonics import (
    HarmonicsComparison,
    fit_spherical_harmonics,
    harmonics_comparison,
    real_spherical_harmonics,
)
from ._model import EnergyCurve, ShapeModel
from ._study import HeldoutStudy, ReconstructionStudy, heldout_study, reconstruction_study

__all__ = [
    "ShapeModel",
    "EnergyCurve",
    "reconstruction_study",
    "ReconstructionStudy",
    "heldout_study",
    "HeldoutStudy",
    "real_spherical_harmonics",
    "fit_spherical_harmonics",
    "harmonics_comparison",
    "HarmonicsComparison",
]
