"""Tests written for the mutants that survived ``make mutation`` (docs/mutation.md): each holds
the code to a truth outside it (values by hand, pyproj, GDAL through rasterio, a relation that
a correct implementation keeps), at the places the rest of the suite did not reach: linear
ephemeris interpolation, rays of any leading shape, bicubic DEM sampling next to the first
cell, the resampling window at the last sample, the RPC's GDAL keys and its check grid."""

from __future__ import annotations

import numpy as np
import pyproj
import pytest

from orthorect.model.interp import interpolate_positions
from orthorect.model.locate import ray_at_height
from orthorect.rpc.model import Rpc
from orthorect.scene import Interpolation


def test_linear_ephemeris_interpolation_by_hand():
    """``linear``: between samples k and k+1 in proportion to time (values by hand)."""
    times = np.array([0.0, 2.0, 4.0])
    pos = np.array([[0.0, 10.0, 100.0], [4.0, 10.0, 80.0], [4.0, 30.0, 60.0]])
    got = interpolate_positions(times, pos, None, Interpolation("linear"),
                                np.array([0.5, 2.0, 3.0]))
    np.testing.assert_allclose(got, [[1.0, 10.0, 95.0], [4.0, 10.0, 80.0],
                                     [4.0, 20.0, 70.0]], atol=1e-12)


def test_ray_at_height_keeps_any_leading_shape():
    """Rays as a (2, 3) grid of positions: each point at its height (pyproj's geodetic height,
    to 1 mm) on its ray, the same points as the rays one by one."""
    to_ecef = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)
    to_geo = pyproj.Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)
    lon = np.array([[5.0, 5.1, 5.2], [5.0, 5.1, 5.2]])
    lat = np.array([[44.0, 44.0, 44.0], [44.1, 44.1, 44.1]])
    sat = np.stack(to_ecef.transform(lon + 0.2, lat, np.full_like(lon, 600e3)), axis=-1)
    ground = np.stack(to_ecef.transform(lon, lat, np.zeros_like(lon)), axis=-1)
    v = ground - sat
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    h = np.array([[0.0, 500.0, 1000.0], [1500.0, 2000.0, 2500.0]])
    p, m = ray_at_height(sat, v, h)
    assert p.shape == (2, 3, 3) and m.shape == (2, 3)
    _, _, hp = to_geo.transform(p[..., 0], p[..., 1], p[..., 2])
    np.testing.assert_allclose(hp, h, atol=1e-3)
    np.testing.assert_allclose(p, sat + m[..., None] * v, atol=1e-6)
    flat, _ = ray_at_height(sat.reshape(-1, 3), v.reshape(-1, 3), h.ravel())
    np.testing.assert_allclose(p.reshape(-1, 3), flat, atol=1e-9)


def test_bicubic_dem_next_to_the_first_and_last_cells():
    """Keys bicubic reproduces a quadratic surface wherever its 4 x 4 window fits: also with
    the point in the second row / column (floor = 1) and in the last full cell."""
    from orthorect.engine import reference_ortho as ref

    rr, cc = np.mgrid[0:12, 0:10].astype(float)
    q = 0.3 * rr**2 - 0.2 * rr * cc + 0.1 * cc**2 + 5
    pr = np.array([1.0, 1.25, 1.9, 5.5, 8.75, 8.0, 1.5])
    pc = np.array([1.0, 1.6, 4.0, 1.1, 6.5, 6.99, 6.0])
    exp = 0.3 * pr**2 - 0.2 * pr * pc + 0.1 * pc**2 + 5
    np.testing.assert_allclose(ref.dem_sample(q.astype(np.float32), pr, pc, bicubic=True), exp,
                               atol=2e-4)


def test_source_window_ignores_points_past_the_last_sample():
    """A point half a pixel or more past the last sample (or line) reads nothing: the window is
    that of the points inside."""
    from orthorect.engine.resample import source_window

    inside = [[10.0, 10.0], [12.0, 14.0]]
    for out in ([20.0, 49.6], [40.0, 49.51], [99.6, 20.0], [20.0, -0.6]):
        assert source_window(np.array(inside + [out]), "nearest", 100, 50) == \
            source_window(np.array(inside), "nearest", 100, 50), out
    # exactly on the edge is inside
    assert source_window(np.array([[10.0, 49.5]]), "nearest", 100, 50)[3] == 50


def _rpc() -> Rpc:
    rng = np.random.default_rng(3)
    c = [np.r_[1.0 if k % 2 else 0.1, rng.normal(0, 0.02, 19)] for k in range(4)]
    c[1][0] = c[3][0] = 1.0
    return Rpc(c[0], c[1], c[2], c[3], 5000.0, 6000.0, 44.1, 5.2, 700.0, 5001.0, 6001.0,
               0.05, 0.07, 600.0)


def test_rpc_gdal_keys_and_a_geotiff_round_trip(tmp_path):
    """``as_dict`` uses GDAL's RPC metadata names (by hand), and an RPC written as GeoTIFF RPC
    tags by rasterio (``rpc_to_rasterio``) is read back by GDAL's own transformer to the same
    image points (rasterio's ``rowcol`` with ``rpcs``: GDAL, not orthorect)."""
    import rasterio
    from rasterio.transform import RPCTransformer

    from orthorect.rpc.write import rpc_to_rasterio

    r = _rpc()
    r.extra = {"err_bias": 1.5, "err_rand": 0.25}
    d = r.as_dict()
    assert set(d) == {"LINE_OFF", "SAMP_OFF", "LAT_OFF", "LONG_OFF", "HEIGHT_OFF", "LINE_SCALE",
                      "SAMP_SCALE", "LAT_SCALE", "LONG_SCALE", "HEIGHT_SCALE", "LINE_NUM_COEFF",
                      "LINE_DEN_COEFF", "SAMP_NUM_COEFF", "SAMP_DEN_COEFF"}
    assert d["LINE_NUM_COEFF"] == r.line_num.tolist() and d["SAMP_DEN_COEFF"][0] == 1.0
    assert (d["LONG_OFF"], d["LAT_OFF"], d["HEIGHT_SCALE"]) == (5.2, 44.1, 600.0)
    path = tmp_path / "rpc.tif"
    with rasterio.open(path, "w", driver="GTiff", width=16, height=16, count=1, dtype="uint8",
                       rpcs=rpc_to_rasterio(r)) as ds:
        ds.write(np.zeros((1, 16, 16), np.uint8))
    with rasterio.open(path) as ds:
        rpcs = ds.rpcs
    assert (rpcs.err_bias, rpcs.err_rand) == (1.5, 0.25)
    lon, lat, h = np.array([5.19, 5.21]), np.array([44.09, 44.12]), np.array([650.0, 800.0])
    pl, ps = r.project(lon, lat, h)
    with RPCTransformer(rpcs) as t:
        # GDAL's pixel space: (x, y) = (sample + 0.5, line + 0.5)
        rows, cols = t.rowcol(lon, lat, zs=h, op=lambda x: x)
    np.testing.assert_allclose(np.asarray(rows) - 0.5, pl, atol=1e-6)
    np.testing.assert_allclose(np.asarray(cols) - 0.5, ps, atol=1e-6)


def test_rpc_fit_checks_at_the_fit_grid_cell_centres(simulated):
    """The RPC fit's check points are the centres of its fit grid's cells, inside the image
    (a 3 x 3 fit grid over a 64 x 48 image: lines 15.75, 47.25, samples 11.75, 35.25)."""
    from orthorect.model.sensor import SensorModel
    from orthorect.rpc.fit import _grid
    from orthorect.scene import load

    out = simulated("zy3-nadir", 12, lines=64, samples=48, n_gcps=0, render=False)
    m = SensorModel(load(out / "truth.json"))
    ll, ss, *_ = _grid(m, 3, np.array([0.0]), offset=0.5)
    assert sorted(set(ll.tolist())) == [15.75, 47.25]
    assert sorted(set(ss.tolist())) == [11.75, 35.25]
    ll, ss, *_ = _grid(m, 3, np.array([0.0, 100.0]))
    assert sorted(set(ll.tolist())) == [0.0, 31.5, 63.0] and ll.size == 18
    assert sorted(set(ss.tolist())) == [0.0, 23.5, 47.0]


@pytest.mark.parametrize("shape", [(5,), (2, 3)])
def test_rpc_to_image_is_project(shape):
    """``to_image`` (the GeoModel interface) is ``project``, any array shape."""
    r = _rpc()
    rng = np.random.default_rng(1)
    lon = 5.2 + rng.uniform(-0.04, 0.04, shape)
    lat = 44.1 + rng.uniform(-0.03, 0.03, shape)
    h = rng.uniform(100, 1200, shape)
    a, b = r.to_image(lon, lat, h), r.project(lon, lat, h)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert a[0].shape == shape


@pytest.mark.parametrize("fmt", ["geom", "json", "rpb", "txt"])
def test_rpc_writers_and_readers_round_trip(tmp_path, fmt):
    """Each of our RPC writers read back by its reader projects as the original (1e-9 px); the
    JSON keeps an affine bias, the OSSIM keyword list states the image size it was given."""
    from orthorect.rpc import read_text, write
    from orthorect.rpc.gdal import write_ossim_geom
    from orthorect.rpc.read import read_rpc_json

    r = _rpc()
    if fmt == "json":
        r.bias = np.array([[0.5, 1e-4, -2e-4], [-0.25, 3e-4, 1e-4]])
    path = tmp_path / {"geom": "x.geom", "json": "x.json", "rpb": "x.RPB",
                       "txt": "x_RPC.TXT"}[fmt]
    if fmt == "geom":
        write_ossim_geom(r, path, 7000, 9000)
        back = read_text.read_ossim_geom(path)
        assert back.size == (7000, 9000)
    elif fmt == "json":
        write.write_rpc_json(r, path)
        back = read_rpc_json(path)
        np.testing.assert_array_equal(back.bias, r.bias)
    elif fmt == "rpb":
        write.write_rpb(r, path)
        back = read_text.read_rpb(path)
    else:
        write.write_rpc_txt(r, path)
        back = read_text.read_rpc_txt(path)
    rng = np.random.default_rng(2)
    lon, lat = 5.2 + rng.uniform(-0.04, 0.04, 20), 44.1 + rng.uniform(-0.03, 0.03, 20)
    h = rng.uniform(100, 1200, 20)
    a, b = r.project(lon, lat, h), back.project(lon, lat, h)
    np.testing.assert_allclose(b[0], a[0], atol=1e-9)
    np.testing.assert_allclose(b[1], a[1], atol=1e-9)


@pytest.mark.parametrize("bad", [5, None, "0 1 2", [0.0] * 19 + [True]])
def test_rpc_json_coefficients_not_a_list_of_numbers(tmp_path, bad):
    """A JSON RPC whose coefficient entry is a number, null, a string or holds a boolean is
    refused in one line naming the key (not a TypeError)."""
    import json

    from orthorect.rpc.model import RpcError
    from orthorect.rpc.read import read_rpc_json
    from orthorect.rpc.write import write_rpc_json

    write_rpc_json(_rpc(), tmp_path / "ok.json")
    d = json.loads((tmp_path / "ok.json").read_text())
    d["coefficients"]["SAMP_NUM_COEFF"] = bad
    (tmp_path / "bad.json").write_text(json.dumps(d))
    with pytest.raises(RpcError, match="coefficients.SAMP_NUM_COEFF must be a list of 20"):
        read_rpc_json(tmp_path / "bad.json")


def test_device_choice_by_kind_and_name(monkeypatch):
    """``--device cpu`` / ``gpu`` pick by the device's type whatever its name; a name matches
    the platform's or the device's name (stand-in devices: the choice is pure bookkeeping)."""
    import types

    import pyopencl as cl

    from orthorect.engine import device as dv

    plat = types.SimpleNamespace(name="Vendor Platform")
    cpu = types.SimpleNamespace(name="Model X", type=cl.device_type.CPU, double_fp_config=1)
    gpu = types.SimpleNamespace(name="Model Y", type=cl.device_type.GPU, double_fp_config=1)
    monkeypatch.setattr(dv, "_all_devices", lambda: [(0, 0, plat, cpu), (0, 1, plat, gpu)])
    assert dv.choose_device("cpu") is cpu and dv.choose_device("CPU") is cpu
    assert dv.choose_device("gpu") is gpu
    assert dv.choose_device("model y") is gpu and dv.choose_device("vendor") is cpu
    assert dv.choose_device("0:1") is gpu and dv.choose_device() is gpu  # a GPU by default
    with pytest.raises(dv.DeviceError, match="no OpenCL device matches 'fpga'"):
        dv.choose_device("fpga")


def test_rpc_crop_up_to_the_image_edges():
    """A crop may reach the last line and sample (the whole image is a crop of itself) and not
    one pixel further; the crop's pixel (0, 0) is the full image's (line0, sample0)."""
    from orthorect.rpc.model import RpcError

    r = _rpc().with_size(100, 80)
    whole = r.crop(0, 0, 100, 80)
    assert whole.size == (100, 80)
    part = r.crop(40, 30, 60, 50)
    lon, lat, h = np.array([5.2]), np.array([44.1]), np.array([700.0])
    (fl, fs), (cl, cs) = r.project(lon, lat, h), part.project(lon, lat, h)
    assert float(fl[0] - cl[0]) == pytest.approx(40.0, abs=1e-9)
    assert float(fs[0] - cs[0]) == pytest.approx(30.0, abs=1e-9)
    for bad in [(1, 0, 100, 80), (0, 1, 100, 80), (-1, 0, 10, 10), (41, 30, 60, 50)]:
        with pytest.raises(RpcError, match="is not inside its 100 x 80 image"):
            r.crop(*bad)
