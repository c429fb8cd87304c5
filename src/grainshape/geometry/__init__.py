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
  ``"basic"``: volume, area, mean radius, equivalent diameter, sphericity, without frames or
  hulls); the others are NaN and absent from ``table()``.
* :func:`angularity`: the difference of normals between two smoothing scales (0.1 and 0.2
  ``d_eq``), area-averaged: 0 for a sphere, about 0.13 rad for a cube, independent of the mesh
  resolution above the smoothing scale (docs/architecture.md, "Definitions").
* :func:`sieve_size`, :func:`sieve_sizes`, :func:`caliper_dimensions`: the side of the
  smallest square aperture a grain passes through, its maximum length and minimum thickness
  (docs/dem.md, "Sieve size"; the registry's opt-in ``sieve_size`` in mm).
* :data:`DESCRIPTORS`, the descriptor registry (:class:`Descriptor`: name, label, unit
  dimension, definition, sources, needs, compute function): every column list, summary, KS
  table, figure label and report reads it; :func:`register_descriptor` adds one;
  :func:`descriptor_names`, :func:`property_columns`, :func:`ks_descriptors`,
  :func:`summary_descriptors`, :func:`dependence_descriptors` select from it; opt-in
  descriptors (``Descriptor(default=False)``, :func:`optional_descriptors`: ``mass``,
  ``sieve_size``, ``angularity``) only when asked for by name (``extra=``).
"""

from ._angularity import ANGULARITY_SCALES, angularity
from ._descriptors import ShapeDescriptors, descriptors, radial_properties
from ._frame import Frame, align, align_all, principal_frame, principal_frames
from ._mass import MassProperties, mass_properties, shared_mass_properties, third_moments
from ._registry import (
    DESCRIPTORS,
    Descriptor,
    Measures,
    dependence_descriptors,
    descriptor_names,
    ks_descriptors,
    optional_descriptors,
    property_columns,
    register_descriptor,
    summary_descriptors,
)
from ._sieve import caliper_dimensions, sieve_size, sieve_sizes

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
    "DESCRIPTORS",
    "Descriptor",
    "Measures",
    "register_descriptor",
    "descriptor_names",
    "property_columns",
    "ks_descriptors",
    "summary_descriptors",
    "dependence_descriptors",
    "optional_descriptors",
    "angularity",
    "ANGULARITY_SCALES",
    "sieve_size",
    "sieve_sizes",
    "caliper_dimensions",
]
