"""Safe output and versioned archive files, shared by every module that writes to disk.

* :func:`atomic_write`: a temporary file beside the destination, renamed into place only when
  the whole content is written (no half-written output).
* :func:`save_archive` / :func:`load_archive`: named numpy arrays plus a JSON header (``kind``,
  ``format_version``) in one ``.npz``; loading raises :class:`~grainshape.errors.ModelFileError`
  naming the file for anything truncated, corrupt, foreign or newer than this version.
* :func:`write_json` / :func:`json_text`: the one JSON writer (strict; NaN and infinities as
  ``null``; numpy values and paths converted), atomic.
* :func:`output_folder` (and :func:`result_folder` for library code): a whole output folder,
  transactional: the run writes into a hidden staging folder, the complete result replaces the
  destination in one rename (or nothing changes); ``manifest.json``, written last, records the
  kind of result; a folder of another kind is refused unless ``overwrite``.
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

__all__ = ["atomic_write", "save_archive", "load_archive", "archive_kind", "ensure_output_dir",
           "output_folder", "OutputFolder", "MANIFEST_NAME", "read_manifest", "json_text",
           "write_json", "destination_of", "result_folder"]

_MAGIC = "grainshape"


def _plain(obj):
    """``obj`` with numpy arrays / scalars as lists / Python numbers, paths as strings, tuples as
    lists and every non-finite float as None (recursively)."""
    if isinstance(obj, float | np.floating):
        x = float(obj)
        return x if np.isfinite(x) else None
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, str) or obj is None:
        return obj
    if isinstance(obj, Mapping):
        return {(k if isinstance(k, str) else str(_plain(k))): _plain(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")


def json_text(data, *, indent: int | None = 2) -> str:
    """Strict JSON text of ``data`` (see :func:`write_json`); no trailing newline."""
    return json.dumps(_plain(data), indent=indent, allow_nan=False)


def write_json(path: str | os.PathLike, data, *, indent: int | None = 2) -> Path:
    """Write ``data`` as strict JSON (UTF-8, one trailing newline), atomically.

    NaN and infinities become ``null``; numpy arrays and scalars become lists and numbers,
    tuples lists, paths strings, mapping keys strings. Anything else raises ``TypeError``.
    """
    text = json_text(data, indent=indent)
    with atomic_write(path, "w", encoding="utf-8") as handle:
        handle.write(text + "\n")
    return Path(path)


def ensure_output_dir(path: str | os.PathLike) -> Path:
    """Create ``path`` (and parents) if needed and check it is a writable folder."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(path, "the output path exists and is not a folder")
    _make_parents(path)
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


def _read_archive(path: Path, what: str, *, arrays: bool) -> tuple[dict, dict[str, np.ndarray]]:
    """``(header, arrays)`` of a file written by :func:`save_archive` (arrays only if asked);
    ``what`` names the expected file in the messages."""
    if not path.exists():
        if os.path.islink(path):
            raise ModelFileError(path, "is a broken symbolic link or a loop of links")
        raise ModelFileError(path, "no such file")
    if path.is_dir():
        raise ModelFileError(path, "is a folder, not a file")
    if not path.is_file():
        raise ModelFileError(path, "is not a regular file (a FIFO, device or socket)")
    if path.stat().st_size > 16 * 1024**3:
        raise ModelFileError(path, f"is {path.stat().st_size / 1024**3:.3g} GiB, far more than a "
                                   f"grainshape {what} file")
    try:
        # The handle is ours: np.load leaves its own file open when the zip is corrupt.
        with open(path, "rb") as handle, np.load(handle, allow_pickle=False) as data:
            files = set(data.files)
            if "__header__" not in files:
                raise ModelFileError(path, f"not a grainshape {what} file (no grainshape header)")
            header = json.loads(bytes(data["__header__"]).decode("utf-8"))
            out = {k[2:]: data[k] for k in files if k.startswith("a_")} if arrays else {}
    except ModelFileError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError,
            UnicodeDecodeError) as exc:
        if "object arrays" in str(exc).lower():  # never suggest unpickling an untrusted file
            raise ModelFileError(path, f"is not a grainshape {what} file: it holds Python objects "
                                       "(an object array), which grainshape never loads") from None
        if "pickle" in str(exc).lower():
            raise ModelFileError(path, f"cannot be read as a grainshape {what} file (not an .npz "
                                       "archive of arrays; grainshape never loads pickled Python "
                                       "objects)") from None
        raise ModelFileError(
            path, f"cannot be read as a grainshape {what} file (truncated or corrupt: {exc})"
        ) from exc
    if not isinstance(header, dict) or header.get("magic") != _MAGIC:
        raise ModelFileError(path, f"not a grainshape {what} file (foreign header)")
    return header, out


def archive_kind(path: str | os.PathLike, *, what: str = "archive") -> str:
    """The ``kind`` recorded in the header of a file written by :func:`save_archive`, read without
    its arrays ("shape-model", "grain-generator", "radial-dataset"...).

    Raises
    ------
    ModelFileError
        Missing, unreadable or corrupt file, or not a grainshape archive.
    """
    header, _ = _read_archive(Path(path), what, arrays=False)
    return str(header.get("kind"))


def load_archive(path: str | os.PathLike, *, kind: str, max_version: int,
                 finite: bool = False) -> tuple[dict[str, np.ndarray], dict, int]:
    """Read a file written by :func:`save_archive`; return ``(arrays, meta, format_version)``.

    ``finite=True`` also refuses NaN or infinite values in any float array, naming the array
    (model files, whose every number must be finite).

    Raises
    ------
    ModelFileError
        Missing, unreadable, truncated or corrupt file; not a grainshape file; a grainshape file of
        another ``kind``; or a ``format_version`` newer than ``max_version``.
    """
    path = Path(path)
    header, arrays = _read_archive(path, kind, arrays=True)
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
    if finite:
        for name in sorted(arrays):
            values = arrays[name]
            if values.dtype.kind in "fc" and not np.isfinite(values).all():
                n_nan = int(np.isnan(values).sum())
                n_inf = int(values.size - n_nan - np.isfinite(values).sum())
                raise ModelFileError(path, f"the {kind} array {name!r} holds {n_nan} NaN and "
                                           f"{n_inf} infinite values; the file is damaged")
    return arrays, dict(header.get("meta") or {}), version


# --------------------------------------------------------------------------------------------
# Transactional output folders

#: Name of the file written last into every result folder: the kind of result and its files.
MANIFEST_NAME = "manifest.json"
MANIFEST_FORMAT = 1
_STAGING = ".grainshape-staging-"
_OLD = ".grainshape-old-"
_LOCK = ".grainshape-lock"
#: Kinds of results of folders written before manifests existed, told by their config table.
_LEGACY_KINDS = {"analyze": "analysis", "generate": "generation", "validate": "validation",
                 "export": "export", "demo": "demo"}
_RENAME_EXCHANGE = 2  # linux/fs.h
_OVERWRITE = {"overwrite": None}  # the parameter the refusals name


class OutputFolder:
    """The folder a run writes into (:attr:`path`, hidden staging) and where it lands (:attr:`target`).

    Attributes
    ----------
    target : Path
        The destination folder the user named.
    path : Path
        The staging folder beside it, where every file of the run is written.
    kind : str
        Kind of result recorded in the manifest ("analysis", "generation", ...).
    notes : list of str
        Lines recorded in the manifest (e.g. a step that was skipped).
    """

    def __init__(self, target: Path, path: Path, kind: str):
        self.target = target
        self.path = path
        self.kind = kind
        self.notes: list[str] = []

    def final(self, path: str | os.PathLike) -> Path:
        """Where ``path`` (inside :attr:`path`) is once the result is in place."""
        p = Path(path)
        try:
            return self.target / p.relative_to(self.path)
        except ValueError:
            return p

    def shown(self, text: str) -> str:
        """``text`` with the staging folder replaced by the destination (for messages)."""
        return str(text).replace(os.fspath(self.path), os.fspath(self.target))

    def __fspath__(self) -> str:
        return os.fspath(self.path)


def destination_of(path: str | os.PathLike) -> str:
    """``path`` with a staging folder of :func:`output_folder` in it replaced by its destination.

    For text that is written into a result and names the result's own folder (a report's
    settings), so that it names where the result lands, not where it was staged.
    """
    parts = Path(path).parts
    out = []
    for part in parts:
        if part.startswith(".") and _STAGING in part:
            part = part[1:part.index(_STAGING)]
        out.append(part)
    return os.fspath(Path(*out)) if out else os.fspath(path)


def read_manifest(folder: str | os.PathLike) -> dict | None:
    """The manifest of a result folder; ``None`` without one; ``{"kind": None}`` if unreadable."""
    path = Path(folder) / MANIFEST_NAME
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {"kind": None}
    return data if isinstance(data, dict) else {"kind": None}


def _result_kind(folder: Path) -> str | None:
    """Kind of the grainshape result in ``folder`` (manifest, else the config of an older run)."""
    manifest = read_manifest(folder)
    if manifest is not None:
        kind = manifest.get("kind")
        return kind if isinstance(kind, str) else "unknown"
    config = folder / "grainshape-config.toml"
    if config.is_file():
        import tomllib

        try:
            tables = tomllib.loads(config.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return "unknown"
        for section in tables:
            if section in _LEGACY_KINDS:
                return _LEGACY_KINDS[section]
        return "unknown"
    return None


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back around a few renames; one that arrives meanwhile is acted on
    at the end (its previous handler is called, or its default action taken).

    The handlers are swapped for a recorder during the window. A thread mask
    (``pthread_sigmask``) would not do: it holds a signal back from the main thread only, and
    the kernel then hands a signal sent to the process to another thread (OpenBLAS', numba's),
    whose C handler trips Python's flag, so that the Python handler still runs inside the
    window.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def record(signum, frame):  # noqa: ARG001 - signal handler signature
        caught.append(signum)

    previous = {sig: signal.signal(sig, record) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for sig in dict.fromkeys(caught):
            handler = previous[sig]
            if callable(handler):
                handler(sig, None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(sig)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2 RENAME_EXCHANGE); False if not available."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd = -100
    result = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE)
    if result == 0:
        return True
    err = ctypes.get_errno()
    if err in (22, 38, 95):  # EINVAL, ENOSYS, EOPNOTSUPP: the file system cannot exchange
        return False
    raise OSError(err, os.strerror(err), os.fspath(b))


def _remove_tree(path: Path) -> None:
    import shutil

    with _signals_deferred():
        shutil.rmtree(path, ignore_errors=True)


class _Lock:
    """An exclusive advisory lock (flock) on a hidden file beside the destination folder."""

    def __init__(self, target: Path):
        import fcntl

        self.path = target.parent / f".{target.name}{_LOCK}"
        for _ in range(10):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
            except OSError as exc:
                raise OutputError(target, f"cannot write beside this folder "
                                          f"({exc.strerror or exc})") from exc
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                try:
                    pid = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
                finally:
                    os.close(fd)
                raise OutputError(target, f"another grainshape run (process {pid or '?'}) is "
                                          "writing this folder; wait for it to end or choose "
                                          "another folder") from None
            try:  # the file we locked must still be the one at the path (not unlinked meanwhile)
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
                self.fd = fd
                return
            os.close(fd)
        raise OutputError(target, "cannot lock the folder (its lock file keeps changing)")

    def release(self) -> None:
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        os.close(self.fd)


def _inside(path: str, folder: Path) -> bool:
    real = os.path.realpath(path)
    base = os.path.realpath(folder)
    return real == base or real.startswith(base.rstrip(os.sep) + os.sep)


def _check_destination(target: Path, kind: str, overwrite: bool, inputs) -> None:
    if target.exists() and not target.is_dir():
        raise OutputError(target, "the output path exists and is not a folder")
    if _inside(os.getcwd(), target):
        raise OutputError(target, "the output folder is the current folder or holds it; "
                                  "choose a new folder for the result")
    import glob

    for item in inputs:
        text = os.fspath(item)
        for candidate in (glob.glob(text, recursive=True) if glob.has_magic(text) else [text]):
            if os.path.exists(candidate) and _inside(candidate, target):
                raise OutputError(target, f"the output folder holds the input {text}, which the "
                                          "new result would replace; choose another folder")
    if not target.is_dir():
        return
    if os.path.ismount(target):
        raise OutputError(target, "is a mount point, which cannot be replaced; write the result "
                                  "into a folder inside it")
    try:
        entries = [e for e in os.listdir(target)]
    except OSError as exc:
        raise OutputError(target, f"cannot list the output folder ({exc.strerror or exc})") from exc
    if not entries:
        return
    found = _result_kind(target)
    if found == kind or overwrite:
        return
    if found is None:
        raise OutputError(target, f"holds {len(entries)} file(s) that are not a grainshape result "
                                  f"(no {MANIFEST_NAME}); choose a new or empty folder, or "
                                  "`overwrite` to replace its content", mentions=_OVERWRITE)
    raise OutputError(target, f"holds a grainshape {found} result, not a {kind}; choose another "
                              "folder, or `overwrite` to replace it", mentions=_OVERWRITE)


def _clean_leftovers(target: Path) -> None:
    """Staging and old folders of this destination left by runs that were killed (SIGKILL...)."""
    prefixes = (f".{target.name}{_STAGING}", f".{target.name}{_OLD}")
    with contextlib.suppress(OSError):
        for entry in os.scandir(target.parent):
            if entry.name.startswith(prefixes) and entry.is_dir(follow_symlinks=False):
                _remove_tree(Path(entry.path))


def _write_manifest(out: OutputFolder) -> None:
    from ._version import __version__

    files = sorted(os.path.relpath(os.path.join(root, name), out.path)
                   for root, _, names in os.walk(out.path) for name in names)
    data = {"grainshape_manifest": MANIFEST_FORMAT, "kind": out.kind,
            "grainshape_version": __version__, "notes": list(out.notes), "files": files}
    write_json(out.path / MANIFEST_NAME, data)


def _commit(stage: Path, target: Path) -> None:
    """Put the complete result ``stage`` in place of ``target`` (renames, signals held)."""
    old = None
    try:
        with _signals_deferred():
            if target.is_dir():
                os.chmod(stage, os.stat(target).st_mode & 0o7777)
                if _exchange(stage, target):
                    old = stage  # the previous result, now under the staging name
                else:
                    old = Path(tempfile.mkdtemp(prefix=f".{target.name}{_OLD}", dir=target.parent))
                    os.rename(target, old / "previous")
                    os.rename(stage, target)
            else:
                os.chmod(stage, 0o777 & ~_umask())
                os.rename(stage, target)
    except OSError as exc:
        raise OutputError(target, f"cannot put the result in place ({exc.strerror or exc})") from exc
    if old is not None:
        _remove_tree(old)


def _make_parents(folder: Path) -> list[Path]:
    """Create ``folder`` and missing parents; return those created (deepest last)."""
    missing = []
    p = folder
    while not p.exists():
        missing.append(p)
        if p.parent == p:
            break
        p = p.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(folder, f"cannot create the output folder ({exc.strerror or exc})") from exc
    if not folder.is_dir():
        raise OutputError(folder, "the output path exists and is not a folder")
    return missing[::-1]


@contextlib.contextmanager
def output_folder(path: str | os.PathLike, kind: str, *, overwrite: bool = False,
                  inputs=()) -> Iterator[OutputFolder]:
    """Write a whole result folder transactionally: the complete new result, or nothing changed.

    The body writes into ``out.path``, a hidden staging folder created beside ``path`` (same file
    system). On success a ``manifest.json`` (kind, version, notes, file list) is written last and
    the staging folder replaces ``path`` with one atomic rename exchange (two renames where the
    file system cannot exchange), SIGINT and SIGTERM held for those few system calls; the
    previous content is then deleted. On any exception (including KeyboardInterrupt and the
    CLI's SIGTERM) the staging folder is deleted and ``path`` is left exactly as it was. Parent
    folders created for ``path`` are removed again on failure.

    Rules, checked before anything is written:

    * an existing folder holding a result of the same ``kind`` is replaced whole: no file of the
      previous run is left beside the new ones;
    * a folder holding another kind of result, or files that are no grainshape result, is refused
      unless ``overwrite``; an empty folder is used;
    * a folder holding one of ``inputs`` (files the run reads), the current folder or a mount point
      is refused;
    * one run at a time per folder: a second run into it while the first is writing is refused
      (an ``flock`` on a hidden lock file beside the folder, released on exit);
    * staging folders left by a killed run are deleted by the next run into the same folder.

    Raises
    ------
    OutputError
        Any of the refusals above, or the result cannot be written or put in place.
    """
    target = Path(os.path.abspath(os.fspath(path)))
    if target.is_symlink() and target.is_dir():
        target = Path(os.path.realpath(target))
    if target.parent == target:
        raise OutputError(target, "cannot replace the root folder; choose a folder inside it")
    created = _make_parents(target.parent)
    lock = None
    try:
        lock = _Lock(target)
        _check_destination(target, kind, overwrite, inputs)
        _clean_leftovers(target)
        try:
            stage = Path(tempfile.mkdtemp(prefix=f".{target.name}{_STAGING}", dir=target.parent))
        except OSError as exc:
            raise OutputError(target, f"cannot write beside this folder "
                                      f"({exc.strerror or exc})") from exc
        out = OutputFolder(target, stage, kind)
        try:
            yield out
            _write_manifest(out)
            _commit(stage, target)
        except BaseException:
            if stage.exists():
                _remove_tree(stage)
            raise
    except BaseException:
        if lock is not None:
            lock.release()
            lock = None
        for folder in reversed(created):
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    finally:
        if lock is not None:
            lock.release()


@contextlib.contextmanager
def result_folder(path: str | os.PathLike, kind: str, *, transactional: bool = True) -> Iterator[Path]:
    """The folder a library function writes a whole result into: the staging folder of
    :func:`output_folder` (the complete result or nothing), or with ``transactional=False``
    ``path`` itself, for a caller already inside one (the command line wraps every command)."""
    if transactional:
        with output_folder(path, kind) as out:
            yield out.path
    else:
        yield ensure_output_dir(path)
