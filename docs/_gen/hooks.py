"""mkdocs hook: the docstrings' reStructuredText roles (``:func:`solve```, ``:data:`X```)
shown as the code they name, and ``Example::`` as ``Example:``, on the API page."""

import re

_ROLE = re.compile(r":(?:func|data|class|mod|attr|meth|obj|exc):(?=<code>)")
_LITERAL = re.compile(r"(\w)::(</p>)")


def on_page_content(html, page, config, files):
    if not page.file.src_uri.startswith("reference/"):
        return html
    return _LITERAL.sub(r"\1:\2", _ROLE.sub("", html))
