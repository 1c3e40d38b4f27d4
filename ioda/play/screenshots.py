"""Screenshots of live sessions for the docs, from scripted input.

    xvfb-run -s "-screen 0 1280x800x24" python -m ioda.play.screenshots --out docs/img/play

(or ``SDL_VIDEODRIVER=dummy`` without a display: the window's surface is the same). It
plays a nav2d and a pour episode from the key log of a simulated person who only has
keys (the task's default simulated user, its commands rounded to -1, 0, +1), and one
question screen, and saves each window at a chosen moment.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from ioda.bench.compose import compose
from ioda.core.episode import Episode
from ioda.play.devices import ScriptedDevice, key_log_for
from ioda.play.questions import Question, ask
from ioda.play.session import Session
from ioda.play.window import Window


def keys_only_user(cfg: DictConfig, episode: int = 0) -> Episode:
    """Trial ``episode`` driven by the task's simulated user with its commands rounded to -1, 0, +1."""
    session = Session(cfg)
    try:
        run = session.run
        trial = run.trial(episode)
        act = trial.user.act
        trial.user.act = lambda obs, info: np.round(act(obs, info))
        return run.episode(trial, run.env(run.controller()))
    finally:
        session.close()


def shoot(cfg: DictConfig, step: int, path: Path, episode: int = 0) -> Path:
    """Play trial ``episode`` under ``cfg`` and save the window as it was drawn at ``step``."""
    session = Session(cfg)
    draw, calls = session.painter.draw, itertools.count()

    def drawn(*args, **kwargs):
        redrawn = draw(*args, **kwargs)
        if next(calls) == step:  # the painter draws the first frame, then once per step
            session.window.save_png(path)
        return redrawn

    session.painter.draw = drawn
    try:
        condition = cfg.condition.name
        lines = ["episode 1 of 1", f"{cfg.task.name} / {condition}"]
        record, _ = session.play(session.trial(episode), condition, f"episode/{condition}", lines)
        if record.steps < step:  # ended earlier: its last frame
            session.window.save_png(path)
    finally:
        session.close()
    return path


def question_shot(path: Path) -> Path:
    """The first post-condition question with answer 5 chosen."""
    device = ScriptedDevice([{"screen": "questions/*", "frame": 1, "down": "5"},
                             {"screen": "questions/*", "frame": 4, "down": "return"}])
    window = Window(device)
    tick = window.tick

    def ticked(deadline):
        if window.frame == 3:
            window.save_png(path)
        return tick(deadline)

    window.tick = ticked
    try:
        ask(window, Question("expectation", "How much did the robot's behavior align with your "
                             "expectations?", "not at all", "completely"), 7, "questions/ioda/expectation",
            realtime=False, progress="Trial 2 of 3: question 1 of 2")
    finally:
        window.close()
    return path


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img/play"))
    parser.add_argument("--nav2d-step", type=float, default=0.55,
                        help="when to take the nav2d picture, a fraction of the episode")
    parser.add_argument("--pour-step", type=float, default=0.5,
                        help="when to take the pour picture, a fraction of the episode")
    parser.add_argument("--pour-condition", default="ioda")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    base = ["window.realtime=false", "device=scripted", "participant=docs"]
    nav2d = compose("play", [*base, "task=nav2d", "condition=ioda"])
    simulated = keys_only_user(nav2d)
    OmegaConf.update(nav2d, "device.log", key_log_for(simulated.user_actions[:, 0]))
    print(shoot(nav2d, round(args.nav2d_step * simulated.steps), args.out / "nav2d.png"))
    pour = compose("play", [*base, "task=pour", f"condition={args.pour_condition}"])
    simulated = keys_only_user(pour)  # the expectation user, its roll commands rounded to keys
    OmegaConf.update(pour, "device.log", key_log_for(simulated.user_actions[:, 0]))
    print(shoot(pour, round(args.pour_step * simulated.steps), args.out / "pour.png"))
    print(question_shot(args.out / "questions.png"))


if __name__ == "__main__":
    main()
