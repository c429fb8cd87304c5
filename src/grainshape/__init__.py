"""grainshape: characterize the 3D shape of real grains and generate statistically equivalent ones.

The data flows one way, one subpackage per step of the method::

    io        scans (STL, OBJ, PLY, OFF, point clouds)  -> TriangleMesh
    geometry  exact mass properties, principal frame, shape descriptors
    sphere    direction sets B1 (constant step) and B2 (repulsion), triangulation, solid angles
    radial    radial distance functions r(direction) -> RadialDataset (grains x directions)
    pod       ShapeModel: proper orthogonal decomposition, energy, reconstruction
    generate  marginals + copula of the POD coefficients -> virtual grains
    validate  Kolmogorov-Smirnov comparisons of real, reconstructed and generated sets
    export    STL/OBJ/PLY and DEM formats (YADE, LMGC90)
    plot, report   figures and the HTML report
"""

from ._version import __version__
from .errors import (
    GrainReadError,
    GrainshapeError,
    MeshQualityError,
    ModelFileError,
    OutputError,
    ParameterError,
    StarShapeError,
)
from .mesh import TriangleMesh

__all__ = [
    "__version__",
    "TriangleMesh",
    "GrainshapeError",
    "GrainReadError",
    "MeshQualityError",
    "StarShapeError",
    "ModelFileError",
    "OutputError",
    "ParameterError",
]
