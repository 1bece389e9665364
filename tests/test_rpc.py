"""RPC00B: evaluation, the fit from a rigorous model, the RPC kernel, RPC ortho vs rigorous."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from conftest import data_required

from orthorect.dem import Dem
from orthorect.engine.device import get_engine
from orthorect.engine.grids import Geodesy, coarse_grids
from orthorect.engine.reference_ortho import pixel_geodetic
from orthorect.engine.rpc import RpcDevice
from orthorect.engine.tile import TileKernels
from orthorect.model.locate import ground_at_height
from orthorect.model.sensor import SensorModel
from orthorect.ortho import OrthoOptions, orthorectify, plan_output
from orthorect.rpc.fit import fit_rpc
from orthorect.rpc.model import Rpc, RpcError
from orthorect.scene import load


@pytest.fixture(scope="module")
def smooth(tmp_path_factory):
    """A ZY-3-like nadir scene with a smooth attitude (RPCs cannot follow jitter)."""
    from orthorect.simulate import SimulationOptions, simulate

    d = tmp_path_factory.mktemp("rpc")
    simulate(d, SimulationOptions(sensor="zy3-fore", seed=8, lines=600, samples=500,
                                  n_gcps=0, render=False, jitter=0.0))
    return d


def test_fit_reaches_1e3_px_on_a_10k_scene(tmp_path):
    from orthorect.simulate import SimulationOptions, simulate

    simulate(tmp_path, SimulationOptions(sensor="zy3-nadir", seed=5, lines=10000,
                                         samples=10000, n_gcps=0, render=False, jitter=0.0,
                                         relief=10.0))
    model = SensorModel(load(tmp_path / "truth.json"))
    rpc, rep = fit_rpc(model, -100.0, 3000.0)
    print(rep)
    assert rep["fit"]["max_px"] < 1e-3
    assert rep["check"]["max_px"] < 1e-3
    # an independent check: random image points at random heights through the rigorous model
    rng = np.random.default_rng(0)
    line, sample = rng.uniform(0, 9999, 500), rng.uniform(0, 9999, 500)
    h = rng.uniform(-100, 3000, 500)
    from orthorect.earth import ecef_to_geodetic

    lon, lat, _ = ecef_to_geodetic(ground_at_height(model, line, sample, h))
    pl, ps = rpc.project(lon, lat, h)
    assert np.max(np.hypot(pl - line, ps - sample)) < 1e-3


def test_jitter_is_the_fit_floor(tmp_path):
    """With the simulator's attitude wobble (µrad at 0.05-0.4 Hz) a cubic RPC cannot follow."""
    from orthorect.simulate import SimulationOptions, simulate

    simulate(tmp_path, SimulationOptions(sensor="zy3-nadir", seed=5, lines=10000,
                                         samples=10000, n_gcps=0, render=False, jitter=1.0,
                                         relief=10.0))
    _, rep = fit_rpc(SensorModel(load(tmp_path / "truth.json")), -100.0, 3000.0)
    assert 1e-3 < rep["check"]["max_px"] < 0.2


def test_localize_inverts_project(smooth):
    model = SensorModel(load(smooth / "truth.json"))
    rpc, _ = fit_rpc(model, 0.0, 2500.0)
    rng = np.random.default_rng(1)
    line, sample = rng.uniform(0, 599, 300), rng.uniform(0, 499, 300)
    h = rng.uniform(0, 2500, 300)
    lon, lat = rpc.localize(line, sample, h)
    pl, ps = rpc.project(lon, lat, h)
    assert np.max(np.hypot(pl - line, ps - sample)) < 1e-6


def test_rpc_kernel_against_numpy(smooth):
    model = SensorModel(load(smooth / "truth.json"))
    rpc, _ = fit_rpc(model, 0.0, 2500.0)
    dem = Dem.open(smooth / "dem.tif")
    grid = plan_output(model, dem, OrthoOptions())
    geo = Geodesy(grid, dem)
    cg = coarse_grids(geo, 30, 40, 80, 96)
    k = TileKernels(RpcDevice.for_model(rpc, get_engine()), dem.grid.data)
    got = k.exact(cg, 80, 96)
    g = pixel_geodetic(cg, dem.grid.data, 80, 96)
    pl, ps = rpc.project(g[..., 0], g[..., 1], g[..., 2])
    assert np.nanmax(np.abs(got[..., 0] - pl)) < 1e-8
    assert np.nanmax(np.abs(got[..., 1] - ps)) < 1e-8


@pytest.mark.parametrize("mode", ["grid", "exact"])
def test_rpc_ortho_matches_rigorous_ortho(smooth, tmp_path, mode):
    model = SensorModel(load(smooth / "truth.json"))
    rpc, _ = fit_rpc(model, -100.0, 3000.0)
    ll, ss = np.mgrid[0:600, 0:500].astype(np.float32)
    with rasterio.open(tmp_path / "c.tif", "w", driver="GTiff", width=500, height=600, count=2,
                       dtype="float32") as ds:
        ds.write(np.stack([ll, ss]))
    a = orthorectify(tmp_path / "c.tif", model, smooth / "dem.tif", tmp_path / "a.tif",
                     OrthoOptions(mode=mode))
    b = orthorectify(tmp_path / "c.tif", rpc, smooth / "dem.tif", tmp_path / "b.tif",
                     OrthoOptions(mode=mode, bounds=tuple(a["bounds"])))
    if mode == "grid":
        assert 0 < b["grid_error_max_px"] <= 0.01 and b["tolerance_px"] == 0.01
    else:
        assert b["grid_error_max_px"] is None and b["tolerance_px"] is None
    with rasterio.open(tmp_path / "a.tif") as da, rasterio.open(tmp_path / "b.tif") as db:
        x, y = da.read(), db.read()
    m = np.isfinite(x[0]) & np.isfinite(y[0])
    assert m.mean() > 0.5
    assert np.max(np.abs(x - y)[:, m]) < 0.01


def test_bad_rpc_coefficients():
    with pytest.raises(RpcError, match="line_num must hold 20 finite coefficients"):
        Rpc(np.zeros(19), np.ones(20), np.zeros(20), np.ones(20), 0, 0, 0, 0, 0, 1, 1, 1, 1, 1)
    with pytest.raises(RpcError, match="h_scale must be a non-zero number"):
        Rpc(np.zeros(20), np.ones(20), np.zeros(20), np.ones(20), 0, 0, 0, 0, 0, 1, 1, 1, 1, 0)


def test_bias_compensation_shift_and_affine():
    from orthorect.gcps import GcpSet
    from orthorect.rpc.bias import fit_bias

    rng = np.random.default_rng(4)
    true = Rpc(np.r_[0, 0, -1.0, np.zeros(17)], np.r_[1.0, np.zeros(19)],
               np.r_[0, 1.0, np.zeros(18)], np.r_[1.0, np.zeros(19)],
               5000.0, 5000.0, 44.0, 5.0, 500.0, 5000.0, 5000.0, 0.05, 0.07, 500.0)
    lon = rng.uniform(4.95, 5.05, 40)
    lat = rng.uniform(43.97, 44.03, 40)
    h = rng.uniform(100, 900, 40)
    line, samp = true.project(lon, lat, h)
    biased = Rpc(true.line_num, true.line_den, true.samp_num, true.samp_den,
                 5003.2, 4998.3, 44.0, 5.0, 500.0, 5000.0, 5000.0, 0.05, 0.07, 500.0)
    obs_l = line + rng.normal(0, 0.2, 40)
    obs_s = samp + rng.normal(0, 0.2, 40)
    role = np.array(["control"] * 6 + ["check"] * 34)
    g = GcpSet(np.array([f"g{i}" for i in range(40)]), obs_l, obs_s, lon, lat, h, role)
    for method in ("shift", "affine"):
        fixed = fit_bias(biased, g, method)
        cl, cs = fixed.project(g.check.lon, g.check.lat, g.check.height)
        tl, ts = true.project(g.check.lon, g.check.lat, g.check.height)
        assert np.sqrt(np.mean((cl - tl) ** 2 + (cs - ts) ** 2)) < 0.2
    # a shift folds into the offsets when written; an affine bias cannot be RPC00B
    d = fit_bias(biased, g, "shift").as_dict()
    assert d["LINE_OFF"] == pytest.approx(5000.0, abs=0.2)
    with pytest.raises(RpcError, match="affine bias compensation cannot be written"):
        fit_bias(biased, g, "affine").as_dict()


@data_required("pleiades/PHRDIMAP_P1BP--2018122638935449CP.XML")
def test_fit_on_the_real_pleiades_model():
    """Issue target: <= 1e-3 px on the Pléiades scene (published fits reach 2e-4 px)."""
    from conftest import shared_data

    from orthorect.readers import read_dimap_physical

    sc = read_dimap_physical(shared_data() / "pleiades" /
                             "PHRDIMAP_P1BP--2018122638935449CP.XML")
    _, rep = fit_rpc(SensorModel(sc), -30.0, 4900.0)
    print(rep)
    assert rep["fit"]["max_px"] < 1e-3 and rep["check"]["max_px"] < 1e-3
