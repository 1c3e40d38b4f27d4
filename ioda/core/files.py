"""Safe file I/O: files are written whole or not at all, read without unpickling and
within bounds, and a folder written by one process at a time."""

from __future__ import annotations

import json
import logging
import math
import os
import socket
import tempfile
import time
import zipfile
import zlib
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

from ioda.core.errors import IODAError

log = logging.getLogger("ioda.files")
JSON_LIMIT = 64 * 2**20
"""The largest JSON document read (bytes): a job's summary or error is a few KiB."""
NPZ_LIMIT = 2 * 2**30
"""The most bytes the arrays of one ``.npz`` may declare; more is refused before allocating."""
LOCK_NAME = ".ioda.lock"

def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_READ_ERRORS = (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile, zlib.error)


@contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path beside ``path``; it replaces ``path`` only if the block succeeds."""
    path = Path(path)
    if path.is_dir():
        raise IODAError(f"cannot write {str(path)!r}: it is a directory; give a file path")
    path.parent.mkdir(parents=True, exist_ok=True)
    # The temporary name keeps the suffix, for writers that insist on one (SB3's ``.zip``).
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}")
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file ordinary permissions
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


def atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], object]) -> Path:
    """Call ``write(file)`` on a temporary file, then move it to ``path`` in one step."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        write(f)
    return Path(path)


def save_figure(fig, path: str | os.PathLike, dpi: int = 110) -> Path:
    """Write a matplotlib figure to ``path`` as a PNG, whole or not at all.

    Draw on a ``matplotlib.figure.Figure`` (no backend is chosen, nothing to close); a
    figure made by ``pyplot`` is closed after, so pyplot's list of figures does not grow.
    """
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, dpi=dpi, format="png")
    finally:
        if getattr(fig.canvas, "manager", None) is not None:  # a pyplot figure
            import matplotlib.pyplot as plt

            plt.close(fig)
    return Path(path)


def read_npz(path: str | os.PathLike, what: str, limit: int = NPZ_LIMIT) -> dict[str, np.ndarray]:
    """All arrays of an ``.npz`` file; object (pickled) arrays and corrupt files are refused.

    Each array's header is checked against the bytes its member really holds, and their
    total against ``limit``, before any array is allocated: a header declaring 8 GB in a
    file of a few MB is refused, not allocated. ``what`` names the kind of file in error
    messages (``"history"``, ``"Deep SVDD"``).
    """
    path = Path(path)
    if not path.is_file():
        raise IODAError(f"no {what} file at {str(path)!r}")
    try:
        check_npz(path, limit)
        with np.load(path, allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    except _READ_ERRORS as exc:
        raise IODAError(f"{path.name} is not a readable {what} file: {exc}") from exc


def check_npy(path: str | os.PathLike, limit: int = NPZ_LIMIT) -> None:
    """Refuse an ``.npy`` whose header declares more bytes than the file holds, or than ``limit``.

    Raises:
        ValueError, OSError: naming what the header declares.
    """
    with open(path, "rb") as f:
        shape, dtype, offset = _npy_header(f)
        size = os.fstat(f.fileno()).st_size
    declared = math.prod(shape) * dtype.itemsize
    if not dtype.hasobject and (declared != size - offset or declared > limit):
        raise ValueError(f"its header declares shape {shape} of {dtype} ({declared} bytes) but "
                         f"the file holds {size - offset} (at most {limit} are read)")


def _npy_header(f) -> tuple[tuple[int, ...], np.dtype, int]:
    fmt = np.lib.format
    version = fmt.read_magic(f)
    if version == (1, 0):
        shape, _, dtype = fmt.read_array_header_1_0(f, max_header_size=10_000)
    elif version == (2, 0):
        shape, _, dtype = fmt.read_array_header_2_0(f, max_header_size=10_000)
    else:  # 3.0: 2.0 with a UTF-8 header
        shape, _, dtype = fmt._read_array_header(f, version, max_header_size=10_000)
    return shape, dtype, f.tell()


def check_npz(path: str | os.PathLike, limit: int = NPZ_LIMIT) -> None:
    """Refuse an ``.npz`` whose array headers declare more than their members hold, or
    more than ``limit`` bytes in all; reads the headers only.

    Raises:
        ValueError, OSError, zipfile.BadZipFile: naming the array and what it declares.
    """
    total = 0
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            if not info.filename.endswith(".npy"):
                continue
            with archive.open(info) as member:
                shape, dtype, offset = _npy_header(member)
            declared = math.prod(shape) * dtype.itemsize
            if declared != info.file_size - offset and not dtype.hasobject:
                raise ValueError(f"array {info.filename!r} declares shape {shape} of {dtype} "
                                 f"({declared} bytes) but its member holds {info.file_size - offset}")
            total += declared
            if total > limit:
                raise ValueError(f"its arrays declare more than {limit} bytes; refused")


def read_json(path: str | os.PathLike, limit: int = JSON_LIMIT) -> Any:
    """A JSON document of at most ``limit`` bytes, with finite numbers only.

    Raises:
        ValueError: too large, nested too deep, a number out of range (``1e400``,
            ``NaN``), or not JSON; the message says which.
        OSError: the file cannot be read.
    """
    with open(path, "rb") as f:
        raw = f.read(limit + 1)
    if len(raw) > limit:
        raise ValueError(f"over {limit} bytes")
    try:
        return json.loads(raw, parse_float=_finite, parse_constant=_no_constant)
    except RecursionError:
        raise ValueError("nested too deep") from None


def _finite(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"the number {text[:40]} is out of range")
    return value


def _no_constant(text: str) -> None:
    raise ValueError(f"{text} is not a number JSON allows")


class FolderLocked(IODAError):
    """A folder another live process is writing; ``holder`` is its lock's record."""

    def __init__(self, folder: Path, holder: dict[str, Any]):
        super().__init__(
            f"{str(folder)!r} is being written by process {holder.get('pid')} on "
            f"{holder.get('host')!r} since {holder.get('started')} (its lock: {LOCK_NAME}); "
            "wait for it, or write into another folder. If no such process runs, remove the lock")
        self.holder = holder


@contextmanager
def folder_lock(folder: str | os.PathLike):
    """Hold ``folder/.ioda.lock`` (naming this process, host and start) while the block runs.

    A lock left by a process that is gone (same host, pid not running) is taken over
    with a warning.

    Raises:
        FolderLocked: a live process (or one on another host) holds the lock.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    mine = {"pid": os.getpid(), "host": socket.gethostname(),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "token": os.urandom(8).hex()}
    for _ in range(3):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            holder = _holder(path)
            if holder is None or not _gone(holder):
                raise FolderLocked(folder, holder or {"pid": "?", "host": "?", "started": "?"}) from None
            log.warning("taking over the lock of %s left by process %s, which is gone", folder,
                        holder.get("pid"))
            path.unlink(missing_ok=True)
            continue
        with os.fdopen(fd, "w") as f:
            json.dump(mine, f)
        break
    else:
        raise FolderLocked(folder, _holder(path) or {})
    try:
        yield mine
    finally:
        if _holder(path) == mine:
            path.unlink(missing_ok=True)


def _holder(path: Path) -> dict[str, Any] | None:
    try:
        holder = read_json(path, limit=4096)
    except (OSError, ValueError):
        return None  # being written this instant, or not a lock of ours
    return holder if isinstance(holder, dict) else None


def _gone(holder: dict[str, Any]) -> bool:
    """Whether the process that holds a lock is known to be gone (same host, not running)."""
    pid = holder.get("pid")
    if holder.get("host") != socket.gethostname() or not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False
