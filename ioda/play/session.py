"""One live session: the task's setup, the window, the device and the IODA steps, built once.

Built from an ``ioda-play`` config by the [Run][ioda.bench.run.Run] ``ioda-bench`` builds
(the same task setup, user factory, IODA steps, controllers and trials), then used for
every screen of the session: free-play episodes, and a study's practice, familiarization
replays, conditions and messages.
"""

from __future__ import annotations

import logging
import os
import time
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from ioda.bench.run import Run
from ioda.core.controller import Controller
from ioda.core.episode import Episode, User
from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.partition import Partition
from ioda.core.step import IODA
from ioda.core.task import TaskSetup, Trial
from ioda.play.live import Finish, LiveUser, Pacing, Painter, Quit, StampedEnv, drive
from ioda.play.views import View
from ioda.play.window import ACCENT, DIM, Window

log = logging.getLogger("ioda.play")
PRACTICE_TRIALS = 10_000  # practice uses trials from here on, apart from the conditions' (seed, p)


def pacing(cfg: DictConfig, env) -> Pacing:
    """The session's [Pacing][ioda.play.live.Pacing]: ``window.rate_hz`` or the env's own rate."""
    w = cfg.window
    rate = w.rate_hz or env.unwrapped.metadata.get("render_fps")
    if not rate:
        raise IODAError(f"{type(env.unwrapped).__name__} declares no metadata['render_fps']; "
                        "set window.rate_hz to the task's control rate")
    every = 0 if not w.video else max(1, round(float(rate) / float(w.video_fps)))
    return Pacing(rate_hz=float(rate), realtime=bool(w.realtime), scene_every=int(w.scene_every),
                  max_skip=int(w.max_skip), video_every=every, video_scale=float(w.video_scale))


class Session:
    """Everything the screens of one ``ioda-play`` run share.

    Args:
        cfg: the composed ``ioda-play`` config.
    """

    def __init__(self, cfg: DictConfig):
        from hydra.utils import instantiate

        self.cfg = cfg
        self.run = Run(cfg)
        self.task, self.setup = self.run.task, self.run.setup
        self.view: View = instantiate(cfg.view) if cfg.get("view") is not None else View()
        self.view.prepare(self.setup.env)
        self.pacing = pacing(cfg, self.setup.env)
        self.device = instantiate(cfg.device)
        w = cfg.window
        self.window = Window(self.device, tuple(w.size), int(w.panel), f"ioda-play: {cfg.task.name}",
                             int(w.font_size))
        self.painter = Painter(self.window, self.view, self.setup.env, str(w.overlay))
        if os.environ.get("MUJOCO_GL") == "egl" and self.window.driver not in ("dummy", "offscreen"):
            log.warning("MUJOCO_GL=egl with a %s window: Mesa's EGL and an X11 window in one process "
                        "fail with EGL_BAD_ACCESS; if MuJoCo's picture fails, use MUJOCO_GL=glfw",
                        self.window.driver)

    @property
    def video_fps(self) -> float:
        """Frames per second of the recorded videos (one frame every ``video_every`` steps)."""
        return self.pacing.rate_hz / max(self.pacing.video_every, 1)

    # -- the parts of a run ------------------------------------------------------------

    def step(self, history: History | None = None) -> IODA:
        """The IODA step the config names, fitted on ``history`` (default: the task's D)."""
        return self.run.step(history)

    def controller(self, condition: str, history: History | None = None) -> Controller:
        """The controller of ``condition`` (IODA fitted on ``history`` under ``ioda``)."""
        return self.run.controller(condition, history)

    def trial(self, episode: int, setup: TaskSetup | None = None) -> Trial:
        """The task's trial ``episode`` under the config's seed: the same one ioda-bench runs."""
        return self.run.trial(episode, setup)

    # -- screens -----------------------------------------------------------------------

    def play(self, trial: Trial, condition: str, label: str, lines: list[str] | None = None,
             history: History | None = None, step: IODA | None = None) -> tuple[Episode, LiveUser]:
        """One live episode of ``trial`` under ``condition``; the record and the live user.

        Under ``ioda`` the step is ``step`` when given (a growing one), else the one fitted
        on ``history`` (default: the task's D).
        """
        stamped = StampedEnv(self.setup.env)
        controller = (self.setup.controller(condition, ioda=step)
                      if step is not None and condition == "ioda" else self.controller(condition, history))
        env = self.run.env(controller, stamped)
        self.device.bind(len(self.setup.partition.user_axes))
        live = LiveUser(trial.user, self.window, self.painter, stamped, self.pacing, trial, label,
                        lines, self.setup.max_steps)
        record = drive(env, live, self.setup.max_steps, trial, self.setup.expectation)
        self.hold(label)
        log.info("%s: %s, %s", label, record.end, live.stats.line())
        return record, live

    def hold(self, label: str) -> None:
        """Keep the last frame up for ``window.end_pause_s`` (real time only)."""
        if not self.pacing.realtime or not self.cfg.window.end_pause_s:
            return
        until = time.perf_counter() + float(self.cfg.window.end_pause_s)
        self.window.start(f"{label}/end")
        while time.perf_counter() < until:
            self.window.tick(min(until, time.perf_counter() + 1 / 30))

    def practice(self, seconds: float, axes: str = "all", overrides: dict[str, Any] | None = None,
                 participant: int = 0, lines: list[str] | None = None) -> dict[str, Any]:
        """Free control for up to ``seconds`` (``return`` ends it early); what was practised.

        ``axes="all"``: the person drives every action axis (the user's first, then the
        robot's) and the policy none; ``"user"``: only the user's axes, the policy the rest
        (condition ``rl``). ``overrides`` change the task's config for practice only
        (the paper practised with an empty cup: ``{n_beads: 0}``).
        """
        if axes not in ("all", "user"):
            raise IODAError(f"practice axes={axes!r} is unknown; use 'all' or 'user'")
        setup, painter = self.setup, self.painter
        if overrides:
            task_cfg = self.cfg.task.copy()
            try:
                task_cfg = OmegaConf.merge(task_cfg, overrides)
            except OmegaConfBaseException as exc:
                raise IODAError(f"practice task overrides {dict(overrides)} do not fit task "
                                f"{self.cfg.task.name}'s config: {exc}") from exc
            setup = self.task.setup(task_cfg)
            self.view.prepare(setup.env)
            painter = Painter(self.window, self.view, setup.env, self.painter.overlay)
        part = setup.partition
        if axes == "all":
            part = Partition(user_axes=[*part.user_axes, *part.robot_axes], action_dim=part.action_dim)
        stamped = StampedEnv(setup.env)
        env = self.run.env(self.run.controller("rl", setup=setup, partition=part), stamped)
        self.device.bind(len(part.user_axes))
        budget, used, episodes = max(1, round(seconds * self.pacing.rate_hz)), 0, 0
        while used < budget:
            trial = self.trial(PRACTICE_TRIALS + 100 * participant + episodes, setup)
            steps = min(setup.max_steps, budget - used)
            live = LiveUser(trial.user, self.window, painter, stamped, self.pacing, trial, "practice",
                            lines, steps, may_finish=True)
            try:
                record = drive(env, live, steps, trial)
            except Finish:
                used += live.steps
                break
            used, episodes = used + record.steps, episodes + 1
        return {"seconds": used / self.pacing.rate_hz, "limit_seconds": float(seconds),
                "episodes": episodes, "axes": axes}

    def replay(self, episode: int, lines: list[str] | None = None) -> History:
        """Replay episode ``episode`` of D in the window (its recorded actions); the states shown."""
        history = self.setup.history
        rows = history.episode_rows(episode)
        if history.actions is None:
            raise IODAError("D has no recorded actions, so its rollouts cannot be replayed; record "
                            "the history with actions, or set study.familiarization.episodes: []")
        actions = np.asarray(history.actions[rows], dtype=np.float64)
        options = self.run.task.replay_options(self.cfg.task, history, episode)
        dim = self.setup.partition.action_dim
        stamped = StampedEnv(self.setup.env)
        env = self.run.env(self.run.controller("rl", partition=Partition(list(range(dim)), dim)),
                           stamped)
        trial = Trial(user=User(), reset_seed=int(self.cfg.seed), reset_options=options)
        live = LiveUser(None, self.window, self.painter, stamped, self.pacing, None,
                        f"replay/{episode}", lines, len(actions))
        live.commands = lambda: actions[min(live.steps, len(actions) - 1)]
        record = drive(env, live, len(actions), trial)
        return History(record.observations[:-1], np.full(record.steps, episode, dtype=np.int64),
                       record.observations[1:], record.actions)

    def message(self, label: str, title: str, text: str,
                footer: str = "press Return to continue") -> None:
        """A text screen that waits for ``return``; ``escape`` raises [Quit][ioda.play.live.Quit]."""
        w = self.window
        w.start(f"message/{label}")
        while True:
            w.surface.fill((24, 26, 30))
            margin = 60
            rect = w.surface.get_rect().inflate(-2 * margin, -2 * margin)
            y = w.text(title, (rect.left, rect.top), "title", ACCENT)
            w.wrapped(text, rect, "large", y=y + 16)
            w.text(footer, (rect.left, rect.bottom - 24), "text", DIM)
            w.flip()
            requests = w.tick(time.perf_counter() + 1 / 30 if self.pacing.realtime else None).requests()
            if "quit" in requests:
                raise Quit
            if "finish" in requests:
                return

    def close(self) -> None:
        """Close the window and the env's renderer."""
        self.window.close()
        close = getattr(self.setup.env, "close", None)
        if close is not None:
            close()
