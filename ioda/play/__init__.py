"""Play it yourself: a person drives the user's axes live, in a window, at the task's control rate.

``ioda-play`` ([ioda.play.app][]) composes the same config groups as ``ioda-bench`` (task,
condition, detector, metric, search) plus an input ``device`` and a task ``view``. A live
episode is the ordinary loop, [ioda.run_episode][], with a [ioda.play.live.LiveUser][]
whose ``act`` waits for the next control tick and reads the device; it is written in the
same job format as a simulated run ([ioda.play.recording][]). ``+study=...`` runs one
participant through a protocol ([ioda.play.study][]).

pygame is imported only by the modules of this package, never by ``import ioda``.
"""

import os

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # before any submodule imports pygame
