"""A live session's growing D: each recorded episode extends the step for the next trial.

With ``grow=true`` (free play) or ``study.grow: true`` (a study) the session's IODA step
is its own ([own_step][ioda.bench.growing.own_step]) and every episode the person drives
is added to its D as soon as it ends ([IODA.extend][ioda.core.step.IODA.extend] in the
background): the refit or index rebuild runs while the app saves the episode's files and
asks the questions, and the next trial waits only for what is not done yet
([ready][ioda.play.grow.GrowingStep.ready]). Each trial's row records ``history_size``
(the ``|D|`` it ran with) and ``grow_wait_ms`` (how long it waited for the last extend).
"""

from __future__ import annotations

import logging
import time
from typing import Any

from ioda.bench.growing import grow
from ioda.core.episode import Episode
from ioda.core.history import History
from ioda.core.step import IODA

log = logging.getLogger("ioda.play")


class GrowingStep:
    """An IODA step whose D grows by the episodes it is given.

    Args:
        step: the session's own step (nobody else extends it).

    Attributes:
        step: the step; its ``history`` is the D of the next trial once
            [ready][ioda.play.grow.GrowingStep.ready] returned.
        added: episodes added so far.
        waited: seconds the last [ready][ioda.play.grow.GrowingStep.ready] waited.
    """

    def __init__(self, step: IODA):
        self.step = step
        self.added = 0
        self.waited = 0.0

    def add(self, record: Episode) -> None:
        """Start adding ``record`` to D in the background (an episode without a step adds nothing)."""
        if grow(self.step, record, background=True):
            self.added += 1

    def add_history(self, history: History) -> None:
        """Add the episodes of ``history`` (a resumed participant's) under fresh ids; waits."""
        like = self.step.history  # the fields D records (driven.npz records them all)
        self.step.extend(History(history.states, history.episode_ids,
                                 history.next_states if like.next_states is not None else None,
                                 history.actions if like.actions is not None else None),
                         background=False)
        self.added += history.n_episodes

    def ready(self) -> float:
        """Wait until every extend so far is done; the seconds waited (also ``waited``)."""
        t0 = time.perf_counter()
        self.step.wait()
        self.waited = time.perf_counter() - t0
        if self.waited > 0.05:
            log.info("waited %.2f s for D to take in the last episode", self.waited)
        return self.waited

    def columns(self) -> dict[str, Any]:
        """The trial's columns: ``history_size`` (``|D|`` now) and ``grow_wait_ms``."""
        return {"history_size": len(self.step.history), "grow_wait_ms": self.waited * 1e3}
