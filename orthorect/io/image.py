"""What an ortho run needs to know of its image, read once (:class:`ImageInfo`): its size, a
crop's offset in its sensor image, its bands, type, nodata, colours, descriptions and tags.

The command line and a batch job read it once and pass it on: the crop's offset and size
(:func:`orthorect.open_model.model_for_image`), ``--height``'s flat surface, the output's bands
(:func:`orthorect.ortho.bands.band_layout` reads it as it reads a dataset: same attribute names)
and the STAC Item's datetime; only the reader thread (:mod:`orthorect.ortho.source`), which
reads the pixels, and an RPC read from the image itself (:func:`orthorect.rpc.read.read_gdal`)
open it again.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field

from ..errors import OrthoError, UsageError


class ImageError(OrthoError, UsageError):
    """The image cannot be read as a raster (exit status 2 on the command line)."""


@dataclass(frozen=True)
class ImageInfo:
    """The image's metadata as rasterio gives it (``name``, ``count``, ``dtypes``, ``nodata``,
    ``colorinterp``, ``descriptions`` keep rasterio's names and types)."""

    name: str
    height: int
    width: int
    count: int
    dtypes: tuple[str, ...]
    nodata: float | None
    colorinterp: tuple = ()  # rasterio.enums.ColorInterp per band
    descriptions: tuple[str | None, ...] = ()
    #: (line, sample) of the crop in its sensor image that a geotransform states: a pure
    #: integer translation without a CRS (what ``gdal_translate -srcwin`` of a raw image, OTB
    #: and shareloc write and read); None when the image says nothing of the kind
    offset: tuple[int, int] | None = None
    #: the default and ``IMAGERY`` metadata domains (acquisition times for the STAC Item)
    tags: dict = field(default_factory=dict)
    #: band 1's colour table (index -> RGBA) of a paletted image, else None
    colormap: dict | None = None
    #: the image has a per-dataset mask band of its own (an internal mask or a ``.msk``
    #: sidecar, GDAL's RFC 15): its 0 pixels are not valid, as gdalwarp reads them
    mask: bool = False

    @property
    def size(self) -> tuple[int, int]:
        """(lines, samples)."""
        return self.height, self.width


def _offset(t, crs, gcps) -> tuple[int, int] | None:
    if crs is not None or gcps or (t.a, t.b, t.d, t.e) != (1.0, 0.0, 0.0, 1.0):
        return None
    if (t.c, t.f) == (0.0, 0.0) or t.c != int(t.c) or t.f != int(t.f) or t.c < 0 or t.f < 0:
        return None
    return int(t.f), int(t.c)


def _has_mask_band(ds) -> bool:
    """Whether ``ds`` has a per-dataset mask band (not alpha, not nodata: those are read as
    they are)."""
    from rasterio.enums import MaskFlags

    flags = ds.mask_flag_enums[0] if ds.count else ()
    return MaskFlags.per_dataset in flags and MaskFlags.alpha not in flags


def _colormap(ds) -> dict | None:
    """Band 1's colour table when the image is paletted (its output keeps it)."""
    from rasterio.enums import ColorInterp

    if ds.count < 1 or ds.colorinterp[0] != ColorInterp.palette:
        return None
    try:
        return dict(ds.colormap(1))
    except ValueError:  # palette interpretation without a table
        return None


def read_image_info(image: str | os.PathLike) -> ImageInfo:
    """The :class:`ImageInfo` of ``image`` (one ``rasterio.open``).

    Raises ImageError ``IMAGE PATH: not a raster GDAL can read (...)``.
    """
    import rasterio
    import rasterio.errors

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            with rasterio.open(image) as ds:
                return ImageInfo(
                    name=ds.name, height=ds.height, width=ds.width, count=ds.count,
                    dtypes=tuple(ds.dtypes), nodata=ds.nodata,
                    colorinterp=tuple(ds.colorinterp), descriptions=tuple(ds.descriptions),
                    offset=_offset(ds.transform, ds.crs, ds.gcps[0]),
                    tags={**ds.tags(), **ds.tags(ns="IMAGERY")}, colormap=_colormap(ds),
                    mask=_has_mask_band(ds))
    except rasterio.errors.RasterioIOError as exc:
        raise ImageError(f"IMAGE {image}: not a raster GDAL can read ({exc})") from None
