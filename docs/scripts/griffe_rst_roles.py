"""A griffe extension for the API reference: render Sphinx roles in docstrings as code.

ioda's docstrings are Google style but use a few Sphinx roles (``:class:`IODA```,
``:func:`~ioda.build```). Markdown has no roles, so they would show as literal text; this
turns each into inline code of the name (``~`` keeps only the last component, as Sphinx
does), and a trailing ``::`` that introduces an indented literal block into ``:``.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|obj|exc|data|const):`(~?)([^`]+)`")
LITERAL = re.compile(r"(?<=\S)::$", re.MULTILINE)


def _role(match: re.Match) -> str:
    short, target = match.groups()
    return f"`{target.rsplit('.', 1)[-1] if short else target}`"


class RstRoles(griffe.Extension):
    """Rewrite Sphinx roles in every docstring griffe loads."""

    def on_object(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            text = ROLE.sub(_role, obj.docstring.value)
            obj.docstring.value = LITERAL.sub(":", text)
