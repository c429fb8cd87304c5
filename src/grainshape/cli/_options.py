"""The effective options of a run: command line, else ``--config``, else the preset, else the
default; their translation into library parameters, and the record of a run's options."""

from __future__ import annotations

import argparse
from collections.abc import Iterable, Sequence
from pathlib import Path

from .. import _defaults as _D
from ._parser import UsageError

#: Generator options of the command line -> GrainGenerator parameters.
GENERATOR_ARGS = {"copula": "copula", "marginal": "marginal", "modes": "n_modes",
                  "energy": "energy", "normalize": "normalize", "transform": "transform",
                  "calibrate": "calibrate"}


def resolve_options(args: argparse.Namespace, command: str) -> argparse.Namespace:
    """Every option's effective value: the command line, else ``--config``, else the preset
    (``--preset``, default ``calibrated``: :data:`grainshape._defaults.PRESETS`), else the
    default of :mod:`grainshape._defaults`. ``args._given`` keeps the names of the options the
    command line or the config gave."""
    defaults = getattr(args, "_defaults", None) or {}
    if getattr(args, "config", None):
        from .._config import read_config

        values = read_config(args.config, command)
        known = vars(args)
        applied = {}
        for key, value in values.items():
            if key not in known or key.startswith("_"):
                raise UsageError(f"grainshape {command}: unknown option {key!r} in {args.config}")
            if known[key] in (None, False, []):
                setattr(args, key, value)
                applied[key] = key
        args._from_config = applied     # checked by grainshape.cli._bounds, named by key
    args._given = frozenset(k for k, v in vars(args).items()
                            if not k.startswith("_") and v not in (None, False, []))
    if hasattr(args, "preset") and args.preset is None:
        args.preset = defaults.get("preset")
    if hasattr(args, "copula") and args.preset in _D.PRESETS:
        # the options the preset sets, recorded with the run (grainshape-config.toml); the
        # library resolves the preset itself (grainshape.generate.resolve_preset)
        table = _D.PRESETS[args.preset]
        preset = {arg: table[name] for arg, name in GENERATOR_ARGS.items() if name in table}
        if args.modes is not None:
            preset.pop("energy", None)  # --modes replaces the preset's energy threshold
        for key in preset:
            if getattr(args, key) is None:
                setattr(args, key, preset[key])
    for key, value in defaults.items():
        if getattr(args, key, None) is None:
            setattr(args, key, value)
    return args


def explicit_generator_options(args) -> dict:
    """The GrainGenerator options given explicitly (command line or ``--config``) by
    --copula, --marginal, --modes, --energy, --normalize, --transform, --calibrate; the preset
    (:func:`grainshape.generate.resolve_preset`) gives the others."""
    options = {name: getattr(args, arg) for arg, name in GENERATOR_ARGS.items()
               if arg in args._given}
    if options.get("normalize") == "none":
        options["normalize"] = None
    calibrate = options.get("calibrate")
    if isinstance(calibrate, str):
        options["calibrate"] = (None if calibrate.strip() == "none" else
                                tuple(n.strip() for n in calibrate.split(",") if n.strip()))
    elif calibrate is not None:   # a list, from --config
        options["calibrate"] = tuple(calibrate)
    return options


def parse_sizes(text):
    if text is None:
        return None
    if isinstance(text, (list, tuple)):    # from --config: integers only (3.5 is no size)
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in text):
            raise UsageError(f"--sizes must be integers, got {list(text)!r}")
        return tuple(text)
    try:
        return tuple(int(v) for v in str(text).split(",") if v.strip())
    except ValueError as exc:
        raise UsageError(f"--sizes must be comma-separated integers, got {text!r}") from exc


def parse_floats(text, option: str):
    if text is None:
        return None
    if isinstance(text, (list, tuple)):
        values = text
    else:
        values = [v for v in str(text).split(",") if v.strip()]
    try:
        return tuple(float(v) for v in values)
    except ValueError as exc:
        raise UsageError(f"{option} must be comma-separated numbers, got {text!r}") from exc


def write_run_config(folder, command: str, args, extra: dict | None = None, *,
                     leave_out: Iterable[str] = ()) -> None:
    """Record every effective option of the run (defaults and preset applied) in
    grainshape-config.toml; ``leave_out`` options did not apply (with a comment saying so)."""
    from .._config import CONFIG_NAME, write_config

    leave_out = tuple(leave_out)
    skip = {"command", "config", "quiet", "verbose", "debug", "output", "overwrite", *leave_out}
    table = {k: v for k, v in vars(args).items() if k not in skip and not k.startswith("_")}
    table.update(extra or {})
    note = (f"not recorded, they did not apply: {', '.join(sorted(leave_out))}"
            if leave_out else "")
    write_config(Path(folder) / CONFIG_NAME, {command: table}, note=note)


def command_of(argv: Sequence[str], parser: argparse.ArgumentParser) -> str | None:
    """The subcommand named in ``argv`` (None if none)."""
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    return next((a for a in argv if sub is not None and a in sub.choices), None)


#: Library parameters set by an option of another name: parameter -> the option's dest, for
#: every command (``"*"``) and per command. Every other parameter is set by the option of its
#: own name (``count`` -> ``--count``, ``max_vertices`` -> ``--max-vertices``).
PARAMETER_OPTIONS = {
    "*": {"fmt": "format", "n_modes": "modes", "max_filled": "max_hole",
          "sieves_mm": "sieves"},
    "specimen": {"target_error": "clump_error", "n_spheres": "clump_spheres"},
    "analyze": {"meshes": "inputs"},
    "export": {"meshes": "inputs"},
}


def option_words(parser: argparse.ArgumentParser, command: str | None) -> dict[str, str]:
    """The table of ``command``: library parameter -> what the command line calls it (its
    longest option string, or the metavar of a positional argument)."""
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    if sub is None or command not in sub.choices:
        return {}
    by_dest = {}
    for action in sub.choices[command]._actions:
        if action.option_strings:
            by_dest[action.dest] = max(action.option_strings, key=len)
        elif action.metavar:
            by_dest[action.dest] = str(action.metavar)
    words = dict(by_dest)
    for table in (PARAMETER_OPTIONS["*"], PARAMETER_OPTIONS.get(command, {})):
        words.update({name: by_dest[dest] for name, dest in table.items() if dest in by_dest})
    return words
