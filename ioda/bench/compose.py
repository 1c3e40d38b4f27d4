"""One way to compose an ioda config outside a running app (scripts, screenshots, tests).

``ioda-bench`` and ``ioda-play`` compose their config through ``@hydra.main``; everything
else calls [compose][ioda.bench.compose.compose], which registers the plugins' config
groups first, as the apps do.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from omegaconf import DictConfig

from ioda.bench.configs import register_plugin_configs

CONFIG_MODULE = "ioda.conf"
"""Where the apps' primary configs (``config``, ``play``) live."""


def compose(config_name: str = "config", overrides: Sequence[str] = (), *,
            config_dir: str | Path | None = None, return_hydra_config: bool = False) -> DictConfig:
    """The config ``config_name`` of ``ioda.conf`` with ``overrides``, as the app would compose it.

    Args:
        config_name: ``config`` (``ioda-bench``) or ``play`` (``ioda-play``).
        overrides: Hydra overrides, e.g. ``["task=pour", "condition=rl"]``.
        config_dir: a folder searched too, as ``--config-dir`` adds one to an app (its
            ``experiment/``, ``study/``, ... files become choices).
        return_hydra_config: keep the ``hydra`` node (a preset's sweep, its mode).

    Raises:
        hydra.errors.HydraException: when the overrides do not compose (Hydra's message).
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module

    register_plugin_configs()
    overrides = list(overrides)
    if config_dir is not None:
        overrides.append(f"hydra.searchpath=[file://{Path(config_dir).resolve()}]")
    with initialize_config_module(CONFIG_MODULE, version_base="1.3"):
        return hydra_compose(config_name, overrides=overrides, return_hydra_config=return_hydra_config)
