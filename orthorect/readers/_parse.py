"""Value parsing the readers share: every failure one :class:`~orthorect.errors.SceneError`
naming the file, the place (element path, key or line) and the value."""

from __future__ import annotations

from datetime import datetime, timedelta
from pathlib import Path
from xml.etree.ElementTree import Element

import numpy as np

from ..errors import SceneError
from ..io.xml import child
from ..io.xml import parse as parse_xml

__all__ = ["fail", "numbers", "seconds", "parse_dimap", "element", "text"]


def fail(path: Path, where: str, message: str) -> SceneError:
    """``FILE: WHERE: message``."""
    return SceneError(f"{path}: {where}: {message}")


def numbers(path: Path, text: str, where: str, n: int | None = None) -> np.ndarray:
    """The space-separated finite numbers of ``text`` found at ``where`` (exactly ``n`` of them,
    if given); ``numbers(path, *text(...))`` reads an element's."""
    try:
        vals = np.array([float(x) for x in text.split()], dtype=np.float64)
    except ValueError:
        raise fail(path, where, f"not a list of numbers: {text[:80]!r}") from None
    if vals.size == 0:
        raise fail(path, where, "empty")
    if n is not None and vals.size != n:
        raise fail(path, where, f"{vals.size} numbers, expected {n}")
    if not np.all(np.isfinite(vals)):
        raise fail(path, where, f"not finite: {text[:80]!r}")
    return vals


def seconds(t: datetime, origin: datetime) -> float:
    """Seconds from ``origin`` to ``t``, computed in whole microseconds."""
    return (t - origin) / timedelta(microseconds=1) * 1e-6


# -- DIMAP XML ----------------------------------------------------------------------------------

def parse_dimap(path: Path) -> Element:
    """The root element of a DIMAP file, parsed safely (:func:`orthorect.io.xml.parse`)."""
    return parse_xml(path, error=SceneError, what="a DIMAP file")


def element(path: Path, node: Element, where: str, *names: str) -> tuple[Element, str]:
    """The element reached from ``node`` (at the element path ``where``) through the child tags
    ``names``, and its element path."""
    for name in names:
        nxt = child(node, name)
        if nxt is None:
            raise fail(path, where, f"missing <{name}>")
        node, where = nxt, f"{where}/{name}"
    return node, where


def text(path: Path, node: Element, where: str, *names: str) -> tuple[str, str]:
    """The stripped text (maybe empty) of :func:`element`, and its element path."""
    el, where = element(path, node, where, *names)
    return (el.text or "").strip(), where
