"""Readers of vendor product metadata into the engine's scene model (``orthorect-scene/1``)."""

from __future__ import annotations

from .pleiades import read_dimap_physical
from .spot5 import read_spot5_geom
from .spot5_dimap import read_spot5_dimap
from .zy3 import read_zy3

__all__ = ["read_dimap_physical", "read_spot5_dimap", "read_spot5_geom", "read_zy3"]
