"""Griffe extension for the API reference: Sphinx roles in docstrings shown as code.

The docstrings cross-reference in Sphinx style (``:class:`~pinrobust.phi.Phi```, ``:func:`simulate```,
``:data:`...```), which Markdown would print literally. This turns each role into inline code:
the last component with a leading ``~`` (``Phi``), else the name as written. The docstrings in
the package are not changed.
"""

from __future__ import annotations

import re

import griffe

ROLE = re.compile(r":(?:py:)?(?:class|func|meth|mod|data|attr|exc|obj|const):`(~?)([^`]+)`")


def _replace(match: re.Match) -> str:
    short, target = match.group(1), match.group(2)
    return f"`{target.rsplit('.', 1)[-1] if short else target}`"


def strip_roles(text: str) -> str:
    return ROLE.sub(_replace, text)


class RstRoles(griffe.Extension):
    """Rewrite the roles of every docstring griffe loads."""

    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = strip_roles(obj.docstring.value)
