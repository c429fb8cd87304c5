"""Defaults of the options of every run: the one place they are written.

The functions of :mod:`grainshape.commands` take their keyword defaults from these tables, the
command line (:mod:`grainshape.cli`) fills the options not given (on the command line or in
``--config``) from them and prints them in its help texts, and every run records the effective
value of each option in ``grainshape-config.toml``. This module imports nothing, so ``grainshape --help`` stays fast.

Keys are the parameter names of the commands (``fmt`` for ``--format``, ``n_modes`` for
``--modes``); the command line maps its option names onto them.
"""

from __future__ import annotations

__all__ = ["ANALYZE", "SCAN", "GENERATE", "GENERATOR", "VALIDATE", "EXPORT", "REPORT", "SIEVE",
           "SPECIMEN", "DEMO",
           "PRESETS", "CALIBRATED_OPTIONS", "RECOMMENDED_OPTIONS"]

#: grainshape analyze / commands.analyze (and load_grains: scale, unit)
ANALYZE = {"directions": 500, "path": "two-stage", "centered": True, "seed": 0, "jobs": 1,
           "scale": 1.0, "unit": ""}
#: reading scans (grainshape.scan.surface_from_scan, load_grain(s); analyze and export): the
#: surface rule, the largest share of a mesh's surface that hole filling may add (docs/scans.md),
#: the floor / turntable removal of point clouds
SCAN = {"surface": "auto", "max_hole": 0.10, "floor": "auto"}
#: grainshape generate / commands.generate (preset: generate.resolve_preset, every command)
GENERATE = {"count": 1000, "seed": 0, "fmt": "stl", "properties": "all", "jobs": 1,
            "preset": "calibrated"}
#: GrainGenerator options (the class's own defaults, and ``--preset paper``): the published
#: method (Gaussian copula, exact marginals, all modes, linear radii); None = not set (all modes,
#: no energy threshold, no size/shape separation, the default radius floor)
GENERATOR = {"copula": "gaussian", "marginal": "exact", "n_modes": None, "energy": None,
             "normalize": None, "transform": "linear", "radius_floor": None,
             "calibrate": None}
#: The generator preset for DEM use (``--preset recommended``): size/shape separation, log radii
#: and an energy threshold match sphericity and convexity of the real grains' radial meshes
#: (not of the original scans: docs/generator.md, goal table).
RECOMMENDED_OPTIONS = {"normalize": "mean_radius", "transform": "log", "energy": 0.975}
#: The default generator of every command (``--preset calibrated``: what ``generate``,
#: ``specimen``, ``validate``, ``report`` and ``demo`` use without ``--preset``, and the library's
#: ``commands`` functions; ``generate.resolve_preset``): size/shape separation, log radii, all
#: modes, and the descriptor calibration of convexity and sphericity on the analysed scans'
#: exact descriptors. It is the candidate that validated best against held-out original stones,
#: at the level of a perfect copy of the training stones, with no threshold fitted on them
#: (docs/generator.md, "The default").
CALIBRATED_OPTIONS = {"normalize": "mean_radius", "transform": "log",
                      "calibrate": ("convexity", "sphericity")}
#: ``--preset``: the generator options each one sets ("paper": none, the class's defaults;
#: "auto": chosen by held-out validation on the user's grains), resolved by
#: ``grainshape.generate.resolve_preset``.
PRESETS = {"calibrated": CALIBRATED_OPTIONS, "paper": {}, "recommended": RECOMMENDED_OPTIONS,
           "auto": {}}
#: grainshape validate / commands.validate (sizes: grainshape.validate.DEFAULT_SIZES)
VALIDATE = {"seed": 0, "sizes": (300, 500, 800, 1000, 2000, 10000), "angularity": 0}
#: grainshape export / commands.export_meshes
EXPORT = {"fmt": "yade"}
#: grainshape report / commands.report (angularity: generated grains whose angularity is
#: compared, 0 = not compared; dem: generated grains of the DEM view, 0 = none)
REPORT = {"figure_format": "png", "seed": 0, "count": 10_000, "angularity": 0, "dem": 200}
#: grainshape sieve
SIEVE = {"figure_format": "png"}
#: grainshape specimen / commands.specimen (count None: --mass is given instead;
#: target_error: the clumps' volume and inertia error target)
SPECIMEN = {"count": None, "seed": 0, "fmt": "stl", "figure_format": "png", "target_error": 0.05,
            "shapes": "conditional", "preset": "calibrated"}
#: grainshape demo / commands.demo
DEMO = {"directions": 500, "path": "two-stage", "centered": True, "count": 10_000, "seed": 0,
        "fmt": "none", "jobs": 1, "figure_format": "png", "angularity": 0, "dem": 200,
        "preset": "calibrated"}
