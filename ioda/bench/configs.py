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
import difflib
import os
import types
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf
from omegaconf.nodes import AnyNode, BooleanNode, FloatNode, IntegerNode, StringNode

from ioda.core.cache import ArtefactCache
from ioda.core.errors import IODAError
from ioda.core.plugins import get_plugin, registry
from ioda.core.task import COMMON_KEYS

PLUGIN_GROUPS = ("detector", "metric", "search")
USER_KEYS = ("name", "task")  # what a user node says about itself, not passed to its class
MAX_EPISODES = 100_000
"""The most episodes one job runs: a job keeps its rows in memory and writes them at the end."""
TRUST_CONFIGS = "IODA_TRUST_CONFIGS"
"""Set to ``1`` to let a user node name any ``_target_`` (only for configs you wrote or trust)."""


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
    calibration: Any = None
    monitor: bool = False
    grow: bool = False
    vector_envs: int = 1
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
    if not 1 <= cfg.episodes <= MAX_EPISODES:
        raise IODAError(f"episodes={cfg.episodes} must be a positive integer of at most "
                        f"{MAX_EPISODES} (a job keeps its rows in memory until it writes them); "
                        "split a longer run over seeds (-m 'seed=range(N)')")
    if cfg.seed < 0:
        raise IODAError(f"seed={cfg.seed} must be a non-negative integer")
    if cfg.get("vector_envs", 1) < 1:
        raise IODAError(f"vector_envs={cfg.vector_envs} must be a positive integer (episodes run "
                        "at a time; 1 runs them one after another)")
    check_task_keys(cfg.task)
    steps = cfg.task.get("max_steps")
    if isinstance(steps, int) and not isinstance(steps, bool) and steps < 1:
        raise IODAError(f"task.max_steps={steps} must be a positive integer (steps per episode)")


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
        near = [f"{key!r} (did you mean {', '.join(map(repr, close))}?)" if
                (close := difflib.get_close_matches(key, known, n=2)) else repr(key) for key in unknown]
        raise IODAError(f"task {name!r} has no key(s) {', '.join(near)}; its keys: "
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


def misspelt_keys(overrides: Sequence[str]) -> list[str]:
    """A hint for each override whose key the config lacks, naming the near key(s).

    Hydra refuses ``episode=3`` or ``detector.quantil=0.5`` without saying what was
    meant; this names it (``episodes``, ``quantile``), from the app's options, the
    plugin chosen on the command line (or by default) and the task's keys. Overrides
    that add (``+``) or delete (``~``) keys, Hydra's own and a preset's choices are not
    judged.
    """
    choices = {**_default_choices(), **{k: v for k, v in (o.split("=", 1) for o in overrides
                                                          if "=" in o) if "." not in k}}
    preset = any(o.lstrip("+").startswith("experiment=") for o in overrides)
    hints = []
    for override in overrides:
        key = override.split("=", 1)[0]
        if "=" not in override or key[:1] in "+~" or key.startswith("hydra") or key in BENCH_GROUPS:
            continue
        group, _, sub = key.partition(".")
        known = [*(f.name for f in dataclasses.fields(BenchOptions)), "hydra"]
        if sub and not preset and group in (*PLUGIN_GROUPS, "task"):
            key, known = sub, _node_keys(group, str(choices.get(group, "")))
        elif sub:
            continue
        if known and key not in known:
            near = difflib.get_close_matches(key, known, n=2)
            hint = f"did you mean {' or '.join(map(repr, near))}?" if near else f"it takes {', '.join(known)}"
            hints.append(f"{override.split('=', 1)[0]!r}: no such key; {hint}")
    return hints


def _default_choices() -> dict[str, str]:
    """The config's default option of each group (``task: nav2d``, ``detector: deep_svdd``)."""
    defaults = _yaml(Path(__file__).resolve().parents[1] / "conf" / "config.yaml").get("defaults", [])
    return {k: str(v) for item in defaults if isinstance(item, dict) for k, v in item.items()}


def _node_keys(group: str, choice: str) -> list[str]:
    """The keys of the node ``group=choice`` (several choices, ``a,b``: none judged)."""
    if "," in choice or "(" in choice:
        return []
    try:
        cls = get_plugin(group, choice)
    except Exception:  # noqa: BLE001 - an unknown choice is Hydra's error to give
        return []
    if group == "task":
        return task_keys(cls)
    return ["name", *cls.default_params()]


BENCH_GROUPS = ("calibration", "condition", "detector", "experiment", "metric", "search", "task",
                "user")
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
    node = OmegaConf.to_container(cfg.user, resolve=True)
    check_targets(node, "user")
    return user_partial(node)


def registered_targets() -> set[str]:
    """Every ``_target_`` the registered tasks' own user nodes (``user/*.yaml``) name."""
    targets: set[str] = set()
    for task in registry("task").values():
        for path in sorted((Path(task.conf_dir) / "user").glob("*.yaml")):
            targets.update(target for _, target in _targets(_yaml(path), "user"))
    return targets


def _targets(node: Any, where: str):
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "_target_":
                yield where, value
            else:
                yield from _targets(value, f"{where}.{key}")
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _targets(value, f"{where}[{i}]")


def check_targets(node: Any, where: str) -> None:
    """Refuse a ``_target_`` in ``node`` that no registered task's user node names.

    Hydra imports and calls whatever a ``_target_`` names, so an override or a shared
    preset such as ``user.noise={_target_:pandas.read_pickle,...}`` runs code. Only the
    targets of the installed tasks' own user nodes are instantiated, unless the
    environment sets ``IODA_TRUST_CONFIGS=1`` (a config cannot set it for itself).

    Raises:
        IODAError: naming the key, the target and how to allow it.
    """
    if os.environ.get(TRUST_CONFIGS) == "1":
        return
    allowed = registered_targets()
    for key, target in _targets(node, where):
        if target not in allowed:
            raise IODAError(
                f"{key}._target_={target!r} is not a user class of an installed task; refused, "
                "since Hydra would import and call it (a config is code: see docs/safety.md). "
                f"Register it in a task's user/*.yaml, or set {TRUST_CONFIGS}=1 in the "
                "environment for configs you trust")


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


def calibration_of(cfg: DictConfig) -> dict[str, Any] | None:
    """The ``calibration`` group's choice as [Calibration][ioda.core.calibration.Calibration]'s fields."""
    node = cfg.get("calibration")
    if node is None:
        return None
    fields = {key: value for key, value in OmegaConf.to_container(node, resolve=True).items()
              if key != "name"}
    return {"method": node.name, **fields}
