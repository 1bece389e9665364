"""Safe XML reading shared by the DIMAP readers (Pléiades v1.4, SPOT-5): defusedxml, no DTD,
entity or external reference accepted; element lookup by local name (namespaces ignored); every
error a :class:`~orthorect.errors.SceneError` naming the file."""

from __future__ import annotations

from pathlib import Path
from xml.etree.ElementTree import Element, ParseError

from defusedxml import DefusedXmlException
from defusedxml import ElementTree as SafeET

from ..errors import SceneError

XML_MAX_BYTES = 64 * 1024 * 1024


def fail(path: Path, where: str, message: str) -> SceneError:
    """``FILE: ELEMENT PATH: message``."""
    return SceneError(f"{path}: {where}: {message}")


def local(tag: object) -> str:
    """An element's tag without its namespace."""
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def parse(path: Path) -> Element:
    """The root element of the XML file ``path`` (at most :data:`XML_MAX_BYTES`)."""
    try:
        size = path.stat().st_size
        if size > XML_MAX_BYTES:
            raise SceneError(f"{path}: {size} bytes is too large for a DIMAP file")
        data = path.read_bytes()
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        return SafeET.fromstring(data, forbid_dtd=True, forbid_entities=True,
                                 forbid_external=True)
    except DefusedXmlException as exc:
        raise SceneError(f"{path}: refused unsafe XML ({type(exc).__name__}: DTDs, entity "
                         f"declarations and external references are not accepted)") from None
    except ParseError as exc:
        raise SceneError(f"{path}: not well-formed XML ({exc})") from None


def child(node: Element, name: str) -> Element | None:
    """The first child of ``node`` named ``name`` (local name), or None."""
    for c in node:
        if local(c.tag) == name:
            return c
    return None


def children(node: Element, name: str) -> list[Element]:
    """Every child of ``node`` named ``name`` (local name)."""
    return [c for c in node if local(c.tag) == name]
