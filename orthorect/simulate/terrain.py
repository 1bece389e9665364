"""Synthetic terrain (ellipsoidal heights, EPSG:4326); the reference texture is texture.py."""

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
