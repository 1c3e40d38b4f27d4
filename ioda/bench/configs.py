"""Config groups built from the registered plugins, so a new plugin is a config choice.

Detectors, metrics and searches get one node each from their ``__init__`` defaults. A
task brings its own config folder (``Task.conf_dir``): ``task.yaml`` becomes the node
``task=<name>``, which also selects the task's default user; every ``user/*.yaml`` is a
choice of the ``user`` group, and every ``experiment/*.yaml`` a preset.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Sequence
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


@dataclasses.dataclass
class BenchOptions:
    """The schema of ``ioda-bench``'s own options: Hydra refuses a value of the wrong type."""

    seed: int = 0
    episodes: int = 10
    progress: bool = True
    cache_dir: str | None = ".ioda_cache"
    resume: bool = False
    task: Any = None
    condition: Any = None
    detector: Any = None
    metric: Any = None
    search: Any = None
    user: Any = None


def check_options(cfg: DictConfig) -> None:
    """Refuse option values of the right type but out of range, before any work."""
    if cfg.episodes < 1:
        raise IODAError(f"episodes={cfg.episodes} must be a positive integer")
    if cfg.seed < 0:
        raise IODAError(f"seed={cfg.seed} must be a non-negative integer")


def _schema_type(hint: Any) -> Any:
    """The OmegaConf field type for a plugin parameter's annotation (``Any`` when untyped)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        rest = [a for a in args if a is not type(None)]
        inner = _schema_type(rest[0]) if len(rest) == 1 else Any
        return Any if inner is Any else typing.Optional[inner]  # noqa: UP045 (OmegaConf needs it)
    if hint in (int, float, str, bool):
        return hint
    if origin in (tuple, list, Sequence) and args and args[0] in (int, float, str, bool):
        return list[args[0]]
    if origin is dict:
        return dict[str, Any]
    return Any


def plugin_schema(kind: str, name: str, cls: type) -> Any:
    """A typed config node of a plugin: its ``__init__`` defaults, typed by its annotations.

    ``detector.quantile=abc`` is then Hydra's error, before anything runs.
    """
    try:
        hints = typing.get_type_hints(cls.__init__)
    except Exception:  # noqa: BLE001 - an annotation that does not resolve is left untyped
        hints = {}
    fields: list[tuple[str, Any, Any]] = [("name", str, dataclasses.field(default=name))]
    for key, default in cls.default_params().items():
        default = _plain(default)
        kind_of = _schema_type(hints.get(key, Any))
        if default is None and kind_of is not Any and typing.get_origin(kind_of) is not typing.Union:
            kind_of = typing.Optional[kind_of]  # noqa: UP045
        value = (dataclasses.field(default_factory=lambda d=default: d) if isinstance(default, list | dict)
                 else dataclasses.field(default=default))
        fields.append((key, kind_of, value))
    return dataclasses.make_dataclass(f"{kind}_{name}_config", fields)


def _yaml(path: Path) -> dict[str, Any]:
    node = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    if not isinstance(node, dict):
        raise IODAError(f"{path} must hold a mapping, got {type(node).__name__}")
    return node


def register_plugin_configs() -> None:
    """Store the config groups of every registered plugin and task.

    Each plugin node is ``{name: <plugin name>, **<its __init__ defaults>}``, typed by the
    ``__init__`` annotations; overriding a key the plugin does not take, or giving a value
    of the wrong type, is a Hydra error. Two tasks declaring one user name is
    an error naming both.
    """
    cs = ConfigStore.instance()
    cs.store(name="bench_options", node=BenchOptions)
    for kind in PLUGIN_GROUPS:
        for name, cls in registry(kind).items():
            cs.store(group=kind, name=name, node=plugin_schema(kind, name, cls))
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


BENCH_GROUPS = ("condition", "detector", "experiment", "metric", "search", "task", "user")
"""The config groups ``ioda-bench --help`` lists (``ioda-play`` adds its own)."""


def group_listing(groups: Sequence[str]) -> str:
    """One line per config group, ``group: option, ...``, for an app's ``--help``.

    Read from the package's config folders and the ConfigStore, so it costs milliseconds
    (Hydra's own ``$APP_CONFIG_GROUPS`` composes every group, about 2 s here).
    """
    conf = Path(__file__).resolve().parents[1] / "conf"
    repo = ConfigStore.instance().repo
    lines = []
    for group in groups:
        names = {path.stem for path in (conf / group).glob("*.yaml")}
        names |= {name.removesuffix(".yaml") for name in repo.get(group, {})}
        lines.append(f"{group}: {', '.join(sorted(names))}")
    return "\n".join(lines)


def register_help_resolver(groups: Sequence[str]) -> None:
    """Make ``${ioda_groups:}`` in an app's help template list ``groups``."""
    OmegaConf.register_new_resolver("ioda_groups", lambda: group_listing(groups), replace=True)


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
