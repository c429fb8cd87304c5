"""Saving and loading a fitted :class:`~grainshape.generate.GrainGenerator` (one ``.npz``)."""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np

from .._files import load_archive, save_archive
from .._version import __version__
from ..errors import ModelFileError, ParameterError
from ._calibration import DescriptorCalibration
from ._copulas import COPULAS
from ._grains import NORMALIZE_OPTIONS, TRANSFORMS, calibrate_names
from ._marginals import MARGINAL_KINDS, EmpiricalMarginal

__all__ = ["save_generator", "load_generator", "KIND"]

KIND = "grain-generator"
# 2: normalize / transform / energy and the working model; 3: calibrate (reads 1 and 2)
FORMAT_VERSION = 3


def model_fingerprint(model) -> str:
    """SHA-256 of a model's mean, modes and coefficients (a loaded generator checks it)."""
    h = hashlib.sha256()
    for name in ("mean_", "modes_", "coefficients_"):
        a = np.ascontiguousarray(getattr(model, name), dtype=np.float64)
        h.update(name.encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _model_bytes(model) -> np.ndarray:
    with tempfile.TemporaryDirectory(prefix="grainshape-gen-") as tmp:
        model_path = Path(tmp) / "model.npz"
        model.save(model_path)
        return np.frombuffer(model_path.read_bytes(), dtype=np.uint8)


def _read_model_bytes(path, data, what: str):
    from ..pod import ShapeModel

    with tempfile.TemporaryDirectory(prefix="grainshape-gen-") as tmp:
        model_path = Path(tmp) / "model.npz"
        model_path.write_bytes(np.asarray(data, dtype=np.uint8).tobytes())
        try:
            return ShapeModel.load(model_path)
        except ModelFileError as exc:
            raise ModelFileError(path, f"{what}: {exc.problem}") from None


def save_generator(gen, path: str | os.PathLike) -> Path:
    """Write the fitted generator, with its shape model embedded, to one ``.npz`` archive.

    ``kind="grain-generator"``, ``format_version=2`` (3 with a calibration, whose reference
    and pilot values it holds, and what the fit of its tilt learned: ``cal_lambda``,
    ``cal_fit``, so that loading does not fit it again; version-3 files without them, written
    before, are fitted again from the values, to the same numbers); written atomically. The model is stored as
    the bytes of its own archive (``ShapeModel.save``), so the file is gen-contained; so is
    the working model of a ``normalize`` / ``transform`` generator (``work_model_file``), so a
    loaded generator draws exactly the same grains on any machine. Version 1 files (no
    ``normalize`` / ``transform`` / ``energy``: the paper's method) are still read.
    """
    gen._check_fitted()
    if not hasattr(gen.model_, "save"):
        raise ParameterError(f"the model ({type(gen.model_).__name__}) cannot be saved")
    arrays = {"model_file": _model_bytes(gen.model_)}
    if not gen.is_paper_method:
        arrays["work_model_file"] = _model_bytes(gen.work_model_)
    arrays.update({f"dep_{k}": np.asarray(v) for k, v in gen.dependence_.to_arrays().items()})
    if gen.calibration_ is not None:
        arrays.update({f"cal_{k}": v for k, v in gen.calibration_.to_arrays().items()})
    meta = {"copula": gen.copula, "marginal": gen.marginal, "n_modes": gen.n_modes_,
            "radius_floor": gen.radius_floor, "radius_floor_used": gen.radius_floor_,
            "normalize": gen.normalize, "transform": gen.transform, "energy": gen.energy,
            "calibrate": None if gen.calibrate is None else list(gen.calibrate),
            "calibration_cap_quantile": (None if gen.calibration_ is None
                                         else gen.calibration_.cap_quantile),
            "model_fingerprint": model_fingerprint(gen.model_),
            "grainshape_version": __version__}
    # version 3 only when it is needed, so files without calibration stay readable by the
    # grainshape versions that read version 2
    version = FORMAT_VERSION if gen.calibration_ is not None else 2
    return save_archive(path, kind=KIND, format_version=version, arrays=arrays,
                        meta=meta)


def load_generator(cls, path: str | os.PathLike, model=None):
    """Read a generator of class ``cls`` written by :func:`save_generator` (format versions 1
    to 3).

    Parameters
    ----------
    cls : type
        :class:`~grainshape.generate.GrainGenerator` (or a subclass).
    path : path-like
    model : ShapeModel, optional
        Use this model instead of the embedded one; it must be the model the generator was
        fitted on (checked by a fingerprint of its arrays).

    Raises
    ------
    ModelFileError
        Missing, truncated, corrupt or foreign file, newer format, missing arrays, an embedded
        model that cannot be read, or a ``model`` that is not the one of the file.
    """
    arrays, meta, version = load_archive(path, kind=KIND, max_version=FORMAT_VERSION,
                                         finite=True)
    try:
        copula = str(meta["copula"])
        marginal = str(meta["marginal"])
        n_modes = int(meta["n_modes"])
        floor = meta["radius_floor"]
        fingerprint = str(meta["model_fingerprint"])
        dep_arrays = {k[4:]: v for k, v in arrays.items() if k.startswith("dep_")}
        model_bytes = arrays["model_file"]
        # Version 1 files knew only the paper's method.
        normalize = meta.get("normalize") if version >= 2 else None
        transform = str(meta.get("transform", "linear")) if version >= 2 else "linear"
        calibrate = meta.get("calibrate") if version >= 3 else None
        cal_arrays = {k[4:]: v for k, v in arrays.items() if k.startswith("cal_")}
        if calibrate is not None:
            calibrate = calibrate_names(calibrate)
            cap_quantile = float(meta["calibration_cap_quantile"])
    except (KeyError, TypeError, ValueError, ParameterError) as exc:
        raise ModelFileError(path, f"grain generator file lacks or has invalid entries ({exc})"
                             ) from None
    if copula not in COPULAS or marginal not in MARGINAL_KINDS:
        raise ModelFileError(path, f"grain generator file names an unknown copula {copula!r} "
                                   f"or marginal {marginal!r}")
    if normalize not in NORMALIZE_OPTIONS or transform not in TRANSFORMS:
        raise ModelFileError(path, f"grain generator file names an unknown normalize "
                                   f"{normalize!r} or transform {transform!r}")
    work = None
    if normalize is not None or transform != "linear":
        if "work_model_file" not in arrays:
            raise ModelFileError(path, "grain generator file lacks its working model "
                                       "(work_model_file)")
        work = _read_model_bytes(path, arrays["work_model_file"], "embedded working model")
    if model is None:
        model = _read_model_bytes(path, model_bytes, "embedded shape model")
    if model_fingerprint(model) != fingerprint:
        raise ModelFileError(path, "was fitted on a different shape model than the one given")
    try:
        gen = cls(copula=copula, marginal=marginal, n_modes=n_modes,
                  radius_floor=None if floor is None else float(floor),
                  normalize=normalize, transform=transform, calibrate=calibrate)
        gen._learn_model(model, work_model=work)
        # energy only chose n_modes at fit time; it is kept as a record.
        energy = meta.get("energy") if version >= 2 else None
        gen.energy = None if energy is None else float(energy)
        dep = COPULAS[copula].from_arrays(dep_arrays)
    except (KeyError, TypeError, ValueError, np.linalg.LinAlgError, ParameterError) as exc:
        raise ModelFileError(path, f"grain generator file has invalid contents ({exc})") from None
    dim = n_modes + (normalize is not None)
    if dep.dim_ != dim:
        raise ModelFileError(path, f"grain generator file has a {copula} model of dimension "
                                   f"{dep.dim_} for {n_modes} modes"
                                   + (" and the size" if normalize is not None else ""))
    gen.dependence_ = dep
    gen.marginals_ = (None if copula == "normal"
                      else EmpiricalMarginal(kind=marginal).fit(gen._training()))
    if calibrate is not None:
        try:
            gen.calibration_ = DescriptorCalibration.from_arrays(calibrate, cal_arrays,
                                                                 cap_quantile)
        except (KeyError, ParameterError) as exc:
            raise ModelFileError(path, f"grain generator file has an invalid calibration "
                                       f"({exc})") from None
    return gen
