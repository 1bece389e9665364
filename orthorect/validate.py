"""Compare an orthoimage with a georeferenced reference: geometric shift and PSNR.

The reference is resampled onto the ortho's grid with rasterio (GDAL's warper, bilinear), then
the shift between the two is measured by phase correlation: the integer peak of the normalised
cross-power spectrum, then a weighted least-squares plane fit of its phase at low frequencies
(accurate to a few thousandths of a pixel for a pure translation).
"""

from __future__ import annotations

import numpy as np
import rasterio
import rasterio.errors
from rasterio.warp import Resampling, reproject

from .errors import OrthorectError


class CompareError(OrthorectError, ValueError):
    """The two rasters cannot be compared (not georeferenced, no overlap, unreadable)."""


def reference_on_grid(reference: str, ortho: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ortho band 1, reference resampled on the ortho grid, mask of pixels valid in both)."""
    for name, path in (("ORTHO", ortho), ("REFERENCE", reference)):
        try:
            with rasterio.open(path) as ds:
                crs = ds.crs
        except rasterio.errors.RasterioIOError as exc:
            raise CompareError(f"{name} {path}: not a raster GDAL can read ({exc})") from None
        if crs is None:
            raise CompareError(f"{name} {path}: not georeferenced (no CRS); compare needs two "
                               "georeferenced rasters")
    with rasterio.open(ortho) as o:
        a = o.read(1).astype(np.float64)
        valid = o.read_masks(1) > 0
        if o.nodata is not None and np.isnan(o.nodata):
            valid &= np.isfinite(a)
        dst = np.full(a.shape, np.nan)
        with rasterio.open(reference) as r:
            reproject(rasterio.band(r, 1), dst, dst_transform=o.transform, dst_crs=o.crs,
                      resampling=Resampling.bilinear, dst_nodata=np.nan)
    valid &= np.isfinite(dst)
    return a, dst, valid


def phase_correlation(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    """Shift (rows, cols) that moves ``b`` onto ``a``: ``a(x) ≈ b(x − shift)``."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    sl = (slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    a, b, m = a[sl], b[sl], mask[sl]
    a = np.where(m, a - a[m].mean(), 0.0)
    b = np.where(m, b - b[m].mean(), 0.0)
    win = np.outer(np.hanning(a.shape[0]), np.hanning(a.shape[1]))
    fa, fb = np.fft.fft2(a * win), np.fft.fft2(b * win)
    cross = fa * np.conj(fb)
    r = np.fft.ifft2(cross / np.maximum(np.abs(cross), 1e-12)).real
    iy, ix = np.unravel_index(np.argmax(r), r.shape)
    iy = iy - r.shape[0] if iy > r.shape[0] // 2 else iy
    ix = ix - r.shape[1] if ix > r.shape[1] // 2 else ix
    fy = np.fft.fftfreq(a.shape[0])[:, None]
    fx = np.fft.fftfreq(a.shape[1])[None, :]
    # remove the integer part, then fit phase = -2π (fy·dy + fx·dx) at low frequencies
    resid = cross * np.exp(2j * np.pi * (fy * iy + fx * ix))
    sel = (np.hypot(fx, fy) < 0.15) & (np.hypot(fx, fy) > 0)
    ph = np.angle(resid[sel])
    w = np.abs(resid[sel])
    gy = np.broadcast_to(fy, resid.shape)[sel]
    gx = np.broadcast_to(fx, resid.shape)[sel]
    design = -2 * np.pi * np.stack([gy, gx], axis=1) * np.sqrt(w)[:, None]
    sol, *_ = np.linalg.lstsq(design, ph * np.sqrt(w), rcond=None)
    return float(iy + sol[0]), float(ix + sol[1])


def psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray, peak: float | None = None) -> float:
    """Peak signal-to-noise ratio (dB) over the mask; peak = the reference's range."""
    d = (a - b)[mask]
    peak = peak if peak is not None else float(np.ptp(b[mask]))
    mse = float(np.mean(d * d))
    return float("inf") if mse == 0 else 10 * np.log10(peak * peak / mse)


def compare(ortho: str, reference: str) -> dict:
    """Shift (px, in the ortho's grid) and PSNR of an ortho against its reference."""
    a, b, m = reference_on_grid(reference, ortho)
    if m.sum() < 1024:
        raise CompareError(f"{ortho} and {reference} overlap on only {int(m.sum())} valid "
                           "pixels (at least 1024 are needed)")
    dy, dx = phase_correlation(a, b, m)
    return {"shift_rows_px": dy, "shift_cols_px": dx, "shift_px": float(np.hypot(dy, dx)),
            "psnr_db": float(psnr(a, b, m)), "pixels": int(m.sum())}
