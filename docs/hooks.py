"""mkdocs hook: render the Sphinx roles of the docstrings (``:func:`x```) as plain code.

The package's docstrings are plain text with double-backtick code and a few Sphinx roles
(``:mod:``, ``:func:``, ``:class:``, ``:meth:``, ``:data:``, ``:attr:``). Rendered as Markdown, a
role shows up as ``:func:<code>x</code>``; this hook drops the role prefix, and for a target written
``~a.b.c`` it shows only ``c`` (Sphinx's convention). It changes nothing else.
"""

from __future__ import annotations

import re

_ROLE = re.compile(r":(?:py:)?(?:mod|func|class|meth|data|attr|obj|exc):<code>(~?)([^<]*)</code>")


def _replace(match: re.Match) -> str:
    tilde, target = match.groups()
    if tilde:
        target = target.rsplit(".", 1)[-1]
    return f"<code>{target}</code>"


def on_page_content(html: str, **kwargs) -> str:
    return _ROLE.sub(_replace, html)
