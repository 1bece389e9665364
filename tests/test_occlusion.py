"""True ortho (issue 12): the hidden-area pass (kernels/occlusion.cl) against its numpy twin, the
twin against a dense sampling of the definition, and the pipeline's masks against the
simulator's truth -- a ground point is visible exactly when it is the first hit of its own
source pixel's ray (``intersect_dem`` on the host model, independent of the pass)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import rasterio
from affine import Affine
from click.testing import CliRunner
from pyproj import Transformer

from orthorect.cli import main
from orthorect.dem import Dem, Grid
from orthorect.earth import geodetic_to_ecef
from orthorect.engine.device import get_engine
from orthorect.engine.grids import CoarseGrids
from orthorect.engine.launch import const_buffer
from orthorect.engine.occlusion import (
    OcclusionKernel,
    march_reference,
    max_pyramid,
    occlusion_reference,
)
from orthorect.io.raster import write_geotiff
from orthorect.model.locate import intersect_dem
from orthorect.model.sensor import SensorModel
from orthorect.open_model import open_model
from orthorect.ortho import OrthoOptions, orthorectify
from orthorect.scene import load
from orthorect.simulate import SimulationOptions, simulate

# ------------------------------------------------------------------ synthetic DEM, the kernel


def _boxes(seed: int, ny: int = 120, nx: int = 140) -> np.ndarray:
    """Noise ground with box buildings of 3-60 m and a few NaN cells."""
    rng = np.random.default_rng(seed)
    z = 100 + 2 * rng.standard_normal((ny, nx)).cumsum(axis=1) / 10
    for _ in range(25):
        r, c = rng.integers(0, ny - 8), rng.integers(0, nx - 8)
        hr, hc = rng.integers(2, 12, size=2)
        z[r:r + hr, c:c + hc] = z[r:r + hr, c:c + hc].max() + rng.uniform(3, 60)
    z[rng.integers(0, ny, 6), rng.integers(0, nx, 6)] = np.nan
    return z.astype(np.float32)


def test_pyramid_levels_bound_their_quads():
    z = _boxes(1, 37, 50)
    pyr, lv = max_pyramid(z)
    zz = np.where(np.isnan(z), -np.inf, z)
    quad = np.maximum(np.maximum(zz[:-1, :-1], zz[:-1, 1:]), np.maximum(zz[1:, :-1], zz[1:, 1:]))
    for level, (off, rows, cols) in enumerate(lv, start=1):
        got = pyr[off:off + rows * cols].reshape(rows, cols)
        s = 1 << level
        for i in range(rows):
            for j in range(cols):
                block = quad[i * s:(i + 1) * s, j * s:(j + 1) * s]
                assert got[i, j] == (block.max() if block.size else -np.inf)
    assert lv[-1, 1:].tolist() == [1, 1] and pyr[lv[-1, 0]] == np.nanmax(z)


def _synthetic_tile(seed: int, height: int = 40, width: int = 48):
    """A tile over the synthetic DEM: coarse grids of cell coordinates, lines of sight of all
    kinds (nadir, steep, grazing, every direction), coordinates with some outside the image."""
    rng = np.random.default_rng(seed)
    step = 16
    rows, cols = int(np.ceil((height - 1) / step)) + 1, int(np.ceil((width - 1) / step)) + 1
    ii, jj = np.mgrid[0:rows, 0:cols] * float(step)
    drow = 30 + 0.9 * ii + 0.2 * jj + rng.uniform(-0.3, 0.3, ii.shape)
    dcol = 40 - 0.15 * ii + 1.1 * jj + rng.uniform(-0.3, 0.3, ii.shape)
    zero = np.zeros_like(drow)
    cg = CoarseGrids(step, rows, cols, zero, zero, drow, dcol, zero)
    ur = rng.uniform(-0.6, 0.6, (2, 2))
    uc = rng.uniform(-0.6, 0.6, (2, 2))
    ur[0, 0] = uc[0, 0] = 0.0  # nadir at a corner
    coords = rng.uniform(0, 100, (height, width, 2))
    coords[rng.random((height, width)) < 0.05] = np.nan
    coords[0, :5, 0] = 120.0  # beyond the image's lines
    return cg, ur, uc, coords


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_equals_numpy_twin(seed):
    eng = get_engine()
    z = _boxes(seed)
    kern = OcclusionKernel(eng, const_buffer(eng, z, np.float32), z)
    cg, ur, uc, coords = _synthetic_tile(seed)
    h, w = coords.shape[:2]
    u_step = w - 1  # the 2 x 2 line-of-sight grid spans the tile
    # a non-square image (100 lines, 80 samples: coordinates up to 100 in both, so samples
    # beyond 80 are outside): lines and samples are not interchangeable
    got = kern.tile_mask(cg, const_buffer(eng, coords.reshape(-1, 2)), h, w, (100, 80), ur, uc,
                         u_step=u_step)
    want = occlusion_reference(z, cg, coords, (100, 80), ur, uc, u_step=u_step)
    assert (got == 1).sum() > 50 and (got == 0).sum() > 50 and (got == 255).sum() > 20
    assert np.array_equal(got, want), f"{np.sum(got != want)} pixels differ"
    # a lower end of the march (the tile's reach) changes nothing when it bounds what is met
    top = float(np.nanmax(z))
    again = kern.tile_mask(cg, const_buffer(eng, coords.reshape(-1, 2)), h, w, (100, 80), ur,
                           uc, u_step=u_step, z_top=top)
    assert np.array_equal(again, got)


def test_twin_against_dense_sampling_of_the_definition():
    """The twin's exact per-quad test against the line sampled 8000 times: hidden where the
    surface rises above line + eps somewhere. On hills (slopes <= ~15 m per cell, so that the
    sampling's own error, (slope x |u| + 1) x step / 2, stays under 10 cm); eps 0.5 m so that
    the visible points (whose excess starts at 0) are clear of it; points within 10 cm of eps
    left out."""
    rng = np.random.default_rng(7)
    yy, xx = np.mgrid[0:120, 0:140].astype(float)
    z = np.full(yy.shape, 100.0)
    for _ in range(40):
        cy, cx, w = rng.uniform(0, 120), rng.uniform(0, 140), rng.uniform(2.5, 7)
        z += rng.uniform(10, 60) * np.exp(-((yy - cy) ** 2 + (xx - cx) ** 2) / (2 * w * w))
    z = z.astype(np.float32)
    n, eps = 3000, 0.5
    r0, c0 = rng.uniform(5, 110, n), rng.uniform(5, 130, n)
    ang = rng.uniform(0, 2 * np.pi, n)
    k = rng.uniform(0, 0.5, n)  # cells per metre: up to 45 deg on a 2 m DSM
    ur, uc = k * np.sin(ang), k * np.cos(ang)
    got = march_reference(z, r0, c0, ur, uc, eps=eps)
    zd = z.astype(np.float64)
    rows, cols = z.shape

    def surf(r, c):
        ri = np.clip(np.floor(r).astype(int), 0, rows - 2)
        ci = np.clip(np.floor(c).astype(int), 0, cols - 2)
        fr, fc = r - ri, c - ci
        return ((zd[ri, ci] * (1 - fc) + zd[ri, ci + 1] * fc) * (1 - fr)
                + (zd[ri + 1, ci] * (1 - fc) + zd[ri + 1, ci + 1] * fc) * fr)

    zp = surf(r0, c0)
    worst = np.full(n, -np.inf)
    t_end = zd.max() - zp
    for f in np.linspace(0, 1, 8001)[1:]:
        t = f * t_end
        r, c = r0 + ur * t, c0 + uc * t
        inside = (r >= 0) & (c >= 0) & (r <= rows - 1) & (c <= cols - 1)
        ex = np.where(inside, surf(np.clip(r, 0, rows - 1), np.clip(c, 0, cols - 1))
                      - (zp + t), -np.inf)
        worst = np.maximum(worst, ex)
    clear = np.abs(worst - eps) > 0.1
    assert clear.mean() > 0.95 and got[clear].sum() > 150 and (got[clear] == 0).sum() > 200
    assert np.array_equal(got[clear] == 1, worst[clear] > eps)


# ------------------------------------------------------------------ simulated city scenes


def _scene(root, name: str, **kw):
    out = root / name
    opts = SimulationOptions(terrain="city", lines=224, samples=224, n_gcps=0, n_control=0,
                             render=False, **kw)
    simulate(out, opts)
    return out


@pytest.fixture(scope="module")
def cities(tmp_path_factory):
    root = tmp_path_factory.mktemp("city")
    return {
        "nadir": _scene(root, "nadir", sensor="zy3-nadir", seed=11),
        "fore": _scene(root, "fore", sensor="zy3-fore", seed=12),
        "aft": _scene(root, "aft", sensor="zy3-aft", seed=13, dem_crs="utm"),
        "roll": _scene(root, "roll", sensor="zy3-nadir", seed=14, roll=30.0, pitch=-12.0,
                       dem_crs="utm"),
        "pitch": _scene(root, "pitch", sensor="zy3-nadir", seed=15, pitch=30.0),
    }


def _truth(scene, mask_path, n: int = 4000, seed: int = 0) -> dict:
    """Mask vs the simulator's first-hit truth at random output pixels with a value. Left out
    as ambiguous: P within 2 cells of a wall (a 4 x 4 cell window spanning > 2 m) and first
    hits 5 cm - 0.5 m from P (grazing)."""
    dem = Dem.open(scene / "dem.tif")
    model = SensorModel(load(scene / "truth.json"))
    with rasterio.open(mask_path) as ds:
        m, tr, crs = ds.read(1), ds.transform, ds.crs
    rr, cc = np.nonzero(m != 255)
    k = np.random.default_rng(seed).choice(rr.size, size=min(n, rr.size), replace=False)
    rr, cc = rr[k], cc[k]
    x, y = tr.c + (cc + 0.5) * tr.a, tr.f + (rr + 0.5) * tr.e
    lon, lat = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(x, y)
    h = dem.sample(lon, lat)
    line, sample = model.to_image(lon, lat, h)
    dist = np.linalg.norm(intersect_dem(model, line, sample, dem)
                          - geodetic_to_ecef(lon, lat, h), axis=1)
    row, col = dem.grid.pixel(lon, lat)
    ri, ci = np.floor(row).astype(int), np.floor(col).astype(int)
    z = dem.grid.data
    win = np.stack([z[np.clip(ri + a, 0, z.shape[0] - 1), np.clip(ci + b, 0, z.shape[1] - 1)]
                    for a in (-1, 0, 1, 2) for b in (-1, 0, 1, 2)])
    clear = ((dist < 0.05) | (dist > 0.5)) & (np.ptp(win, axis=0) <= 2.0)
    hid, got = dist[clear] > 0.5, m[rr, cc][clear] == 1
    return {"n": int(clear.sum()), "hidden": int(hid.sum()),
            "agreement": float(np.mean(hid == got)),
            "recall": float(np.sum(hid & got) / max(1, hid.sum())),
            "precision": float(np.sum(hid & got) / max(1, got.sum()))}


@pytest.mark.parametrize("name,mode", [("nadir", "grid"), ("fore", "grid"), ("aft", "exact"),
                                       ("roll", "grid"), ("pitch", "grid")])
def test_mask_matches_first_hit_truth(cities, tmp_path, name, mode):
    scene = cities[name]
    opts = OrthoOptions(occlusion="mask", occlusion_mask=str(tmp_path / "m.tif"), mode=mode)
    rep = orthorectify(scene / "image.tif", open_model(model=str(scene / "truth.json")),
                       scene / "dem.tif", tmp_path / "o.tif", opts)
    t = _truth(scene, tmp_path / "m.tif")
    print(name, t)
    assert t["n"] > 2500 and t["agreement"] >= 0.995, t
    if name == "nadir":  # 0.1 deg off nadir: walls hide almost nothing, and the mask agrees
        assert rep["hidden_fraction"] < 0.005
        return
    assert t["hidden"] > 100 and t["recall"] >= 0.98 and t["precision"] >= 0.98, t
    assert 0.02 < rep["hidden_fraction"] < 0.5


def test_rpc_of_the_scene_matches_the_rigorous_truth(cities, tmp_path):
    from orthorect.rpc.fit import fit_rpc
    from orthorect.rpc.write import write_rpb

    scene = cities["fore"]
    dem = Dem.open(scene / "dem.tif")
    rpc, _ = fit_rpc(SensorModel(load(scene / "truth.json")), dem.min_height - 10,
                     dem.max_height + 10)
    write_rpb(rpc, tmp_path / "image.RPB")
    opts = OrthoOptions(occlusion="mask", occlusion_mask=str(tmp_path / "m.tif"))
    orthorectify(scene / "image.tif", open_model(rpc=str(tmp_path / "image.RPB"),
                                                 image=str(scene / "image.tif")),
                 scene / "dem.tif", tmp_path / "o.tif", opts)
    t = _truth(scene, tmp_path / "m.tif")
    print("rpc", t)
    assert t["hidden"] > 100 and t["agreement"] >= 0.995, t
    assert t["recall"] >= 0.98 and t["precision"] >= 0.98, t


def test_nodata_mode_blanks_hidden_and_keeps_visible(cities, tmp_path):
    scene = cities["fore"]
    model = open_model(model=str(scene / "truth.json"))
    outs = {}
    for occ in ("off", "mask", "nodata"):
        orthorectify(scene / "image.tif", model, scene / "dem.tif", tmp_path / f"{occ}.tif",
                     OrthoOptions(occlusion=occ, occlusion_mask=str(tmp_path / f"m_{occ}.tif")))
        with rasterio.open(tmp_path / f"{occ}.tif") as ds:
            outs[occ] = (ds.read(1), ds.read_masks(1), ds.nodata)
    with rasterio.open(tmp_path / "m_off.tif") as ds:
        m = ds.read(1)
    hidden, visible = m == 1, m == 0
    assert hidden.sum() > 200
    off, mask, nod = outs["off"][0], outs["mask"][0], outs["nodata"][0]
    assert np.array_equal(mask, off)  # mask keeps every value
    assert np.all(outs["mask"][1][hidden] == 0) and np.all(outs["mask"][1][visible] == 255)
    assert np.mean(nod[hidden] == outs["nodata"][2]) >= 0.99
    assert np.mean(nod[visible] == off[visible]) >= 0.99
    assert np.all(outs["nodata"][1][hidden] == 0)


def test_alpha_band_and_cog_carry_the_mask(cities, tmp_path):
    """With --dst-alpha the hidden pixels get alpha 0 (values kept); a COG keeps the dataset
    mask of --occlusion mask."""
    scene = cities["fore"]
    model = open_model(model=str(scene / "truth.json"))
    orthorectify(scene / "image.tif", model, scene / "dem.tif", tmp_path / "a.tif",
                 OrthoOptions(occlusion="mask", dst_alpha=True,
                              occlusion_mask=str(tmp_path / "m.tif")))
    orthorectify(scene / "image.tif", model, scene / "dem.tif", tmp_path / "c.tif",
                 OrthoOptions(occlusion="mask", cog=True))
    with rasterio.open(tmp_path / "m.tif") as ds:
        m = ds.read(1)
    with rasterio.open(tmp_path / "a.tif") as ds:
        assert ds.count == 2
        alpha = ds.read(2)
    with rasterio.open(tmp_path / "c.tif") as ds:
        cmask = ds.read_masks(1)
    assert (m == 1).sum() > 200
    assert np.all(alpha[m == 1] == 0) and np.all(alpha[m == 0] > 0)
    assert np.all(cmask[m == 1] == 0) and np.all(cmask[m == 0] == 255)


def test_flat_surface_hides_nothing(cities, tmp_path):
    scene = cities["roll"]  # 30 deg across track
    model = open_model(model=str(scene / "truth.json"))
    from orthorect.ortho.plan import flat_dem

    rep = orthorectify(scene / "image.tif", model, flat_dem(model, 250.0), tmp_path / "o.tif",
                       OrthoOptions(occlusion="mask"))
    assert rep["hidden_px"] == 0 and rep["visible_px"] > 40000


def test_single_tower_hides_its_strip(cities, tmp_path):
    """One 120 m tower on a flat 2 m UTM DSM seen 22 deg forward: the hidden ground behind it
    runs h tan(theta) along the line of sight's horizontal direction, to within a pixel."""
    scene = cities["fore"]
    model = SensorModel(load(scene / "truth.json"))
    lc, sc = (model.lines - 1) / 2, (model.samples - 1) / 2
    lon, lat, _ = model.to_ground(np.array([lc]), np.array([sc]), np.array([100.0]))
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32600" if lat[0] < 0 else
                                  f"EPSG:{32601 + int((lon[0] + 180) // 6)}", always_xy=True)
    x0, y0 = (float(v[0]) for v in to_utm.transform(lon, lat))
    cell, n, h = 2.0, 800, 120.0
    z = np.full((n, n), 100.0, dtype=np.float32)
    z[395:405, 395:405] = 100.0 + h  # a 20 m square tower at the centre
    tr = Affine(cell, 0, x0 - n, 0, -cell, y0 + n)
    write_geotiff(tmp_path / "dsm.tif", z, tr, to_utm.target_crs.to_wkt())
    dem = Dem(Grid(z, tr, to_utm.target_crs, str(tmp_path / "dsm.tif")))
    # the line of sight's horizontal displacement per metre of height, from the model itself
    p = [model.to_ground(np.array([lc]), np.array([sc]), np.array([hh])) for hh in (100.0, 220.0)]
    dxy = np.subtract(*[np.array(to_utm.transform(q[0], q[1])).ravel() for q in p[::-1]])
    tan_t = float(np.hypot(*dxy)) / 120.0
    d = -dxy / np.hypot(*dxy)  # away from the sensor: where the hidden strip lies
    res = 1.0
    opts = OrthoOptions(occlusion="mask", occlusion_mask=str(tmp_path / "m.tif"), res=res,
                        crs=to_utm.target_crs.to_wkt(),
                        bounds=(x0 - 150, y0 - 150, x0 + 150, y0 + 150))
    orthorectify(scene / "image.tif", open_model(model=str(scene / "truth.json")), dem,
                 tmp_path / "o.tif", opts)
    with rasterio.open(tmp_path / "m.tif") as ds:
        m, mt = ds.read(1), ds.transform
    s = np.arange(0, 150, 0.05)
    lengths = []
    for off in np.linspace(-6, 6, 7):  # lines through the tower, parallel to the view
        px = x0 + off * -d[1] + s * d[0]
        py = y0 + off * d[0] + s * d[1]
        cc = np.floor((px - mt.c) / mt.a).astype(int)
        rr = np.floor((py - mt.f) / mt.e).astype(int)
        on = m[rr, cc] == 1
        roof = (np.abs(px - x0) < 10) & (np.abs(py - y0) < 10)
        edge = s[~roof][0]  # leaving the tower's footprint
        lengths.append(s[on].max() - edge if on.any() else 0.0)
    want = h * tan_t
    print("tower strip", np.round(lengths, 2), "h tan(theta)", round(want, 2))
    assert want > 40
    assert np.all(np.abs(np.array(lengths) - want) <= 1.5 * res), (lengths, want)


def test_los_is_a_straight_line_in_cells(cities):
    """The pass takes the line of sight as straight in DEM cells x height: its departure from
    the model's own ray, 32 deg off nadir over 300 m of height (190 m across, 95 cells of the
    2 m DSM), is the Earth's curvature, D^2 / 8R x tan(theta) ~ 1.5e-3 cells (3 mm)."""
    scene = cities["roll"]
    model = SensorModel(load(scene / "truth.json"))
    dem = Dem.open(scene / "dem.tif")
    ll, ss = np.meshgrid(np.linspace(0, model.lines - 1, 5), np.linspace(0, model.samples - 1, 5))
    hs = np.linspace(100, 400, 13)
    pts = [dem.grid.pixel(*model.to_ground(ll, ss, np.full(ll.shape, hh))[:2]) for hh in hs]
    r = np.array([p[0] for p in pts])
    c = np.array([p[1] for p in pts])
    f = ((hs - hs[0]) / (hs[-1] - hs[0]))[:, None, None]
    dev = np.hypot(r - (r[0] + f * (r[-1] - r[0])), c - (c[0] + f * (c[-1] - c[0])))
    assert np.hypot(r[-1] - r[0], c[-1] - c[0]).min() > 80  # the line moves 80+ cells
    assert dev.max() < 2.5e-3, dev.max()


def test_los_nodes_without_an_image_point_take_the_mean_direction(cities):
    """``los_grid``: a node whose image point the model cannot give takes the mean direction
    of the others; no node with one: every node the direction at the image centre."""
    from orthorect.engine.grids import Geodesy
    from orthorect.engine.occlusion import los_grid
    from orthorect.ortho.plan import plan_output

    scene = cities["roll"]
    model = SensorModel(load(scene / "truth.json"))
    dem = Dem.open(scene / "dem.tif")
    geo = Geodesy(plan_output(model, dem, OrthoOptions()), dem)

    def image_points(drop):
        def f(lon, lat, h):
            line, sample = model.to_image(lon, lat, h)
            ls = np.stack([line, sample], axis=-1)
            ls[drop(ls.shape[:-1])] = np.nan
            return ls
        return f

    args = (model, geo, 0, 0, 200, 260, 150.0, 450.0)
    ur, uc = los_grid(*args)
    assert ur.shape == (5, 6) and np.all(np.isfinite(ur)) and np.ptp(uc) > 0
    gone = np.zeros(ur.shape, bool)
    gone[::2, 1::2] = True
    ur2, uc2 = los_grid(*args, image_points=image_points(lambda sh: gone))
    np.testing.assert_allclose(ur2[~gone], ur[~gone], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ur2[gone], ur[~gone].mean(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(uc2[gone], uc[~gone].mean(), rtol=0, atol=1e-12)
    ur3, uc3 = los_grid(*args, image_points=image_points(lambda sh: np.ones(sh, bool)))
    cl, cs = np.array([(model.lines - 1) / 2.0]), np.array([(model.samples - 1) / 2.0])
    r = [dem.grid.pixel(*model.to_ground(cl, cs, np.array([h]))[:2]) for h in (150.0, 450.0)]
    np.testing.assert_allclose(ur3, float((r[1][0] - r[0][0])[0]) / 300.0, rtol=1e-9)
    np.testing.assert_allclose(uc3, float((r[1][1] - r[0][1])[0]) / 300.0, rtol=1e-9)


# ------------------------------------------------------------------ command line, batch


def test_cli_mask_file_tags_and_refusals(cities, tmp_path):
    scene = cities["fore"]
    base = ["ortho", str(scene / "image.tif"), "--model", str(scene / "truth.json"), "--dem",
            str(scene / "dem.tif"), "--quiet"]
    r = CliRunner().invoke(main, base + ["--out", str(tmp_path / "o.tif"), "--occlusion",
                                         "nodata", "--occlusion-mask", str(tmp_path / "m.tif"),
                                         "--report", str(tmp_path / "r.json")])
    assert r.exit_code == 0, r.output
    rep = json.loads((tmp_path / "r.json").read_text())
    with rasterio.open(tmp_path / "m.tif") as ds:
        m, tags = ds.read(1), ds.tags()
        assert ds.dtypes[0] == "uint8" and ds.nodata == 255
    with rasterio.open(tmp_path / "o.tif") as ds:
        otags = ds.tags()
        assert ds.shape == m.shape
    assert set(np.unique(m)) == {0, 1, 255}
    frac = np.sum(m == 1) / np.sum(m != 255)
    assert abs(frac - rep["hidden_fraction"]) < 1e-12
    for t in (tags, otags):
        assert abs(float(t["ORTHORECT_HIDDEN_FRACTION"]) - frac) < 1e-6
    assert json.loads(otags["ORTHORECT"])["occlusion"] == "nodata"
    for bad in (str(tmp_path / "x.tif"), str(scene / "dem.tif")):  # = --out, = an input
        out = tmp_path / "x.tif"
        r = CliRunner().invoke(main, base + ["--out", str(out), "--occlusion-mask", bad])
        assert r.exit_code == 2 and "--occlusion-mask" in r.output, r.output
        assert len(r.output.strip().splitlines()) == 1 and not out.exists()
    r = CliRunner().invoke(main, base + ["--out", str(out), "--occlusion", "maybe"])
    assert r.exit_code == 2


def test_batch_manifest_column():
    from orthorect.batch import OPTION_PARSERS, ORTHO_DEFAULTS

    assert ORTHO_DEFAULTS["occlusion"] == OrthoOptions().occlusion == "off"
    assert OPTION_PARSERS["occlusion"](" Nodata ") == "nodata"
    with pytest.raises(ValueError, match="off, mask, nodata"):
        OPTION_PARSERS["occlusion"]("yes")
    assert OrthoOptions.from_mapping({"occlusion": "mask"}).occlusion == "mask"


def test_batch_job_with_an_occlusion_column(cities, tmp_path):
    """A manifest row with ``occlusion nodata`` gives the bytes ``ortho --occlusion nodata``
    writes."""
    scene = cities["fore"]
    man = tmp_path / "jobs.csv"
    man.write_text("image,model,dem,out,occlusion\n"
                   f"{scene / 'image.tif'},{scene / 'truth.json'},{scene / 'dem.tif'},b.tif,"
                   "NoData\n")
    r = CliRunner().invoke(main, ["batch", str(man), "--out-dir", str(tmp_path / "out"),
                                  "--quiet"])
    assert r.exit_code == 0, r.output
    orthorectify(scene / "image.tif", open_model(model=str(scene / "truth.json")),
                 scene / "dem.tif", tmp_path / "o.tif", OrthoOptions(occlusion="nodata"))
    with rasterio.open(tmp_path / "out" / "b.tif") as a, rasterio.open(tmp_path / "o.tif") as b:
        assert np.array_equal(a.read(), b.read())
        assert json.loads(a.tags()["ORTHORECT"])["occlusion"] == "nodata"
        assert a.tags()["ORTHORECT_HIDDEN_FRACTION"] == b.tags()["ORTHORECT_HIDDEN_FRACTION"]


def test_mask_does_not_depend_on_the_tiling(cities, tmp_path):
    """Buildings outside a tile hide inside it: 48 px tiles give the 512 px tiles' mask."""
    scene = cities["roll"]
    model = open_model(model=str(scene / "truth.json"))
    masks = []
    for tile in (512, 48):
        orthorectify(scene / "image.tif", model, scene / "dem.tif", tmp_path / f"o{tile}.tif",
                     OrthoOptions(tile=tile, occlusion_mask=str(tmp_path / f"m{tile}.tif")))
        with rasterio.open(tmp_path / f"m{tile}.tif") as ds:
            masks.append(ds.read(1))
    assert (masks[0] == 1).sum() > 1000
    assert np.array_equal(masks[0], masks[1])
