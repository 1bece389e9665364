"""Which product a file or folder is, from its content (``orthorect import``'s auto format)."""

from __future__ import annotations

import re
from pathlib import Path

from ..errors import OrthorectError


class ProductError(OrthorectError, ValueError):
    """The product format could not be recognised."""


def detect_product(path: str) -> str:
    """The product format of a file or folder, from its content."""
    p = Path(path)
    if p.is_dir():
        if list(p.glob("*_att.txt")) and list(p.glob("*.cbr")):
            return "zy3"
        raise ProductError(f"{p}: a folder, but not a ZY-3 product (no *_att.txt / *.cbr); "
                       "use --format")
    text = p.read_bytes()[:1 << 20].decode("utf-8", "replace")
    if "PHR_Dimap_Document" in text[:4096]:
        return "pleiades"
    if re.search(r"<Dimap_Document[\s>]", text[:4096]) and (
            re.search(r"<MISSION>\s*SPOT\s*</MISSION>", text)
            or "METADATA.DIM" in p.name.upper()):
        return "spot5-dimap"  # the reader refuses other SPOT missions, naming the element
    if "ossimSpot5Model" in text:
        return "spot5-geom"
    raise ProductError(f"{p}: unrecognised product (ZY-3 folder, Pléiades DIMAP v1.4, "
                       "SPOT-5 OSSIM geom, SPOT-5 DIMAP METADATA.DIM); use --format")
