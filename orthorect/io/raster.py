"""Raster and file writing with no half-written outputs: temporary name, then rename."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

import numpy as np
import rasterio

from .outputs import atomic_path

__all__ = ["atomic_path", "gdal_warnings", "write_geotiff"]


_SAID: set[str] = set()  # GDAL warnings passed on by this process


@contextlib.contextmanager
def gdal_warnings(what: str) -> Iterator[None]:
    """Pass GDAL's warnings raised inside the block (an unknown creation option, a value GDAL
    ignores: ``COMPRESS=FOO``) on once each per process, as warnings of the ``orthorect``
    logger naming ``what`` (e.g. the user's path); rasterio logs them to ``rasterio._env``,
    which nobody sees. Printed on stderr when the program configures no logging (Python's
    last resort)."""
    import logging

    seen: list[str] = []

    class _Keep(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            if record.levelno >= logging.WARNING:
                msg = record.getMessage().removeprefix("CPLE_NotSupported in ")
                msg = msg.removeprefix("CPLE_IllegalArg in ").removeprefix("CPLE_AppDefined in ")
                if msg not in seen and msg not in _SAID:
                    seen.append(msg)

    src = logging.getLogger("rasterio._env")
    keep = _Keep()
    src.addHandler(keep)
    try:
        yield
    finally:
        src.removeHandler(keep)
        log = logging.getLogger("orthorect")
        for msg in seen:
            _SAID.add(msg)
            log.warning("%s: GDAL: %s", what, msg)


def write_geotiff(path: str | os.PathLike, data: np.ndarray, transform=None, crs=None,
                  nodata: float | None = None, **options) -> None:
    """Write a (bands, rows, cols) or (rows, cols) array as a tiled, compressed GeoTIFF."""
    arr = data[None] if data.ndim == 2 else data
    profile = {
        "driver": "GTiff", "height": arr.shape[1], "width": arr.shape[2], "count": arr.shape[0],
        "dtype": arr.dtype.name, "tiled": True, "blockxsize": 256, "blockysize": 256,
        "compress": "deflate",
    }
    if arr.shape[1] < 256 or arr.shape[2] < 256:
        profile.update(tiled=False)
        profile.pop("blockxsize")
        profile.pop("blockysize")
    if transform is not None:
        profile["transform"] = transform
    if crs is not None:
        profile["crs"] = crs
    if nodata is not None:
        profile["nodata"] = nodata
    profile.update(options)
    with atomic_path(path) as tmp, rasterio.open(tmp, "w", **profile) as ds:
        ds.write(arr)
