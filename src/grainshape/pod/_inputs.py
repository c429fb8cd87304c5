"""Input checks shared by the POD, its studies and the harmonics comparison: radii, weights and
the two accepted forms of a data set (a RadialDataset, or bare radii with their weights)."""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError

__all__: list[str] = []


def _is_dataset(data) -> bool:
    return hasattr(data, "radii") and hasattr(data, "directions")


def _check_radii(radii, *, name: str = "radii", n_directions: int | None = None) -> np.ndarray:
    """(n, M) float64 copy of ``radii``; a 1-D input is one grain."""
    try:
        arr = np.array(radii, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`{name}` must be a numeric (n_grains, n_directions) array, "
                             f"got {type(radii).__name__} ({exc})") from None
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2:
        raise ParameterError(f"`{name}` must be a (n_grains, n_directions) array, got shape {arr.shape}")
    if n_directions is not None and arr.shape[1] != n_directions:
        raise ParameterError(f"`{name}` must have {n_directions} directions (columns) like the model, "
                             f"got shape {arr.shape}")
    if arr.size == 0:
        raise ParameterError(f"`{name}` is empty, got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        g, m = np.argwhere(bad)[0]
        raise ParameterError(f"`{name}` must be finite, got {arr[g, m]} for grain {g}, direction {m} "
                             f"({int(bad.sum())} non-finite values)")
    return arr


def _check_weights(weights, m: int) -> np.ndarray:
    try:
        w = np.array(weights, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"`weights` must be a numeric (M,) array, got {type(weights).__name__} "
                             f"({exc})") from None
    if w.shape != (m,):
        raise ParameterError(f"`weights` must have shape ({m},) (one per direction), got shape {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        i = int(np.flatnonzero(~(np.isfinite(w) & (w > 0)))[0])
        raise ParameterError(f"`weights` must be finite and positive, got {w[i]} at index {i}")
    return w


def _weights_or_uniform(weights, m: int) -> np.ndarray:
    """``weights`` checked, or the uniform quadrature ``4 pi / m`` of ``m`` directions when None."""
    return np.full(m, 4.0 * np.pi / m) if weights is None else _check_weights(weights, m)
