"""The ``grainshape`` command line: a thin layer over :mod:`grainshape.commands`.

* ``_parser``: the argument parser of every subcommand (defaults from :mod:`grainshape._defaults`);
* ``_options``: the effective options (command line > ``--config`` > ``--preset`` > default),
  their library parameters, and the record of a run (grainshape-config.toml);
* ``_bounds``: the type and physical range of every numeric option and ``--config`` value,
  checked before any work (the option, or the config file and key, named as typed);
* ``_console``: where it prints (the only place that prints), tables;
* ``_commands``: one function per subcommand, each writing its result folder through one
  transactional :func:`grainshape._files.output_folder`;
* ``_dispatch``: :func:`main`, errors in one line and the exit codes.

Exit codes: 0 success, 1 failure (bad input, some grains unreadable, ...), 2 usage error.
Errors are printed in one line without a traceback unless ``--debug`` is given.
"""

from ._console import format_table
from ._dispatch import main
from ._parser import build_parser

__all__ = ["main", "build_parser", "format_table"]
