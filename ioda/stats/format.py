"""The one way numbers and "mean ± CI" are written in reports and pages."""

from __future__ import annotations

import math

NA = "n/a"


def format_value(value: float | None, spec: str = ".3g") -> str:
    """``value`` in the format ``spec``; ``n/a`` for None or NaN; a negative number that
    rounds to zero without its minus sign.

    Example:
        >>> format_value(0.123456), format_value(float("nan")), format_value(2.5, ".2f")
        ('0.123', 'n/a', '2.50')
    """
    if value is None or (isinstance(value, float | int) and math.isnan(value)):
        return NA
    text = format(value, spec)
    return text[1:] if text.startswith("-") and _is_zero(text[1:]) else text  # no "-0.00"


def _is_zero(text: str) -> bool:
    try:
        return float(text) == 0
    except ValueError:
        return False


def format_mean_ci(mean: float | None, half: float | None = math.nan, spec: str = ".3g",
                   half_spec: str = ".2g") -> str:
    """``mean ± half`` (``mean`` alone when the half-width is NaN; ``n/a`` without a mean).

    Reports use significant digits (``.3g ± .2g``, the default); leaderboard pages fixed
    decimals (``spec=half_spec=".2f"``).

    Example:
        >>> format_mean_ci(2.5, 0.6454), format_mean_ci(0.8, 0.05, ".2f", ".2f")
        ('2.5 ± 0.65', '0.80 ± 0.05')
    """
    text = format_value(mean, spec)
    if text == NA or half is None or math.isnan(half):
        return text
    return f"{text} ± {format(half, half_spec)}"
