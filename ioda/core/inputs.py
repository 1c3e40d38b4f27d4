"""Loading a task's input files: a missing file names the command that creates it."""

from __future__ import annotations

from pathlib import Path

from ioda.core.history import History
from ioda.core.validation import IODAError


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
    if not isinstance(rollouts, int) or rollouts < 1:
        raise IODAError(f"task.history_rollouts={rollouts!r} must be a positive integer or null")
    return history.first_episodes(rollouts)
