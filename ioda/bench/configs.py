"""Config groups built from the registered plugins, so a new plugin is a config choice.

Detectors, metrics and searches get one node each from their ``__init__`` defaults. A
task brings its own config folder (``Task.conf_dir``): ``task.yaml`` becomes the node
``task=<name>``, typed by its defaults ([task_schema][ioda.bench.configs.task_schema]),
which also selects the task's default user; every ``user/*.yaml`` is a choice of the
``user`` group, every ``experiment/*.yaml`` a preset, every ``study/*.yaml`` a study
protocol (``ioda-play +study=<name>``) and ``view.yaml`` the ``view`` of its name.

Task keys in a sweep over tasks: every task declares the keys of
[COMMON_KEYS][ioda.core.task.COMMON_KEYS] (``max_steps``); a ``task.<key>`` override that
one task lacks composes, and that task's jobs fail with an error naming the key
([check_options][ioda.bench.configs.check_options]), while the others run.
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
from omegaconf.nodes import AnyNode, BooleanNode, FloatNode, IntegerNode, StringNode

from ioda.core.build import build
from ioda.core.cache import ArtefactCache
from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.plugins import get_plugin, registry
from ioda.core.step import IODA
from ioda.core.task import COMMON_KEYS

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
    """Refuse what composed but cannot run, before any work.

    Option values of the right type but out of range, and ``task.<key>`` overrides of a
    key the task's ``task.yaml`` does not declare (they compose, so that a sweep over
    tasks fails only the jobs of the tasks that lack the key).

    Raises:
        IODAError: naming the value, or the unknown keys and the task's keys.
    """
    if cfg.episodes < 1:
        raise IODAError(f"episodes={cfg.episodes} must be a positive integer")
    if cfg.seed < 0:
        raise IODAError(f"seed={cfg.seed} must be a non-negative integer")
    check_task_keys(cfg.task)


def task_keys(task: type) -> list[str]:
    """The keys a task's config node takes: those its ``task.yaml`` declares, and ``name``."""
    return [*_yaml(Path(task.conf_dir) / "task.yaml"), "name"]


def check_task_keys(node: DictConfig, task: type | None = None) -> None:
    """Refuse keys of a composed ``task`` node that its task (default: the registered ``node.name``) lacks.

    Raises:
        IODAError: naming the unknown keys and the keys the task takes.
    """
    name = node.name
    known = task_keys(task if task is not None else get_plugin("task", name))
    unknown = [key for key in node if key not in known]
    if unknown:
        raise IODAError(f"task {name!r} has no key(s) {', '.join(map(repr, unknown))}; its keys: "
                        f"{', '.join(k for k in known if k != 'name')} (keys every task takes: "
                        f"{', '.join(COMMON_KEYS)})")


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


_VALUE_NODES = {bool: BooleanNode, int: IntegerNode, float: FloatNode, str: StringNode}


def task_schema(name: str, conf_dir: str | Path) -> DictConfig:
    """A task's typed config node: ``conf_dir/task.yaml``'s keys, each typed by its default.

    An int default takes integers, a float default numbers, a bool default booleans, a
    string default strings; a ``null``, list or mapping default takes any value. A value
    of the wrong type (``task.max_steps=abc``) is then Hydra's error at compose. The node
    is open (not in struct mode): a key it lacks composes, and
    [check_task_keys][ioda.bench.configs.check_task_keys] refuses it in the job.
    """
    values = _yaml(Path(conf_dir) / "task.yaml")
    node = {key: value if isinstance(value, list | dict) else _VALUE_NODES.get(type(value), AnyNode)(value)
            for key, value in values.items()}
    node["name"] = StringNode(name)
    schema = OmegaConf.create(node)
    OmegaConf.set_struct(schema, False)
    return schema


def _yaml(path: Path) -> dict[str, Any]:
    node = OmegaConf.to_container(OmegaConf.load(path), resolve=False)
    if not isinstance(node, dict):
        raise IODAError(f"{path} must hold a mapping, got {type(node).__name__}")
    return node


def register_plugin_configs() -> None:
    """Store the config groups of every registered plugin and task.

    Each plugin node is ``{name: <plugin name>, **<its __init__ defaults>}``, typed by the
    ``__init__`` annotations; overriding a key the plugin does not take, or giving a value
    of the wrong type, is a Hydra error. Each task brings its node (typed by
    [task_schema][ioda.bench.configs.task_schema]), users, presets, study protocols and
    view from its ``conf_dir``. Two tasks declaring one user name is an error naming both.
    A broken plugin or task is left out (see [ioda.core.plugins][]).
    """
    cs = ConfigStore.instance()
    cs.store(name="bench_options", node=BenchOptions)
    for kind in PLUGIN_GROUPS:
        for name, cls in registry(kind).items():
            cs.store(group=kind, name=name, node=plugin_schema(kind, name, cls))
    owners: dict[str, str] = {}
    for name, task in registry("task").items():
        conf = Path(task.conf_dir)
        node = OmegaConf.merge({"defaults": [{"/user@_global_.user": task.default_user}, "_self_"]},
                               task_schema(name, conf))
        cs.store(group="task", name=name, node=node)
        for path in sorted((conf / "user").glob("*.yaml")):
            if path.stem in owners and owners[path.stem] != name:
                raise IODAError(f"two tasks declare the user {path.stem!r}: {owners[path.stem]} "
                                f"and {name}; user names are global, rename one")
            owners[path.stem] = name
            cs.store(group="user", name=path.stem, node={"name": path.stem, "task": name,
                                                         **_yaml(path)})
        for group in ("experiment", "study"):
            for path in sorted((conf / group).glob("*.yaml")):
                cs.store(group=group, name=path.stem, node=_yaml(path), package="_global_")
        if (conf / "view.yaml").is_file():
            cs.store(group="view", name=name, node=OmegaConf.load(conf / "view.yaml"))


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
    owner = cfg.user.get("task")
    if owner != cfg.task.name:
        raise IODAError(f"task {cfg.task.name!r} has no user {cfg.user.name!r} (that is a "
                        f"{owner} user); {cfg.task.name} users: {', '.join(task_users(cfg.task.name))}")
    return user_partial(OmegaConf.to_container(cfg.user, resolve=True))


def user_partial(node: dict[str, Any]):
    """A user node (``_target_`` and keyword arguments) as a ``functools.partial`` of its class.

    The node's ``name`` and ``task`` say what the user is, and are not passed to it.
    """
    from hydra.utils import instantiate

    node = {key: value for key, value in node.items() if key not in USER_KEYS}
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
