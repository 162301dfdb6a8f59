"""mkdocs hook: turn the Sphinx roles of the docstrings (``:func:`x```) into cross-references.

The package's docstrings are plain text with double-backtick code and a few Sphinx roles
(``:mod:``, ``:func:``, ``:class:``, ``:meth:``, ``:data:``, ``:attr:``). Rendered as Markdown, a
role shows up as ``:func:<code>x</code>``; this hook makes it an *optional* autorefs
cross-reference to ``x`` (``mkdocs-autorefs``, which mkdocstrings installs): a link to the object's
entry when an API page documents it, else the code span alone (no warning, so ``--strict`` still
passes for references to objects no page shows). A target written ``~a.b.c`` shows only ``c``
(Sphinx's convention) and links to ``a.b.c``. It changes nothing else.
"""

from __future__ import annotations

import html
import re

_ROLE = re.compile(r":(?:py:)?(?:mod|func|class|meth|data|attr|obj|exc):<code>(~?)([^<]*)</code>")


def _replace(match: re.Match) -> str:
    tilde, target = match.groups()
    shown = target.rsplit(".", 1)[-1] if tilde else target
    ident = html.unescape(target).strip()
    if not re.fullmatch(r"[A-Za-z_][\w.]*", ident):  # not a dotted name: keep the code span
        return f"<code>{shown}</code>"
    return f'<autoref identifier="{html.escape(ident)}" optional><code>{shown}</code></autoref>'


def on_page_content(html_text: str, **kwargs) -> str:
    return _ROLE.sub(_replace, html_text)
