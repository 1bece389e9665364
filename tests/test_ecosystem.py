"""Issue 15: GDAL's option names, output type, exact bounds, alpha, colours, COG tiles,
verbosity, threads, ``devices`` and ``--version``, STAC Items. One small simulated scene (256 x
256 px) is shared by the module; each expected value comes from an independent computation
(numpy on another output, the scene's own files, GDAL's reading of the output)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
import rasterio
from click.testing import CliRunner
from rasterio.enums import ColorInterp

from orthorect.cli import main


def _run(*args):
    res = CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)
    return res


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    d = tmp_path_factory.mktemp("eco")
    res = _run("simulate", d / "sim", "--lines", 256, "--samples", 256, "--seed", 1,
               "--gcps", 0, "--control", 0)
    assert res.exit_code == 0, res.output
    return d


def _ortho(scene, image, out, *extra):
    s = scene / "sim"
    res = _run("ortho", image, "--model", s / "truth.json", "--dem", s / "dem.tif", "-o", out,
               "--overwrite", *extra)
    assert res.exit_code == 0, res.output
    return res


def _read(path):
    """Pixels, profile, and what else the tests look at (read while the file is open)."""
    from types import SimpleNamespace

    with rasterio.open(path) as ds:
        info = SimpleNamespace(res=ds.res, tags=ds.tags(), colorinterp=ds.colorinterp,
                               descriptions=ds.descriptions)
        return ds.read(), ds.profile, info


def test_gdal_names_resolution_and_type(scene):
    img = scene / "sim" / "image.tif"
    near = scene / "near.tif"
    _ortho(scene, img, near, "-r", "near", "--tr", 2.5, 2.5)
    a, prof, ds = _read(near)
    assert (ds.res, prof["dtype"]) == ((2.5, 2.5), "uint16")
    assert json.loads(ds.tags["ORTHORECT"])["resampling"] == "nearest"
    # GDAL's name and ours give the same pixels
    _ortho(scene, img, scene / "near2.tif", "--resampling", "nearest", "--res", 2.5)
    assert np.array_equal(a, _read(scene / "near2.tif")[0])
    f32 = scene / "cubic_f32.tif"
    _ortho(scene, img, f32, "-r", "cubic", "-ot", "Float32", "--tr", 2.5, 2.5)
    f, prof, ds = _read(f32)
    assert prof["dtype"] == "float32" and np.isnan(prof["nodata"])
    assert json.loads(ds.tags["ORTHORECT"])["resampling"] == "bicubic"
    # -ot Byte: the same values rounded and clipped to 0..255, said once
    res = _ortho(scene, img, scene / "cubic_u8.tif", "-r", "cubic", "-ot", "Byte", "--tr", 2.5,
                 2.5)
    assert res.output.count("clipped") == 1 and "0..255" in res.output
    b, prof, _ = _read(scene / "cubic_u8.tif")
    valid = ~np.isnan(f)
    truth = np.clip(np.rint(np.where(valid, f, 0)), 0, 255).astype(np.uint8)
    assert prof["dtype"] == "uint8" and prof["nodata"] == 0
    assert np.array_equal(b[valid], truth[valid]) and (b[~valid] == 0).all()
    assert (truth[valid] == 255).mean() > 0.5  # the clipping was exercised


def test_tr_rectangular_pixels(scene):
    """``--tr 3 5``: pixels 3 m wide and 5 m high, seeing what the 1 m grid's pixels at their
    centres see (exact inverse, Float32: the same geometry per point); --te on multiples of
    15 m so that each 3 x 5 centre is a 1 m centre (row 5r + 2, column 3c + 1)."""
    import math

    s, img = scene / "sim", scene / "sim" / "image.tif"
    _ortho(scene, img, scene / "sq0.tif", "--tr", 1, 1)
    with rasterio.open(scene / "sq0.tif") as ds:
        w, _, _, n = ds.bounds
    west, north = math.ceil(w / 15) * 15 + 30, math.floor(n / 15) * 15 - 30
    te = (west, north - 300, west + 300, north)
    common = ("--te", *te, "--mode", "exact", "-ot", "Float32")
    res = _ortho(scene, img, scene / "rect.tif", "--tr", 3, 5, *common, "--report",
                 scene / "rect.json")
    _ortho(scene, img, scene / "sq.tif", "--tr", 1, 1, *common)
    a, prof, ds = _read(scene / "rect.tif")
    assert ds.res == (3.0, 5.0) and (prof["width"], prof["height"]) == (100, 60), res.output
    rep = json.loads((scene / "rect.json").read_text())
    assert (rep["res"], rep["res_y"]) == (3.0, 5.0)
    b = _read(scene / "sq.tif")[0][:, 2::5, 1::3]
    assert a.shape == b.shape
    ok = np.isfinite(a) & np.isfinite(b)
    assert ok.mean() > 0.7 and np.array_equal(np.isfinite(a), np.isfinite(b))
    # (the exact inverse's Newton tolerance: measured max 0.004 DN; half a pixel off: ~20 DN)
    assert np.abs(a - b)[ok].max() < 0.02
    # --tr and --res that disagree: one line
    r = CliRunner().invoke(main, ["ortho", str(img), "--model", str(s / "truth.json"), "--dem",
                                  str(s / "dem.tif"), "-o", str(scene / "x.tif"), "--tr", "2",
                                  "3", "--res", "4"])
    assert r.exit_code == 2 and "disagree" in r.output and not (scene / "x.tif").exists()


def test_te_and_tap(scene):
    img = scene / "sim" / "image.tif"
    _ortho(scene, img, scene / "near.tif", "-r", "near", "--tr", 2.5, 2.5)
    with rasterio.open(scene / "near.tif") as ds:
        w, s_, e, n = ds.bounds
    # --te: exactly the bounds asked, half a pixel off the snapped grid
    te = (w + 1.25 + 0.1, s_ + 20.1, e - 20.3, n - 1.25 + 0.1)
    _ortho(scene, img, scene / "te.tif", "--te", *te, "--tr", 2.5, 2.5, "-r", "near")
    with rasterio.open(scene / "te.tif") as ds:
        t = ds.transform
        assert (t.c, t.f) == (te[0], te[3])
        assert (ds.width, ds.height) == (round((te[2] - te[0]) / 2.5), round((te[3] - te[1]) /
                                                                             2.5))
    # --te --tap, and --bounds: snapped outward to multiples of 2.5 m
    for extra in (("--te", *te, "--tap"), ("--bounds", *te)):
        _ortho(scene, img, scene / "tap.tif", *extra, "--tr", 2.5, 2.5, "-r", "near")
        with rasterio.open(scene / "tap.tif") as ds:
            t = ds.transform
            assert t.c / 2.5 == round(t.c / 2.5) and t.f / 2.5 == round(t.f / 2.5)
            assert t.c <= te[0] and t.f >= te[3] and ds.bounds.right >= te[2]
            snapped = ds.read(1)
            r0, c0 = round((n - t.f) / 2.5), round((t.c - w) / 2.5)
    # the snapped grid is the default grid's, pixel for pixel (same geometry, nearest)
    full = _read(scene / "near.tif")[0][0]
    assert np.array_equal(snapped, full[r0:r0 + snapped.shape[0], c0:c0 + snapped.shape[1]])


def _rgba(scene):
    """The scene's image as RGB Byte (G, B derived) with a description, and as RGBA whose
    alpha hides the left 100 samples and a square; the alpha as a data image of its own."""
    src = scene / "sim" / "image.tif"
    with rasterio.open(src) as ds:
        v = ds.read(1).astype(np.float64)
        prof = ds.profile
    u8 = np.clip(v / v.max() * 250, 0, 255).astype(np.uint8)
    rgb = np.stack([u8, 255 - u8, u8 // 2])
    alpha = np.full(u8.shape, 255, np.uint8)
    alpha[:, :100] = 0
    alpha[150:200, 150:200] = 0
    prof.update(dtype="uint8", nodata=None, photometric="RGB")
    paths = {}
    for name, bands, extra in (("rgb", rgb, {}), ("rgba", np.concatenate([rgb, alpha[None]]),
                                                  {"alpha": "YES"})):
        paths[name] = scene / f"{name}.tif"
        with rasterio.open(paths[name], "w", **{**prof, "count": len(bands), **extra}) as o:
            o.write(bands)
            o.set_band_description(1, "red from the pan")
    paths["mask"] = scene / "mask.tif"
    with rasterio.open(paths["mask"], "w", **{**prof, "count": 1, "photometric": None}) as o:
        o.write(alpha[None])
    return paths


def test_colours_alpha_and_dst_alpha(scene):
    p = _rgba(scene)
    _ortho(scene, p["rgb"], scene / "rgb_o.tif", "--dst-alpha", "--cog", "--tile", 256)
    a, prof, ds = _read(scene / "rgb_o.tif")
    assert ds.colorinterp == (ColorInterp.red, ColorInterp.green, ColorInterp.blue,
                              ColorInterp.alpha)
    assert ds.descriptions[0] == "red from the pan" and prof["nodata"] is None
    assert (prof["blockxsize"], prof["blockysize"]) == (256, 256)  # --tile with --cog
    assert set(np.unique(a[3])) == {0, 255}
    # the alpha says where the nodata run has values (independent: the kernel's nodata)
    _ortho(scene, p["rgb"], scene / "rgb_f.tif", "-ot", "Float32")
    f = _read(scene / "rgb_f.tif")[0]
    assert np.array_equal(a[3] == 255, ~np.isnan(f[0]))
    # an RGBA image: its alpha is a mask, not data. Truth: the alpha orthorectified as data
    # (bilinear: 255 exactly where every pixel of non-zero weight has alpha 255)
    _ortho(scene, p["rgba"], scene / "rgba_o.tif")
    b, prof, ds = _read(scene / "rgba_o.tif")
    assert ds.colorinterp[3] == ColorInterp.alpha and prof["nodata"] is None
    _ortho(scene, p["mask"], scene / "mask_o.tif", "-ot", "Float32")
    m = _read(scene / "mask_o.tif")[0][0]
    truth = m > 254.99
    assert np.array_equal(b[3] == 255, truth)
    assert 0.2 < truth.mean() < (a[3] == 255).mean() - 0.2  # the mask cut a good part
    # where valid, the data are the RGB ortho's; elsewhere 0
    assert np.array_equal(b[:3][:, truth], a[:3][:, truth]) and (b[:3][:, ~truth] == 0).all()


def test_version_devices_verbosity_threads(scene):
    res = _run("--version")
    assert res.exit_code == 0
    for word in ("GDAL 3.", "PROJ ", "pyopencl ", "OpenCL platform"):
        assert word in res.output
    res = _run("devices")
    assert res.exit_code == 0 and "Portable Computing Language" in res.output
    assert sum(line.startswith("*") for line in res.output.splitlines()) == 1
    rows = json.loads(_run("devices", "--json").output)
    assert sum(r["chosen"] for r in rows) == 1 and all("compute_units" in r for r in rows)
    assert _run("ortho", "-h").output.startswith("Usage:")
    res = _ortho(scene, scene / "sim" / "image.tif", scene / "v.tif", "-v", "--tr", 5, 5)
    assert "1 tiles of 1024 px" in res.output and "tile at row" not in res.output
    res = _ortho(scene, scene / "sim" / "image.tif", scene / "v.tif", "-vv", "--tr", 5, 5)
    assert "tile at row 0 col 0" in res.output  # -vv: debug, per tile
    res = _ortho(scene, scene / "sim" / "image.tif", scene / "q.tif", "-q", "-ot", "Byte")
    assert res.output == ""  # -q: not even the clipping warning
    # --threads: PoCL's compute units in a fresh process (PoCL reads it once per process)
    env = {k: v for k, v in os.environ.items() if not k.startswith("POCL_")}
    out = subprocess.run([sys.executable, "-m", "orthorect.cli", "devices", "--json",
                          "--threads", "1"], capture_output=True, text=True, env=env,
                         check=True).stdout
    pocl = [r for r in json.loads(out) if "Portable" in r["platform"]]
    assert pocl and all(r["compute_units"] == 1 for r in pocl)


def test_batch_columns(tmp_path, scene):
    from orthorect.batch.job import build_job

    row = {"image": str(scene / "sim" / "image.tif"), "model": str(scene / "sim" /
                                                                    "truth.json"),
           "dem": str(scene / "sim" / "dem.tif"), "out": str(tmp_path / "o.tif"),
           "resampling": "near", "dtype": "float32", "tap": "false", "dst-alpha": "yes"}
    job, errs = build_job(row, "row 1", tmp_path, None, {})
    assert not errs
    o = job.options
    assert (o["resampling"], o["dtype"], o["tap"], o["dst-alpha"]) == ("nearest", "float32",
                                                                      False, True)
    job, errs = build_job({**row, "dtype": "Complex64"}, "row 2", tmp_path, None, {})
    assert job is None and "dtype" in errs[0] and "Byte" in errs[0]


def _inside(geom: dict, lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
    """Points inside a GeoJSON (Multi)Polygon (outer rings less holes; matplotlib's test)."""
    from matplotlib.path import Path

    polys = geom["coordinates"] if geom["type"] == "MultiPolygon" else [geom["coordinates"]]
    pts = np.column_stack([lon, lat])
    inside = np.zeros(len(pts), dtype=bool)
    for rings in polys:
        p = Path(rings[0]).contains_points(pts)
        for hole in rings[1:]:
            p &= ~Path(hole).contains_points(pts)
        inside |= p
    return inside


def test_stac_item(scene):
    from pyproj import Transformer

    s = scene / "sim"
    ortho, item_path = scene / "stac" / "o.tif", scene / "stac" / "items" / "o.json"
    item_path.parent.mkdir(parents=True)
    _ortho(scene, s / "image.tif", ortho, "--stac", item_path, "--cog")
    item = json.loads(item_path.read_text())
    props = item["properties"]
    with rasterio.open(ortho) as ds:
        mask = ds.dataset_mask() > 0
        crs, t, shape, bounds = ds.crs, ds.transform, [ds.height, ds.width], list(ds.bounds)
        tags = json.loads(ds.tags()["ORTHORECT"])
    # datetime: the scene file's epoch plus its middle line's time (line_time is linear)
    doc = json.loads((s / "truth.json").read_text())
    lt = doc["line_time"]
    import datetime as dt

    epoch = dt.datetime.fromisoformat(doc["epoch"].replace("Z", "+00:00"))

    def at(line):
        return epoch + dt.timedelta(seconds=lt["reference_time"] + (line - lt[
            "reference_line"]) * lt["line_period"])

    iso = dt.datetime.fromisoformat
    assert abs(iso(props["datetime"]) - at(127.5)) < dt.timedelta(microseconds=2)
    assert abs(iso(props["start_datetime"]) - at(0)) < dt.timedelta(microseconds=2)
    assert abs(iso(props["end_datetime"]) - at(255)) < dt.timedelta(microseconds=2)
    # projection and asset: the written file's own
    assert props["proj:code"] == crs.to_string() and props["proj:shape"] == shape
    assert props["proj:transform"] == list(t)[:6] and props["proj:bbox"] == bounds
    asset = item["assets"]["data"]
    assert (item_path.parent / asset["href"]).resolve() == ortho.resolve()
    assert asset["roles"] == ["data"] and "cloud-optimized" in asset["type"]
    assert props["orthorect:grid_error_max_px"] == tags["grid_error_max_px"]
    assert props["orthorect:model_kind"] == "rigorous" and props["processing:software"]
    # geometry: holds every valid pixel centre; exceeds them by less than one block of the
    # reduced mask (2 x 2 px here)
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]]
    x, y = t.c + t.a * (cols.ravel() + 0.5), t.f + t.e * (rows.ravel() + 0.5)
    lon, lat = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(x, y)
    inside = _inside(item["geometry"], lon, lat)
    valid = mask.ravel()
    assert inside[valid].mean() > 0.995  # centres on the outline itself may test outside
    assert (inside & ~valid).sum() < 0.03 * valid.sum()
    w, s_, e, n = item["bbox"]
    assert w <= lon[valid].min() and e >= lon[valid].max()
    assert s_ <= lat[valid].min() and n >= lat[valid].max()
    assert e - w < 1.02 * (lon[valid].max() - lon[valid].min())
    # pystac validates the core and projection schemas offline (the processing extension's
    # schema is not bundled: not checked here)
    pytest.importorskip("jsonschema")
    from pystac.validation import validate_dict

    d = dict(item, stac_extensions=[u for u in item["stac_extensions"]
                                    if "processing" not in u])
    assert any("projection" in u for u in validate_dict(d))


def test_stac_of_an_rpc_ortho(scene):
    s = scene / "sim"
    rpb = scene / "sim.RPB"
    res = _run("rpc-fit", s / "truth.json", "--out", rpb, "--dem", s / "dem.tif",
               "--overwrite")
    assert res.exit_code == 0, res.output
    out = scene / "rpc_o.tif"
    res = _run("ortho", s / "image.tif", "--rpc", rpb, "--dem", s / "dem.tif", "-o", out,
               "--stac", scene / "rpc_o.json", "--overwrite")
    assert res.exit_code == 0 and "no acquisition time" in res.output
    props = json.loads((scene / "rpc_o.json").read_text())["properties"]
    assert props["orthorect:model_kind"] == "rpc" and "processing" in props[
        "orthorect:datetime_source"]
    res = _run("ortho", s / "image.tif", "--rpc", rpb, "--dem", s / "dem.tif", "-o", out,
               "--stac", scene / "rpc_o.json", "--overwrite", "--datetime",
               "2013-08-05T10:42:19.4Z")
    props = json.loads((scene / "rpc_o.json").read_text())["properties"]
    assert props["datetime"] == "2013-08-05T10:42:19.400000Z"


def test_batch_stac_beside_each_output(scene, tmp_path):
    s = scene / "sim"
    man = tmp_path / "jobs.csv"
    man.write_text("image,model,dem,out,stac,dtype\n"
                   f"{s / 'image.tif'},{s / 'truth.json'},{s / 'dem.tif'},a.tif,yes,Byte\n"
                   f"{s / 'image.tif'},{s / 'truth.json'},{s / 'dem.tif'},b.tif,,\n")
    out = tmp_path / "out"
    res = _run("batch", man, "--out-dir", out, "--quiet", "-r", "near")
    assert res.exit_code == 0, res.output
    item = json.loads((out / "a.stac.json").read_text())
    assert (out / item["assets"]["data"]["href"]).resolve() == (out / "a.tif").resolve()
    assert not (out / "b.stac.json").exists()
    with rasterio.open(out / "a.tif") as a, rasterio.open(out / "b.tif") as b:
        assert (a.dtypes[0], b.dtypes[0]) == ("uint8", "uint16")
        assert json.loads(a.tags()["ORTHORECT"])["resampling"] == "nearest"
    res = _run("batch", man, "--out-dir", tmp_path / "out2", "--quiet", "--stac")
    assert res.exit_code == 0 and (tmp_path / "out2" / "b.stac.json").exists()


def test_progress_bar_stages_rate_eta():
    import io

    from orthorect.progress import ProgressBar

    s = io.StringIO()
    bar = ProgressBar("ortho", "tiles", enabled=True, stream=s)
    bar.stage("planning")
    for i in range(1, 5):
        if bar.stage_name != "tiles":
            bar.stage("tiles", total=4)
        bar.update(i, 4, tail=f"  job: tile {i}/4")
    bar.stage("overviews")
    bar.close()
    frames = [f.strip() for f in s.getvalue().split("\r") if f.strip()]
    assert frames[0].startswith("ortho: planning") and "0/? tiles" in frames[0]
    tiles = [f for f in frames if f.startswith("ortho: tiles")]
    assert any("4/4 tiles" in f and "tiles/s" in f and "<00:00" in f and "tile 4/4" in f
               for f in tiles)  # count, rate, ETA, tail
    assert frames[-1].startswith("ortho: overviews") and "4/4" in frames[-1]
    quiet = io.StringIO()
    off = ProgressBar("ortho", "tiles", enabled=False, stream=quiet)
    off.stage("planning")
    off.update(1, 2)
    off.close()
    assert quiet.getvalue() == "" and off.done == 1


def test_pictures(scene, tmp_path):
    """Each picture is written (a PNG of the expected size), from a real run of its command;
    the rpc-fit map's maximum is the fit report's own check figure's order."""
    import matplotlib.image as mpimg

    s = scene / "sim"
    out = tmp_path / "o.tif"
    _ortho(scene, s / "image.tif", out, "--quicklook", tmp_path / "ql.png")
    ql = mpimg.imread(tmp_path / "ql.png")
    with rasterio.open(out) as ds:
        assert ql.shape == (ds.height, ds.width, 4)  # under 1024 px: full size, RGBA
        valid = ds.dataset_mask() > 0
    assert np.array_equal(ql[..., 3] > 0, valid)  # transparent where no value
    res = _run("compare", out, s / "texture.tif", "--plot", tmp_path / "cmp.png")
    assert res.exit_code == 0 and mpimg.imread(tmp_path / "cmp.png").shape[1] > 800
    res = _run("rpc-fit", s / "truth.json", "--out", tmp_path / "f.RPB", "--dem", s / "dem.tif",
               "--plot", tmp_path / "rpc.png", "--report", tmp_path / "f.json")
    assert res.exit_code == 0 and (tmp_path / "rpc.png").exists()
    rep = json.loads((tmp_path / "f.json").read_text())
    assert 0 < rep["map"]["max_px"] < 10 * rep["check"]["max_px"] + 1e-6
    gcps = tmp_path / "gcps.csv"  # the scene was simulated without GCPs: 12 of its own
    rows = ["id,line,sample,lon,lat,height,role"]
    from orthorect.model.sensor import SensorModel
    from orthorect.scene import load

    truth = SensorModel(load(s / "truth.json"))
    ll, ss = np.meshgrid([20.0, 128.0, 230.0], [15.0, 90.0, 170.0, 240.0], indexing="ij")
    lon, lat, h = truth.to_ground(ll.ravel(), ss.ravel(), np.full(ll.size, 300.0))
    for i, (a, b, x, y, z) in enumerate(zip(ll.ravel(), ss.ravel(), lon, lat, h, strict=True)):
        rows.append(f"p{i},{a},{b},{x:.9f},{y:.9f},{z:.3f},{'control' if i % 2 else 'check'}")
    gcps.write_text("\n".join(rows) + "\n")
    res = _run("refine", s / "scene.json", "--gcps", gcps, "--method", "los-shift", "--out",
               tmp_path / "r.json", "--plot", tmp_path / "r.png", "--report",
               tmp_path / "rr.json")
    assert res.exit_code == 0, res.output
    assert mpimg.imread(tmp_path / "r.png").shape[1] >= 1000  # two panels
    # the refined model's ortho: the refinement's check RMSE in its STAC Item
    res = _run("ortho", s / "image.tif", "--model", tmp_path / "r.json", "--dem",
               s / "dem.tif", "-o", tmp_path / "ro.tif", "--stac", tmp_path / "ro.json",
               "--refine-report", tmp_path / "rr.json")
    assert res.exit_code == 0, res.output
    props = json.loads((tmp_path / "ro.json").read_text())["properties"]
    check = json.loads((tmp_path / "rr.json").read_text())["after"]["check"]
    assert props["orthorect:refine_method"] == "los-shift" and props[
        "orthorect:check_points"] == check["n"] == 6
    assert props["orthorect:check_planimetric_rmse_m"] == check["planimetric_rmse_m"]


def test_batch_report_footprint_map(scene, tmp_path):
    s = scene / "sim"
    man = tmp_path / "jobs.csv"
    man.write_text("image,model,dem,out\n"
                   f"{s / 'image.tif'},{s / 'truth.json'},{s / 'dem.tif'},a.tif\n")
    res = _run("batch", man, "--out-dir", tmp_path / "out", "--quiet")
    assert res.exit_code == 0, res.output
    md = (tmp_path / "out" / "batch-report.md").read_text()
    assert "![footprints of the outputs](batch-report-footprints.png)" in md
    assert (tmp_path / "out" / "batch-report-footprints.png").stat().st_size > 1000
    rep = json.loads((tmp_path / "out" / "batch-report.json").read_text())
    with rasterio.open(tmp_path / "out" / "a.tif") as ds:
        assert rep["jobs"][0]["bounds"] == pytest.approx(list(ds.bounds))


def test_utm_zone_with_the_norway_and_svalbard_exceptions():
    import math

    from orthorect.errors import UsageError
    from orthorect.utm import utm_crs, utm_zone

    # the UTM/MGRS definition written out here (DMA TM 8358.1 sec. 2-6), independently
    def truth(lon, lat):
        zone = int(math.floor((lon + 180.0) / 6.0)) % 60 + 1
        if 56 <= lat < 64 and 3 <= lon < 12:
            zone = 32
        if 72 <= lat < 84:
            for a, b, z in ((0, 9, 31), (9, 21, 33), (21, 33, 35), (33, 42, 37)):
                if a <= lon < b:
                    zone = z
        return zone, lat >= 0

    rng = np.random.default_rng(5)
    pts = np.column_stack([rng.uniform(-180, 180, 300), rng.uniform(-80, 84, 300)])
    pts = np.vstack([pts, [[4.5, 60.5], [2.9, 60], [11.9, 63.9], [10, 78], [8.9, 75],
                           [21.0, 80], [41.9, 83], [6.0, 45], [0.0, 0.0], [3, -1e-9],
                           [179.999, 10], [-180, 10], [5.2, 44.2]]])
    for lon, lat in pts:
        assert utm_zone(lon, lat) == truth(lon, lat), (lon, lat)
    # pyproj's database agrees outside the exceptions (its query, ~0.2 s a point: the fall-back)
    from orthorect.utm import query_zone

    for lon, lat in pts[:8].tolist() + [[6.0, 45], [0.0, 0.0], [3, -1e-9], [-180, 10]]:
        assert query_zone(lon, lat) == truth(lon, lat), (lon, lat)
    assert utm_crs(4.5, 60.5).to_epsg() == 32632 and utm_crs(10, 78).to_epsg() == 32633
    assert utm_crs(24.4, -33.65).to_epsg() == 32735
    with pytest.raises(UsageError, match="beyond UTM"):
        utm_zone(10, 85)


def test_gcps_from_geojson_and_gdal(tmp_path):
    from rasterio.control import GroundControlPoint
    from rasterio.crs import CRS

    from orthorect.gcps import GcpError, read_gcps

    pts = [("a", 10.25, 20.5, 5.19, 44.21, 503.5, "control"),
           ("b", 300.0, 410.75, 5.25, 44.15, 1250.0, "check")]
    csv_path = tmp_path / "g.csv"
    csv_path.write_text("id,line,sample,lon,lat,height,role\n" + "".join(
        f"{i},{ln},{sm},{lo},{la},{h},{r}\n" for i, ln, sm, lo, la, h, r in pts))
    ref = read_gcps(csv_path)

    def feature(i, ln, sm, lo, la, h, r, ji):
        props = {"id": i, "role": r, **({"ji": [sm, ln]} if ji else {"line": ln,
                                                                     "sample": sm})}
        return {"type": "Feature", "properties": props,
                "geometry": {"type": "Point", "coordinates": [lo, la, h]}}

    for ji in (False, True):
        gj = tmp_path / f"g{ji}.geojson"
        gj.write_text(json.dumps({"type": "FeatureCollection",
                                  "features": [feature(*p, ji) for p in pts]}))
        g = read_gcps(gj, lines=500, samples=500)
        for k in ("line", "sample", "lon", "lat", "height"):
            assert np.array_equal(getattr(g, k), getattr(ref, k)), (ji, k)
        assert list(g.ids) == ["a", "b"] and list(g.role) == ["control", "check"]
    # a raster's GDAL GCPs (corner-based pixel/line, here in UTM 31N with heights)
    from pyproj import Transformer

    x, y = Transformer.from_crs(4326, 32631, always_xy=True).transform(
        [p[3] for p in pts], [p[4] for p in pts])
    gcps = [GroundControlPoint(row=p[1] + 0.5, col=p[2] + 0.5, x=x[i], y=y[i], z=p[5],
                               id=p[0]) for i, p in enumerate(pts)]
    tif = tmp_path / "img.tif"
    with rasterio.open(tif, "w", driver="GTiff", width=500, height=500, count=1,
                       dtype="uint8", gcps=gcps, crs=CRS.from_epsg(32631)) as ds:
        ds.write(np.zeros((1, 500, 500), np.uint8))
    g = read_gcps(tif, lines=500, samples=500)
    assert np.allclose(g.line, ref.line, atol=1e-9) and np.allclose(g.sample, ref.sample,
                                                                    atol=1e-9)
    assert np.allclose(g.lon, ref.lon, atol=1e-9) and np.allclose(g.lat, ref.lat, atol=1e-9)
    assert np.allclose(g.height, ref.height, atol=1e-6)  # (GeoTIFF tie points have no ids)
    bad = tmp_path / "bad.geojson"
    bad.write_text(json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"id": "p"}, "geometry": {"type": "LineString",
                                                                    "coordinates": []}}]}))
    with pytest.raises(GcpError, match="p: lon is not a number"):
        read_gcps(bad)


def test_te_grid_is_gdalwarp_s(tmp_path):
    """--te without --tap: the grid gdalwarp -te -tr makes (its size and origin), for bounds
    that are not multiples of the resolution."""
    import shutil

    from pyproj import CRS

    from orthorect.ortho.plan import exact_grid

    exe = shutil.which("gdalwarp")
    assert exe, "gdalwarp (GDAL's command line) is needed"
    src = tmp_path / "src.tif"
    with rasterio.open(src, "w", driver="GTiff", width=64, height=64, count=1, dtype="uint8",
                       crs="EPSG:32631", transform=rasterio.transform.Affine(
                           5.0, 0.0, 599990.0, 0.0, -5.0, 5370100.0)) as ds:
        ds.write(np.ones((1, 64, 64), np.uint8))
    for te, res in (((600000.3, 5370000.7, 600100.9, 5370055.2), 2.5),
                    ((600001.0, 5370001.0, 600131.0, 5370077.0), 3.0)):
        out = tmp_path / "gw.tif"
        subprocess.run([exe, "-q", "-overwrite", "-te", *map(str, te), "-tr", str(res),
                        str(res), str(src), str(out)], check=True)
        g = exact_grid(CRS.from_epsg(32631), te, res)
        with rasterio.open(out) as ds:
            assert (g.width, g.height) == (ds.width, ds.height)
            assert (g.west, g.north) == pytest.approx((ds.transform.c, ds.transform.f),
                                                      abs=1e-6)


def test_an_image_mask_band_is_a_mask_as_gdal_reads_it(scene, tmp_path):
    """An image with a mask band of its own (an internal mask, GDAL's RFC 15; no nodata, no
    alpha): its 0 pixels are not valid, as gdalwarp reads them. Truth: the ortho of the same
    image with those pixels set to 0 and nodata 0 — byte for byte; with --dst-alpha the alpha
    is 0 exactly there."""
    s = scene / "sim"
    with rasterio.open(s / "image.tif") as src:
        prof, a = src.profile, src.read()
    h, w = a.shape[1:]
    m = np.full((h, w), 255, np.uint8)
    m[h // 4: h // 2, w // 3: 2 * w // 3] = 0
    m[::7, ::5] = 0
    prof.pop("nodata", None)
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True):
        with rasterio.open(tmp_path / "masked.tif", "w", **prof) as d:
            d.write(a)
            d.write_mask(m)
    with rasterio.open(tmp_path / "masked.tif") as d:
        assert d.nodata is None and [f.name for f in d.mask_flag_enums[0]] == ["per_dataset"]
    b = a.copy()
    b[:, m == 0] = 0
    with rasterio.open(tmp_path / "nd.tif", "w", **{**prof, "nodata": 0}) as d:
        d.write(b)
    for name in ("masked", "nd", "plain"):
        img = s / "image.tif" if name == "plain" else tmp_path / f"{name}.tif"
        _ortho(scene, img, tmp_path / f"o_{name}.tif", "-q")
    got, truth, plain = (_read(tmp_path / f"o_{n}.tif")[0] for n in ("masked", "nd", "plain"))
    assert np.array_equal(got, truth)
    assert (got == 0).sum() > (plain == 0).sum() + 1000  # the mask made a difference
    _ortho(scene, tmp_path / "masked.tif", tmp_path / "o_alpha.tif", "-q", "--dst-alpha")
    al = _read(tmp_path / "o_alpha.tif")[0]
    assert al.shape[0] == 2 and np.array_equal(al[1] == 0, truth[0] == 0)
