"""Compare an orthoimage with a georeferenced reference: geometric shift and PSNR.

The reference is resampled onto the ortho's grid with rasterio (GDAL's warper, bilinear), then
the shift between the two is measured by phase correlation (Kuglin & Hines 1975; the sub-pixel
part after Stone et al. 2001, a weighted plane fit of the cross-power spectrum's phase): the
integer peak of the cross-correlation of the Hann-windowed images, then a weighted
least-squares plane fit of the phase at low frequencies. PSNR is scikit-image's
(``skimage.metrics.peak_signal_noise_ratio``, the same formula to rounding) over the pixels
valid in both.

Why not ``skimage.registration.phase_cross_correlation`` for the shift (measured with
``bench/phase_correlation.py``: 256 x 256 px, 30 pairs per row of analytic non-periodic
textures, each shifted by a known uniform (-3, 3) px in both axes, Gaussian noise of the given
fraction of the image's standard deviation added to each; RMS of the shift error in px,
``upsample_factor=100``)::

    texture          noise  ours    skimage  skimage, Hann window + normalization=None
    flat 0.02-0.3/px 0      0.0021  1.85     0.0037  (its 1/100 px step)
    flat 0.02-0.3/px 0.05   0.0036  1.01     0.0039
    flat 0.02-0.3/px 0.2    0.0109  0.38     0.0056
    1/f 0.005-0.3/px 0      0.152   2.44     0.128
    1/f 0.005-0.3/px 0.05   0.152   2.43     0.131
    1/f 0.005-0.3/px 0.2    0.156   2.42     0.234

scikit-image as its documentation calls it (no window, phase normalisation) is misled by the
images' borders (0.4-2.4 px). Given our window and no normalisation it is close: better in three
rows (by 0.005-0.025 px), worse in three (by 0.0003-0.08 px), and never finer than its 1/100 px
step, where the plane fit has no step (0.002 px on clean pairs). Ours is kept, as the faster
(15-19 ms a pair against 21-79 ms, a loaded 2-core machine) and the more exact on clean
texture. The same table found our integer peak, then taken from the *normalised* (phase-only)
spectrum, wrong on noisy 1/f pairs (8.6 px RMS at noise 0.05, 16 px at 0.2: the whitening
lifts the noise): the peak is now the plain cross-correlation's (the 1/f rows above; the flat
rows within 0.0013 px of before).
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
    # the integer peak of the plain cross-correlation: the phase-only one (cross / |cross|)
    # whitens the noise too and loses the peak in noisy low-contrast pairs (module docstring)
    r = np.fft.ifft2(cross).real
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
    """Peak signal-to-noise ratio (dB) of ``a`` against the reference ``b`` over the mask:
    ``10 log10(peak^2 / MSE)``, peak = the reference's range (scikit-image's
    ``peak_signal_noise_ratio`` with that ``data_range``); equal images: infinity."""
    from skimage.metrics import peak_signal_noise_ratio

    x, ref = a[mask], b[mask]
    peak = peak if peak is not None else float(np.ptp(ref))
    if np.array_equal(x, ref):
        return float("inf")
    return float(peak_signal_noise_ratio(ref, x, data_range=peak))


def compare(ortho: str, reference: str) -> dict:
    """Shift (px, in the ortho's grid) and PSNR of an ortho against its reference."""
    a, b, m = reference_on_grid(reference, ortho)
    if m.sum() < 1024:
        raise CompareError(f"{ortho} and {reference} overlap on only {int(m.sum())} valid "
                           "pixels (at least 1024 are needed)")
    dy, dx = phase_correlation(a, b, m)
    return {"shift_rows_px": dy, "shift_cols_px": dx, "shift_px": float(np.hypot(dy, dx)),
            "psnr_db": float(psnr(a, b, m)), "pixels": int(m.sum())}
