"""The ortho engine: kernels against their numpy twins, coordinate images against an independent
inverse, the simulated ortho against its reference texture, output defaults and bad input."""

from __future__ import annotations

import json

import numpy as np
import oracle
import pyproj
import pytest
import rasterio
from conftest import data_required
from foreign_scenes import make_scene
from independent import lonlat_raster_sampler
from scipy.interpolate import RegularGridInterpolator

from orthorect.dem import Dem
from orthorect.engine import reference_ortho as ref
from orthorect.engine.grids import Geodesy, PlanError, coarse_grids
from orthorect.engine.inverse import DeviceTables, RigorousDevice
from orthorect.engine.tile import TileKernels
from orthorect.geomodel import FootprintError
from orthorect.model.locate import ground_at_height
from orthorect.model.sensor import SensorModel
from orthorect.model.tables import TableModel, Tables, detector_table, line_table
from orthorect.open_model import open_model
from orthorect.ortho import OrthoError, OrthoOptions, orthorectify
from orthorect.ortho.tiles import grid_nodes
from orthorect.scene import from_dict, load
from orthorect.simulate.terrain import grid_for, terrain
from orthorect.validate import compare


def _coord_image(path, lines, samples):
    ll, ss = np.mgrid[0:lines, 0:samples].astype(np.float32)
    with rasterio.open(path, "w", driver="GTiff", width=samples, height=lines, count=2,
                       dtype="float32") as ds:
        ds.write(np.stack([ll, ss]))


def _dem_reader(path):
    return lonlat_raster_sampler(path)


@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    """A scene this code never made (oracle's generator), a DEM under it, a coordinate image."""
    d = tmp_path_factory.mktemp("foreign")
    doc = make_scene("j2000_table", 21)
    (d / "scene.json").write_text(json.dumps(doc))
    model = SensorModel(from_dict(doc))
    ll = np.array([0, 0, model.lines - 1, model.lines - 1.0])
    ss = np.array([0, model.samples - 1.0, 0, model.samples - 1])
    p = ground_at_height(model, np.tile(ll, 2), np.tile(ss, 2),
                         np.repeat([0.0, 1500.0], 4))
    lon, lat, _ = oracle_geodetic(p)
    bounds = (lon.min() - 0.01, lat.min() - 0.01, lon.max() + 0.01, lat.max() + 0.01)
    tr, ny, nx = grid_for(bounds, 30.0)
    z = terrain(np.random.default_rng(5), ny, nx, 1200.0, 200.0).astype(np.float32)
    with rasterio.open(d / "dem.tif", "w", driver="GTiff", width=nx, height=ny, count=1,
                       dtype="float32", crs="EPSG:4326", transform=tr) as ds:
        ds.write(z[None])
    _coord_image(d / "coords.tif", model.lines, model.samples)
    return d, doc, model


def oracle_geodetic(p):
    t = pyproj.Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)
    return t.transform(p[:, 0], p[:, 1], p[:, 2])


def _check_coords(out, doc, dem_path, n, tol, seed=0):
    """At random valid output pixels, the stored (line, sample) vs the oracle's inverse of the
    pixel's ground point (pyproj for the pixel centre, scipy for the DEM height)."""
    with rasterio.open(out) as ds:
        a = ds.read()
        t, crs = ds.transform, ds.crs
    valid = np.isfinite(a[0]) & np.isfinite(a[1])
    rows, cols = np.nonzero(valid)
    rng = np.random.default_rng(seed)
    pick = rng.choice(rows.size, size=min(n, rows.size), replace=False)
    x, y = t.c + t.a * (cols[pick] + 0.5), t.f + t.e * (rows[pick] + 0.5)
    lon, lat = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(x, y)
    h = _dem_reader(dem_path)(lon, lat)
    errs = []
    for i in range(pick.size):
        ol, os_ = oracle.image_from_ground(doc, lon[i], lat[i], h[i])
        errs.append(np.hypot(a[0, rows[pick[i]], cols[pick[i]]] - ol,
                             a[1, rows[pick[i]], cols[pick[i]]] - os_))
    errs = np.array(errs)
    assert errs.max() < tol, errs.max()
    return errs


def _window_ortho(foreign, name: str, **opts) -> tuple:
    """A 400 x 300 px window in the middle of the foreign scene (``--bounds``), 3 m, UTM,
    128 px tiles: (output path, report)."""
    d, doc, model = foreign
    out = d / f"coords-{name}.tif"
    c = ground_at_height(model, np.array([model.lines / 2]), np.array([model.samples / 2]),
                         np.array([700.0]))
    lon, lat, _ = oracle_geodetic(c)
    zone = int((lon[0] + 180) // 6) + 1
    crs = f"EPSG:{32600 + zone if lat[0] >= 0 else 32700 + zone}"
    x, y = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lon, lat)
    res = 3.0
    bounds = (x[0] - 200 * res, y[0] - 150 * res, x[0] + 200 * res, y[0] + 150 * res)
    rep = orthorectify(d / "coords.tif", open_model(d / "scene.json"), d / "dem.tif", out,
                       OrthoOptions(res=res, bounds=bounds, tile=128, crs=crs, **opts))
    # bounds snap outward to multiples of the resolution
    assert rep["width"] in (400, 401) and rep["height"] in (300, 301)
    return out, rep


@pytest.fixture(scope="module")
def windows(foreign):
    """The window's coordinate image in exact mode, grid mode (default 0.01 px) and grid mode
    at ``--tolerance 0.001``."""
    return {"exact": _window_ortho(foreign, "exact", mode="exact"),
            "grid": _window_ortho(foreign, "grid", mode="grid"),
            "grid-0.001": _window_ortho(foreign, "grid-0.001", mode="grid", tolerance=0.001)}


def _read2(path) -> np.ndarray:
    with rasterio.open(path) as ds:
        return ds.read().astype(np.float64)


# the contract: grid mode within --tolerance (0.01 px); exact mode observed 1.4e-4 px (the
# float32 coordinate image, the DEM's float32 heights)
@pytest.mark.parametrize("mode,tol", [("grid", 0.01), ("exact", 5e-4)])
def test_coordinate_image_against_independent_inverse(foreign, windows, mode, tol):
    d, doc, _ = foreign
    out, rep = windows[mode]
    errs = _check_coords(out, doc, d / "dem.tif", 120, tol)
    print(mode, "max", errs.max(), "rms", np.sqrt(np.mean(errs**2)), rep["grid_error_max_px"])
    if mode == "exact":
        assert rep["grid_error_max_px"] is None and rep["tolerance_px"] is None


@pytest.mark.parametrize("name,tol", [("grid", 0.01), ("grid-0.001", 0.001)])
def test_reported_grid_error_is_the_measured_one(windows, name, tol):
    """The report's ``grid_error_max_px`` (sampled per tile) against a dense measurement: the
    grid image minus the exact image at every pixel (the exact image is itself held to the
    oracle at 5e-4 px above). Within 20 % and within the tolerance; at 0.001 px the grid has to
    be refined (the default grid's error is ~7x that)."""
    exact = _read2(windows["exact"][0])
    out, rep = windows[name]
    grid = _read2(out)
    ok = np.all(np.isfinite(exact), axis=0) & np.all(np.isfinite(grid), axis=0)
    assert ok.mean() > 0.9
    dense = float(np.max(np.hypot(*(grid - exact)[:, ok])))
    reported = rep["grid_error_max_px"]
    print(name, "reported", reported, "dense", dense, "rms", rep["grid_error_rms_px"])
    assert rep["tolerance_px"] == tol
    assert reported <= tol
    assert 0.8 * dense <= reported <= 1.2 * dense, (reported, dense)
    if name == "grid-0.001":
        assert windows["grid"][1]["grid_error_max_px"] > 3 * tol  # refinement was needed
        assert dense <= 1.2 * tol


def test_kernels_against_numpy_twins(simulated):
    out = simulated("zy3-fore", seed=3, lines=160, samples=140)
    sm = SensorModel(load(out / "truth.json"))
    dem = Dem.open(out / "dem.tif")
    tm = TableModel(sm, Tables(line_table(sm, margin=64), detector_table(sm)))
    dev = DeviceTables.upload(tm)
    from orthorect.ortho import plan_output

    grid = plan_output(sm, dem, OrthoOptions())
    geo = Geodesy(grid, dem)
    h, w = 72, 90
    cg = coarse_grids(geo, 20, 10, h, w)
    for bicubic in (False, True):
        k = TileKernels(RigorousDevice(dev), dem.grid.data, bicubic=bicubic)
        buf, g = k.heights(cg, h, w)
        gr = ref.pixel_geodetic(cg, dem.grid.data, h, w, bicubic=bicubic)[..., 2]
        assert np.nanmax(np.abs(g - gr)) < 1e-8
        np.testing.assert_array_equal(np.isnan(g), np.isnan(gr))
        c = k.exact(cg, h, w)
        cr = ref.ortho_exact(tm, cg, dem.grid.data, h, w, bicubic=bicubic)
        assert np.nanmax(np.abs(c - cr)) < 1e-6
    hs = np.linspace(np.nanmin(g) - 1, np.nanmax(g) + 1, 4)
    nodes = grid_nodes(k, geo, 20, 10, h, w, 16.0, hs)
    cgd, start = k.grid(buf, h, w, nodes, 16.0, hs[0], hs[1] - hs[0], keep=True)
    cgr = ref.ortho_grid(g, nodes, 16.0, hs[0], hs[1] - hs[0])
    assert np.nanmax(np.abs(cgd - cgr)) < 1e-8
    only = k.grid(buf, h, w, nodes, 16.0, hs[0], hs[1] - hs[0])  # without keep: the array
    assert isinstance(only, np.ndarray) and np.array_equal(only, cgd, equal_nan=True)
    # exact Newton started from the grid lands on the same solution as from the affine guess
    assert np.nanmax(np.abs(k.exact(cg, h, w, start=start) - c)) < 1e-6


def test_dem_sampling_twin_against_scipy(simulated):
    out = simulated("zy3-nadir", seed=2)
    dem = Dem.open(out / "dem.tif")
    z = dem.grid.data.astype(np.float32)
    rng = np.random.default_rng(0)
    r = rng.uniform(0, z.shape[0] - 1, 500)
    c = rng.uniform(0, z.shape[1] - 1, 500)
    f = RegularGridInterpolator((np.arange(z.shape[0]), np.arange(z.shape[1])),
                                z.astype(float))
    np.testing.assert_allclose(ref.dem_sample(z, r, c), f(np.stack([r, c], -1)), atol=1e-9)
    # bicubic reproduces a quadratic surface in the interior
    rr, cc = np.mgrid[0:20, 0:20].astype(float)
    q = (0.3 * rr**2 - 0.2 * rr * cc + 0.1 * cc**2 + 5).astype(np.float32)
    pr, pc = rng.uniform(2, 16, 50), rng.uniform(2, 16, 50)
    exp = 0.3 * pr**2 - 0.2 * pr * pc + 0.1 * pc**2 + 5
    np.testing.assert_allclose(ref.dem_sample(q, pr, pc, bicubic=True), exp, atol=2e-4)


@pytest.mark.parametrize("sensor", ["zy3-nadir", "zy3-aft"])
def test_simulated_ortho_matches_texture(simulated, tmp_path, sensor):
    out = simulated(sensor, seed=1, lines=384, samples=384)
    ortho = tmp_path / "ortho.tif"
    rep = orthorectify(out / "image.tif", open_model(out / "truth.json"), out / "dem.tif", ortho)
    res = compare(str(ortho), str(out / "texture.tif"))
    print(sensor, res, rep["grid_error_max_px"])
    assert res["shift_px"] <= 0.05
    # PSNR against the texture the scene was rendered from: measured 45.9 dB (nadir), 37.6 dB
    # (aft: 3.5 m pixels over a 2.1 m texture lose more detail); a floor 3 dB below
    assert res["psnr_db"] >= {"zy3-nadir": 43.0, "zy3-aft": 34.5}[sensor], res
    assert res["pixels"] > 0.6 * rep["width"] * rep["height"]  # measured 73 %, 72 %
    with rasterio.open(ortho) as ds:
        assert ds.dtypes[0] == "uint16" and ds.nodata == 0
        assert ds.crs.to_epsg() // 100 in (326, 327)  # utm by default
        assert ds.profile["tiled"]
        tags = json.loads(ds.tags()["ORTHORECT"])
        assert tags["grid_error_max_px"] <= 0.01
    d = load(out / "truth.json")
    gsd = 2.1 if sensor == "zy3-nadir" else 3.5
    assert rep["res"] == pytest.approx(gsd, abs=0.11)
    assert d.lines == 384


@data_required("dem/egm96_15.gtx")
def test_geoid_converts_orthometric_dem(simulated, tmp_path):
    out = simulated("zy3-nadir", seed=4, lines=128, samples=128)
    from conftest import shared_data

    geoid = shared_data() / "dem" / "egm96_15.gtx"
    from orthorect.dem import Grid

    g = Grid.open(geoid)
    with rasterio.open(out / "dem.tif") as ds:
        z = ds.read(1).astype(float)
        t = ds.transform
        prof = ds.profile
    rows, cols = np.mgrid[0:z.shape[0], 0:z.shape[1]]
    lon, lat = t.c + t.a * (cols + 0.5), t.f + t.e * (rows + 0.5)
    n = g.sample(lon, lat)
    assert np.all(np.isfinite(n)) and np.ptp(n) < 50 and np.abs(n).max() > 0.5
    with rasterio.open(tmp_path / "ortho_h.tif", "w", **prof) as ds:
        ds.write((z - n).astype(np.float32)[None])
    _coord_image(tmp_path / "c.tif", 128, 128)
    a = orthorectify(tmp_path / "c.tif", open_model(out / "truth.json"),
                     out / "dem.tif", tmp_path / "a.tif",
                     OrthoOptions(mode="exact"))
    b = orthorectify(tmp_path / "c.tif", open_model(out / "truth.json"), tmp_path / "ortho_h.tif",
                     tmp_path / "b.tif", OrthoOptions(mode="exact"), geoid=geoid)
    assert a["width"] == b["width"]
    with rasterio.open(tmp_path / "a.tif") as da, rasterio.open(tmp_path / "b.tif") as db:
        x, y = da.read(), db.read()
    both = np.isfinite(x) & np.isfinite(y)
    # the geoid is bilinear at 15' (smooth), the DEM differs only by float32 rounding
    assert np.nanmax(np.abs(x - y)[both]) < 2e-3


def test_bad_inputs_fail_before_work(simulated, tmp_path):
    out = simulated("zy3-nadir", seed=2)
    _coord_image(tmp_path / "small.tif", 50, 50)
    with pytest.raises(OrthoError, match="image is 50 lines x 50 samples but the model"):
        orthorectify(tmp_path / "small.tif", open_model(out / "truth.json"), out / "dem.tif",
                     tmp_path / "o.tif")
    with pytest.raises(PlanError, match="pyproj cannot parse"):
        orthorectify(out / "image.tif", open_model(out / "truth.json"),
                     out / "dem.tif", tmp_path / "o.tif",
                     OrthoOptions(crs="EPSG:99999999"))
    # a DEM that covers only a corner of the scene
    with rasterio.open(out / "dem.tif") as ds:
        z = ds.read(1)
        prof = ds.profile
    prof.update(width=10, height=10)
    with rasterio.open(tmp_path / "tiny.tif", "w", **prof) as ds:
        ds.write(z[None, :10, :10])
    with pytest.raises(FootprintError, match="does not cover the image footprint"):
        orthorectify(out / "image.tif", open_model(out / "truth.json"), tmp_path / "tiny.tif",
                     tmp_path / "o.tif")
    assert not (tmp_path / "o.tif").exists()


def test_interrupted_run_leaves_no_output(simulated, tmp_path, monkeypatch):
    out = simulated("zy3-nadir", seed=2)
    calls = {"n": 0}
    from orthorect.ortho import prepared_scene as prepared_module

    real = prepared_module.coarse_grids  # called once per tile, whatever the tile pass

    def failing(*a, **k):
        calls["n"] += 1
        if calls["n"] > 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(prepared_module, "coarse_grids", failing)
    with pytest.raises(KeyboardInterrupt):
        orthorectify(out / "image.tif", open_model(out / "truth.json"), out / "dem.tif",
                     tmp_path / "o.tif", OrthoOptions(tile=32))
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("method", ["nearest", "bilinear", "bicubic", "lanczos"])
def test_every_resampling_keeps_dtype_and_bands(simulated, tmp_path, method):
    out = simulated("zy3-nadir", seed=2)
    with rasterio.open(out / "image.tif") as ds:
        img = ds.read(1)
    rgb = np.stack([img, img // 2, (img // 4).astype(np.uint16)]).astype(np.uint16)
    with rasterio.open(tmp_path / "rgb.tif", "w", driver="GTiff", width=img.shape[1],
                       height=img.shape[0], count=3, dtype="uint16", nodata=0) as ds:
        ds.write(rgb)
    o = tmp_path / f"{method}.tif"
    orthorectify(tmp_path / "rgb.tif", open_model(out / "truth.json"), out / "dem.tif", o,
                 OrthoOptions(resampling=method, creation_options={"COMPRESS": "DEFLATE"}))
    with rasterio.open(o) as ds:
        a = ds.read()
        assert ds.count == 3 and ds.dtypes == ("uint16",) * 3
        assert ds.compression is not None
    valid = a[0] > 0
    assert valid.mean() > 0.3
    # bands keep their relation (band 2 = band 1 / 2 up to rounding and interpolation)
    assert np.median(np.abs(a[1][valid] * 2.0 - a[0][valid])) <= 2.0
