"""Readers of vendor product metadata into the engine's scene model (``orthorect-scene/1``).

:data:`READERS` names each reader by its product format; :func:`read_product` reads a product of
a named format, or of the format :func:`~orthorect.readers.detect.detect_product` finds.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from ..scene.model import SceneModel
from .detect import ProductError, detect_product
from .pleiades import read_dimap_physical
from .spot5 import read_spot5_geom
from .spot5_dimap import read_spot5_dimap
from .zy3 import read_zy3

__all__ = ["READERS", "ProductError", "detect_product", "read_dimap_physical", "read_product",
           "read_spot5_dimap", "read_spot5_geom", "read_zy3"]

#: product format -> reader (a ZY-3 folder, a Pléiades DIMAP v1.4 PHRDIMAP_*.XML, a SPOT-5 OSSIM
#: keyword list, a SPOT-5 DIMAP METADATA.DIM)
READERS: dict[str, Callable[[str | os.PathLike], SceneModel]] = {
    "zy3": read_zy3,
    "pleiades": read_dimap_physical,
    "spot5-geom": read_spot5_geom,
    "spot5-dimap": read_spot5_dimap,
}


def read_product(path: str | os.PathLike, fmt: str = "auto") -> tuple[str, SceneModel]:
    """The format and the scene model of the product at ``path``; ``fmt`` one of
    :data:`READERS` or ``"auto"`` (:func:`~orthorect.readers.detect.detect_product`, which
    raises :class:`~orthorect.readers.detect.ProductError` for an unrecognised product)."""
    if fmt == "auto":
        fmt = detect_product(str(path))
    elif fmt not in READERS:
        raise ProductError(f"unknown product format {fmt!r} (expected auto or one of "
                           f"{', '.join(READERS)})")
    return fmt, READERS[fmt](path)
