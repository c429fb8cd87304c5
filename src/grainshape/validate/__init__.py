"""Validation of generated (or reconstructed) grain sets against real grains.

* :func:`ks_table` -> :class:`KSTable` of two-sample Kolmogorov-Smirnov tests per descriptor;
  :func:`compare_sets` does the same for two property tables or CSV files (``grainshape validate``).
* :func:`kendall_comparison`, :func:`descriptor_dependence` -> :class:`DependenceComparison` of
  Kendall tau matrices (POD coefficients, descriptor pairs).
* :func:`validation_study` -> :class:`ValidationReport`: KS tables per set size (300...10000) vs the
  radial and the exact real descriptors, a held-out check, dependence checks and a comparison of
  copula / marginal / generator-option variants with the best one named and the variants that
  tie with it within the seed-to-seed spread; ``to_json``, ``to_csv``, ``summary_rows``.
* :func:`dem_view` -> :class:`DemView`: convex hulls of real and generated grains reduced to 16,
  32 and 64 vertices (what a polyhedral DEM code receives), compared by KS tests.
"""

from ._dem import DEM_BUDGETS, DEM_DESCRIPTORS, DemView, dem_view, dem_view_from_tables
from ._ks import (
    KS_HEADERS,
    DependenceComparison,
    KSRow,
    KSTable,
    compare_sets,
    default_descriptors,
    descriptor_dependence,
    kendall_comparison,
    ks_table,
    read_property_csv,
)
from ._results import HeldoutCheck, ValidationReport, VariantScore, variant_name
from ._select import AUTO_CANDIDATES, Selection, select_generator
from ._study import DEFAULT_SIZES, DEFAULT_VARIANTS, VARIANT_OPTIONS, validation_study

__all__ = [
    "ks_table",
    "KSTable",
    "KSRow",
    "compare_sets",
    "read_property_csv",
    "kendall_comparison",
    "descriptor_dependence",
    "DependenceComparison",
    "validation_study",
    "ValidationReport",
    "VariantScore",
    "HeldoutCheck",
    "variant_name",
    "default_descriptors",
    "KS_HEADERS",
    "DEFAULT_SIZES",
    "DEFAULT_VARIANTS",
    "VARIANT_OPTIONS",
    "select_generator",
    "Selection",
    "AUTO_CANDIDATES",
    "dem_view",
    "dem_view_from_tables",
    "DemView",
    "DEM_BUDGETS",
    "DEM_DESCRIPTORS",
]
