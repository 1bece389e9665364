"""The simulator's reference texture, procedural and made by tiles: any pixel's value is a
function of its grid position and the scene's :class:`TextureSpec`, so the texture is made,
written and sampled by fixed-size tiles (memory: a few tiles, whatever the scene size).

What it holds (as the full-grid spectral texture it replaced: fields, detail, roads,
buildings, band-limited like the optics, values 0..1023):

* fields and detail: fractional Brownian motion as a sum of octaves of value noise (hashed
  lattice values, uniform in [-1, 1), smoothed by the cubic B-spline: Lewis, "Algorithms for
  solid noise synthesis", SIGGRAPH 1989; Ebert et al., "Texturing and Modeling", ch. 2),
  lattice spacings S = 2 .. 4096 texture pixels. An fBm of power f^-beta holds, per octave of
  frequency, a variance proportional to f^(2 - beta): equal octaves for the fields (beta 2),
  octaves with variance ~ 1/S for the detail (beta 1); one noise per octave carries both (the
  sum of two independent fields of one band is one field of the summed variance). Each octave
  is weighted by the optics' MTF at its frequency PEAK / S (Gaussian PSF, sigma 0.6 GSD = 1.2
  texture pixels at GSD/2: exp(-2 pi^2 sigma^2 f^2); a B-spline octave's power lies below
  ~0.3 / S, PEAK fitted). Measured against the old texture (a 1024^2 window of the 2000^2
  scene of seed 1, three seeds of the new): per octave of frequency from 1/512 to 0.5
  cycles/pixel the new amplitude is 0.87-1.13 of the old (without S = 2, and PEAK 0.8: 0.2-0.5
  of it above 1/8 cycles/pixel, the demo's PSNR 54 dB instead of 47).
* roads: six straight bands 4 pixels wide (850); buildings: rectangles 4..22 pixels a side
  (120 or 900), at most one per 32-pixel cell (probability 1024 / 20000: one per 20000 pixels
  as before), each drawn over what is below it with the exact Gaussian blur of its box (a box
  blurred by the PSF: a difference of two Phi; a rectangle: the product of two such), over
  the pixels within REACH of the box; roads first, then the buildings in the cells' row-major
  order (one order everywhere, so tiles agree at their borders).

Why this synthesis (measured, 2000^2 scene, texture 6100 x 6443): the full-grid FFT
synthesis took 8.6 s and 24 B per texture pixel (float64 spectra: 3.8 GB at 4000^2;
pocketfft at awkward sizes, normal variates per spectrum cell). A gradient-noise kernel in
OpenCL (PoCL, both cores) made 2-6 Mpx/s: PoCL does not vectorise its hashes and branches.
The B-spline value noise is separable: on a tile, one octave is Wy L Wx^T (L the hashed
lattice values around the tile, Wy, Wx the B-spline weights of its rows and columns), so all
octaves of a batch of tiles are two batched float32 matrix products (BLAS), the hashes
only at lattice points. The tests hold the tiles to a direct per-pixel evaluation.

A seed reproduces a texture within one version of the simulator, not across versions.
"""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from ..dem import bilinear_cells

TILE = 256  # texture pixels a side of a tile (= texture.tif's blocks)
SIGMA = 1.2  # the optics' PSF in texture pixels: 0.6 GSD at GSD / 2
SPACINGS = tuple(2 ** k for k in range(1, 13))  # octaves' lattice spacings, pixels
FIELDS, DETAIL, MEAN = 140.0, 40.0, 480.0  # DN: fields' and detail's std, the mean
ROAD_DN, ROAD_HALF, N_ROADS = 850.0, 2.0, 6
BUILDING_DN = (120.0, 900.0)
CELL = 32  # pixels a side of a building cell
BUILDING_P16 = int(round(CELL * CELL / 20000 * 65536))  # P(building in a cell) * 2^16
PEAK = 0.33  # an octave's frequency, cycles per lattice spacing (fitted to the old spectrum)
REACH = 6.0 * SIGMA  # the blur drawn beyond a box's edge (Phi(-6) = 1e-9)


def bspline_weights(t: np.ndarray) -> np.ndarray:
    """Cubic B-spline weights (..., 4) of the lattice points -1, 0, 1, 2 at fraction ``t``."""
    t = np.asarray(t)
    t2, t3 = t * t, t * t * t
    return np.stack([(1 - t) ** 3 / 6, (3 * t3 - 6 * t2 + 4) / 6,
                     (-3 * t3 + 3 * t2 + 3 * t + 1) / 6, t3 / 6], axis=-1)


def _noise_std() -> float:
    """Standard deviation of one octave of the noise (lattice values of variance 1/3):
    (1/3) E[sum_k w_k(tx)^2] E[sum_k w_k(ty)^2], the fractions uniform over a cell."""
    t = (np.arange(20000) + 0.5) / 20000
    e = float(np.mean(np.sum(bspline_weights(t) ** 2, axis=-1)))
    return math.sqrt(e * e / 3)


def octave_amplitudes() -> np.ndarray:
    """DN per unit of each octave's noise: fields (equal variance per octave) and detail
    (variance ~ 1/S), totals FIELDS and DETAIL before the optics, times the MTF at the
    octave's frequency PEAK / S, over the noise's own std."""
    s = np.array(SPACINGS, dtype=np.float64)
    fields = FIELDS ** 2 / s.size
    detail = DETAIL ** 2 * (1 / s) / np.sum(1 / s)
    mtf = np.exp(-2 * np.pi ** 2 * SIGMA ** 2 * (PEAK / s) ** 2)
    return np.sqrt(fields + detail) * mtf / _noise_std()


def _mix_int(x: int) -> int:
    """:func:`mix` of one Python integer (a numpy call costs ~10 us a scalar)."""
    x &= 0xFFFFFFFF
    x ^= x >> 16
    x = (x * 0x7FEB352D) & 0xFFFFFFFF
    x ^= x >> 15
    x = (x * 0x846CA68B) & 0xFFFFFFFF
    return x ^ (x >> 16)


def mix(x) -> np.ndarray:
    """C. Wellons' lowbias32 integer hash on uint32 (wrapping arithmetic)."""
    x = np.asarray(x).astype(np.uint32)
    x ^= x >> np.uint32(16)
    x *= np.uint32(0x7FEB352D)
    x ^= x >> np.uint32(15)
    x *= np.uint32(0x846CA68B)
    x ^= x >> np.uint32(16)
    return x


def lattice(key: int, iy: np.ndarray, ix: np.ndarray) -> np.ndarray:
    """The value noise's lattice values at integer (iy, ix), uniform in [-1, 1) (float32)."""
    h = mix(np.asarray(ix, np.int64) + mix(np.asarray(iy, np.int64) + key).astype(np.int64))
    return (h >> np.uint32(8)).astype(np.float32) * np.float32(2.0 ** -23) - np.float32(1.0)


_PHI_X = np.linspace(-8.0, 8.0, 4097)
_PHI = np.array([0.5 * math.erfc(-x / math.sqrt(2.0)) for x in _PHI_X])


def phi(x: np.ndarray) -> np.ndarray:
    """The standard normal CDF, by linear interpolation in a table at 1/256 steps (error
    < 5e-7: Phi'' <= 0.242, (1/256)^2 / 8 of it)."""
    return np.interp(x, _PHI_X, _PHI)


def blurred_box(x: np.ndarray, a, b) -> np.ndarray:
    """The indicator of [a, b] blurred by the PSF at ``x``:
    Phi((b - x) / sigma) - Phi((a - x) / sigma)."""
    return phi((b - x) / SIGMA) - phi((a - x) / SIGMA)


@dataclass(frozen=True)
class TextureSpec:
    """Everything the texture's pixels depend on besides their position, drawn once from the
    scene's generator (:meth:`draw`)."""

    rows: int
    cols: int
    keys: tuple  # hash key per octave
    offsets: tuple  # (row, col) offset per octave, pixels (integer + 1/2)
    amps: tuple  # DN per octave
    roads: tuple  # (cos, sin, off) per road: signed distance cos (c - c0) + sin (r - r0) - off
    building_key: int

    @classmethod
    def draw(cls, rng: np.random.Generator, rows: int, cols: int) -> TextureSpec:
        n = len(SPACINGS)
        keys = rng.integers(0, 2 ** 32, size=n + 1, dtype=np.uint64)
        offs = rng.integers(0, 4096, size=(n, 2)) + 0.5
        roads = []
        for _ in range(N_ROADS):
            ang = rng.uniform(0, np.pi)
            off = rng.uniform(-0.4, 0.4) * min(rows, cols)
            roads.append((math.cos(ang), math.sin(ang), off))
        return cls(rows, cols, tuple(int(k) for k in keys[:n]),
                   tuple((float(a), float(b)) for a, b in offs),
                   tuple(float(a) for a in octave_amplitudes()), tuple(roads), int(keys[n]))

    @property
    def centre(self) -> tuple[float, float]:
        """(row, col) the roads' distances are measured from."""
        return self.rows / 2, self.cols / 2


@functools.lru_cache(maxsize=256)
def _phase_weights(s: int, off: float, phase: int, n: int) -> tuple[int, np.ndarray]:
    """The B-spline weights (n, nl) of ``n`` pixels from a first pixel p0 with p0 % s = phase
    on nl = (n - 1) // s + 5 lattice points from index p0 // s + (the returned first index)."""
    nl = (n - 1) // s + 5
    x = (phase + np.arange(n) + off) / s
    ix = np.floor(x).astype(np.int64)
    w = bspline_weights(x - ix).astype(np.float32)
    lo = int(ix[0]) - 1
    out = np.zeros((n, nl), dtype=np.float32)
    for j in range(4):
        out[np.arange(n), ix - lo - 1 + j] = w[:, j]
    out.flags.writeable = False
    return lo, out


def _axis_weights(p0: np.ndarray, s: int, off: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """For tiles starting at pixel ``p0`` (k,): the first lattice index of each (k,) and the
    weights, (n, nl) when all tiles share them (s divides every p0), else (k, n, nl)."""
    phases = (p0 % s).tolist()
    got = {ph: _phase_weights(s, off, ph, n) for ph in set(phases)}
    lo = p0 // s + np.array([got[ph][0] for ph in phases], dtype=np.int64)
    if len(got) == 1:
        return lo, got[phases[0]][1]
    return lo, np.stack([got[ph][1] for ph in phases])


def noise_tiles(spec: TextureSpec, origins: np.ndarray) -> np.ndarray:
    """(k, TILE, TILE) float32: MEAN plus the octaves' noise on the tiles at ``origins``
    (k, 2: first row, first column): per octave M = amp L Wx^T, then the sum of Wy M over the
    octaves as one product [Wy_1 Wy_2 ...] [M_1; M_2; ...] for the octaves whose row weights
    all the tiles share, one more for the others."""
    r0, c0 = origins[:, 0].astype(np.int64), origins[:, 1].astype(np.int64)
    if np.any(r0 % TILE) or np.any(c0 % TILE):
        raise ValueError(f"tiles start at multiples of {TILE} pixels")
    shared: tuple[list, list] = ([], [])
    own: tuple[list, list] = ([], [])
    k = r0.size
    for s, key, (orow, ocol), amp in zip(SPACINGS, spec.keys, spec.offsets, spec.amps,
                                         strict=True):
        ly, wy = _axis_weights(r0, s, orow, TILE)
        lx, wx = _axis_weights(c0, s, ocol, TILE)
        ny, nx = wy.shape[-1], wx.shape[-1]
        lat = lattice(key, ly[:, None, None] + np.arange(ny)[None, :, None],
                      lx[:, None, None] + np.arange(nx)[None, None, :])
        lat *= np.float32(amp)
        m = np.matmul(lat, np.swapaxes(wx, -1, -2))
        part = shared if s <= TILE else own  # (tiles start at multiples of TILE)
        part[0].append(wy)
        part[1].append(m)
    out = np.matmul(np.concatenate(shared[0], axis=-1), np.concatenate(shared[1], axis=1))
    if own[0]:
        wys = [w if w.ndim == 3 else np.broadcast_to(w, (k, *w.shape)) for w in own[0]]
        out += np.matmul(np.concatenate(wys, axis=2), np.concatenate(own[1], axis=1))
    out += np.float32(MEAN)
    return out


def _road_band(cs: float, sn: float, off: float, cc: float, rc: float, r0: int, c0: int,
               n: int, lim: float) -> tuple[np.ndarray, np.ndarray]:
    """(rows, columns) in the tile of every pixel that may lie within ``lim`` of the road
    cs (c - cc) + sn (r - rc) = off: along the faster-changing axis, a window of
    ceil(2 lim / |slope|) + 2 pixels from below the line's crossing (9x fewer than the tile)."""
    along = np.arange(n)
    if abs(cs) >= abs(sn):  # d changes faster along the columns: a band of columns a row
        centre = cc + (off - sn * (r0 + along - rc)) / cs - c0
        half = lim / abs(cs)
    else:
        centre = rc + (off - cs * (c0 + along - cc)) / sn - r0
        half = lim / abs(sn)
    w = math.ceil(2 * half) + 2
    across = np.floor(centre - half).astype(np.int64)[:, None] + np.arange(w)[None, :]
    ok = (across >= 0) & (across < n)
    first = np.broadcast_to(along[:, None], across.shape)[ok]
    second = across[ok]
    return (first, second) if abs(cs) >= abs(sn) else (second, first)


def draw_features(spec: TextureSpec, tile: np.ndarray, r0: int, c0: int) -> None:
    """In place: the roads and buildings over the tile (float32) whose first pixel is (r0, c0)."""
    n = tile.shape[0]
    rc, cc = spec.centre
    rr = np.arange(r0, r0 + n, dtype=np.float64)
    cols = np.arange(c0, c0 + n, dtype=np.float64)
    lim = ROAD_HALF + REACH
    for cs, sn, off in spec.roads:
        corners = [cs * (c - cc) + sn * (r - rc) - off for r in rr[[0, -1]] for c in cols[[0, -1]]]
        if min(corners) > lim or max(corners) < -lim:
            continue
        # the pixels with |d| < lim lie in a band along the road: per row (column), the
        # columns (rows) within lim / |cos| (|sin|) of the road's line; d only there
        ii, jj = _road_band(cs, sn, off, cc, rc, r0, c0, n, lim)
        d = cs * (cols[jj] - cc) + sn * (rr[ii] - rc) - off
        near = np.abs(d) < lim
        ii, jj, d = ii[near], jj[near], d[near]
        alpha = blurred_box(d, -ROAD_HALF, ROAD_HALF)
        v = tile[ii, jj]
        tile[ii, jj] = v + alpha * (ROAD_DN - v)
    # buildings: the cells whose boxes (centre 4..27 into the cell, half side <= 11.5) reach
    # the tile, in row-major order
    ext = math.ceil(11.5 + REACH)
    cy = np.arange((r0 - CELL - ext) // CELL, (r0 + n + ext) // CELL + 1)
    cx = np.arange((c0 - CELL - ext) // CELL, (c0 + n + ext) // CELL + 1)
    hb = mix(cx[None, :].astype(np.int64)
             + mix(cy[:, None].astype(np.int64) + spec.building_key).astype(np.int64))
    on_i, on_j = np.nonzero((hb & np.uint32(0xFFFF)) < BUILDING_P16)
    for i, j, h in zip(cy[on_i].tolist(), cx[on_j].tolist(), hb[on_i, on_j].tolist(),
                       strict=True):
        h2 = _mix_int(h)
        by = i * CELL + 4 + (h2 & 0xFF) % 24
        bx = j * CELL + 4 + ((h2 >> 8) & 0xFF) % 24
        hy, hx = 2 + ((h2 >> 16) & 0xFF) % 10, 2 + (h2 >> 24) % 10
        dn = BUILDING_DN[(h >> 16) & 1]
        ya, yb = by - hy - 0.5, by + hy - 0.5  # the box covers pixel centres by-hy..by+hy-1
        xa, xb = bx - hx - 0.5, bx + hx - 0.5
        i0, i1 = max(math.ceil(ya - REACH) - r0, 0), min(math.floor(yb + REACH) - r0 + 1, n)
        j0, j1 = max(math.ceil(xa - REACH) - c0, 0), min(math.floor(xb + REACH) - c0 + 1, n)
        if i1 <= i0 or j1 <= j0:
            continue
        alpha = (blurred_box(rr[i0:i1], ya, yb)[:, None]
                 * blurred_box(cols[j0:j1], xa, xb)[None, :])
        win = tile[i0:i1, j0:j1]
        win += (alpha * (dn - win)).astype(np.float32)


def make_tiles(spec: TextureSpec, origins: np.ndarray) -> np.ndarray:
    """(k, TILE, TILE) float32 tiles of the texture at ``origins`` (k, 2: first row, column)."""
    origins = np.asarray(origins, dtype=np.int64).reshape(-1, 2)
    out = np.empty((origins.shape[0], TILE, TILE), dtype=np.float32)
    for k0 in range(0, origins.shape[0], TILES_PER_BATCH):
        part = origins[k0:k0 + TILES_PER_BATCH]
        tiles = noise_tiles(spec, part)
        for tile, (r0, c0) in zip(tiles, part.tolist(), strict=True):
            draw_features(spec, tile, r0, c0)
        np.clip(tiles, 0.0, 1023.0, out=tiles)
        out[k0:k0 + part.shape[0]] = tiles
    return out


@contextlib.contextmanager
def tiled_writer(path, rows: int, cols: int, transform, **options) -> Iterator:
    """A float32 lon/lat GeoTIFF of TILE-pixel blocks open for writing by windows, renamed into
    ``path`` when the block ends (GDAL's block cache held to 16 MB: the tiles go to the file,
    not to memory)."""
    import rasterio

    from ..io.outputs import atomic_path

    profile = {"driver": "GTiff", "height": rows, "width": cols, "count": 1,
               "dtype": "float32", "tiled": True, "blockxsize": TILE, "blockysize": TILE,
               "crs": "EPSG:4326", "transform": transform,
               "BIGTIFF": "IF_SAFER"}
    profile.update(options)
    with atomic_path(path) as tmp, rasterio.Env(GDAL_CACHEMAX=16), \
            rasterio.open(tmp, "w", **profile) as ds:
        yield ds


#: texture.tif's creation options: uncompressed. Measured, the 624 tiles of the 2000^2 scene
#: (6100 x 6443 float32) written by windows on 2 cores shared with other work: none 0.30 s,
#: 156 MB; ZSTD 1 0.59 s, 100 MB; ZSTD 1 + floating-point predictor on values in 1/32 DN
#: steps 0.86-1.0 s, 66 MB; deflate 1 2.1 s, 89 MB (the old texture: deflate 1, 136 MB)
TEXTURE_CO = {"compress": None}

#: tiles per batch of matrix products (~1.2 MB of lattice and weights per tile)
TILES_PER_BATCH = 16


class TiledTexture:
    """The texture of ``spec`` on the lon/lat grid ``transform``, made tile by tile as the
    renderer asks for it (:meth:`sample`), each tile written to ``ds`` (a rasterio dataset of
    256-pixel blocks) the first time it is made; :meth:`finish` makes and writes the tiles no
    ray asked for. Tiles not used by the last ``keep`` calls are dropped (made again, the same
    values, if a later call needs them): memory is a few calls' tiles.

    ``post(tile, transform)``: applied to every tile as made (the city's roofs)."""

    def __init__(self, spec: TextureSpec, transform, ds=None, post=None, keep: int = 2):
        self.spec, self.transform, self.ds, self.post, self.keep = (
            spec, transform, ds, post, keep)
        self.rows, self.cols = spec.rows, spec.cols
        self.ntr, self.ntc = -(-self.rows // TILE), -(-self.cols // TILE)
        self.written = np.zeros(self.ntr * self.ntc, dtype=bool)
        self.cache: dict[int, tuple[np.ndarray, int]] = {}
        self.calls = 0
        self.made = 0  # tiles made, remakes included

    def _origins(self, keys: np.ndarray) -> np.ndarray:
        return np.stack([keys // self.ntc * TILE, keys % self.ntc * TILE], axis=1)

    def _make(self, keys: np.ndarray, cache: bool = True, tiles=None) -> list[np.ndarray]:
        """Make (unless ``tiles`` are given), finish (``post``), write when not yet written,
        cache (when ``cache``) the tiles of ``keys``."""
        from affine import Affine

        orig = self._origins(keys)
        if tiles is None:
            tiles = make_tiles(self.spec, orig)
        self.made += keys.size
        out = []
        for key, (r0, c0), tile in zip(keys.tolist(), orig.tolist(), tiles, strict=True):
            if self.post is not None:
                tile = self.post(tile, self.transform @ Affine.translation(c0, r0))
            if not self.written[key] and self.ds is not None:
                import rasterio.windows

                h, w = min(TILE, self.rows - r0), min(TILE, self.cols - c0)
                self.ds.write(tile[:h, :w], 1, window=rasterio.windows.Window(c0, r0, w, h))
            self.written[key] = True
            if cache:
                self.cache[key] = (tile, self.calls)
            out.append(tile)
        return out

    def pixel(self, lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fractional (row, col) of lon/lat, 0 at the first cell's centre (as Grid.pixel)."""
        t = self.transform
        return (lat - t.f) / t.e - 0.5, (lon - t.c) / t.a - 0.5

    def sample(self, lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
        """Bilinear value at lon/lat (degrees), NaN outside the grid: Grid.sample's arithmetic
        on the tiles (the same values as on the whole texture)."""
        self.calls += 1
        row, col = self.pixel(np.asarray(lon, np.float64), np.asarray(lat, np.float64))
        inside, ri, ci, fr, fc = bilinear_cells(row, col, self.rows, self.cols)
        t, ntc = TILE, self.ntc
        t1 = t + 1
        # each point's tile (the points outside use cell (0, 0): tile 0) and, for the points on
        # a tile's last row or column, the tiles their other corners lie in
        tr, tc = ri // t, ci // t
        lr, lc = ri - tr * t, ci - tc * t
        key = tr * ntc + tc
        mark = np.zeros(self.ntr * ntc, dtype=bool)
        mark[key] = True
        er, ec = lr == t - 1, lc == t - 1
        mark[key[er] + ntc] = True
        mark[key[ec] + 1] = True
        mark[key[er & ec] + ntc + 1] = True
        keys = np.flatnonzero(mark)
        missing = np.array([k for k in keys.tolist() if k not in self.cache], dtype=np.intp)
        if missing.size:
            self._make(missing)
        # the tiles with an apron (the next tiles' first row and column) where a point needs it
        stack = np.empty((keys.size, t1, t1), dtype=np.float32)
        for n, k in enumerate(keys.tolist()):
            tile, _ = self.cache[k]
            stack[n, :t, :t] = tile
            self.cache[k] = (tile, self.calls)
            right = k % ntc + 1 < ntc and mark[k + 1]
            below = k + ntc < mark.size and mark[k + ntc]
            if right:
                stack[n, :t, t] = self.cache[k + 1][0][:, 0]
            if below:
                stack[n, t, :t] = self.cache[k + ntc][0][0, :]
            if right and below and mark[k + ntc + 1]:
                stack[n, t, t] = self.cache[k + ntc + 1][0][0, 0]
        lut = np.zeros(self.ntr * ntc, dtype=np.intp)
        lut[keys] = np.arange(keys.size) * (t1 * t1)
        flat = stack.reshape(-1)
        base = lut[key] + lr * t1 + lc
        d = [flat[base], flat[base + 1], flat[base + t1], flat[base + t1 + 1]]
        v = ((d[0] * (1 - fc) + d[1] * fc) * (1 - fr) + (d[2] * (1 - fc) + d[3] * fc) * fr)
        for k in [k for k, (_, used) in self.cache.items() if used <= self.calls - self.keep]:
            del self.cache[k]
        return np.where(inside, v, np.nan)

    def finish(self) -> None:
        """Make and write the tiles not written yet (no ray fell on them), a batch at a time.
        (Two threads making the batches: all 624 tiles of a 2000^2 scene in 1.01 s against
        1.08-1.11 s on one, 1.7 s of CPU either way on 2 cores -- the buildings' small array
        work holds the GIL, GDAL's threads take the other core -- and 25-45 MB more peak
        memory, the threads' own malloc arenas: not kept.)"""
        self.cache.clear()
        todo = np.flatnonzero(~self.written)
        for k0 in range(0, todo.size, TILES_PER_BATCH):
            self._make(todo[k0:k0 + TILES_PER_BATCH], cache=False)
