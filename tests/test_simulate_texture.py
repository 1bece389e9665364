"""The simulator's procedural texture (orthorect/simulate/texture.py): its tiles are the value
the definition gives pixel by pixel, tiles agree whatever batch made them, the tiled sampler
is the whole-grid bilinear, the texture holds fields, detail, roads and buildings,
band-limited; a scene is reproduced bit for bit by its seed; memory does not grow with the
scene."""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys

import numpy as np
import pytest
import rasterio
from affine import Affine

from orthorect.dem import Grid
from orthorect.simulate import texture as tx


def _lowbias32(x: int) -> int:
    """C. Wellons' lowbias32 in Python integers (the hash the texture is defined with)."""
    x &= 0xFFFFFFFF
    x ^= x >> 16
    x = (x * 0x7FEB352D) & 0xFFFFFFFF
    x ^= x >> 15
    x = (x * 0x846CA68B) & 0xFFFFFFFF
    x ^= x >> 16
    return x


def _b3(x: np.ndarray) -> np.ndarray:
    """The cubic B-spline (de Boor): 2/3 - x^2 + |x|^3 / 2 on |x| < 1, (2 - |x|)^3 / 6 on
    1 <= |x| < 2, 0 beyond."""
    a = np.abs(x)
    return np.where(a < 1, 2 / 3 - a * a + a ** 3 / 2, np.where(a < 2, (2 - a) ** 3 / 6, 0.0))


def _phi(x: float) -> float:
    return 0.5 * math.erfc(-x / math.sqrt(2))


def _direct(spec: tx.TextureSpec, r: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The definition evaluated at pixels (r, c) in float64: the octaves' lattice values
    (hashed with the Python-integer hash) times B-spline weights of the distances, the roads'
    and buildings' boxes blurred by the PSF with math.erf, drawn in order, clipped."""
    r, c = np.asarray(r, dtype=float), np.asarray(c, dtype=float)
    v = np.full(r.shape, tx.MEAN)
    hash_ = np.vectorize(_lowbias32, otypes=[np.int64])
    for s, key, (orow, ocol), amp in zip(tx.SPACINGS, spec.keys, spec.offsets, spec.amps,
                                         strict=True):
        y, x = (r + orow) / s, (c + ocol) / s
        for dy in range(-1, 3):
            for dx in range(-1, 3):
                iy, ix = np.floor(y) + dy, np.floor(x) + dx
                h = hash_(ix.astype(np.int64) + hash_(iy.astype(np.int64) + key))
                lat = (h >> 8) * 2.0 ** -23 - 1.0
                v += amp * lat * _b3(y - iy) * _b3(x - ix)
    erf = np.vectorize(math.erf)
    k = 1 / (tx.SIGMA * math.sqrt(2))
    rc, cc = spec.centre
    for cs, sn, off in spec.roads:
        d = cs * (c - cc) + sn * (r - rc) - off
        alpha = 0.5 * (erf((tx.ROAD_HALF - d) * k) - erf((-tx.ROAD_HALF - d) * k))
        alpha[np.abs(d) >= tx.ROAD_HALF + tx.REACH] = 0.0
        v += alpha * (tx.ROAD_DN - v)
    for cy in range((int(r.min()) - 64) // 32, (int(r.max()) + 64) // 32):
        for cx in range((int(c.min()) - 64) // 32, (int(c.max()) + 64) // 32):
            hb = _lowbias32(cx + _lowbias32(cy + spec.building_key))
            if (hb & 0xFFFF) >= tx.BUILDING_P16:
                continue
            h2 = _lowbias32(hb)
            by, bx = cy * 32 + 4 + (h2 & 0xFF) % 24, cx * 32 + 4 + ((h2 >> 8) & 0xFF) % 24
            hy, hx = 2 + ((h2 >> 16) & 0xFF) % 10, 2 + (h2 >> 24) % 10
            dn = tx.BUILDING_DN[(hb >> 16) & 1]
            ya, yb, xa, xb = by - hy - 0.5, by + hy - 0.5, bx - hx - 0.5, bx + hx - 0.5
            near = ((r > ya - tx.REACH) & (r < yb + tx.REACH)
                    & (c > xa - tx.REACH) & (c < xb + tx.REACH))
            ay = 0.5 * (erf((yb - r) * k) - erf((ya - r) * k))
            ax = 0.5 * (erf((xb - c) * k) - erf((xa - c) * k))
            alpha = np.where(near, ay * ax, 0.0)
            v += alpha * (dn - v)
    return np.clip(v, 0, 1023)


def _spec(seed=3, rows=3000, cols=2800):
    return tx.TextureSpec.draw(np.random.default_rng(seed), rows, cols)


def test_hash_and_phi_are_what_the_texture_is_defined_with():
    xs = np.array([0, 1, 2, 12345, 2 ** 31, 2 ** 32 - 1])
    assert tx.mix(xs).tolist() == [_lowbias32(int(x)) for x in xs]
    x = np.linspace(-7, 7, 1001)
    assert np.max(np.abs(tx.phi(x) - np.array([_phi(v) for v in x]))) < 1e-6
    w = tx.bspline_weights(np.array([0.0, 0.3, 0.999]))
    for t, row in zip([0.0, 0.3, 0.999], w, strict=True):
        np.testing.assert_allclose(row, _b3(t - np.array([-1, 0, 1, 2])), atol=1e-15)


def _check_tile(spec, origin, rr=None, cc=None):
    """A tile (two float32 matrix products) against the float64 per-pixel definition on
    2000 of its pixels (or ``rr``, ``cc``): within float32 rounding."""
    tile = tx.make_tiles(spec, np.array([origin]))[0]
    if rr is None:
        rng = np.random.default_rng(origin[0] + origin[1])
        rr, cc = rng.integers(0, tx.TILE, 2000), rng.integers(0, tx.TILE, 2000)
    want = _direct(spec, origin[0] + rr, origin[1] + cc)
    assert np.max(np.abs(tile[rr, cc] - want)) < 2e-3
    return tile


@pytest.mark.parametrize("origin", [(0, 0), (512, 2560), (2816, 1792)])
def test_tiles_are_the_definition_pixel_by_pixel(origin):
    _check_tile(_spec(), origin)


def test_roads_and_buildings_are_the_definition():
    """The pixels within 12 px of a road, and those of every building's box and blur."""
    spec = _spec()
    cs, sn, off = spec.roads[0]
    rc, cc = spec.centre
    r, c = rc + sn * off, cc + cs * off  # a point on the road
    t0 = (int(r) // tx.TILE * tx.TILE, int(c) // tx.TILE * tx.TILE)
    rr, cc2 = np.mgrid[0:tx.TILE, 0:tx.TILE]
    d = cs * (cc2 + t0[1] - cc) + sn * (rr + t0[0] - rc) - off
    near = np.abs(d) < 12
    tile = _check_tile(spec, t0, rr[near], cc2[near])
    assert np.mean(tile[np.abs(d) < 0.5]) > 700  # the road's middle is bright
    # buildings: the dark or bright pixels and 8 px around them
    org = (1024, 1024)
    tile = tx.make_tiles(spec, np.array([org]))[0]
    on = (tile < 200) | (tile > 870)
    near = np.zeros_like(on)
    for k in range(-8, 9):
        near |= np.roll(np.roll(on, k, 0), 0, 1) | np.roll(on, k, 1)
    assert on.sum() > 20
    _check_tile(spec, org, *np.nonzero(near))


def test_tiles_do_not_depend_on_their_batch():
    spec = _spec(seed=4, rows=9000, cols=9000)
    org = np.array([[r, c] for r in (0, 256, 4096, 8704) for c in (0, 768, 5120)])
    together = tx.make_tiles(spec, org)
    for k in (0, 5, 11):
        alone = tx.make_tiles(spec, org[k:k + 1])[0]
        assert np.array_equal(alone, together[k])
    with pytest.raises(ValueError, match="multiples"):
        tx.make_tiles(spec, np.array([[3, 0]]))


def test_tiled_sampler_is_the_whole_grid_bilinear(tmp_path):
    """TiledTexture.sample (tiles made on demand, dropped, made again) is Grid.sample on the
    texture assembled whole, bit for bit, NaN outside; the file it writes is that texture."""
    rows, cols = 700, 900
    spec = tx.TextureSpec.draw(np.random.default_rng(5), rows, cols)
    tr = Affine(1e-5, 0, 112.0, 0, -1e-5, 35.0)
    org = np.array([[r, c] for r in range(0, rows, 256) for c in range(0, cols, 256)])
    tiles = tx.make_tiles(spec, org)
    whole = np.zeros((rows, cols), np.float32)
    for (r0, c0), t in zip(org, tiles, strict=True):
        whole[r0:r0 + 256, c0:c0 + 256] = t[:rows - r0, :cols - c0][:256, :256]
    grid = Grid(whole, tr, "EPSG:4326")
    rng = np.random.default_rng(6)
    path = tmp_path / "t.tif"
    with tx.tiled_writer(path, rows, cols, tr, **tx.TEXTURE_CO) as ds:
        tt = tx.TiledTexture(spec, tr, ds, keep=1)
        for _ in range(6):  # batches in different places: tiles dropped and made again
            lon = 112.0 + rng.uniform(-0.0005, cols * 1e-5 + 0.0005, 3000)
            lat = 35.0 - rng.uniform(-0.0005, rows * 1e-5 + 0.0005, 3000)
            got, want = tt.sample(lon, lat), grid.sample(lon, lat)
            assert np.array_equal(np.isnan(got), np.isnan(want))
            assert np.isnan(got).any() and np.isfinite(got).any()
            ok = np.isfinite(want)
            assert np.array_equal(got[ok], want[ok])
        # across tile borders and corners: the four corners in up to four tiles
        rr, cc = np.meshgrid([255.3, 255.9, 511.5, 255.0], [255.6, 511.2, 767.99, 256.0])
        lon, lat = tr @ (cc.ravel() + 0.5, rr.ravel() + 0.5)
        got, want = tt.sample(lon, lat), grid.sample(lon, lat)
        assert np.isfinite(want).all() and np.array_equal(got, want)
        tt.finish()
        assert len(tt.cache) == 0 and tt.written.all()
    with rasterio.open(path) as ds:
        assert ds.dtypes[0] == "float32" and ds.block_shapes[0] == (256, 256)
        assert np.array_equal(ds.read(1), whole)


def test_texture_holds_fields_detail_roads_buildings_band_limited():
    """On a 1024^2 window: the fBm's power per octave of frequency is about even from 1/512
    to 1/16 cycles/pixel (beta 2 fields dominate there), falls past the optics' cutoff, and
    almost none is left at 0.35..0.5 cycles/pixel (the image samples every 2nd pixel: no
    aliasing); std and range as the fields, roads and buildings give; buildings one in about
    20000 pixels."""
    spec = _spec(seed=7, rows=4096, cols=4096)
    org = np.array([[r, c] for r in range(1024, 2048, 256) for c in range(1024, 2048, 256)])
    tiles = tx.make_tiles(spec, org)
    img = np.zeros((1024, 1024))
    for (r0, c0), t in zip(org - 1024, tiles, strict=True):
        img[r0:r0 + 256, c0:c0 + 256] = t
    assert 0 <= img.min() and img.max() <= 1023
    assert 80 < img.std() < 180
    a = (img - img.mean()) * np.hanning(1024)[:, None] * np.hanning(1024)[None, :]
    p = np.abs(np.fft.fft2(a)) ** 2
    f = np.hypot(np.fft.fftfreq(1024)[:, None], np.fft.fftfreq(1024)[None, :])
    bands = [p[(f >= lo) & (f < 2 * lo)].sum() for lo in (1 / 512, 1 / 256, 1 / 128, 1 / 64,
                                                          1 / 32)]
    assert max(bands) / min(bands) < 3, bands
    high = p[(f >= 0.3536) & (f < 0.5)].sum()
    mid = p[(f >= 0.125) & (f < 0.25)].sum()
    assert high < 0.05 * mid and high < 1e-4 * p.sum(), (high, mid)
    # buildings: hashed cells over a large area
    cy, cx = np.mgrid[0:300, 0:300]
    hb = tx.mix(cx.astype(np.int64) + tx.mix(cy.astype(np.int64) + spec.building_key)
                .astype(np.int64))
    frac = np.mean((hb & 0xFFFF) < tx.BUILDING_P16)
    assert frac == pytest.approx(1024 / 20000, rel=0.1)


def _digest(folder) -> dict:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.iterdir())}


def test_a_seed_reproduces_the_scene_bit_for_bit(tmp_path):
    from orthorect.simulate import SimulationOptions, simulate

    for name, seed in (("a", 21), ("b", 21), ("c", 22)):
        simulate(tmp_path / name, SimulationOptions(seed=seed, lines=300, samples=260))
    a, b, c = (_digest(tmp_path / n) for n in "abc")
    assert set(a) >= {"texture.tif", "image.tif", "dem.tif", "gcps.csv", "truth.json"}
    assert a == b
    assert a["texture.tif"] != c["texture.tif"] and a["image.tif"] != c["image.tif"]


_RSS = """
import json, resource, sys
from orthorect.simulate import SimulationOptions, simulate
n = int(sys.argv[2])
simulate(sys.argv[1], SimulationOptions(seed=1, lines=n, samples=n))
print(json.dumps(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss))
"""


def test_memory_does_not_grow_with_the_texture(tmp_path):
    """Peak RSS of a 2000^2 scene over a 1000^2 one (textures 6100 x 6443 and 3.1k x 3.3k
    pixels: 29 Mpx more, 116 MB in float32, ~700 MB in the old full-grid synthesis's float64
    spectra): the image, the DEM and blocks a line of the image wide, measured 37-44 MB."""
    peaks = []
    for n in (1000, 2000):
        res = subprocess.run([sys.executable, "-c", _RSS, str(tmp_path / str(n)), str(n)],
                             capture_output=True, text=True, check=True)
        peaks.append(json.loads(res.stdout.strip().splitlines()[-1]) / 1024)
        with rasterio.open(tmp_path / str(n) / "texture.tif") as ds:
            shape = ds.shape
    assert shape[0] * shape[1] > 35e6
    assert peaks[1] - peaks[0] < 80, peaks  # MB
