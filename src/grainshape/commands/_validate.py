"""``grainshape validate``: KS tests of real grains against another set, or the validation study."""

from __future__ import annotations

import csv
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from .. import _defaults as _d
from .._files import atomic_write, ensure_output_dir, write_json
from .._params import check_int
from ..errors import InputError, ModelFileError, ParameterError
from . import _layout as layout
from ._angularity import generated_with_angularity, has_values, original_table_with_angularity
from ._guards import check_study_sizes

__all__ = ["Validation", "validate", "study_options", "study_arguments"]

Progress = Callable[[Iterable], Iterable] | None


@dataclass(frozen=True)
class Validation:
    """Result of :func:`validate`.

    Attributes
    ----------
    result : KSTable, list of KSTable, or ValidationReport
    tables : list of (title, headers, rows)
        Printable tables.
    files : dict of str to Path
    """

    result: object
    tables: list
    files: dict


def validate(real: str | os.PathLike, *, output: str | os.PathLike,
             generated: str | os.PathLike | None = None, seed: int = _d.VALIDATE["seed"],
             sizes: Sequence[int] | None = None, angularity: int = _d.VALIDATE["angularity"],
             preset: str = _d.GENERATE["preset"], options: dict | None = None,
             progress: Progress = None) -> Validation:
    """KS comparison of real grains with another set, or the full validation study of a model.

    With ``generated`` (a properties.csv, or a folder holding one): two-sample KS tests of every
    descriptor between the real and the other set. When ``real`` is an analysis folder, the other
    set is compared with both the radial meshes of the real grains (like with like for generated
    or reconstructed grains, which are radial meshes) and the exact original meshes.
    Without ``generated``: :func:`grainshape.validate.validation_study` of the analysis folder's
    model (sets of ``sizes`` grains, held-out check, dependence, generator variants), whose
    generator is the one every command uses when none is named: the folder's generator.npz
    when it has one, else that of ``preset`` (default ``calibrated``) with the explicit
    ``options`` (:func:`study_options`). ``preset`` and ``options`` do not apply with
    ``generated``.
    Writes ``validation.json`` and ``validation.csv`` in ``output``.

    ``angularity`` > 0 adds the angularity (the opt-in descriptor, docs/architecture.md),
    computed on the first ``angularity`` generated grains (a properties.csv column when it has
    one, else the grain files of the folder, else the first grains of its generator's stream
    for the seed it recorded) and on every real grain (the originals' from the analysis,
    ``grainshape analyze --angularity``, or the embedded stones; their radial meshes).
    """
    from ..validate import (
        DEFAULT_SIZES,
        KS_HEADERS,
        compare_sets,
        read_property_csv,
        validation_study,
    )

    real = Path(real)
    angularity = check_int(angularity, "angularity", low=0)
    folder = ensure_output_dir(output)
    files = {layout.VALIDATION_JSON: folder / layout.VALIDATION_JSON,
             layout.VALIDATION_CSV: folder / layout.VALIDATION_CSV}
    if not os.path.exists(real):
        raise ModelFileError(real, "no such file or folder")
    if generated is None:
        if not real.is_dir():
            raise ParameterError("without `generated`, `real` must be an analysis folder (with "
                                 f"{layout.RADIAL_DATASET} and {layout.MODEL}), got the file "
                                 f"{real}", parameter="real", mentions={"generated": None})
        dataset, model = layout.load_analysis(real)
        check_study_sizes(sizes, len(dataset.directions))
        if angularity and not has_values(dataset.properties, "angularity"):
            from dataclasses import replace

            props = original_table_with_angularity(dict(dataset.properties), real)
            dataset = replace(dataset, properties=props)
        chosen = study_options(real, dataset, model, preset=preset, options=options, rng=seed)
        report = validation_study(dataset, model, sizes=tuple(sizes or DEFAULT_SIZES), rng=seed,
                                  angularity=angularity, progress=progress,
                                  **study_arguments(chosen))
        report.to_json(files[layout.VALIDATION_JSON])
        report.to_csv(files[layout.VALIDATION_CSV])
        return Validation(result=report, tables=report.summary_tables(), files=files)
    other = read_property_csv(layout.properties_file(Path(generated)))
    real_unit, other_unit = layout.unit_of_result(real), layout.unit_of_result(Path(generated))
    if real_unit and other_unit and real_unit != other_unit:
        raise InputError(f"{real} is in {real_unit} and {generated} in {other_unit}: the sets "
                         "cannot be compared as they are (rescale one of them: the `scale` "
                         "and `unit` of the analysis)")
    # the original meshes first (what generated grains must be like), their radial meshes beside
    real_folder = layout.folder_of(real)
    originals = read_property_csv(layout.properties_file(real))
    if angularity:
        originals = original_table_with_angularity(originals, real_folder)
        other = generated_with_angularity(other, Path(generated), angularity)
    references = [("real original meshes", originals)]
    ds = layout.load_dataset(real_folder)
    if ds is not None:
        from ..geometry import radial_properties

        wanted = ("all", "angularity") if angularity else "all"
        references.append(("real radial meshes", radial_properties(
            ds.radii, ds.directions, descriptors=wanted).table()))
    from ..report._study import compared_descriptors

    names = compared_descriptors(*(ref for _, ref in references), other)
    tables = [compare_sets(ref, other, label=label, descriptors=names or None)
              for label, ref in references]
    write_json(files[layout.VALIDATION_JSON], {"comparisons": [t.to_dict() for t in tables]})
    with atomic_write(files[layout.VALIDATION_CSV]) as handle:
        writer = csv.writer(handle)
        writer.writerow(("reference", *KS_HEADERS))
        for t in tables:
            for row in t.summary_table()[1]:
                writer.writerow((t.label, *row))
    subset = ""
    if angularity and "angularity" in tables[0].descriptors:
        subset = (f" (angularity on the first {tables[0].row('angularity').n_other} generated "
                  "grains)")
    made = _generator_of(Path(generated))
    printable = [(f"KS tests: {Path(generated)}{made} against the {t.label}{subset}",
                  *t.summary_table()) for t in tables]
    return Validation(result=tables, tables=printable, files=files)


def study_options(folder, dataset, model, *, preset: str = _d.GENERATE["preset"],
                  options: dict | None = None, rng=0) -> dict:
    """The options of the validation study's generator: those of ``folder``'s generator.npz
    when it has one (and no explicit ``options``), else those of ``preset`` with ``options``
    (:func:`grainshape.generate.resolve_preset`, the calibration left out on too few grains,
    ``auto`` chosen on ``dataset``)."""
    from ..generate import GrainGenerator, resolve_preset
    from ._generate import auto_selection

    saved = layout.folder_of(folder) / layout.GENERATOR if folder is not None else None
    if saved is not None and saved.is_file() and not options:
        generator = GrainGenerator.load(saved, model=model)
        return {k: getattr(generator, k) for k in _d.GENERATOR}
    choice = resolve_preset(preset, explicit=options, n_grains=len(dataset.radii),
                            select=lambda: auto_selection(dataset, rng=rng))
    return dict(choice.options)


def study_arguments(options: dict) -> dict:
    """:func:`grainshape.validate.validation_study`'s arguments of the generator ``options``."""
    rest = dict(options)
    return {"copula": rest.pop("copula", _d.GENERATOR["copula"]),
            "marginal": rest.pop("marginal", _d.GENERATOR["marginal"]),
            "n_modes": rest.pop("n_modes", None), "radius_floor": rest.pop("radius_floor", None),
            "generator_options": rest}


def _generator_of(generated: Path) -> str:
    """" (generated with <every option>)" of the generator.npz beside a generated set, "" when
    there is none (or it cannot be read)."""
    path = layout.folder_of(generated) / layout.GENERATOR
    if not path.is_file():
        return ""
    from ..errors import GrainshapeError
    from ..generate import GrainGenerator, options_text

    try:
        return f" (generated with {options_text(GrainGenerator.load(path).settings)})"
    except GrainshapeError:
        return ""
