"""Safe file I/O: files are written whole or not at all, and read without unpickling."""

from __future__ import annotations

import os
import tempfile
import zipfile
import zlib
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path
from typing import IO

import numpy as np

from ioda.core.errors import IODAError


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


def read_npz(path: str | os.PathLike, what: str) -> dict[str, np.ndarray]:
    """All arrays of an ``.npz`` file; object (pickled) arrays and corrupt files are refused.

    ``what`` names the kind of file in error messages (``"history"``, ``"Deep SVDD"``).
    """
    path = Path(path)
    if not path.is_file():
        raise IODAError(f"no {what} file at {str(path)!r}")
    try:
        with np.load(path, allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    except _READ_ERRORS as exc:
        raise IODAError(f"{path.name} is not a readable {what} file: {exc}") from exc
