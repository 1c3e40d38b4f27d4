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
from hydra.core.config_store import ConfigStore
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from ioda.bench.app import format_summary
from ioda.bench.configs import BENCH_GROUPS, register_help_resolver, register_plugin_configs
from ioda.bench.help import app_help, wants_help
from ioda.core.plugins import registry
from ioda.play.live import Quit
from ioda.play.recording import append_episode, episode_row, save_json, save_video, write_job
from ioda.play.session import Session

log = logging.getLogger("ioda.play")


def register_view_configs() -> None:
    """A task's own ``view.yaml`` (beside its ``task.yaml``) becomes the ``view`` option of its name.

    The built-in tasks' views are ``ioda/conf/view/<task>.yaml``; a third-party task ships
    its view in its ``conf_dir``, and ``ioda-play task=<name>`` picks it up.
    """
    store = ConfigStore.instance()
    for name, task in registry("task").items():
        path = Path(task.conf_dir) / "view.yaml"
        if path.is_file():
            store.store(group="view", name=name, node=OmegaConf.load(path))


def play(cfg: DictConfig, out_dir: str | Path) -> dict[str, Any] | None:
    """Drive ``cfg.episodes`` live episodes and record them into ``out_dir``; the summary.

    Episode ``i`` is the task's trial ``i`` under ``cfg.seed``, the very trial ``ioda-bench``
    gives its simulated user, so people and simulated users meet the same trials. Quitting
    keeps the episodes finished so far; None when there is none.
    """
    out = Path(out_dir)
    session = Session(cfg)
    condition = cfg.condition.name
    step = session.step() if condition == "ioda" else None
    rows = []
    try:
        for episode in range(int(cfg.episodes)):
            trial = session.trial(episode)
            lines = [f"episode {episode + 1} of {cfg.episodes}"]
            if session.painter.overlay == "full":
                lines.append(f"{cfg.task.name} / {condition}")
            try:
                record, live = session.play(trial, condition, f"episode/{condition}/{episode}", lines)
            except Quit:
                log.info("quit during episode %d: it is not recorded", episode)
                break
            rows.append(episode_row(cfg, session.task, session.setup, trial, record, episode=episode,
                                    step=step, extra={"restarts": live.restarts, **live.stats.columns()}))
            save_video(live.frames, out / f"video_{episode}.gif", session.video_fps)
            save_json(out / f"keys_{episode}.json", live.key_log)
            save_json(out / f"timing_{episode}.json", live.stats.timing())
            if cfg.append_history:
                history = append_episode(cfg.append_history, record)
                log.info("appended the episode to %s (%d episodes)", cfg.append_history,
                         history.n_episodes)
    finally:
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
    register_view_configs()
    register_help_resolver((*BENCH_GROUPS, "device", "study", "view"))
    if wants_help(sys.argv[1:]):
        print(app_help("play", sys.argv[1:]))
        return
    _main()


if __name__ == "__main__":
    main()
