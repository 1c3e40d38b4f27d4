"""``ioda-play``: drive the user's axes yourself, live, under a condition; or run a study participant.

Example:

    ioda-play task=nav2d condition=ioda participant=alice episodes=3
    ioda-play task=pour condition=stop device=gamepad
    ioda-play +study=paper_pour participant=4

Free play writes one job folder (``hydra.run.dir``) in the ``ioda-bench`` format; study mode
writes into the study folder (see [ioda.play.study][]).
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from ioda.bench.configs import BENCH_GROUPS, register_help_resolver, register_plugin_configs
from ioda.bench.growing import own_step
from ioda.bench.help import app_help, wants_help
from ioda.bench.run import format_summary
from ioda.play.grow import GrowingStep
from ioda.play.live import Quit
from ioda.play.recording import append_episode, episode_row, save_live_files, write_job
from ioda.play.session import Session

log = logging.getLogger("ioda.play")


def play(cfg: DictConfig, out_dir: str | Path) -> dict[str, Any] | None:
    """Drive ``cfg.episodes`` live episodes and record them into ``out_dir``; the summary.

    Episode ``i`` is the task's trial ``i`` under ``cfg.seed``, the very trial ``ioda-bench``
    gives its simulated user, so people and simulated users meet the same trials. With
    ``grow=true`` (under ``ioda``) each episode joins D for the next
    ([GrowingStep][ioda.play.grow.GrowingStep]), as ``ioda-bench grow=true`` replays it.
    Quitting keeps the episodes finished so far; None when there is none.
    """
    out = Path(out_dir)
    session = Session(cfg)
    condition = cfg.condition.name
    grower = GrowingStep(own_step(session.run)) if cfg.get("grow") and condition == "ioda" else None
    step = grower.step if grower else (session.step() if condition == "ioda" else None)
    rows = []
    try:
        for episode in range(int(cfg.episodes)):
            trial = session.trial(episode)
            lines = [f"episode {episode + 1} of {cfg.episodes}"]
            if session.painter.overlay == "full":
                lines.append(f"{cfg.task.name} / {condition}")
            grown = {}
            if grower is not None:
                grower.ready()  # the last episode's extend, if it is still running
                grown = grower.columns()
            try:
                record, live = session.play(trial, condition, f"episode/{condition}/{episode}", lines,
                                            step=step)
            except Quit:
                log.info("quit during episode %d: it is not recorded", episode)
                break
            if grower is not None:
                grower.add(record)  # in the background, while the files are saved
            rows.append(episode_row(session.run, trial, record, episode=episode, step=step,
                                    extra={"restarts": live.restarts, **live.stats.columns(), **grown}))
            save_live_files(out, episode, live, session.video_fps)
            if cfg.append_history:
                history = append_episode(cfg.append_history, record)
                log.info("appended the episode to %s (%d episodes)", cfg.append_history,
                         history.n_episodes)
    finally:
        if grower is not None:
            grower.ready()  # no extend left running in a thread when the session ends
        session.close()
    if not rows:
        log.warning("no episode finished; nothing recorded")
        return None
    return write_job(out, rows, cfg)


@hydra.main(version_base="1.3", config_path="../conf", config_name="play")
def _main(cfg: DictConfig) -> None:
    if cfg.get("study") is not None:
        from ioda.play.study import run_participant

        folder = run_participant(cfg)
        print(f"participant folder: {folder}")
        return
    out_dir = HydraConfig.get().runtime.output_dir
    summary = play(cfg, out_dir)
    if summary is not None:
        print(format_summary(summary))
        print(f"results in {out_dir}")


def main() -> None:
    """Console entry point: register plugin configs, hand over to Hydra."""
    register_plugin_configs()
    register_help_resolver((*BENCH_GROUPS, "device", "study", "view"))
    if wants_help(sys.argv[1:]):
        print(app_help("play", sys.argv[1:]))
        return
    _main()


if __name__ == "__main__":
    main()
