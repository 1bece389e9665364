"""``orthorect batch``: many scenes, in-process or on Dask."""

from __future__ import annotations

from ..batch import batch

__all__ = ["batch"]
