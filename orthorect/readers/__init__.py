"""Readers of vendor product metadata into the engine's scene model (``orthorect-scene/1``)."""

from __future__ import annotations

from .pleiades import read_dimap_physical
from .zy3 import read_zy3

__all__ = ["read_dimap_physical", "read_zy3"]
