"""Host of kernels/occlusion.cl (true ortho: which output pixels the DEM hides) and its numpy
twin :func:`occlusion_reference`.

The definition (issue 12): an output pixel's ground point ``P`` (its DEM height) is hidden when
the line of sight from ``P`` to the sensor at ``P``'s imaging time passes below the DEM surface.
Here that line is taken, in DEM cell coordinates x height, as the straight line through ``P``
with the direction :func:`los_grid` computes on coarse nodes: two heights of one image point
(``to_image`` then ``to_ground`` at the tile's lowest height and at the DEM's highest), so for
the rigorous model it is the chord of the ray to ``S(line)`` and for an RPC the locus of
``localize`` at those heights; any DEM CRS (projected DSMs included) through pyproj, as
:mod:`.grids` does. The chord departs from the true ray by the Earth's curvature over the
horizontal reach ``D``: ``D² / 8R`` in height, ``D² tan θ / 8R`` across; measured 1.5e-3
cells (3 mm) on a 2 m DSM 32° off nadir over 300 m of height (``D`` = 190 m;
``tests/test_occlusion.py``), against the 1 cm ``EPS_M`` and the 2 m cells. The march and the
exact test per DEM quad are described in the kernel's header.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import OrthoError
from ..geomodel import GeoModel
from .device import Engine
from .grids import CoarseGrids, Geodesy
from .launch import const_buffer, launch, read_back, work_buffer

#: the line of sight must pass this far (m) below the surface to count as hidden: above the
#: float32 rounding of heights (< 1 mm at 9 km) and of a flat roof's bilinear value
EPS_M = 0.01
#: coarse grid of the line of sight: one node every ``LOS_STEP`` output pixels (the direction
#: turns by the image's field of view over the scene: 1e-4 rad per 64 px, 1e-9 cells of error)
LOS_STEP = 64
VISIBLE, HIDDEN, NO_DATA = 0, 1, 255


def _max3(a: np.ndarray, axis: int) -> np.ndarray:
    """``out[i] = max(a[2i], a[2i+1], a[2i+2])`` along ``axis`` (0 or 1) for
    ``i < ceil((n - 1) / 2)``, the missing ``a[n]`` left out (no padded copies)."""
    n = a.shape[axis]
    m = max(1, n // 2)

    def sl(start, stop=None):
        s_ = slice(start, stop, 2)
        return a[s_] if axis == 0 else a[:, s_]

    if n < 2:
        return a.copy()
    out = np.maximum(sl(0, 2 * m), sl(1, 2 * m))
    third = sl(2)
    k = third.shape[axis]
    if axis == 0:
        np.maximum(out[:k], third, out=out[:k])
    else:
        np.maximum(out[:, :k], third, out=out[:, :k])
    return out


def max_pyramid(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The maximum pyramid of the bilinear quads of ``z`` (NaN: no value), from level 1.

    Quad ``(i, j)`` spans cells ``[i, i+1] x [j, j+1]`` and the largest of its 4 corners bounds
    the bilinear surface over it (level 0, which the kernel takes from the corners it reads
    anyway); level 1 holds the largest over blocks of 2 x 2 quads (3 x 3 cells), level ``L``
    the largest of 2 x 2 blocks of level ``L - 1``, down to 1 x 1 (the DEM's largest value).
    No value is ``-inf`` (a block without values is passed over). Returns the levels 1.. one
    after the other (float32) and ``(offset, rows, cols)`` per level (int32, ``levels x 3``).
    """
    z = np.asarray(z)
    ny, nx = z.shape
    n1 = max(1, (ny - 1 + 1) // 2)
    q = np.empty((n1, max(1, (nx - 1 + 1) // 2)), dtype=np.float32)
    for r0 in range(0, ny - 1, 4096):  # by row blocks: no DEM-sized float64 temporaries
        a = np.array(z[r0:r0 + 4097], dtype=np.float32)
        a[np.isnan(a)] = -np.inf
        rows = _max3(a, 0)[:min(n1 - r0 // 2, 2048)]
        q[r0 // 2:r0 // 2 + rows.shape[0]] = _max3(rows, 1)
    levels = [q]
    while q.shape != (1, 1):
        r, c = q.shape
        if r % 2 or c % 2:
            p = np.full((r + r % 2, c + c % 2), -np.inf, dtype=np.float32)
            p[:r, :c] = q
        else:
            p = q
        m = np.maximum(p[0::2], p[1::2])
        q = np.maximum(m[:, 0::2], m[:, 1::2])
        levels.append(q)
    lv, off = [], 0
    for a in levels:
        lv.append((off, a.shape[0], a.shape[1]))
        off += a.size
    return np.concatenate([a.ravel() for a in levels]), np.asarray(lv, dtype=np.int32)


def los_grid(model: GeoModel, geo: Geodesy, row0: int, col0: int, height: int, width: int,
             h_lo: float, h_hi: float, step: int = LOS_STEP, image_points=None
             ) -> tuple[np.ndarray, np.ndarray]:
    """The line of sight's direction in DEM cells per metre of height, ``(ur, uc)``, on nodes
    every ``step`` px of a tile (node (i, j) at tile pixel (j·step, i·step)).

    At each node's ground point at the ellipsoidal height ``h_lo``: its image point, located
    again at ``h_hi`` (``h_hi > h_lo``), both points converted to DEM cells
    (``image_points(lon, lat, h) -> (..., 2)``: the model's inverse, e.g. its device twin's
    ``nodes``; default ``model.to_image``). Nodes whose
    image point the model cannot give take the mean of the others (the direction changes by
    the field of view only); none: the direction at the image centre.
    """
    nc = max(2, int(math.ceil((width - 1) / step)) + 1)
    nr = max(2, int(math.ceil((height - 1) / step)) + 1)
    jj, ii = np.meshgrid(np.arange(nc) * float(step), np.arange(nr) * float(step))
    lon, lat = geo.lonlat(row0 + ii, col0 + jj)
    if image_points is None:
        line, sample = model.to_image(lon, lat, np.full(lon.shape, h_lo))
    else:
        ls = image_points(lon, lat, np.full(lon.shape, h_lo))
        line, sample = ls[..., 0], ls[..., 1]
    line, sample = np.asarray(line, np.float64), np.asarray(sample, np.float64)
    ok = np.isfinite(line) & np.isfinite(sample)
    if not np.any(ok):  # no node has an image point: the direction at the image centre
        line = np.full(lon.shape, (model.lines - 1) / 2.0)
        sample = np.full(lon.shape, (model.samples - 1) / 2.0)
        lon, lat, _ = model.to_ground(line, sample, np.full(lon.shape, h_lo))
        ok = np.isfinite(lon) & np.isfinite(lat)
    # the node's own ground point is the line's point at h_lo (where its image point was taken);
    # nodes without one are located at the centre only to keep the arrays finite: they take
    # the mean direction of the others below
    cl, cs = (model.lines - 1) / 2.0, (model.samples - 1) / 2.0
    hi = model.to_ground(np.where(ok, line, cl), np.where(ok, sample, cs),
                         np.full(lon.shape, h_hi))
    r1, c1 = geo.dem.grid.pixel(np.where(ok, lon, np.nan), np.where(ok, lat, np.nan))
    r2, c2 = geo.dem.grid.pixel(hi[0], hi[1])
    ur, uc = (r2 - r1) / (h_hi - h_lo), (c2 - c1) / (h_hi - h_lo)
    good = ok & np.isfinite(ur) & np.isfinite(uc)
    if not np.any(good):
        raise OrthoError(f"{model.name}: --occlusion: no line of sight can be located over "
                         f"the output tile at row {row0}, col {col0} (heights {h_lo:.0f} and "
                         f"{h_hi:.0f} m)")
    ur = np.where(good, ur, ur[good].mean())
    uc = np.where(good, uc, uc[good].mean())
    return ur, uc


class OcclusionKernel:
    """The hidden-area pass of one job: the DEM's maximum pyramid on the device next to the DEM
    the tile kernels hold (``tile_kernels.dem_buf``: the whole DEM window of the job, so that
    objects outside a tile hide inside it)."""

    def __init__(self, engine: Engine, dem_buf, dem_values: np.ndarray, eps: float = EPS_M):
        self.eng = engine
        self.dem_buf = dem_buf
        self.dem_shape = dem_values.shape
        pyr, lv = max_pyramid(dem_values)
        self.z_top = float(pyr[lv[-1, 0]])
        self.levels = lv.shape[0] + 1  # level 0, the quads, from the DEM itself
        self.pyr_buf = const_buffer(engine, pyr, np.float32)
        self.lv_buf = const_buffer(engine, lv, np.int32)
        self.eps = eps

    def reach_top(self, z: np.ndarray, cg: CoarseGrids, ur: np.ndarray, uc: np.ndarray
                  ) -> float:
        """The highest DEM value a tile's lines of sight can meet below the DEM's top: the
        largest over the tile's cells grown by how far the lines go until they are above the
        whole DEM (``(z_top - lowest) · u`` cells). The march ends there (exactly: a line
        leaves that window only above ``z_top``)."""
        rows, cols = z.shape
        r_lo, r_hi = float(np.nanmin(cg.drow)), float(np.nanmax(cg.drow))
        c_lo, c_hi = float(np.nanmin(cg.dcol)), float(np.nanmax(cg.dcol))
        if not all(map(np.isfinite, (r_lo, r_hi, c_lo, c_hi))):
            return self.z_top

        def win(a0, a1, b0, b1):
            a0, b0 = max(0, int(np.floor(a0)) - 1), max(0, int(np.floor(b0)) - 1)
            a1, b1 = min(rows, int(np.ceil(a1)) + 2), min(cols, int(np.ceil(b1)) + 2)
            return z[a0:a1, b0:b1] if a1 > a0 and b1 > b0 else None

        under = win(r_lo, r_hi, c_lo, c_hi)
        if under is None or not np.any(np.isfinite(under)):
            return self.z_top
        reach = self.z_top - float(np.nanmin(under))
        w = win(r_lo + min(0.0, float(ur.min()) * reach), r_hi + max(0.0, float(ur.max()) * reach),
                c_lo + min(0.0, float(uc.min()) * reach), c_hi + max(0.0, float(uc.max()) * reach))
        return float(np.nanmax(w))

    def tile_mask(self, cg: CoarseGrids, coords_buf, height: int, width: int,
                  image_size: tuple[int, int], ur: np.ndarray, uc: np.ndarray,
                  u_step: int = LOS_STEP, z_top: float | None = None) -> np.ndarray:
        """0 visible, 1 hidden, 255 no image or no DEM height, per tile pixel (uint8,
        ``(height, width)``). ``coords_buf``: the tile's source coordinates on the device
        (None: not known yet, the caller marks the pixels without an image value);
        ``z_top``: where the march ends (:meth:`reach_top`; default the DEM's top)."""
        n = height * width
        out = work_buffer(self.eng, n)
        b = const_buffer
        launch(self.eng, "occlusion_tile", n, out, np.int32(width), np.int32(height),
               coords_buf if coords_buf is not None else b(self.eng, np.zeros(2)),
               np.int32(coords_buf is not None), np.int32(image_size[0]),
               np.int32(image_size[1]),
               b(self.eng, cg.drow), b(self.eng, cg.dcol), np.int32(cg.cols), np.int32(cg.rows),
               np.float64(cg.step), b(self.eng, ur), b(self.eng, uc), np.int32(ur.shape[1]),
               np.int32(ur.shape[0]), np.float64(u_step), self.dem_buf,
               np.int32(self.dem_shape[0]), np.int32(self.dem_shape[1]), self.pyr_buf,
               self.lv_buf, np.int32(self.levels), np.float64(self.eps),
               np.float64(self.z_top if z_top is None else z_top))
        return read_back(self.eng, out, (height, width), dtype=np.uint8)


# ---------------------------------------------------------------------------------------------
# numpy twin
# ---------------------------------------------------------------------------------------------


def _bilinear(z: np.ndarray, qr: np.ndarray, qc: np.ndarray, fr: np.ndarray, fc: np.ndarray
              ) -> np.ndarray:
    cols = z.shape[1]
    zf = z.ravel()
    k = qr * cols + qc
    return ((zf[k] * (1 - fc) + zf[k + 1] * fc) * (1 - fr)
            + (zf[k + cols] * (1 - fc) + zf[k + cols + 1] * fc) * fr)


def march_reference(z: np.ndarray, r0: np.ndarray, c0: np.ndarray, ur: np.ndarray,
                    uc: np.ndarray, eps: float = EPS_M, z_top: float | None = None
                    ) -> np.ndarray:
    """Twin of ``occ_march`` without the pyramid: every DEM quad the line crosses is tested
    exactly (the pyramid only skips quads the line passes above, so the answers are the same).
    ``z``: the DEM (float32 values, NaN nodata); the rest per point. 1 hidden, 0 visible."""
    z = np.asarray(z, dtype=np.float32).astype(np.float64)
    rows, cols = z.shape
    r0, c0, ur, uc = (np.asarray(a, np.float64).ravel() for a in (r0, c0, ur, uc))
    qr0 = np.clip(np.floor(r0).astype(int), 0, rows - 2)
    qc0 = np.clip(np.floor(c0).astype(int), 0, cols - 2)
    zp = _bilinear(z, qr0, qc0, r0 - qr0, c0 - qc0)
    t_end = (np.nanmax(z) if z_top is None else z_top) - zp
    umax = np.maximum(np.abs(ur), np.abs(uc))
    nudge = np.where(umax > 0, 1e-7 / np.where(umax > 0, umax, 1.0), 0.0)
    hidden = np.zeros(r0.size, dtype=bool)
    t = np.zeros(r0.size)
    act = np.flatnonzero(np.isfinite(zp))
    zpe = zp + eps

    def excess(i, qr, qc, tt):
        fr = r0[i] + ur[i] * tt - qr
        fc = c0[i] + uc[i] * tt - qc
        return _bilinear(z, qr, qc, fr, fc) - (zpe[i] + tt)

    with np.errstate(invalid="ignore", divide="ignore"):
        while act.size:
            r = r0[act] + ur[act] * t[act]
            c = c0[act] + uc[act] * t[act]
            inside = (t[act] < t_end[act]) & (r >= 0) & (c >= 0) & (r <= rows - 1) & (
                c <= cols - 1)
            act, r, c = act[inside], r[inside], c[inside]
            if not act.size:
                break
            qr = np.clip(np.floor(r).astype(int), 0, rows - 2)
            qc = np.clip(np.floor(c).astype(int), 0, cols - 2)

            def leave(x0, u, lo, hi):
                return np.where(u > 0, (hi - x0) / u, np.where(u < 0, (lo - x0) / u, np.inf))

            t0 = t[act]
            t1 = np.minimum(leave(r0[act], ur[act], qr, qr + 1.0),
                            leave(c0[act], uc[act], qc, qc + 1.0))
            t1 = np.minimum(np.maximum(t1, t0), t_end[act])
            hit = (excess(act, qr, qc, t0) > 0) | (excess(act, qr, qc, t1) > 0)
            zf = z.ravel()
            k = qr * cols + qc
            z00, z01, z10, z11 = zf[k], zf[k + 1], zf[k + cols], zf[k + cols + 1]
            dx = z00 - z01 - z10 + z11
            a = dx * ur[act] * uc[act]
            ar, ac = r0[act] - qr, c0[act] - qc
            b = (z01 - z00) * uc[act] + (z10 - z00) * ur[act] + dx * (
                ar * uc[act] + ac * ur[act]) - 1.0
            tv = -b / (2 * a)
            vert = (a < 0) & (tv > t0) & (tv < t1)
            hit |= vert & (excess(act, qr, qc, np.where(vert, tv, t0)) > 0)
            hidden[act[hit]] = True
            t[act] = t1 + nudge[act]
            act = act[~hit]
    return hidden.astype(np.uint8)


def occlusion_reference(z: np.ndarray, cg: CoarseGrids, coords: np.ndarray,
                        image_size: tuple[int, int], ur: np.ndarray, uc: np.ndarray,
                        u_step: int = LOS_STEP, eps: float = EPS_M,
                        z_top: float | None = None) -> np.ndarray:
    """Twin of ``occlusion_tile``: the tile's mask (uint8, ``coords.shape[:2]``) from its
    source coordinates ``coords`` (height, width, 2), coarse grids and line-of-sight grids."""
    from .reference_ortho import coarse_bilinear, dem_sample

    height, width = coords.shape[:2]
    py, px = np.mgrid[0:height, 0:width].astype(np.float64)
    r0 = coarse_bilinear(cg.drow, cg.step, px, py)
    c0 = coarse_bilinear(cg.dcol, cg.step, px, py)
    vr = coarse_bilinear(ur, u_step, px, py)
    vc = coarse_bilinear(uc, u_step, px, py)
    zp = dem_sample(np.asarray(z, np.float32), r0, c0)
    ln, sm = coords[..., 0], coords[..., 1]
    lines, samples = image_size
    with np.errstate(invalid="ignore"):
        inside = (ln >= -0.5) & (ln <= lines - 0.5) & (sm >= -0.5) & (sm <= samples - 0.5)
    ok = inside & np.isfinite(zp)
    out = np.full((height, width), NO_DATA, dtype=np.uint8)
    out[ok] = march_reference(z, r0[ok], c0[ok], vr[ok], vc[ok], eps, z_top)
    return out

