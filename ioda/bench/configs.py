"""Config groups built from the registered plugins, so a new plugin is a config choice."""

from __future__ import annotations

from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from ioda.core.build import build
from ioda.core.cache import ArtefactCache
from ioda.core.history import History
from ioda.core.plugins import registry
from ioda.core.step import IODA

PLUGIN_GROUPS = ("detector", "metric", "search")


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def register_plugin_configs() -> None:
    """Store one config per registered plugin in the groups ``detector``, ``metric``, ``search``.

    Each node is ``{name: <plugin name>, **<its __init__ defaults>}``; overriding a key
    the plugin does not take is a Hydra error.
    """
    cs = ConfigStore.instance()
    for kind in PLUGIN_GROUPS:
        for name, cls in registry(kind).items():
            node = {"name": name, **{k: _plain(v) for k, v in cls.default_params().items()}}
            cs.store(group=kind, name=name, node=node)


def plugin_params(node: DictConfig) -> dict[str, Any]:
    """The plugin's keyword arguments from its config node (everything but ``name``)."""
    params = OmegaConf.to_container(node, resolve=True)
    params.pop("name")
    return params


def artefact_cache(cfg: DictConfig) -> ArtefactCache | None:
    """The run's shared cache of fitted artefacts (``cache_dir``), or None when disabled."""
    return ArtefactCache(cfg.cache_dir) if cfg.get("cache_dir") else None


def build_step(cfg: DictConfig, history: History) -> IODA | None:
    """The IODA step the config names, fitted on ``history``; None unless condition is ioda."""
    if cfg.condition.name != "ioda":
        return None
    return build(history, cfg.detector.name, cfg.metric.name, cfg.search.name,
                 detector_params=plugin_params(cfg.detector),
                 metric_params=plugin_params(cfg.metric),
                 search_params=plugin_params(cfg.search), cache=artefact_cache(cfg))
