"""Loading a task's input files: a missing file names the command that creates it."""

from __future__ import annotations

from pathlib import Path

from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.validation import check_int


def require_file(value: str | None, default: Path, what: str, command: str) -> Path:
    """The path ``value`` (or ``default`` when unset); an error naming ``command`` if absent."""
    path = Path(value) if value else default
    if not path.is_file():
        raise IODAError(f"no {what} at {str(path)!r}; create it with: {command}")
    return path


def load_history(value: str | None, default: Path, command: str, rollouts: int | None) -> History:
    """The history at ``value`` (or ``default``), limited to its first ``rollouts`` episodes."""
    history = History.load(require_file(value, default, "history", command))
    if rollouts is None:
        return history
    return history.first_episodes(check_int("task.history_rollouts (or null)", rollouts, low=1))
