"""The file names of a result folder: each written here once, for every layer that reads or
writes them (the commands, and below them the specimen's real grains and the rigid-body data
read back from an export). :mod:`grainshape.commands._layout` adds the folder's readers.

Every file of a run goes into one output folder (written through :func:`grainshape._files.output_folder`),
each written atomically, under these names:

==========================  =====================================================================
``properties.csv``          one row per grain: name, volume, area, mean_radius, ... (input unit)
``radial_dataset.npz``      the RadialDataset (aligned radii on B2, properties, provenance)
``model.npz``               the fitted ShapeModel (POD)
``energy.csv``              k, energy, error for k = 1..K
``reconstruction.csv``      per error threshold: k and KS statistic / p-value of each descriptor
``reconstruction.json``     the whole reconstruction study (also against the original meshes)
``heldout.csv``             projection error of held-out grains against k
``harmonics.csv``           POD against spherical harmonics, error per number of coefficients
``example_grain.npz``       the data of the radial-sampling figure (first grain)
``failures.csv``            inputs that could not be read, with the reason (only if any)
``scan_report.csv``         per grain read from files: source kind, surface reconstruction, holes
                            filled, parts and points dropped (grainshape.scan.ScanReport)
``generator.npz``           the fitted GrainGenerator (generate)
``validation.json/.csv``    KS validation of generated sets (validate, demo)
``polyhedra_report.csv``    volume and shape change of convex hulls / vertex reduction (export)
``grading.csv``             grading curve by mass (sieve, specimen)
``grainshape-config.toml``  the options used, for ``--config``
==========================  =====================================================================
"""

from __future__ import annotations

#: The file names of a result folder.
PROPERTIES = "properties.csv"
RADIAL_DATASET = "radial_dataset.npz"
MODEL = "model.npz"
GENERATOR = "generator.npz"
ENERGY = "energy.csv"
RECONSTRUCTION = "reconstruction.csv"
RECONSTRUCTION_ORIGINAL = "reconstruction_original.csv"
RECONSTRUCTION_JSON = "reconstruction.json"
HELDOUT = "heldout.csv"
HARMONICS = "harmonics.csv"
EXAMPLE = "example_grain.npz"
FAILURES = "failures.csv"
SCAN_REPORT = "scan_report.csv"
VALIDATION_JSON = "validation.json"
VALIDATION_CSV = "validation.csv"
DEM_VIEW = "dem_view.csv"
REPORT = "report.html"
FIGURES = "figures"
GENERATED = "generated"
POLYHEDRA_REPORT = "polyhedra_report.csv"
YADE_GRAINS = "grains_yade.txt"
YADE_SCRIPT = "deposit_yade.py"
LMGC90 = "lmgc90"
GRADING = "grading.csv"
SIEVE_SIZES = "sieve_sizes.csv"
INDICES = "indices.json"
