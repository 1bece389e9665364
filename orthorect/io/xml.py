"""Safe XML reading, shared by the DIMAP scene readers (Pléiades v1.4, SPOT-5) and the RPC readers
(DIMAP, DigitalGlobe): :mod:`defusedxml` with DTDs refused outright, so no entity is ever expanded
and no external resource is ever fetched; files of at most :data:`XML_MAX_BYTES`; element lookup
by local name (namespaces ignored). Every error is the caller's error class, naming the file."""

from __future__ import annotations

from pathlib import Path
from xml.etree.ElementTree import Element, ParseError

from defusedxml import DefusedXmlException
from defusedxml import ElementTree as SafeET

XML_MAX_BYTES = 64 * 1024 * 1024


def local(tag: object) -> str:
    """An element's tag without its namespace."""
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def parse(path: Path, *, error: type[Exception], what: str) -> Element:
    """The root element of the XML file ``path`` (at most :data:`XML_MAX_BYTES`), parsed safely.

    Failures raise ``error`` naming the file; ``what`` names the kind of file in the size
    message (``"a DIMAP file"``: "... bytes is too large for a DIMAP file").
    """
    try:
        size = path.stat().st_size
        if size > XML_MAX_BYTES:
            raise error(f"{path}: {size} bytes is too large for {what}")
        data = path.read_bytes()
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        return SafeET.fromstring(data, forbid_dtd=True, forbid_entities=True,
                                 forbid_external=True)
    except DefusedXmlException as exc:
        raise error(f"{path}: refused unsafe XML ({type(exc).__name__}: DTDs, entity "
                    f"declarations and external references are not accepted)") from None
    except ParseError as exc:
        raise error(f"{path}: not well-formed XML ({exc})") from None
    except (LookupError, ValueError) as exc:  # expat: an unknown or unsupported encoding
        raise error(f"{path}: cannot read its XML: {exc}") from None


def child(node: Element, name: str) -> Element | None:
    """The first child of ``node`` named ``name`` (local name), or None."""
    for c in node:
        if local(c.tag) == name:
            return c
    return None


def children(node: Element, name: str) -> list[Element]:
    """Every child of ``node`` named ``name`` (local name)."""
    return [c for c in node if local(c.tag) == name]


def find(node: Element, *names: str) -> Element | None:
    """The first descendant (any depth) whose local tag is the last of ``names``, reached
    through the others in order; None where there is none."""
    current: list[Element] = [node]
    for name in names:
        nxt = [e for c in current for e in c.iter() if e is not c and local(e.tag) == name]
        if not nxt:
            return None
        current = nxt
    return current[0]
