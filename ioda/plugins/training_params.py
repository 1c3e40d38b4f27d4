"""The training parameters that the network plugins (Deep SVDD, the learned metric) share."""

from __future__ import annotations

from typing import Any

from ioda.core.validation import check_bool, check_float, check_int, check_seed


def check_training_params(owner: Any, *, min_batch_size: int = 1) -> None:
    """Check `owner`'s ``epochs``, ``batch_size``, ``lr``, ``weight_decay``, ``seed`` and ``progress``
    (a bool, or None: shown where stderr is a terminal).

    Args:
        owner: the plugin whose parameters these are.
        min_batch_size: the smallest ``batch_size`` its loss can use.

    Raises:
        IODAError: naming the owner, the first parameter out of range, its value and the
            accepted range.
    """
    check_int("epochs", owner.epochs, low=1, owner=owner)
    check_int("batch_size", owner.batch_size, low=min_batch_size, owner=owner)
    check_float("lr", owner.lr, low=0, low_open=True, owner=owner)
    check_float("weight_decay", owner.weight_decay, low=0, owner=owner)
    check_seed(owner.seed, owner=owner)
    if owner.progress is not None:  # None: a progress bar where stderr is a terminal
        check_bool("progress", owner.progress, owner=owner)
