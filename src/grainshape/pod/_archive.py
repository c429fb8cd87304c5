"""The shape model's file: one versioned ``.npz`` archive (kind ``shape-model``) with the fitted
arrays, the options and the direction set, written and read bit for bit."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence

import numpy as np

from .._files import load_archive, save_archive
from ..errors import ModelFileError, ParameterError

__all__: list[str] = []

_KIND = "shape-model"
_FORMAT_VERSION = 1


def write_model(model, path: str | os.PathLike):
    """Write a fitted :class:`~grainshape.pod.ShapeModel` (see its ``save``)."""
    arrays = {
        "mean": model.mean_, "eigenvalues": model.eigenvalues_,
        "singular_values": model.singular_values_, "modes": model.modes_,
        "coefficients": model.coefficients_, "weights": model.weights_,
        "names": np.asarray(model.names_, dtype=str),
    }
    meta = {"centered": model.centered, "rank_tol": model.rank_tol, "method": model.method,
            "unit": model.unit_, "n_grains": model.n_grains_,
            "provenance": json.loads(json.dumps(model.provenance_, default=_json_default)),
            "has_directions": model.directions_ is not None}
    if model.directions_ is not None:
        ds = model.directions_
        arrays["dir_directions"] = np.asarray(ds.directions, dtype=np.float64)
        arrays["dir_faces"] = np.asarray(ds.faces, dtype=np.int64)
        arrays["dir_weights"] = np.asarray(ds.weights, dtype=np.float64)
        meta["dir_kind"] = str(getattr(ds, "kind", ""))
        meta["dir_params"] = json.loads(json.dumps(dict(getattr(ds, "params", {}) or {}),
                                                   default=_json_default))
    return save_archive(path, kind=_KIND, format_version=_FORMAT_VERSION, arrays=arrays, meta=meta)


def read_model(cls, path: str | os.PathLike):
    """A ``cls`` (:class:`~grainshape.pod.ShapeModel`) read from ``path`` (see its ``load``)."""
    arrays, meta, _ = load_archive(path, kind=_KIND, max_version=_FORMAT_VERSION,
                                   finite=True)
    need = ["mean", "eigenvalues", "singular_values", "modes", "coefficients", "weights", "names"]
    if meta.get("has_directions"):
        need += ["dir_directions", "dir_faces", "dir_weights"]
    missing = [n for n in need if n not in arrays]
    if missing:
        raise ModelFileError(path, f"shape model file lacks the arrays {missing}")
    try:
        model = cls(centered=bool(meta["centered"]), rank_tol=float(meta["rank_tol"]),
                    method=str(meta["method"]))
        mean, lam, s = arrays["mean"], arrays["eigenvalues"], arrays["singular_values"]
        modes, coeffs, w = arrays["modes"], arrays["coefficients"], arrays["weights"]
        names = tuple(str(n) for n in arrays["names"])
        k, m = modes.shape
        g = int(meta["n_grains"])
        ok = (mean.shape == (m,) and lam.shape == (k,) and s.shape == (k,) and w.shape == (m,)
              and coeffs.shape == (g, k) and len(names) == g and k >= 1
              and all(a.dtype == np.float64 for a in (mean, lam, s, modes, coeffs, w))
              and np.all(np.isfinite(modes)) and np.all(w > 0) and np.all(lam > 0))
    except (KeyError, TypeError, ValueError, ParameterError) as exc:
        raise ModelFileError(path, f"shape model file has invalid contents ({exc})") from None
    if not ok:
        raise ModelFileError(path, "shape model file has arrays of inconsistent shapes or values")
    directions = None
    if meta.get("has_directions"):
        directions = _make_direction_set(path, arrays, meta, m)
    model.mean_, model.eigenvalues_, model.singular_values_ = mean, lam, s
    model.modes_, model.coefficients_, model.weights_ = modes, coeffs, w
    model.directions_, model.unit_, model.names_ = directions, str(meta.get("unit", "")), names
    model.n_grains_ = g
    model.provenance_ = dict(meta.get("provenance") or {})
    model._set_tail()
    return model


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if isinstance(obj, set | frozenset | Sequence):
        return list(obj)
    return str(obj)


def _make_direction_set(path, arrays, meta, m: int):
    d, f, w = arrays["dir_directions"], arrays["dir_faces"], arrays["dir_weights"]
    if d.shape != (m, 3) or w.shape != (m,) or f.ndim != 2 or f.shape[1] != 3:
        raise ModelFileError(path, f"shape model file has a direction set of inconsistent shape "
                                   f"(directions {d.shape}, weights {w.shape}, faces {f.shape}) "
                                   f"for {m} directions")
    from ..sphere import DirectionSet

    try:
        ds = DirectionSet(directions=d, faces=f, weights=w, kind=str(meta.get("dir_kind", "")),
                          params=dict(meta.get("dir_params") or {}))
    except (TypeError, ValueError) as exc:
        raise ModelFileError(path, f"shape model file has an invalid direction set ({exc})") from None
    if not np.array_equal(ds.directions, d):
        # DirectionSet renormalises its vectors, which can move already-unit vectors by one ulp;
        # keep the saved bits so that a loaded model reproduces the saved one exactly.
        if np.abs(ds.directions - d).max() > 1e-12:
            raise ModelFileError(path, "shape model file has directions that are not unit vectors")
        exact = np.array(d, dtype=np.float64)
        exact.setflags(write=False)
        object.__setattr__(ds, "directions", exact)
    return ds
