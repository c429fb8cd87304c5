"""Exact measurement, principal frame and shape descriptors of grains.

Definitions of every quantity: docs/architecture.md, "Definitions" and "Principal frame".

* :func:`mass_properties` / :func:`shared_mass_properties` -> :class:`MassProperties`: exact
  volume, area, centroid and inertia (about the centroid, unit density) of many grains at once;
  :func:`third_moments`: ``∫ x_i^3 dV`` in a given frame.
* :func:`principal_frame` / :func:`principal_frames` -> :class:`Frame`; :func:`align`,
  :func:`align_all`: centre and rotate grains to their principal axes (x longest, z shortest,
  signs by the third moments; improper when needed).
* :func:`descriptors` / :func:`radial_properties` -> :class:`ShapeDescriptors`: volume, area,
  equivalent diameter, extents L >= I >= S, elongation, flatness, sphericity, convexity, mean
  radius, as one array per descriptor; :meth:`ShapeDescriptors.table`.
  ``radial_properties(radii, directions, descriptors=...)`` computes a subset (e.g.
  ``"basic"`` = :data:`BASIC_DESCRIPTORS`: volume, area, mean radius, equivalent diameter,
  sphericity, without frames or hulls); the others are NaN and absent from ``table()``.
"""

from ._descriptors import (
    BASIC_DESCRIPTORS,
    TABLE_KEYS,
    ShapeDescriptors,
    descriptors,
    radial_properties,
)
from ._frame import Frame, align, align_all, principal_frame, principal_frames
from ._mass import MassProperties, mass_properties, shared_mass_properties, third_moments

__all__ = [
    "MassProperties",
    "mass_properties",
    "shared_mass_properties",
    "third_moments",
    "Frame",
    "principal_frame",
    "principal_frames",
    "align",
    "align_all",
    "ShapeDescriptors",
    "descriptors",
    "radial_properties",
    "TABLE_KEYS",
    "BASIC_DESCRIPTORS",
]
