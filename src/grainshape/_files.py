"""Safe output and versioned archive files, shared by every module that writes to disk.

* :func:`atomic_write` writes to a temporary file in the destination folder and renames it into
  place only when the whole content was written, so no half-written output is ever left behind.
* :func:`save_archive` / :func:`load_archive` store named numpy arrays plus a JSON header with a
  ``kind`` and a ``format_version`` in one ``.npz`` file. Loading checks both and raises
  :class:`~grainshape.errors.ModelFileError` naming the file for anything truncated, corrupt,
  foreign or newer than this version of grainshape understands.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
import zipfile
import zlib
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np

from .errors import ModelFileError, OutputError

__all__ = ["atomic_write", "save_archive", "load_archive", "ensure_output_dir"]

_MAGIC = "grainshape"


def ensure_output_dir(path: str | os.PathLike) -> Path:
    """Create ``path`` (and parents) if needed and check it is a writable folder."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(path, "the output path exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(path, f"cannot create the output folder ({exc.strerror or exc})") from exc
    if not path.is_dir():
        raise OutputError(path, "the output path exists and is not a folder")
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputError(path, "the output folder is not writable")
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", **open_kwargs) -> Iterator:
    """Open a temporary file beside ``path``; on success rename it to ``path``, else delete it.

    ``mode`` is ``"w"`` (text, UTF-8 by default) or ``"wb"``.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"`mode` must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    if mode == "w":
        open_kwargs.setdefault("encoding", "utf-8")
        open_kwargs.setdefault("newline", "")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    except OSError as exc:
        raise OutputError(path, f"cannot write here ({exc.strerror or exc})") from exc
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs get the usual mode
        with os.fdopen(fd, mode, **open_kwargs) as handle:
            yield handle
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(path, f"cannot write ({exc.strerror or exc})") from exc
        raise


def save_archive(path: str | os.PathLike, *, kind: str, format_version: int,
                 arrays: Mapping[str, np.ndarray], meta: Mapping | None = None) -> Path:
    """Write ``arrays`` and a JSON header (``kind``, ``format_version``, ``meta``) to one .npz file.

    Arrays must not be object arrays (they are saved with ``allow_pickle=False``).
    """
    path = Path(path)
    header = {"magic": _MAGIC, "kind": kind, "format_version": int(format_version),
              "meta": dict(meta or {})}
    payload = {f"a_{k}": np.asarray(v) for k, v in arrays.items()}
    for key, value in payload.items():
        if value.dtype == object:
            raise TypeError(f"array {key[2:]!r} has dtype object; convert it before saving")
    payload["__header__"] = np.frombuffer(json.dumps(header).encode("utf-8"), dtype=np.uint8)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **payload)
    with atomic_write(path, "wb") as handle:
        handle.write(buffer.getvalue())
    return path


def load_archive(path: str | os.PathLike, *, kind: str,
                 max_version: int) -> tuple[dict[str, np.ndarray], dict, int]:
    """Read a file written by :func:`save_archive`; return ``(arrays, meta, format_version)``.

    Raises
    ------
    ModelFileError
        Missing, unreadable, truncated or corrupt file; not a grainshape file; a grainshape file of
        another ``kind``; or a ``format_version`` newer than ``max_version``.
    """
    path = Path(path)
    if not path.exists():
        raise ModelFileError(path, "no such file")
    if path.is_dir():
        raise ModelFileError(path, "is a folder, not a file")
    try:
        # The handle is ours: np.load leaves its own file open when the zip is corrupt.
        with open(path, "rb") as handle, np.load(handle, allow_pickle=False) as data:
            files = set(data.files)
            if "__header__" not in files:
                raise ModelFileError(path, f"not a grainshape {kind} file (no grainshape header)")
            header = json.loads(bytes(data["__header__"]).decode("utf-8"))
            arrays = {k[2:]: data[k] for k in files if k.startswith("a_")}
    except ModelFileError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError,
            UnicodeDecodeError) as exc:
        raise ModelFileError(
            path, f"cannot be read as a grainshape {kind} file (truncated or corrupt: {exc})"
        ) from exc
    if not isinstance(header, dict) or header.get("magic") != _MAGIC:
        raise ModelFileError(path, f"not a grainshape {kind} file (foreign header)")
    if header.get("kind") != kind:
        raise ModelFileError(path, f"is a grainshape {header.get('kind')!r} file, expected {kind!r}")
    version = header.get("format_version")
    if not isinstance(version, int) or version < 1:
        raise ModelFileError(path, f"has an invalid format version {version!r}")
    if version > max_version:
        raise ModelFileError(
            path, f"has format version {version}, newer than the {max_version} this grainshape "
                  "reads; upgrade grainshape"
        )
    return arrays, dict(header.get("meta") or {}), version
