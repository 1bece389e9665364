"""Conventions a reader had to choose, logged once per process.

A reader never guesses silently: where a product format leaves a convention open (a pixel origin,
a sign, a time scale) and the reader settles it (against a reference, or by the format's note), it
says so here, through the ``orthorect.readers`` logger at INFO level, once per process for each
(reader, convention) pair -- not once per file or per point. ``orthorect import`` shows these lines
on stderr.
"""

from __future__ import annotations

import logging

log = logging.getLogger("orthorect.readers")
_said: set[tuple[str, str]] = set()


def convention(reader: str, *texts: str) -> None:
    """Log each of ``texts`` (conventions ``reader`` chose), in order, unless already logged."""
    for text in texts:
        key = (reader, text)
        if key not in _said:
            _said.add(key)
            log.info("%s convention: %s", reader, text)


def said() -> list[tuple[str, str]]:
    """Every (reader, convention) logged so far in this process, in order (for tests)."""
    return sorted(_said)


def forget() -> None:
    """Forget what was logged (tests use this to see a reader's conventions again)."""
    _said.clear()
