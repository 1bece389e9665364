"""Synthetic terrain (ellipsoidal heights) and a reference texture, both in EPSG:4326."""

from __future__ import annotations

import numpy as np
from affine import Affine


def _fbm(rng: np.random.Generator, ny: int, nx: int, beta: float) -> np.ndarray:
    """Fractional-Brownian surface by spectral synthesis (power ∝ f^−beta), unit variance."""
    fy = np.fft.fftfreq(ny)[:, None]
    fx = np.fft.rfftfreq(nx)[None, :]
    # (in place, one spectrum-sized array at a time: the values of
    # amp * (normal + 1j * normal), the real parts drawn first)
    amp = fx * fx + fy * fy
    np.sqrt(amp, out=amp)
    amp[0, 0] = 1.0
    np.power(amp, -beta / 2, out=amp)
    amp[0, 0] = 0.0
    spec = np.empty(amp.shape, dtype=np.complex128)
    spec.real = rng.normal(size=amp.shape)
    spec.imag = rng.normal(size=amp.shape)
    spec.real *= amp
    spec.imag *= amp
    del amp
    # irfft2 as irfftn computes it (the inverse FFT along the rows, then the real inverse
    # along the columns: bitwise the same values), the first in place: one spectrum-sized
    # complex array less at the peak
    np.fft.ifft(spec, axis=0, out=spec)
    z = np.fft.irfft(spec, n=nx, axis=1)
    del spec
    z -= z.mean()
    z /= z.std()
    return z


def grid_for(bounds: tuple[float, float, float, float], cell_m: float
             ) -> tuple[Affine, int, int]:
    """Geotransform and size of a lon/lat grid of ~``cell_m`` cells covering ``bounds``."""
    west, south, east, north = bounds
    lat = np.radians(0.5 * (south + north))
    dlat = cell_m / 110574.0
    dlon = cell_m / (111320.0 * np.cos(lat))
    nx = int(np.ceil((east - west) / dlon)) + 1
    ny = int(np.ceil((north - south) / dlat)) + 1
    return Affine(dlon, 0, west, 0, -dlat, north), ny, nx


def terrain(rng: np.random.Generator, ny: int, nx: int, relief: float,
            base: float) -> np.ndarray:
    """Heights from ``base`` (plains) to ``base + relief`` (mountains) with real slopes.

    A rough fBm is multiplied by a smooth ramp so that one part of the grid is plain and the
    rest rises into mountains; ridges are sharpened by a power law.
    """
    rough = _fbm(rng, ny, nx, 3.2)
    rough = (rough - rough.min()) / (rough.max() - rough.min())
    ramp_dir = rng.uniform(0, 2 * np.pi)
    yy, xx = np.mgrid[0:ny, 0:nx]
    s = (np.cos(ramp_dir) * (xx / max(nx - 1, 1) - 0.5)
         + np.sin(ramp_dir) * (yy / max(ny - 1, 1) - 0.5))
    ramp = 1.0 / (1.0 + np.exp(-8.0 * s))
    z = ramp * rough**1.5
    z = (z - z.min()) / (z.max() - z.min())
    return base + relief * z


def texture(rng: np.random.Generator, ny: int, nx: int) -> np.ndarray:
    """A reference scene: fields, roads, buildings; float32 values in roughly 50-950."""
    img = _fbm(rng, ny, nx, 2.0)  # the fields
    img *= 140.0
    img += 480.0
    detail = _fbm(rng, ny, nx, 1.0)
    detail *= 40.0
    img += detail  # 480 + 140 fields + 40 detail, in place
    del detail
    # roads: a few straight bright lines, drawn by blocks of rows (the same values as on
    # full-size coordinate grids, a fraction of the memory)
    xx = np.arange(nx, dtype=np.float64)[None, :]
    roads = [(rng.uniform(0, np.pi), rng.uniform(-0.4, 0.4) * min(nx, ny)) for _ in range(6)]
    for r0 in range(0, ny, 1024):
        yy = np.arange(r0, min(r0 + 1024, ny), dtype=np.float64)[:, None]
        part = img[r0:r0 + yy.shape[0]]
        for ang, off in roads:
            d = np.abs(np.cos(ang) * (xx - nx / 2) + np.sin(ang) * (yy - ny / 2) - off)
            part[d < 2.0] = 850.0
    # buildings: dark and bright rectangles
    for _ in range(max(10, nx * ny // 20000)):
        cy, cx = rng.integers(0, ny), rng.integers(0, nx)
        hy, hx = rng.integers(2, 12, size=2)
        img[max(cy - hy, 0):cy + hy, max(cx - hx, 0):cx + hx] = rng.choice([120.0, 900.0])
    # band-limit like the optics do (the grid is at GSD/2): the image samples it without aliasing
    k = np.exp(-0.5 * (np.arange(-4, 5) / 1.2) ** 2)  # the optics PSF: sigma 0.6 GSD
    k /= k.sum()
    # (along rows, then along columns, by blocks: np.convolve(line, k, "same") of every line,
    # zeros outside, as nine shifted sums -- the same values to rounding, 1e-13 of them)
    blur_rows(img, k)
    blur_cols(img, k)
    return np.clip(img, 0, 1023, out=img).astype(np.float32)


def blur_rows(a: np.ndarray, k: np.ndarray, block: int = 256) -> None:
    """In place: each row of ``a`` becomes ``np.convolve(row, k, mode="same")`` (``k`` of odd
    length, at most the row's; zeros beyond the ends), computed by blocks of ``block`` rows."""
    n, h = a.shape[1], k.size // 2
    if k.size > n:
        raise ValueError(f"blur kernel of {k.size} taps longer than the rows ({n})")
    for r0 in range(0, a.shape[0], block):
        src = np.array(a[r0:r0 + block])
        out = a[r0:r0 + block]
        out *= k[h]
        for j in range(k.size):
            d = j - h  # out[i] += k[j] * src[i - d] (the convolution's flipped index)
            if d > 0:
                out[:, d:] += k[j] * src[:, :n - d]
            elif d < 0:
                out[:, :n + d] += k[j] * src[:, -d:]


def blur_cols(a: np.ndarray, k: np.ndarray, block: int = 256) -> None:
    """In place: each column of ``a`` becomes ``np.convolve(column, k, mode="same")``, by
    blocks of ``block`` contiguous rows (the original rows just above a block carried over)."""
    ny, h = a.shape[0], k.size // 2
    if k.size > ny:
        raise ValueError(f"blur kernel of {k.size} taps longer than the columns ({ny})")
    block = max(block, h)
    prev = a[:0].copy()  # the originals of rows [max(r0 - h, 0), r0)
    for r0 in range(0, ny, block):
        r1 = min(r0 + block, ny)
        lo, hi = r0 - prev.shape[0], min(r1 + h, ny)
        src = np.concatenate([prev, a[r0:hi]])  # originals of rows [lo, hi)
        prev = src[max(r1 - h, lo) - lo:r1 - lo].copy()
        out = a[r0:r1]
        out *= k[h]
        for j in range(k.size):
            d = j - h  # out[i] += k[j] * orig[i - d]
            if d == 0:
                continue
            i0, i1 = max(r0, lo + d), min(r1, hi + d)
            if i1 > i0:
                out[i0 - r0:i1 - r0] += k[j] * src[i0 - d - lo:i1 - d - lo]


def city(rng: np.random.Generator, ny: int, nx: int, cell_m: float, relief: float,
         base: float, towers: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A surface model of flat-roofed box buildings on gentle terrain (``--terrain city``):
    heights (ny, nx) and the roof mask (True on buildings).

    Blocks of about 60-100 m separated by streets hold 1-4 buildings each, 8-45 m tall; a few
    towers (``towers``, default one per 0.25 km², at least 2) of 80-150 m. Walls are vertical
    in the grid (one cell from street to roof) and roofs flat at the highest ground under the
    building plus its height: the renderer then sees real hidden ground behind every wall.
    """
    ground = base + relief * (_fbm(rng, ny, nx, 4.0) * 0.25 + 0.5)
    z = ground.copy()
    roof = np.zeros((ny, nx), dtype=bool)

    def put(r0: int, c0: int, hr: int, hc: int, height: float) -> None:
        r1, c1 = min(ny, r0 + hr), min(nx, c0 + hc)
        r0, c0 = max(0, r0), max(0, c0)
        if r1 - r0 < 2 or c1 - c0 < 2:
            return
        z[r0:r1, c0:c1] = ground[r0:r1, c0:c1].max() + height
        roof[r0:r1, c0:c1] = True

    block = max(8, int(round(rng.uniform(60, 100) / cell_m)))
    street = max(3, int(round(16 / cell_m)))
    for br in range(0, ny, block + street):
        for bc in range(0, nx, block + street):
            if rng.uniform() < 0.15:  # a square or a park
                continue
            for _ in range(int(rng.integers(1, 5))):
                hr, hc = (int(x) for x in rng.integers(max(3, block // 4), block + 1, size=2))
                r0 = br + int(rng.integers(0, max(1, block - hr + 1)))
                c0 = bc + int(rng.integers(0, max(1, block - hc + 1)))
                put(r0, c0, hr, hc, float(rng.uniform(8, 45)))
    area_km2 = ny * nx * cell_m * cell_m / 1e6
    n_towers = max(2, int(round(area_km2 / 0.25))) if towers is None else towers
    for _ in range(n_towers):
        side = max(3, int(round(rng.uniform(20, 40) / cell_m)))
        r0, c0 = int(rng.integers(0, max(1, ny - side))), int(rng.integers(0, max(1, nx - side)))
        put(r0, c0, side, side, float(rng.uniform(80, 150)))
    return z, roof
