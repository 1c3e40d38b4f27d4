"""``--help`` for ioda's Hydra apps, without Hydra's listing of every config group.

Hydra's own ``--help`` composes every config group twice to fill ``$APP_CONFIG_GROUPS``
and ``$HYDRA_CONFIG_GROUPS`` (about 2 s here, whether the template uses them or not).
This composes the app's config once and fills the same template: ``${ioda_groups:}``
lists the groups (see [group_listing][ioda.bench.configs.group_listing]) and
``$CONFIG`` is the config the given overrides compose.

The command line is read with Hydra's own parser, so every Hydra flag means what it
means to the app: ``--config-dir DIR`` adds a config folder, ``--config-name`` and
``--config-path`` choose another primary config, ``--resolve`` resolves ``$CONFIG``;
flags that choose what a run does (``-m``, ``--cfg``, ``--info``) are ignored by help.
"""

from __future__ import annotations

import string
from collections.abc import Sequence
from pathlib import Path

from omegaconf import OmegaConf

HELP_FLAGS = ("--help", "-h")
APP_DIR = Path(__file__).resolve().parent
"""Where a relative ``--config-path`` starts, as it does for the apps' ``@hydra.main``."""


def wants_help(argv: Sequence[str]) -> bool:
    """Whether the command line asks for the app's help (``--hydra-help`` is Hydra's)."""
    return any(arg in HELP_FLAGS for arg in argv)


def app_help(config_name: str, argv: Sequence[str]) -> str:
    """The app's help text for ``config_name`` in ``ioda.conf``, with ``argv``'s overrides and flags.

    Raises:
        SystemExit: when the command line does not parse or its overrides do not
            compose, with Hydra's message (as a run with them would print).
    """
    from hydra import compose, initialize_config_dir, initialize_config_module
    from hydra._internal.utils import get_args_parser
    from hydra.errors import HydraException

    args = get_args_parser().parse_args(list(argv))
    overrides = list(args.overrides)
    if args.config_dir is not None:
        config_dir = Path(args.config_dir).resolve()
        if not config_dir.is_dir():
            raise SystemExit(f"Additional config directory '{config_dir}' not found")
        overrides.append(f"hydra.searchpath=[file://{config_dir}]")
    try:
        if args.config_path is not None:
            primary = Path(args.config_path)
            primary = primary if primary.is_absolute() else (APP_DIR / primary).resolve()
            init = initialize_config_dir(str(primary), version_base="1.3")
        else:
            init = initialize_config_module("ioda.conf", version_base="1.3")
        with init:
            cfg = compose(args.config_name or config_name, overrides=overrides, return_hydra_config=True)
    except HydraException as err:
        raise SystemExit(f"{err}") from None
    if args.resolve:  # `${hydra:...}` resolves against the composed hydra node, as in a run
        from hydra.core.hydra_config import HydraConfig

        HydraConfig.instance().set_config(cfg)
    template = str(cfg.hydra.help.template)
    job = OmegaConf.to_container(cfg, resolve=False)
    job.pop("hydra")
    shown = OmegaConf.to_yaml(OmegaConf.create(job), resolve=bool(args.resolve))
    return string.Template(template).safe_substitute(CONFIG=shown)
