"""The belief server's state file (docs/reliability.md "State file"): versioned, fingerprinted,
checksummed, written atomically.

A state file is a numpy ``.npz`` archive of named arrays plus four header entries: ``format``
(:data:`FORMAT`), ``version`` (:data:`VERSION`), ``fingerprint`` (of the scenario's model, see
``search_planner.model.fingerprint``) and ``checksum`` (SHA-256 of every other entry). Reading
checks all four and raises :class:`StateFileError` naming the path and the reason; it never
changes the file. Writing goes to a temporary file in the same directory, is fsynced, renamed over
the old file, and the directory is fsynced, so a crash leaves either the old or the new state.
"""

from __future__ import annotations

import fcntl
import hashlib
import os
import re
import tempfile
import threading
import time
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

FORMAT = "search_planner belief state"
VERSION = 2  # 1: the unversioned files of earlier releases (refused)
_HEADER = ("format", "version", "fingerprint", "checksum")
# the entries of a version-1 file (no header): the evidence, two counters and the grid's shape
_VERSION_1 = frozenset({"log_lik_z", "log_lik_y", "applied", "dropped", "shape"})


class StateFileError(ValueError):
    """A state file that cannot be used; the message names the path and the reason."""


def array_digest(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 (hex) of named arrays: name, dtype, shape and little-endian bytes of each, by name."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.asarray(arrays[name])
        if a.dtype.byteorder == ">":
            a = a.astype(a.dtype.newbyteorder("<"))
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def write_state(path: str | Path, fingerprint: str, arrays: dict[str, np.ndarray], file_format: str | None = None,
                version: int | None = None) -> None:
    """Write ``arrays`` atomically and durably (temp file, fsync, rename, fsync of the directory),
    under the header ``file_format`` and ``version`` (None: the belief server's)."""
    path, file_format, version = Path(path), file_format or FORMAT, VERSION if version is None else version
    clash = set(arrays) & set(_HEADER)
    if clash:
        raise ValueError(f"reserved state entries {sorted(clash)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    entries = {name: np.asarray(a) for name, a in arrays.items()}
    header = {"format": np.array(file_format), "version": np.array(version, dtype=np.int64),
              "fingerprint": np.array(fingerprint), "checksum": np.array(array_digest(entries))}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **header, **entries)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    fsync_directory(path.parent)


def fsync_directory(directory: Path) -> None:
    """Make a rename in ``directory`` durable."""
    fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def read_state(path: str | Path, fingerprint: str, file_format: str | None = None,
               version: int | None = None) -> dict[str, np.ndarray]:
    """The arrays of a state file written by :func:`write_state` for the model ``fingerprint``;
    :class:`StateFileError` if it is unreadable, truncated, corrupt, of another ``file_format`` or
    ``version`` (None: the belief server's), or of another scenario's model."""
    file_format, expected = file_format or FORMAT, VERSION if version is None else version
    path, kind = Path(path), file_format.removeprefix("search_planner ")

    def fail(reason: str) -> StateFileError:
        return StateFileError(f"state file {path}: {reason}")

    try:
        with open(path, "rb") as f:
            magic = f.read(4)
        if magic != b"PK\x03\x04":
            raise fail("unreadable or truncated (" + ("empty file" if not magic else "not a numpy .npz archive") + ")")
        with np.load(path, allow_pickle=False) as data:
            contents = {name: data[name] for name in data.files}
    except (FileNotFoundError, StateFileError):
        raise
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise fail(f"unreadable or truncated ({type(exc).__name__}: {exc})") from exc
    missing = [k for k in _HEADER if k not in contents]
    if "format" in missing and set(contents) == _VERSION_1 and file_format == FORMAT:
        raise fail(f"format version 1 (the unversioned file of an earlier release); this release reads "
                   f"version {expected}")
    if "format" in missing or str(contents.get("format")) != file_format:
        raise fail(f"not a {kind} file (format {contents.get('format', 'missing')!s:.60})")
    if "version" in missing:
        raise fail(f"format version 1 (unversioned); this release reads version {expected}")
    entry = contents["version"]
    if entry.shape != () or not np.issubdtype(entry.dtype, np.integer):
        raise fail(f"not a {kind} file (version {entry!s:.40})")
    version = int(entry)
    if version != expected:
        raise fail(f"format version {version}; this release reads version {expected}")
    if missing:
        raise fail(f"header entries missing: {', '.join(missing)}")
    body = {k: v for k, v in contents.items() if k not in _HEADER}
    if array_digest(body) != str(contents["checksum"]):
        raise fail("checksum mismatch: the file is corrupt")
    if str(contents["fingerprint"]) != fingerprint:
        raise fail(f"written for another scenario model (fingerprint {str(contents['fingerprint'])[:12]}…, "
                   f"this scenario's is {fingerprint[:12]}…)")
    return body


def leftover_writes(path: str | Path) -> list[Path]:
    """Temporary files of writes of ``path`` cut short by a crash: regular files named exactly as
    :func:`write_state` names them (``.<name>.<8 mkstemp characters>.tmp``), so another state file's
    (``<name>.x``, ``s[1]`` against ``s1``) never matches."""
    path = Path(path)
    shape = re.compile(rf"\.{re.escape(path.name)}\.[A-Za-z0-9_]{{8}}\.tmp")
    return [p for p in path.parent.iterdir() if shape.fullmatch(p.name) and p.is_file() and not p.is_symlink()]


def back_up(path: str | Path) -> Path | None:
    """Rename an existing state file out of the way (``<name>.<UTC time>.bak``); its new path, or
    None if there was none. Never overwrites an earlier backup."""
    path = Path(path)
    if not path.exists():
        return None
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    for n in range(1000):
        backup = path.with_name(f"{path.name}.{stamp}{f'.{n}' if n else ''}.bak")
        if not backup.exists():
            os.rename(path, backup)
            fsync_directory(path.parent)
            return backup
    raise StateFileError(f"state file {path}: no free backup name")


class StateLock:
    """An exclusive lock on ``<state file>.lock``: one belief server per state file. The kernel
    releases it when the process dies, SIGKILL included. A lock that cannot be created or is held
    by another process raises :class:`StateFileError`."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(f"{path}.lock")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:  # a parent that is a file, a read-only or virtual file system, no permission
            where = f": {exc.filename}" if exc.filename else ""
            raise StateFileError(f"state file {path}: cannot create its lock {self.path} "
                                 f"({exc.strerror or exc}{where})") from None
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self._fd)
            raise StateFileError(f"state file {path}: in use by another process (lock {self.path})") from None

    def release(self) -> None:
        if self._fd >= 0:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = -1


class BackgroundWriter:
    """Writes the latest submitted snapshot with :func:`write_state` on its own thread, so a slow
    fsync never holds up the caller; snapshots submitted while a write is under way are coalesced
    (only the newest is written). Every written file is a complete, consistent snapshot."""

    def __init__(self, path: str | Path, fingerprint: str, on_error: Callable[[Exception], None],
                 file_format: str | None = None, version: int | None = None) -> None:
        self.path, self.fingerprint, self.on_error = Path(path), fingerprint, on_error
        self.header = {k: v for k, v in (("file_format", file_format), ("version", version)) if v is not None}
        self.submitted = self.written = 0
        self._pending: dict[str, np.ndarray] | None = None
        self._cond = threading.Condition()
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="state-writer", daemon=True)
        self._thread.start()

    def submit(self, arrays: dict[str, np.ndarray]) -> None:
        """Queue ``arrays`` (which the caller must not modify afterwards) to be written."""
        with self._cond:
            self._pending = arrays
            self.submitted += 1
            self._cond.notify_all()

    @property
    def idle(self) -> bool:
        """Nothing pending and no write under way."""
        with self._cond:
            return self._pending is None and self.written >= self.submitted

    def flush(self, timeout: float = 10.0) -> bool:
        """Wait until everything submitted so far is on disk (True) or ``timeout`` passes."""
        with self._cond:
            target = self.submitted
            return self._cond.wait_for(lambda: self.written >= target, timeout)

    def close(self, timeout: float = 10.0) -> None:
        """Write what is pending, then stop the thread."""
        self.flush(timeout)
        with self._cond:
            self._closed = True
            self._cond.notify_all()
        self._thread.join(timeout)

    def _run(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._pending is not None or self._closed)
                if self._pending is None:
                    return
                arrays, self._pending, number = self._pending, None, self.submitted
            try:
                write_state(self.path, self.fingerprint, arrays, **self.header)
            except Exception as exc:  # reported, and the next snapshot is tried again
                self.on_error(exc)
            with self._cond:
                self.written = number
                self._cond.notify_all()
