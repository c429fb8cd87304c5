"""The generator presets: one meaning for each name, in every command that takes ``--preset``.

A preset is a set of :class:`~grainshape.generate.GrainGenerator` options
(:data:`grainshape._defaults.PRESETS`):

* ``calibrated`` (the default of every command, :data:`DEFAULT_PRESET`): size/shape
  separation, log radii, all modes and the descriptor calibration of convexity and sphericity
  on the analysed scans (:data:`~grainshape.generate.CALIBRATED_OPTIONS`);
* ``paper``: the published method, the class's own defaults (no option);
* ``recommended``: size/shape separation, log radii and an energy threshold
  (:data:`~grainshape.generate.RECOMMENDED_OPTIONS`);
* ``auto``: options chosen by held-out validation on the user's grains
  (:func:`grainshape.validate.select_generator`). The choice needs the analysed grains and
  the validation layer, above this one: the caller passes it as ``select``.

:func:`resolve_preset` turns a name into the options a generator is built with: the preset's,
then the options given explicitly (which win), without the calibration when the model has too
few grains for it (said in :attr:`Preset.notes`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from .. import _defaults as _d
from .._params import check_choice, check_int
from ..errors import ParameterError

__all__ = ["PRESET_NAMES", "DEFAULT_PRESET", "Preset", "resolve_preset", "options_text"]

#: The preset names, in the order of ``--preset``'s choices.
PRESET_NAMES = tuple(_d.PRESETS)
#: The preset of every command when none is named.
DEFAULT_PRESET = _d.GENERATE["preset"]


@dataclass(frozen=True)
class Preset:
    """A preset resolved into generator options.

    Attributes
    ----------
    name : str
        The preset's name.
    options : dict
        The options of ``GrainGenerator(**options)``: the preset's, then the explicit ones.
    notes : tuple of str
        What the preset could not apply, and why (a calibration on too few grains).
    selection : object or None
        For ``auto``: the :class:`~grainshape.validate.Selection` that picked the options.
    """

    name: str
    options: dict = field(default_factory=dict)
    notes: tuple = ()
    selection: object = None

    def describe(self) -> str:
        """The preset and every option it sets, e.g. ``"calibrated (normalize=mean_radius,
        transform=log, calibrate=volume,area,...)"``."""
        return f"{self.name} ({options_text(self.options)})"


def options_text(options: Mapping) -> str:
    """Generator options in words, every one named (the class's defaults for those not set):
    ``"copula=gaussian, marginal=exact, modes=all, ..."``."""
    full = {k: v for k, v in _d.GENERATOR.items()}
    full.update(options)
    words = []
    for key, value in full.items():
        if key == "n_modes":
            shown = "all" if value is None and full.get("energy") is None else value
            if shown is None:
                continue
            words.append(f"modes={shown}")
            continue
        if key == "energy" and value is None:
            continue
        if key == "radius_floor" and value is None:
            words.append("radius_floor=default")
            continue
        if isinstance(value, tuple | list):
            value = ",".join(map(str, value))
        words.append(f"{key}={'none' if value is None else value}")
    return ", ".join(words)


def resolve_preset(name: str = DEFAULT_PRESET, *, explicit: Mapping | None = None,
                   n_grains: int | None = None,
                   select: Callable[[], object] | None = None) -> Preset:
    """The generator options of preset ``name``.

    Parameters
    ----------
    name : {"calibrated", "paper", "recommended", "auto"}
        The preset (default: :data:`DEFAULT_PRESET`).
    explicit : mapping, optional
        Options given explicitly (``GrainGenerator`` parameter names); they win over the
        preset's. An explicit ``n_modes`` replaces the preset's ``energy``.
    n_grains : int, optional
        The number of grains of the shape model: a preset's calibration needs
        ``generate._calibration.min_grains`` of them, and is left out (with a note) on fewer.
        An explicit ``calibrate`` is kept (the generator then refuses it).
    select : callable, optional
        For ``auto``: returns the :class:`~grainshape.validate.Selection` of the analysed
        grains (``lambda: select_generator(dataset, ...)``).

    Raises
    ------
    ParameterError
        An unknown name, or ``auto`` without ``select``.
    """
    from ._calibration import min_grains
    from ._generator import calibrate_names

    name = check_choice(name, "preset", PRESET_NAMES)
    explicit = dict(explicit or {})
    selection = None
    if name == "auto":
        if select is None:
            raise ParameterError("`preset` auto chooses the options by held-out validation on "
                                 "the analysed grains, which are not available here; name "
                                 "another preset", parameter="preset")
        selection = select()
        options = dict(selection.options)
    else:
        options = dict(_d.PRESETS[name])
    if explicit.get("n_modes") is not None:
        options.pop("energy", None)
    options.update(explicit)
    notes = []
    names = calibrate_names(options.get("calibrate")) or ()
    if names and "calibrate" not in explicit and n_grains is not None:
        n_grains = check_int(n_grains, "n_grains", low=0)
        needed = min_grains(len(names))
        if n_grains < needed:
            options.pop("calibrate")
            notes.append(f"{n_grains} grains, the calibration of the preset '{name}' needs at "
                         f"least {needed}: generated without it")
    return Preset(name=name, options=options, notes=tuple(notes), selection=selection)
