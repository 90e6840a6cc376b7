"""MkDocs hooks for ``make docs`` (``hooks:`` in mkdocs.yml).

``PENDING``: packages whose docstrings still give mkdocstrings warnings but which another
branch is rewriting (issue 15, part 8), so they are not edited here.  Their warnings
are still printed, as INFO lines starting with "pending docstring fix", and do not fail
``mkdocs build --strict``; a warning from any other module does.  Empty this tuple once
those packages are fixed (``make docs`` then holds them too).
"""

from __future__ import annotations

import logging

PENDING = ("src/sitstand/optimize/", "src/sitstand/scenarios/", "api/optimize.md",
           "api/scenarios.md")
"""Path prefixes (of a source file, or of the API page that renders it)."""


class _Pending(logging.Filter):
    """Turn a warning about a ``PENDING`` path into an INFO line saying so."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno == logging.WARNING:
            text = record.getMessage()
            if any(p in text for p in PENDING):
                record.levelno, record.levelname = logging.INFO, "INFO"
                record.msg, record.args = f"pending docstring fix: {text}", ()
        return True


def on_startup(command: str, dirty: bool) -> None:
    """Install the filter on the handlers of the ``mkdocs`` logger (the console's and
    ``--strict``'s counter): a handler's filters see every plugin's records (griffe's
    docstring warnings, autorefs' links), a logger's only its own."""
    for handler in logging.getLogger("mkdocs").handlers:
        if not any(isinstance(f, _Pending) for f in handler.filters):
            handler.addFilter(_Pending())
