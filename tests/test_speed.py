"""What the speed work changed, held to what it replaced and to the numpy twins (no timings).

The fused pass (kernels/fused.cl, engine/fused.py) computes in one launch what ortho_grid_fused,
resample and to_<int> compute one after the other: it must give the same bytes, for every type
it reads, every method, with and without source nodata, several bands, a geoid, tiles whose
width is not a multiple of the run length, on its scalar path and on its four-pixel (double4)
path. (Its interpolations are evaluated along rows, a + ax * b per cell, where the three
kernels evaluate each pixel's bilinear form: the same values to ~1e-12 px, so the same values
to rounding; on these cases, here, the same bytes.) The chain of numpy twins (pixel heights,
the 3-D grid, resampling, to_dtype) is the independent truth.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest

from orthorect.engine import reference as ref
from orthorect.engine import reference_ortho as refo
from orthorect.engine.device import get_engine
from orthorect.engine.fused import FUSED_TYPES, fused_runs, fused_supported, grid_resample
from orthorect.engine.grids import CoarseGrids
from orthorect.engine.resample import METHODS, resample_coords, to_dtype
from orthorect.engine.tile import TileKernels

IMG = (100, 200)  # the whole image (lines, samples)
WIN = (10, 70, 20, 150)  # the source window: lines [10, 70), samples [20, 150)


def _tile(height: int, width: int, step: float, levels: int, geoid: bool, seed: int):
    """A tile's inputs: coarse grids over a DEM with a hole, K-level grid nodes whose
    coordinates depend on x, y and (non-linearly) on the height, some of them outside the
    image."""
    rng = np.random.default_rng(seed)
    dem = (300 + 400 * rng.random((40, 40))).astype(np.float32)
    dem[20:23, 5:9] = np.nan
    cstep = 16
    nc = max(2, math.ceil((width - 1) / cstep) + 1)
    nr = max(2, math.ceil((height - 1) / cstep) + 1)
    jj, ii = np.meshgrid(np.arange(nc) * cstep, np.arange(nr) * cstep)
    drow = -1.5 + ii * (41.0 / max(height, 1)) + 0.01 * jj
    dcol = 0.5 + jj * (38.0 / max(width, 1)) - 0.02 * ii  # a little outside the DEM: NaN h
    und = (20 + 3 * np.sin(ii / 30.0) + 0.01 * jj) if geoid else np.zeros_like(drow)
    cg = CoarseGrids(cstep, nr, nc, np.zeros_like(drow), np.zeros_like(drow), drow, dcol, und)
    gx = max(2, math.ceil((width - 1) / step) + 1)
    gy = max(2, math.ceil((height - 1) / step) + 1)
    h0, h1 = 250.0, 780.0
    hs = np.linspace(h0, h1, levels)
    x = np.arange(gx) * step
    y = np.arange(gy) * step
    yy, xx = np.meshgrid(y, x, indexing="ij")
    nodes = np.empty((levels, gy, gx, 2))
    for k, h in enumerate(hs):
        t = (h - 500.0) / 500.0
        nodes[k, ..., 0] = 6.0 + 0.9 * yy + 0.07 * xx + 4.0 * t + 1.5 * t * t
        nodes[k, ..., 1] = 15.0 + 1.2 * xx - 0.05 * yy - 3.0 * t + 0.8 * t * t
    return cg, dem, nodes, step, h0, (h1 - h0) / (levels - 1)


def _source(dtype: str, bands: int, with_nodata: bool, seed: int):
    rng = np.random.default_rng(seed + 100)
    shape = (bands, WIN[1] - WIN[0], WIN[3] - WIN[2])
    if np.dtype(dtype).kind == "f":
        src = (rng.random(shape) * 3000 - 100).astype(dtype)
        nd = float("nan") if with_nodata else None
    else:
        info = np.iinfo(dtype)
        src = rng.integers(info.min, info.max, size=shape, endpoint=True).astype(dtype)
        nd = float(src.flat[7]) if with_nodata else None
    if with_nodata:
        src[:, 5:8, 30:34] = np.nan if np.isnan(nd) else nd
    return src, nd


def _three_kernels(kern, cg, height, width, nodes, step, h0, dh, src, code, nd, dst_nd):
    """What the pipeline ran before the fused pass: grid coordinates, resample, conversion."""
    eng = kern.eng
    coords = kern.grid_buffer(cg, height, width, nodes, step, h0, dh)
    dt = src.dtype.name
    on_device = dt in ("uint8", "uint16", "int16")
    vals = resample_coords(eng, coords, height * width, src, WIN[0], WIN[2], IMG[0], IMG[1],
                           code, nd, dst_nd, out_dtype=dt if on_device else None)
    return vals if on_device else to_dtype(vals, dt, dst_nd)


def _case(dtype, bands, method, with_nd, geoid, hw, step, levels):
    """One case's tile, source (and its nodata), output nodata and kernels (seeded per case)."""
    seed = zlib.crc32(repr((dtype, bands, method, hw)).encode()) % 1000  # fixed per case
    cg, dem, nodes, step, h0, dh = _tile(*hw, step, levels, geoid, seed)
    src, nd = _source(dtype, bands, with_nd, seed)
    dst_nd = float("nan") if dtype == "float32" else 0.0
    return cg, dem, nodes, step, h0, dh, src, nd, dst_nd, TileKernels(None, dem,
                                                                      engine=get_engine())


CASES = [  # dtype, bands, method, source nodata, geoid, (height, width), grid step, levels
    ("uint16", 1, "bilinear", False, False, (37, 83), 16.0, 3),
    ("uint16", 2, "bilinear", True, True, (50, 64), 32.0, 5),
    ("uint8", 3, "nearest", True, False, (29, 45), 8.0, 2),
    ("uint8", 1, "bicubic", False, True, (33, 17), 16.0, 4),
    ("int16", 1, "lanczos", True, False, (21, 70), 16.0, 3),
    ("int16", 2, "bicubic", False, False, (40, 40), 39.0, 3),
    ("float32", 1, "bilinear", True, True, (37, 83), 16.0, 3),
    ("float32", 2, "lanczos", False, False, (19, 33), 4.0, 5),
    # integer, bilinear, no source nodata, grid steps of 16 multiples: the double4 fast path
    # (fused.cl) on most runs, the scalar code on the last run of each row
    ("int16", 2, "bilinear", False, True, (24, 100), 32.0, 4),
    ("uint8", 1, "bilinear", False, False, (16, 70), 64.0, 2),
]


def _same_to_rounding(got: np.ndarray, want: np.ndarray, dst_nd: float) -> None:
    """The fused pass against the three kernels: coordinates differ by ~1e-12 px (rows
    evaluated as a + ax * b), so a float32 value may differ in its last bit and an integer one
    round the other way at a half (never seen on these cases, where the bytes are equal;
    allowed, rarely, for another CPU's rounding); nodata exactly where it was."""
    if got.dtype.kind == "f":
        assert np.array_equal(np.isnan(got), np.isnan(want))
        both = np.isfinite(want)
        scale = float(np.max(np.abs(want[both])))
        assert np.max(np.abs(got[both] - want[both])) <= 1e-6 * scale
    else:
        d = np.abs(got.astype(np.int64) - want.astype(np.int64))
        assert d.max() <= 1 and np.mean(d > 0) < 1e-3
        assert np.mean((got == dst_nd) != (want == dst_nd)) < 1e-3


@pytest.mark.parametrize("dtype,bands,method,with_nd,geoid,hw,step,levels", CASES)
def test_fused_pass_equals_the_three_kernels(dtype, bands, method, with_nd, geoid, hw, step,
                                             levels):
    height, width = hw
    cg, dem, nodes, step, h0, dh, src, nd, dst_nd, kern = _case(dtype, bands, method, with_nd,
                                                               geoid, hw, step, levels)
    code = METHODS[method]
    want = _three_kernels(kern, cg, height, width, nodes, step, h0, dh, src, code, nd, dst_nd)
    got = grid_resample(kern, cg, height, width, nodes, step, h0, dh, src, WIN[0], WIN[2],
                        IMG[0], IMG[1], code, nd, dst_nd)
    assert got.dtype == np.dtype(dtype) and got.shape == (bands, height * width)
    _same_to_rounding(got, want, dst_nd)
    # and in flight on another queue, waited for later: the same bytes as the first run
    import pyopencl as cl

    side = cl.CommandQueue(kern.eng.context, kern.eng.device)
    run = grid_resample(kern, cg, height, width, nodes, step, h0, dh, src, WIN[0], WIN[2],
                        IMG[0], IMG[1], code, nd, dst_nd, queue=side, wait=False)
    assert run.result().tobytes() == got.tobytes()
    # the test is not vacuous: values and nodata both occur
    fill = np.isnan(got) if dtype == "float32" else got == dst_nd
    assert 0 < fill.mean() < 0.6


@pytest.mark.parametrize("levels", [2, 5])
def test_fused_pass_across_the_image_edges(levels):
    """A tile that leaves the image across its first sample and its last line, the height
    moving the edge within runs: the runs that map outside whatever the height are skipped
    (fused_run_outside, its bound on the Lagrange levels), those that cross the edge are not:
    the same values as the three kernels, nodata and values both on the double4 path."""
    height, width = 40, 96
    cg, dem, nodes, step, h0, dh, src, nd, dst_nd, kern = _case(
        "uint16", 1, "bilinear", False, False, (height, width), 16.0, levels)
    nodes = nodes.copy()
    nodes[..., 1] -= 60.0 + 25.0 * np.linspace(-1, 1, levels)[:, None, None]  # samples -70..75
    nodes[..., 0] += 60.0 + 15.0 * np.linspace(-1, 1, levels)[:, None, None]  # lines 51..117
    code = METHODS["bilinear"]
    want = _three_kernels(kern, cg, height, width, nodes, step, h0, dh, src, code, nd, dst_nd)
    got = grid_resample(kern, cg, height, width, nodes, step, h0, dh, src, WIN[0], WIN[2],
                        IMG[0], IMG[1], code, nd, dst_nd)
    _same_to_rounding(got, want, dst_nd)
    fill = (want == dst_nd).reshape(height, width)
    assert 0.2 < fill.mean() < 0.8  # both sides of the edges
    # some 16 px runs wholly outside, some crossing the edge
    runs = fill[:, :width - width % 16].reshape(height, -1, 16)
    assert np.any(runs.all(axis=2)) and np.any(runs.any(axis=2) & ~runs.all(axis=2))


@pytest.mark.parametrize("dtype,bands,method,with_nd,geoid,hw,step,levels", CASES[::2])
def test_fused_pass_against_the_numpy_twins(dtype, bands, method, with_nd, geoid, hw, step,
                                            levels):
    height, width = hw
    cg, dem, nodes, step, h0, dh, src, nd, dst_nd, kern = _case(dtype, bands, method, with_nd,
                                                               geoid, hw, step, levels)
    got = grid_resample(kern, cg, height, width, nodes, step, h0, dh, src, WIN[0], WIN[2],
                        IMG[0], IMG[1], METHODS[method], nd, dst_nd)
    h = refo.pixel_geodetic(cg, dem, height, width)[..., 2]
    coords = refo.ortho_grid(h, nodes, step, h0, dh)
    vals = ref.resample(src, WIN[0], WIN[2], IMG[0], IMG[1], coords, method, nd, dst_nd)
    want = to_dtype(vals.reshape(bands, -1), dtype, dst_nd)
    # the twins divide where the kernels multiply by reciprocals: coordinates agree to ~1e-12
    # px, so a value may round the other way at an integer's half (rare, by one unit)
    if dtype == "float32":
        both = np.isfinite(got) & np.isfinite(want)
        assert np.array_equal(np.isnan(got), np.isnan(want))
        scale = float(np.nanmax(np.abs(want)))
        assert np.max(np.abs(got[both] - want[both])) <= 1e-4 * scale
    else:
        d = np.abs(got.astype(np.int64) - want.astype(np.int64))
        assert d.max() <= 1 and np.mean(d > 0) < 1e-3
        assert np.array_equal(got == dst_nd, want == dst_nd) or np.mean(
            (got == dst_nd) != (want == dst_nd)) < 1e-3


def test_fused_types_and_runs():
    assert set(FUSED_TYPES) == {"uint8", "uint16", "int16", "float32"}
    assert fused_supported("uint16") and not fused_supported("float64")
    assert not fused_supported("int32")
    assert fused_runs(512, 512) == 512 * 32 and fused_runs(3, 17) == 3 * 2
    kern = TileKernels(None, np.zeros((4, 4), np.float32), engine=get_engine())
    cg, dem, nodes, step, h0, dh = _tile(8, 8, 4.0, 2, False, 0)
    with pytest.raises(ValueError, match="the fused pass reads"):
        grid_resample(kern, cg, 8, 8, nodes, step, h0, dh, np.zeros((1, 4, 4), np.float64),
                      0, 0, 4, 4, 1, None, float("nan"))


@pytest.mark.parametrize("bicubic", [False, True])
@pytest.mark.parametrize("geoid", [False, True])
def test_error_check_points_on_the_host_equal_the_device(bicubic, geoid):
    """The grid's error check runs on the host (ortho/tiles.py: no round trip to a device
    busy with the tile before): the point twins give ortho_grid_at's heights and coordinates,
    and the DEM read around the points only gives the whole DEM's values (edges, holes,
    points outside, the bicubic fallback next to the edges)."""
    height, width = 45, 70
    cg, dem, nodes, step, h0, dh = _tile(height, width, 16.0, 3, geoid, 11)
    import dataclasses

    rows, cols = np.mgrid[0:cg.rows, 0:cg.cols]  # lon, lat of their own (the tile's are 0)
    cg = dataclasses.replace(cg, lon=5.0 + 0.01 * cols + 1e-4 * rows * cols,
                             lat=43.0 - 0.01 * rows + 2e-5 * cols ** 2)
    kern = TileKernels(None, dem, bicubic=bicubic, engine=get_engine())
    idx = np.random.default_rng(3).choice(height * width, 400, replace=False).astype(np.int32)
    px, py = (idx % width).astype(float), (idx // width).astype(float)
    g = refo.geodetic_points(cg, dem, px, py, bicubic)
    # the heights against the kernel's (tile_heights), lon/lat against each grid on its own
    dev_h = kern.heights(cg, height, width)[1].reshape(-1)[idx]
    assert np.array_equal(np.isnan(g[:, 2]), np.isnan(dev_h))
    assert np.nanmax(np.abs(g[:, 2] - dev_h)) < 1e-9
    for k, grid in enumerate((cg.lon, cg.lat)):
        assert np.array_equal(g[:, k], refo.coarse_bilinear(grid, cg.step, px, py))
    assert 0.05 < np.mean(np.isnan(g[:, 2])) < 0.6  # holes and the outside both met
    got = refo.grid_points(g[:, 2], px, py, nodes, step, h0, dh)
    want = kern.grid_at(cg, width, idx, nodes, step, h0, dh)  # the kernel
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.nanmax(np.abs(got - want)) < 1e-9
    # a window of one point, the DEM's corners and beyond it
    z = dem
    rr = np.array([0.0, 0.0, 39.0, 39.0, 0.5, 38.7, -0.1, 39.2, np.nan, 1.2])
    cc = np.array([0.0, 39.0, 0.0, 39.0, 38.9, 0.3, 5.0, 5.0, 3.0, np.nan])
    for k in range(rr.size):
        one = refo.dem_sample_points(z, rr[k:k + 1], cc[k:k + 1], bicubic)
        whole = refo.dem_sample(z, rr[k:k + 1], cc[k:k + 1], bicubic)
        assert np.array_equal(one, whole, equal_nan=True)
    assert np.all(np.isnan(refo.dem_sample_points(z, np.array([50.0]), np.array([3.0]))))


