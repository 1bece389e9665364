"""The resample kernel (kernels/resample.cl), its host wrapper and its numpy twin.

The twin is checked against the kernel on random images and points; the kernel is checked against
truths that need neither: polynomials the methods reproduce, exact pixel values, constants, the
edge and nodata rules, and scipy's bilinear interpolation.
"""

from __future__ import annotations

import numpy as np
import pytest

from orthorect.engine import reference as ref
from orthorect.engine import resample as rs

METHODS = list(rs.METHODS)
ND = -9999.0


@pytest.fixture(scope="module")
def engine():
    from orthorect.engine.device import DeviceError, get_engine, list_devices

    try:
        list_devices()
    except DeviceError as exc:  # pragma: no cover - depends on the machine
        pytest.skip(f"no OpenCL platform: {exc}")
    return get_engine()   # a kernel that does not build is a failure, not a skip


def _launch(engine, src, row0, col0, img_lines, img_samples, coords, code, src_nodata, nodata):
    """The resample kernel as is (no window check), points uploaded here."""
    from orthorect.engine.launch import const_buffer

    pts = np.ascontiguousarray(coords, dtype=np.float64)
    return rs.resample_coords(engine, const_buffer(engine, pts), pts.shape[0], src, row0, col0,
                              img_lines, img_samples, code, src_nodata, nodata)


def kernel(engine, src, coords, method, src_nodata=None, dst_nodata=ND, row0=0, col0=0,
           size=None):
    lines, samples = size or src.shape[1:]
    return rs.resample(src, row0, col0, lines, samples, coords, method, src_nodata, dst_nodata,
                       engine=engine)


def twin(src, coords, method, src_nodata=None, dst_nodata=ND, row0=0, col0=0, size=None):
    lines, samples = size or src.shape[1:]
    return ref.resample(src, row0, col0, lines, samples, coords, method, src_nodata, dst_nodata)


def edge_coords(rng, lines: int, samples: int, n: int) -> np.ndarray:
    """Random points over the image and a pixel and a half around it, with integer and
    half-integer ones, the exact image bounds, points just outside them, and NaNs."""
    c = np.column_stack([rng.uniform(-2.0, lines + 1.0, n), rng.uniform(-2.0, samples + 1.0, n)])
    k = n // 8
    c[:k] = np.round(c[:k])                                   # integers
    c[k:2 * k, 0] = np.round(c[k:2 * k, 0])                   # integer line only
    c[2 * k:3 * k, 1] = np.round(c[2 * k:3 * k, 1]) + 0.5     # half-integer sample
    bounds_l = [-0.5, np.nextafter(-0.5, -1), lines - 0.5, np.nextafter(lines - 0.5, lines), 0,
                lines - 1, -0.25, lines - 0.75]
    bounds_s = [-0.5, np.nextafter(-0.5, -1), samples - 0.5, np.nextafter(samples - 0.5, samples),
                0, samples - 1, -0.25, samples - 0.75]
    grid = np.array([(a, b) for a in bounds_l for b in bounds_s])
    c[3 * k:3 * k + grid.shape[0]] = grid
    # fractions near 0 and 1, and where the kernel's Lanczos sinc(d / 3) changes formula
    tiny = [-1e-17, -1e-300, 1e-300, 5e-324, 1 - 1e-16, 2 + 1e-15, 3e-4 * (1 - 1e-15),
            3e-4 * (1 + 1e-15)]
    start = 3 * k + grid.shape[0]
    c[start:start + 64] = [(a, b) for a in tiny for b in tiny]
    c[-20:-10, 0] = np.nan
    c[-10:, 1] = np.nan
    return c


def ulps(a: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """|a - truth| in units of the float32 spacing at the truth."""
    return np.abs(a.astype(np.float64) - truth) / np.spacing(np.abs(truth).astype(np.float32))


# ---- the kernel against its numpy twin ---------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("kind", ["float32", "uint16"])
def test_kernel_matches_twin(engine, method, kind):
    rng = np.random.default_rng(METHODS.index(method) * 2 + (kind == "uint16"))
    lines, samples = 37, 41
    if kind == "float32":
        src = rng.normal(100.0, 50.0, (3, lines, samples)).astype(np.float32)
        nodata = -1.0
    else:
        src = rng.integers(1, 65535, (1, lines, samples), endpoint=True).astype(np.uint16)
        nodata = 0.0
    holes = rng.random(src.shape) < 0.02
    src[holes] = nodata
    coords = edge_coords(rng, lines, samples, 20000)
    a = kernel(engine, src, coords, method, nodata)
    b = twin(src, coords, method, nodata)
    assert a.shape == b.shape == (src.shape[0], coords.shape[0]) and a.dtype == np.float32
    np.testing.assert_array_equal(a == ND, b == ND)
    ok = b != ND
    assert 0.3 < ok.mean() < 0.95   # both rules (outside, nodata) and real values are exercised
    scale = float(np.abs(src.astype(np.float64)).max())
    np.testing.assert_allclose(a[ok], b[ok], rtol=1e-5, atol=1e-5 * scale)


@pytest.mark.parametrize("method", METHODS)
def test_kernel_matches_twin_nan_nodata(engine, method):
    rng = np.random.default_rng(7)
    src = rng.uniform(-1.0, 1.0, (2, 25, 30)).astype(np.float32)
    src[rng.random(src.shape) < 0.01] = np.nan
    coords = edge_coords(rng, 25, 30, 5000)
    a = kernel(engine, src, coords, method, np.nan, np.nan)
    b = twin(src, coords, method, np.nan, np.nan)
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    ok = ~np.isnan(b)
    assert ok.mean() > 0.3
    np.testing.assert_allclose(a[ok], b[ok], rtol=1e-5, atol=1e-5)


def test_window_clamp_matches_twin(engine):
    """A window that misses part of the support is clamped to, in the kernel as in the twin."""
    rng = np.random.default_rng(3)
    img = rng.uniform(0, 100, (1, 40, 40)).astype(np.float32)
    coords = rng.uniform(5, 35, (2000, 2))
    win = np.ascontiguousarray(img[:, 10:30, 12:28])
    for method, code in rs.METHODS.items():
        a = _launch(engine, win, 10, 12, 40, 40, coords, code, None, ND)
        b = twin(win, coords, method, row0=10, col0=12, size=(40, 40))
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-4)


# ---- windows ---------------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("where", ["interior", "corner"])
def test_window_gives_the_full_image_result(engine, method, where):
    rng = np.random.default_rng(11)
    img = rng.uniform(0, 1000, (2, 60, 70)).astype(np.float32)
    img[0, 30, 30] = 0.0
    if where == "interior":
        coords = np.column_stack([rng.uniform(20, 35, 3000), rng.uniform(10, 50, 3000)])
    else:
        coords = np.column_stack([rng.uniform(50, 61, 3000), rng.uniform(-2, 8, 3000)])
    coords[:100] = np.round(coords[:100])
    full = kernel(engine, img, coords, method, 0.0)
    l0, l1, s0, s1 = rs.source_window(coords, method, 60, 70)
    for pad in (0, rs.support_margin(method)):
        r0, c0 = max(l0 - pad, 0), max(s0 - pad, 0)
        win = img[:, r0:l1 + pad, c0:s1 + pad]
        part = kernel(engine, win, coords, method, 0.0, row0=r0, col0=c0, size=(60, 70))
        np.testing.assert_array_equal(part, full)


def test_support_margin_window_covers():
    rng = np.random.default_rng(5)
    for method in METHODS:
        m = rs.support_margin(method)
        for _ in range(200):
            c = rng.uniform(-0.5, 99.5, (rng.integers(1, 5), 2))
            if rng.random() < 0.3:
                c = np.round(c)
            l0, l1, s0, s1 = rs.source_window(c, method, 100, 100)
            assert l0 >= max(int(np.floor(c[:, 0].min())) - m, 0)
            assert l1 - 1 <= min(int(np.ceil(c[:, 0].max())) + m, 99)
            assert s0 >= max(int(np.floor(c[:, 1].min())) - m, 0)
            assert s1 - 1 <= min(int(np.ceil(c[:, 1].max())) + m, 99)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("side", ["top", "bottom", "left", "right"])
def test_too_small_window_raises(engine, method, side):
    rng = np.random.default_rng(2)
    img = rng.uniform(0, 1, (1, 50, 50)).astype(np.float32)
    coords = rng.uniform(15.2, 34.8, (500, 2))
    l0, l1, s0, s1 = rs.source_window(coords, method, 50, 50)
    l0 += side == "top"
    l1 -= side == "bottom"
    s0 += side == "left"
    s1 -= side == "right"
    win = np.ascontiguousarray(img[:, l0:l1, s0:s1])
    with pytest.raises(rs.WindowError, match=r"needs image lines .* source window holds"):
        kernel(engine, win, coords, method, row0=l0, col0=s0, size=(50, 50))
    # and the missing pixels were needed: run the kernel anyway (it clamps to the window)
    clamped = _launch(engine, win, l0, s0, 50, 50, coords, rs.METHODS[method], None, ND)
    assert not np.array_equal(clamped, kernel(engine, img, coords, method))


def test_window_outside_the_image_raises(engine):
    img = np.zeros((1, 10, 10), dtype=np.float32)
    pts = np.array([[5.0, 5.0]])
    for row0, col0, size in [(-1, 0, (10, 10)), (0, 1, (10, 10)), (0, 0, (9, 10))]:
        with pytest.raises(rs.WindowError, match="is not inside the"):
            kernel(engine, img, pts, "nearest", row0=row0, col0=col0, size=size)


def test_window_check_ignores_outside_and_nan(engine):
    img = np.arange(100, dtype=np.float32).reshape(1, 10, 10)
    coords = np.array([[4.0, 4.0], [np.nan, 0.0], [-7.0, 50.0], [4.5, 100.0]])
    out = kernel(engine, img[:, 4:5, 4:5], coords, "bilinear", row0=4, col0=4, size=(10, 10))
    np.testing.assert_array_equal(out, [[44.0, ND, ND, ND]])
    assert rs.source_window(coords[1:], "bicubic", 10, 10) is None


# ---- independent truths ----------------------------------------------------------------------


def plane(lines: int, samples: int, quadratic: bool):
    """a + b line + c sample (+ quadratic terms), dyadic coefficients so the image is exact."""
    def f(ln, s):
        v = 500.0 + 0.75 * ln - 0.5 * s
        if quadratic:
            v = v + 0.0625 * ln * ln + 0.03125 * ln * s - 0.046875 * s * s
        return v

    ln, s = np.mgrid[0:lines, 0:samples].astype(np.float64)
    img = f(ln, s).astype(np.float32)
    assert np.array_equal(img, f(ln, s))
    return img[None], f


@pytest.mark.parametrize("method", ["bilinear", "bicubic"])
def test_linear_reproduced(engine, method):
    img, f = plane(40, 50, quadratic=False)
    rng = np.random.default_rng(1)
    lo = 0 if method == "bilinear" else 1         # interior: the whole support inside the image
    coords = np.column_stack([rng.uniform(lo, 39 - lo, 5000), rng.uniform(lo, 49 - lo, 5000)])
    out = kernel(engine, img, coords, method)[0]
    assert ulps(out, f(coords[:, 0], coords[:, 1])).max() <= 1.0


def test_bicubic_reproduces_quadratic(engine):
    img, f = plane(40, 50, quadratic=True)
    rng = np.random.default_rng(4)
    coords = np.column_stack([rng.uniform(1, 38, 5000), rng.uniform(1, 48, 5000)])
    out = kernel(engine, img, coords, "bicubic")[0]
    assert ulps(out, f(coords[:, 0], coords[:, 1])).max() <= 1.0
    # and bilinear does not (the check has teeth)
    bilinear = kernel(engine, img, coords, "bilinear")[0]
    assert ulps(bilinear, f(coords[:, 0], coords[:, 1])).max() > 10


@pytest.mark.parametrize("kind", [np.float32, np.uint16])
def test_nearest_returns_pixels(engine, kind):
    rng = np.random.default_rng(6)
    src = (rng.random((2, 30, 20)) * 60000).astype(kind)
    coords = np.column_stack([rng.uniform(-0.5, 29.5, 5000), rng.uniform(-0.5, 19.5, 5000)])
    coords[:50] = np.round(coords[:50]) + 0.5       # ties go up: floor(x + 0.5)
    out = kernel(engine, src, coords, "nearest")
    r = np.clip(np.floor(coords[:, 0] + 0.5), 0, 29).astype(int)
    c = np.clip(np.floor(coords[:, 1] + 0.5), 0, 19).astype(int)
    np.testing.assert_array_equal(out, src[:, r, c].astype(np.float32))


@pytest.mark.parametrize("method", METHODS)
def test_integer_coords_give_pixels(engine, method):
    rng = np.random.default_rng(8)
    src = rng.normal(0, 1000, (2, 30, 20)).astype(np.float32)
    r, c = rng.integers(0, 30, 3000), rng.integers(0, 20, 3000)
    r[:4], c[:4] = [0, 0, 29, 29], [0, 19, 0, 19]
    out = kernel(engine, src, np.column_stack([r, c]).astype(np.float64), method)
    np.testing.assert_array_equal(out, src[:, r, c])


@pytest.mark.parametrize("method", METHODS)
def test_zero_weight_nodata_neighbours_are_ignored(engine, method):
    """Checkerboard of nodata: an integer point reads only its own pixel; a point integer in one
    axis reads only its row or column."""
    rng = np.random.default_rng(9)
    src = rng.uniform(1, 100, (1, 20, 20)).astype(np.float32)
    ln, s = np.mgrid[0:20, 0:20]
    board = src.copy()
    board[0][(ln + s) % 2 == 1] = -1.0
    pts = np.array([[4.0, 6.0], [10.0, 10.0], [0.0, 0.0], [19.0, 19.0]])
    out = kernel(engine, board, pts, method, -1.0)
    np.testing.assert_array_equal(out[0], board[0, [4, 10, 0, 19], [6, 10, 0, 19]])
    # rows 9 and 11 nodata: line 10 with a fractional sample still has a value (not nearest-only)
    rows = src.copy()
    rows[0, [9, 11]] = -1.0
    out = kernel(engine, rows, np.array([[10.0, 7.3], [10.2, 7.3]]), method, -1.0)[0]
    assert out[0] != ND
    expect_bad = method != "nearest"
    assert (out[1] == ND) == expect_bad


@pytest.mark.parametrize("method", METHODS)
def test_nodata_in_support(engine, method):
    """A nodata pixel poisons exactly the points whose support gives it a non-zero weight, in its
    own band only."""
    src = np.full((2, 30, 30), 7.0, dtype=np.float32)
    src[0, 15, 15] = 0.0
    ls = np.arange(10.0, 20.01, 0.25)
    coords = np.stack(np.meshgrid(ls, ls, indexing="ij"), axis=-1).reshape(-1, 2)
    out = kernel(engine, src, coords, method, 0.0)

    def touches(x):
        if method == "nearest":
            return np.floor(x + 0.5) == 15
        before, after = {"bilinear": (0, 1), "bicubic": (1, 2), "lanczos": (2, 3)}[method]
        fl = np.floor(x)
        return np.where(x == fl, x == 15, (fl - before <= 15) & (15 <= fl + after))

    bad = touches(coords[:, 0]) & touches(coords[:, 1])
    np.testing.assert_array_equal(out[0] == ND, bad)
    assert not (out[1] == ND).any()
    assert not (kernel(engine, src, coords, method, None) == ND).any()   # no nodata given
    assert np.abs(out[:, ~bad] - 7.0).max() <= 4 * np.spacing(np.float32(7.0))


@pytest.mark.parametrize("method", METHODS)
def test_constant_image(engine, method):
    rng = np.random.default_rng(10)
    src = np.full((1, 17, 23), 1234.5, dtype=np.float32)
    coords = edge_coords(rng, 17, 23, 5000)
    out = kernel(engine, src, coords, method)[0]
    inside = ((coords[:, 0] >= -0.5) & (coords[:, 0] <= 16.5)
              & (coords[:, 1] >= -0.5) & (coords[:, 1] <= 22.5))
    assert (out[~inside] == ND).all()
    assert ulps(out[inside], np.float64(1234.5)).max() <= 1.0


def test_lanczos_weights_sum_to_one(engine):
    frac = np.concatenate([[0.0, 1e-12, 0.5, 1 - 1e-12], np.random.default_rng(0).random(1000)])
    offsets, w = ref.resample_weights("lanczos", frac)
    np.testing.assert_array_equal(offsets, np.arange(-2, 4))
    np.testing.assert_allclose(w.sum(axis=1), 1.0, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(w[0], [0, 0, 1, 0, 0, 0])
    # symmetric: the weights at f are those at 1 - f, mirrored
    _, wm = ref.resample_weights("lanczos", 1.0 - frac[4:])
    np.testing.assert_allclose(w[4:], wm[:, ::-1], atol=1e-13)
    # unnormalised they do not sum to 1 (the normalisation matters)
    x = 0.3 - offsets
    assert abs((np.sinc(x) * np.sinc(x / 3)).sum() - 1) > 1e-3
    # the kernel: ones stay one
    src = np.ones((1, 12, 12), dtype=np.float32)
    coords = np.column_stack([2.0 + frac[4:], 9.0 - frac[4:]])
    out = kernel(engine, src, coords, "lanczos")[0]
    assert ulps(out, np.float64(1.0)).max() <= 1.0


def test_keys_weights():
    frac = np.array([0.0, 0.25, 0.5])
    offsets, w = ref.resample_weights("bicubic", frac)
    np.testing.assert_array_equal(offsets, [-1, 0, 1, 2])
    np.testing.assert_array_equal(w[0], [0, 1, 0, 0])
    # Keys (1981), a = -1/2, at x = 1/2: (-1/16, 9/16, 9/16, -1/16)
    np.testing.assert_allclose(w[2], [-1 / 16, 9 / 16, 9 / 16, -1 / 16], atol=1e-15)
    np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-15)


def test_outside_and_nan(engine):
    src = np.arange(1, 13, dtype=np.float32).reshape(1, 3, 4)
    below, above = np.nextafter(-0.5, -1.0), np.nextafter(2.5, 3.0)
    pts = np.array([[-0.5, -0.5], [2.5, 3.5], [below, 0.0], [above, 0.0], [0.0, 3.5 + 1e-9],
                    [np.nan, 1.0], [1.0, np.nan], [np.inf, 1.0], [-50.0, 2.0]])
    for method in METHODS:
        out = kernel(engine, np.concatenate([src, src * 10]), pts, method, None, -5.0)
        assert (out[:, 2:] == -5.0).all()
        assert (out[:, :2] != -5.0).all()
    out = kernel(engine, src, pts[:2], "bilinear")[0]
    np.testing.assert_array_equal(out, [1.0, 12.0])   # corners replicate the corner pixels


def test_edge_replicates(engine):
    rng = np.random.default_rng(12)
    src = rng.uniform(0, 10, (1, 6, 8)).astype(np.float32)
    out = kernel(engine, src, np.array([[-0.4, 3.25], [5.3, 3.25], [2.0, -0.2]]), "bilinear")[0]
    s0, s5 = src[0, 0].astype(np.float64), src[0, 5].astype(np.float64)
    expect = [0.75 * s0[3] + 0.25 * s0[4], 0.75 * s5[3] + 0.25 * s5[4], src[0, 2, 0]]
    np.testing.assert_allclose(out, expect, rtol=1e-7)


def test_bilinear_matches_scipy(engine):
    ndimage = pytest.importorskip("scipy.ndimage")
    rng = np.random.default_rng(13)
    img = rng.normal(0, 100, (45, 33)).astype(np.float32)
    coords = np.column_stack([rng.uniform(-0.5, 44.5, 20000), rng.uniform(-0.5, 32.5, 20000)])
    coords[:500] = np.round(coords[:500])
    out = kernel(engine, img[None], coords, "bilinear")[0]
    truth = ndimage.map_coordinates(img.astype(np.float64), coords.T, order=1, mode="nearest")
    np.testing.assert_allclose(out, truth, rtol=1e-5, atol=1e-4)


# ---- the wrapper -----------------------------------------------------------------------------


def test_shapes_and_dtypes(engine):
    rng = np.random.default_rng(14)
    src16 = rng.integers(0, 65535, (3, 20, 20)).astype(np.uint16)
    coords = rng.uniform(0, 19, (5, 7, 2))
    out = kernel(engine, src16, coords, "bicubic")
    assert out.shape == (3, 5, 7) and out.dtype == np.float32
    np.testing.assert_array_equal(out, kernel(engine, src16.astype(np.float32), coords,
                                              "bicubic"))
    np.testing.assert_array_equal(out, twin(src16, coords, "bicubic"))
    assert kernel(engine, src16, np.empty((0, 2)), "nearest").shape == (3, 0)
    assert kernel(engine, src16, np.array([2.0, 3.0]), "nearest").shape == (3,)
    with pytest.raises(ValueError, match="unknown resampling method"):
        kernel(engine, src16, coords, "cubic")
    with pytest.raises(ValueError, match=r"\(bands, rows, cols\)"):
        kernel(engine, src16[0], coords, "nearest", size=(20, 20))
    with pytest.raises(ValueError, match=r"\(\.\.\., 2\)"):
        kernel(engine, src16, coords[..., :1], "nearest")


def test_methods_and_margins():
    assert rs.METHODS == {"nearest": 0, "bilinear": 1, "bicubic": 2, "lanczos": 3}
    assert [rs.support_margin(m) for m in METHODS] == [1, 1, 2, 3]
    with pytest.raises(ValueError):
        rs.support_margin("spline")


def test_to_dtype():
    nan = np.float32(np.nan)
    v = np.array([0.0, -3.2, 1.4, 2.5, 3.5, 254.6, 300.0, nan], dtype=np.float32)
    out = rs.to_dtype(v, np.uint8, 0)
    assert out.dtype == np.uint8
    np.testing.assert_array_equal(out, [0, 0, 1, 2, 4, 255, 255, 0])   # ties to even

    v = np.array([65535, 70000, -1, 1234.5, 1235.5, 40000.49, 0.5], dtype=np.float32)
    out = rs.to_dtype(v, np.uint16, 65535)
    assert out.dtype == np.uint16
    np.testing.assert_array_equal(out, [65535, 65535, 0, 1234, 1236, 40000, 0])

    v = np.array([-32768, -40000, 40000, -2.5, -2.6, 17.49, nan], dtype=np.float32)
    out = rs.to_dtype(v, np.int16, -32768)
    assert out.dtype == np.int16
    np.testing.assert_array_equal(out, [-32768, -32768, 32767, -2, -3, 17, -32768])

    v = np.array([1.25, -9999.0, nan, 3e38], dtype=np.float32)
    out = rs.to_dtype(v, np.float32, -9999.0)
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out, v)

    big = np.array([1e30, -1e30], dtype=np.float32)
    np.testing.assert_array_equal(rs.to_dtype(big, np.int64, None),
                                  [np.iinfo(np.int64).max - 1023, np.iinfo(np.int64).min])
    np.testing.assert_array_equal(rs.to_dtype(big, np.uint32, 0), [2**32 - 1, 0])
    for bad in (-1, 256, 0.5, np.nan):
        with pytest.raises(ValueError, match="is not a value of uint8"):
            rs.to_dtype(v, np.uint8, bad)
    with pytest.raises(ValueError, match="NaN"):
        rs.to_dtype(np.array([nan]), np.uint8, None)


def test_resample_then_to_dtype_keeps_uint16(engine):
    rng = np.random.default_rng(15)
    src = rng.integers(1, 65535, (1, 16, 16), endpoint=True).astype(np.uint16)
    src[0, 8, 8] = 0
    coords = np.array([[8.0, 8.0], [3.0, 4.0], [3.3, 4.6], [-3.0, 0.0], [0.0, 0.0]])
    out = rs.to_dtype(kernel(engine, src, coords, "lanczos", 0, 0), src.dtype, 0)
    assert out.dtype == np.uint16
    assert out[0, 0] == 0 and out[0, 3] == 0
    assert out[0, 1] == src[0, 3, 4] and out[0, 4] == src[0, 0, 0]
    assert out[0, 2] != 0


@pytest.mark.parametrize("dtype", sorted(rs.DEVICE_INT_TYPES))
def test_device_integer_conversion_equals_to_dtype(engine, dtype):
    """The to_<int> kernels give exactly what to_dtype gives on the host: ties to even, clamps,
    NaN and nodata, every integer in range and the float32 values around the type's limits."""
    import pyopencl as cl

    from orthorect.engine.launch import launch

    info = np.iinfo(dtype)
    lo, hi = float(info.min), float(info.max)
    rng = np.random.default_rng(5)
    edge = [lo, hi, lo - 0.5, hi + 0.5, lo - 1, hi + 1, lo + 0.5, hi - 0.5, -0.5, 0.5, 1.5, 2.5,
            -1.5, -2.5, 3e38, -3e38, np.inf, -np.inf, np.nan, 0.49999997, 1e9, -1e9]
    v = np.concatenate([np.array(edge, dtype=np.float32),
                        rng.uniform(lo - 10, hi + 10, 20000).astype(np.float32),
                        np.round(rng.uniform(lo, hi, 5000)).astype(np.float32) + 0.5])
    for nodata in sorted({float(info.min), 0.0, float(info.max)}):
        want = rs.to_dtype(v, dtype, nodata)
        mf = cl.mem_flags
        b_in = cl.Buffer(engine.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=v)
        got = np.empty(v.size, dtype=dtype)
        b_out = cl.Buffer(engine.context, mf.WRITE_ONLY, got.nbytes)
        launch(engine, rs.DEVICE_INT_TYPES[dtype], v.size, b_in, b_out, np.int32(v.size),
               np.float64(nodata))
        cl.enqueue_copy(engine.queue, got, b_out)
        np.testing.assert_array_equal(got, want, err_msg=f"{dtype} nodata {nodata}")
