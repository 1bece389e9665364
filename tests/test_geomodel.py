"""The one model interface: both kinds honour it, and a third kind plugs in without touching the
pipeline, ``locate`` or ``info`` (only its device twin is registered)."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
import rasterio

from orthorect.dem import Dem
from orthorect.engine import models as device_models
from orthorect.engine.inverse import RigorousDevice
from orthorect.geomodel import GeoModel
from orthorect.info import describe
from orthorect.locate_csv import locate_table, read_table
from orthorect.open_model import open_model
from orthorect.ortho import OrthoOptions, orthorectify
from orthorect.rpc.fit import fit_rpc


class Wrapped(GeoModel):
    """A model of a new kind: it delegates to a rigorous model (a stand-in for, say, a CSM line
    scanner with its own OpenCL twin)."""

    kind = "test-wrapped"

    def __init__(self, inner):
        self.inner = inner

    lines = property(lambda self: self.inner.lines)
    samples = property(lambda self: self.inner.samples)
    name = property(lambda self: "wrapped:" + self.inner.name)

    def to_ground(self, line, sample, h):
        return self.inner.to_ground(line, sample, h)

    def to_ground_dem(self, line, sample, dem, extrapolate=False):
        return self.inner.to_ground_dem(line, sample, dem, extrapolate)

    def to_image(self, lon, lat, h):
        return self.inner.to_image(lon, lat, h)

    def valid(self, line, sample):
        return self.inner.valid(line, sample)


class WrappedTwin:
    @classmethod
    def for_model(cls, model, engine):
        return RigorousDevice.for_model(model.inner, engine)


def _pixels(path) -> str:
    with rasterio.open(path) as ds:
        return hashlib.sha256(ds.read().tobytes()).hexdigest()


def test_a_third_model_kind_plugs_in(simulated, tmp_path, monkeypatch):
    out = simulated("zy3-fore", seed=3, lines=200, samples=180)
    sm = open_model(model=out / "truth.json")
    monkeypatch.setitem(device_models.DEVICE_MODELS, Wrapped.kind, WrappedTwin)
    a = orthorectify(out / "image.tif", sm, out / "dem.tif", tmp_path / "a.tif",
                     OrthoOptions(tile=64))
    b = orthorectify(out / "image.tif", Wrapped(sm), out / "dem.tif", tmp_path / "b.tif",
                     OrthoOptions(tile=64))
    assert _pixels(tmp_path / "a.tif") == _pixels(tmp_path / "b.tif")
    assert a["grid_error_max_px"] == b["grid_error_max_px"] <= 0.01
    text = "line,sample\n10,20\n150.5,99\n-5,3\n"
    ta, tb = read_table(text, "<a>"), read_table(text, "<b>")
    dem = Dem.open(out / "dem.tif")
    assert locate_table(sm, ta, "ground", dem=dem) == locate_table(Wrapped(sm), tb, "ground",
                                                                   dem=dem) == 1
    assert ta.rows == tb.rows
    da, db = describe(sm, 100.0), describe(Wrapped(sm), 100.0)
    assert da["footprint"] == db["footprint"]
    # the generic GSD goes through lon/lat; the rigorous model's own stays in ECEF
    assert db["gsd_along_m"] == pytest.approx(da["gsd_along_m"], abs=1e-6)
    assert db["kind"] == "test-wrapped" and "epoch" not in db


def test_a_kind_without_twin_is_refused_by_name(simulated, tmp_path):
    out = simulated("zy3-nadir", seed=2)
    with pytest.raises(Exception, match="no OpenCL twin for models of kind 'test-wrapped'"):
        orthorectify(out / "image.tif", Wrapped(open_model(model=out / "truth.json")),
                     out / "dem.tif", tmp_path / "o.tif")
    assert not (tmp_path / "o.tif").exists()


@pytest.mark.parametrize("kind", ["rigorous", "rpc"])
def test_both_kinds_round_trip_through_the_interface(simulated, kind):
    out = simulated("zy3-aft", seed=4, lines=160, samples=150)
    m = open_model(model=out / "truth.json")
    if kind == "rpc":
        m, _ = fit_rpc(m, 0.0, 3000.0)
    assert m.kind == kind and (m.lines, m.samples) == (160, 150)
    rng = np.random.default_rng(1)
    line, sample = rng.uniform(0, 159, 50), rng.uniform(0, 149, 50)
    h = rng.uniform(0, 2500, 50)
    lon, lat, hh = m.to_ground(line, sample, h)
    np.testing.assert_allclose(hh, h, atol=1e-3)
    bl, bs = m.to_image(lon, lat, hh)
    assert np.max(np.hypot(bl - line, bs - sample)) < 1e-6
    dem = Dem.open(out / "dem.tif")
    lon, lat, hd = m.to_ground_dem(line, sample, dem)
    assert np.max(np.abs(hd - dem.sample(lon, lat))) < 0.01  # on the DEM surface
    assert np.all(m.valid(line, sample)) and not np.any(m.valid(line - 200, sample))
    gx, gy = m.gsd(1000.0)
    assert 3.0 < gx < 4.0 and 3.0 < gy < 4.0  # ZY-3's 3.5 m fore/aft camera, as simulated


@pytest.mark.parametrize("sensor, refined", [("zy3-nadir", False), ("zy3-nadir", True),
                                             ("spot5-hrs-fore", False)])
def test_a_rigorous_crop_sees_what_the_full_image_sees(simulated, sensor, refined):
    """SensorModel.crop: crop pixel (l, s) located and projected as full pixel (l + l0,
    s + s0), for a look table (ZY-3), a focal plane (SPOT-5) and a seed 000 correction (a
    LOS-refined scene); a crop beyond the image is refused."""
    from orthorect.errors import SceneError
    from orthorect.gcps import read_gcps
    from orthorect.model.sensor import SensorModel
    from orthorect.refine.methods import refine
    from orthorect.scene import load

    sim = simulated(sensor, seed=6, lines=300, samples=280)
    full = SensorModel(load(sim / "scene.json"))
    if refined:
        full, _ = refine(full, read_gcps(sim / "gcps.csv", full.lines, full.samples),
                         "los-affine")
        assert full.scene.correction is not None
    l0, s0 = 37, 51
    crop = full.crop(l0, s0, 200, 180)
    assert (crop.lines, crop.samples) == (200, 180)
    rng = np.random.default_rng(0)
    ll, ss = rng.uniform(0, 199, 200), rng.uniform(0, 179, 200)
    h = rng.uniform(0, 800, 200)
    a = np.stack(crop.to_ground(ll, ss, h))
    b = np.stack(full.to_ground(ll + l0, ss + s0, h))
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)  # degrees: < 0.1 mm
    pl, ps = crop.to_image(*b)
    np.testing.assert_allclose(pl, ll, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ps, ss, rtol=0, atol=1e-6)
    with pytest.raises(SceneError, match="not inside"):
        full.crop(200, 0, 200, 10)
