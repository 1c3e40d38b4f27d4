"""Config groups built from the registered plugins, so a new plugin is a config choice.

Detectors, metrics and searches get one node each from their ``__init__`` defaults. A
task brings its own config folder (``Task.conf_dir``): ``task.yaml`` becomes the node
``task=<name>``, which also selects the task's default user; every ``user/*.yaml`` is a
choice of the ``user`` group, and every ``experiment/*.yaml`` a preset.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from ioda.core.build import build
from ioda.core.cache import ArtefactCache
from ioda.core.history import History
from ioda.core.plugins import registry
from ioda.core.step import IODA
from ioda.core.validation import IODAError

PLUGIN_GROUPS = ("detector", "metric", "search")
USER_KEYS = ("name", "task")  # what a user node says about itself, not passed to its class


def _plain(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _yaml(path: Path) -> dict[str, Any]:
    node = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    if not isinstance(node, dict):
        raise IODAError(f"{path} must hold a mapping, got {type(node).__name__}")
    return node


def register_plugin_configs() -> None:
    """Store the config groups of every registered plugin and task.

    Each plugin node is ``{name: <plugin name>, **<its __init__ defaults>}``; overriding a
    key the plugin does not take is a Hydra error. Two tasks declaring one user name is
    an error naming both.
    """
    cs = ConfigStore.instance()
    for kind in PLUGIN_GROUPS:
        for name, cls in registry(kind).items():
            node = {"name": name, **{k: _plain(v) for k, v in cls.default_params().items()}}
            cs.store(group=kind, name=name, node=node)
    owners: dict[str, str] = {}
    for name, task in registry("task").items():
        conf = Path(task.conf_dir)
        node = {"defaults": [{"/user@_global_.user": task.default_user}, "_self_"],
                **_yaml(conf / "task.yaml"), "name": name}
        cs.store(group="task", name=name, node=node)
        for path in sorted((conf / "user").glob("*.yaml")):
            if path.stem in owners and owners[path.stem] != name:
                raise IODAError(f"two tasks declare the user {path.stem!r}: {owners[path.stem]} "
                                f"and {name}; user names are global, rename one")
            owners[path.stem] = name
            cs.store(group="user", name=path.stem, node={"name": path.stem, "task": name,
                                                         **_yaml(path)})
        for path in sorted((conf / "experiment").glob("*.yaml")):
            cs.store(group="experiment", name=path.stem, node=_yaml(path), package="_global_")


def task_users(task: str) -> list[str]:
    """The user choices that belong to ``task``."""
    users = ConfigStore.instance().repo.get("user", {})
    return sorted(name.removesuffix(".yaml") for name, entry in users.items()
                  if isinstance(entry.node, DictConfig) and entry.node.get("task") == task)


def user_factory(cfg: DictConfig):
    """The configured user as a ``functools.partial`` of its class (Hydra ``_partial_``).

    Raises [IODAError][ioda.IODAError] when the user belongs to another task, listing
    the run's task's users.
    """
    from hydra.utils import instantiate

    owner = cfg.user.get("task")
    if owner != cfg.task.name:
        raise IODAError(f"task {cfg.task.name!r} has no user {cfg.user.name!r} (that is a "
                        f"{owner} user); {cfg.task.name} users: {', '.join(task_users(cfg.task.name))}")
    node = OmegaConf.to_container(cfg.user, resolve=True)
    for key in USER_KEYS:
        node.pop(key, None)
    return instantiate(node, _partial_=True)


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
