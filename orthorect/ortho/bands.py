"""The output's bands from the image's: which bands are resampled as data, the output type
(``-ot``), the colour interpretation and descriptions carried over, and the alpha band (the
image's own, or ``--dst-alpha``).

An alpha band is a mask, never resampled as data (GDAL's RFC 15 masks and ``gdalwarp
-dstalpha`` behave so): a source pixel is valid where the image's alpha is non-zero and its
value is not the image's nodata; an output pixel is valid where the resampling of the data
bands found a value (no invalid source pixel under a non-zero weight of its kernel), and its
alpha is then :func:`alpha_max` of the type, else 0.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..engine.resample import to_dtype
from .options import OptionError, OrthoOptions
from .plan import lossy

log = logging.getLogger("orthorect.ortho")


def alpha_max(dtype: str) -> float:
    """The alpha of a valid pixel: 255 for Byte and for floats (``gdalwarp -dstalpha``'s
    default), the type's largest value for the other integers (65535 for UInt16, 127 for
    Int8, whose 255 wrapped to -1: every pixel transparent)."""
    dt = np.dtype(dtype)
    if dt.kind in "iu" and dt != np.uint8:
        return float(np.iinfo(dt).max)
    return 255.0


def alpha_is_mask(dtype: str, count: int) -> bool:
    """Whether GDAL reads the last band of a ``count``-band output as its mask: only the alpha
    of grey + alpha or RGB + alpha (2 or 4 bands) of Byte or UInt16 (GDAL's
    ``GDALRasterBand::GetMaskFlags``, RFC 15). Otherwise GDAL says every pixel is valid, so
    the writer adds a per-dataset mask band equal to alpha > 0."""
    return count in (2, 4) and np.dtype(dtype).name in ("uint8", "uint16")


@dataclass
class BandLayout:
    """How the image's bands become the output's (0-based band indexes)."""

    data: list[int]  # the image bands resampled as data, in output order
    # the band of a source window that masks its pixels: the image's alpha band, or its own
    # mask band read after its bands (``src_mask``: :class:`~.source.Source` ``with_mask``)
    src_alpha: int | None
    dtype: str  # the output type (numpy name)
    alpha: bool  # the output ends with an alpha band
    colorinterp: list[str]  # of the output bands (rasterio ColorInterp names)
    descriptions: list[str | None]
    colormap: dict | None = None  # a paletted image's colour table, kept on band 1
    src_mask: bool = False  # the image has a mask band of its own (GDAL's RFC 15)

    @property
    def masked(self) -> bool:
        """Whether the source's pixels are masked (an alpha or a mask band): resampled as
        float with NaN at invalid pixels (:meth:`masked_source`), never as data."""
        return self.src_alpha is not None

    @property
    def count(self) -> int:
        """Bands of the output."""
        return len(self.data) + (1 if self.alpha else 0)

    def masked_source(self, window: np.ndarray, src_nodata: float | None) -> np.ndarray:
        """The data bands of a source window (all image bands) as float32 with NaN at every
        invalid pixel: alpha 0, or the image's nodata (then resampled with NaN as nodata)."""
        d = window[self.data].astype(np.float32)
        if src_nodata is not None and not np.isnan(src_nodata):
            d[d == np.float32(src_nodata)] = np.nan
        if self.src_alpha is not None:
            d[:, window[self.src_alpha] == 0] = np.nan
        return d

    def with_alpha(self, vals: np.ndarray, fill: float) -> np.ndarray:
        """Resampled data bands ``(bands, n)`` float32, NaN where no value, as the output block
        ``(count, n)``: the values in the output type (``fill`` where none) and the alpha
        band, :func:`alpha_max` where any band has a value."""
        valid = ~np.all(np.isnan(vals), axis=0)
        data = np.where(np.isnan(vals), np.float32(fill), vals)
        out = np.empty((self.count, vals.shape[1]), dtype=self.dtype)
        out[:-1] = to_dtype(data, self.dtype, None)
        out[-1] = np.where(valid, alpha_max(self.dtype), 0).astype(self.dtype)
        return out


def band_layout(src, opts: OrthoOptions) -> BandLayout:
    """The :class:`BandLayout` of the open rasterio dataset ``src`` under ``opts``; says once
    (a warning) when ``-ot`` is an integer type narrower than the image's, whose values are
    then clipped to its range."""
    from rasterio.enums import ColorInterp

    interp = [c.name for c in src.colorinterp]
    alpha_bands = [i for i, c in enumerate(src.colorinterp) if c == ColorInterp.alpha]
    if len(alpha_bands) > 1:
        raise OptionError(f"IMAGE {src.name}: {len(alpha_bands)} alpha bands; expected one")
    src_alpha = alpha_bands[0] if alpha_bands else None
    data = [i for i in range(src.count) if i != src_alpha]
    # an image's own mask band (not alpha, not nodata): read after its bands, a mask as alpha is
    src_mask = src_alpha is None and bool(getattr(src, "mask", False))
    if not data:
        raise OptionError(f"IMAGE {src.name}: only an alpha band, no data to orthorectify")
    dtype = opts.dtype or src.dtypes[0]
    _say_clipping(src.dtypes[0], dtype, opts.nodata)
    alpha = src_alpha is not None or opts.dst_alpha  # (a mask band gives no alpha band)
    if alpha and not opts.cog and lossy(opts.creation_options):
        log.warning("--co COMPRESS=%s with an alpha band: the alpha is compressed with loss "
                    "too (pixels at its edges change validity); --cog makes it an exact mask, "
                    "or give a lossless COMPRESS", opts.creation_options.get("COMPRESS"))
    colorinterp = [interp[i] for i in data] + (["alpha"] if alpha else [])
    desc = list(src.descriptions)
    descriptions = [desc[i] for i in data] + (
        [desc[src_alpha] if src_alpha is not None else "alpha"] if alpha else [])
    colormap = getattr(src, "colormap", None)
    if not isinstance(colormap, dict) or (data[:1] != [0]):  # only band 1's, kept as band 1
        colormap = None
    if colormap is not None and opts.resampling != "nearest":
        log.warning("IMAGE %s is paletted: %s resampling mixes its colour indices (values "
                    "that are no colour of it); -r near keeps them", src.name, opts.resampling)
    return BandLayout(data=data, src_alpha=src.count if src_mask else src_alpha, dtype=dtype,
                      alpha=alpha, colorinterp=colorinterp, descriptions=descriptions,
                      colormap=colormap, src_mask=src_mask)


def _say_clipping(src_dtype: str, dtype: str, nodata: float | None = None) -> None:
    """One warning when values of ``src_dtype`` may not fit the integer type ``dtype``; it
    also says when ``nodata`` is the end values are clipped to (``-ot Byte --nodata 255`` of a
    16-bit scene: every pixel above 255 becomes nodata, most of the scene)."""
    s, d = np.dtype(src_dtype), np.dtype(dtype)
    if d.kind not in "iu" or s == d:
        return
    info = np.iinfo(d)
    if s.kind in "iu":
        si = np.iinfo(s)
        if si.min >= info.min and si.max <= info.max:
            return
    lo = np.iinfo(s).min if s.kind in "iu" else -np.inf
    hi = np.iinfo(s).max if s.kind in "iu" else np.inf
    also = ""
    if nodata is not None and ((nodata == info.max and hi > info.max)
                               or (nodata == info.min and lo < info.min)):
        also = (f"; those clipped to {nodata:g} become nodata (--nodata {nodata:g}): give a "
                "nodata inside the range")
    log.warning("-ot %s: values outside %d..%d are clipped to that range (the image is %s)%s",
                _gdal_name(dtype), info.min, info.max, _gdal_name(src_dtype), also)


def _gdal_name(dtype: str) -> str:
    from .options import DTYPES

    return next((g for g, n in DTYPES.items() if n == np.dtype(dtype).name), str(dtype))
