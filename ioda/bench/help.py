"""``--help`` for ioda's Hydra apps, without Hydra's listing of every config group.

Hydra's own ``--help`` composes every config group twice to fill ``$APP_CONFIG_GROUPS``
and ``$HYDRA_CONFIG_GROUPS`` (about 2 s here, whether the template uses them or not).
This composes the app's config once and fills the same template: ``${ioda_groups:}``
lists the groups (see [group_listing][ioda.bench.configs.group_listing]) and
``$CONFIG`` is the config the given overrides compose.
"""

from __future__ import annotations

import string
from collections.abc import Sequence

from omegaconf import OmegaConf

HELP_FLAGS = ("--help", "-h")


def wants_help(argv: Sequence[str]) -> bool:
    """Whether the command line asks for the app's help (``--hydra-help`` is Hydra's)."""
    return any(arg in HELP_FLAGS for arg in argv)


def app_help(config_name: str, argv: Sequence[str]) -> str:
    """The app's help text for ``config_name`` in ``ioda.conf``, with ``argv``'s overrides.

    Raises:
        SystemExit: when the overrides do not compose, with Hydra's message (as a run
            with them would print).
    """
    from hydra import compose, initialize_config_module
    from hydra.errors import HydraException

    overrides = [arg for arg in argv if not arg.startswith("-")]
    try:
        with initialize_config_module("ioda.conf", version_base="1.3"):
            cfg = compose(config_name, overrides=overrides, return_hydra_config=True)
    except HydraException as err:
        raise SystemExit(f"{err}") from None
    template = str(cfg.hydra.help.template)
    with_hydra = OmegaConf.to_container(cfg, resolve=False)
    with_hydra.pop("hydra")
    return string.Template(template).safe_substitute(CONFIG=OmegaConf.to_yaml(with_hydra))
