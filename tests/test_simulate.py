"""The simulator's scenes have the sensors' geometry, the injected errors and a faithful image."""

from __future__ import annotations

import csv

import erfa
import numpy as np
import pytest
import rasterio
from independent import lonlat_raster_sampler

from orthorect.dem import Dem
from orthorect.earth import EarthRotation, ecef_to_geodetic
from orthorect.info import describe
from orthorect.model.locate import ground_at_height, intersect_dem
from orthorect.model.sensor import SensorModel
from orthorect.scene import load

SPECS = {
    # sensor: (gsd across, gsd along, |view| deg, forward?, altitude km)
    "zy3-nadir": (2.1, 2.1, 0.0, None, 505),
    "zy3-fore": (3.5, 3.5, 22.0, True, 505),
    "zy3-aft": (3.5, 3.5, 22.0, False, 505),
    "spot5-hrs-fore": (10.0, 5.0, 20.0, True, 822),
    "spot5-hrs-aft": (10.0, 5.0, 20.0, False, 822),
}


@pytest.mark.parametrize("sensor", list(SPECS))
def test_sensor_geometry(simulated, sensor):
    out = simulated(sensor, seed=3, lines=64, samples=48)
    gsd_x, gsd_y, view, forward, alt = SPECS[sensor]
    model = SensorModel(load(out / "truth.json"))
    d = describe(model)
    # GSD at the nominal view: the line-to-line step is the ground speed times the line period
    # whatever the along-track view angle (the geometry turns rigidly with the orbit)
    assert d["gsd_across_m"] == pytest.approx(gsd_x, rel=0.05)
    assert d["gsd_along_m"] == pytest.approx(gsd_y, rel=0.05)
    assert d["off_nadir_deg"] == pytest.approx(view, abs=0.5)
    assert d["satellite_height_km"] == pytest.approx(alt, abs=15)
    if forward is not None:
        # a forward view looks ahead of the satellite's motion
        t = model.line_time(np.array([31.5]))
        s, v = model.los(np.array([31.5]), np.array([24.0]))
        vel = model.position(t + 0.5) - model.position(t - 0.5)
        assert (np.dot(v[0], vel[0]) > 0) == forward
    if sensor == "zy3-nadir":
        assert model.scene.line_time.line_period == pytest.approx(0.31e-3, rel=0.06)


def test_orbit_is_sun_synchronous_inclination(simulated):
    out = simulated("zy3-nadir", seed=3, lines=64, samples=48)
    sc = load(out / "truth.json")
    eph = sc.ephemeris
    er = EarthRotation(sc.epoch, (eph.times[0], eph.times[-1]))
    k = len(eph.times) // 2
    # back to J2000 with ERFA's c2t06a directly (UT1 ~ UTC, no polar motion: arcseconds,
    # far below the 0.05 deg asked): r_J = C^T r_E; v_J = C^T (v_E + w x r_E)
    u1, u2 = erfa.dtf2d("UTC", *[int(x) for x in sc.epoch[:10].split("-")],
                        int(sc.epoch[11:13]), int(sc.epoch[14:16]), float(sc.epoch[17:-1]))
    u2 += eph.times[k] / 86400.0
    t1, t2 = erfa.taitt(*erfa.utctai(u1, u2))
    c = erfa.c2t06a(t1, t2, u1, u2, 0.0, 0.0)
    # and orthorect's own rotation agrees with it to those arcseconds (1e-4 rad)
    assert np.max(np.abs(er.exact(np.array([eph.times[k]]))[0] - c)) < 1e-4
    w = np.array([0, 0, 7.2921150e-5])
    r = c.T @ eph.positions[k]
    v = c.T @ (eph.velocities[k] + np.cross(w, eph.positions[k]))
    h = np.cross(r, v)
    inc = np.degrees(np.arccos(h[2] / np.linalg.norm(h)))
    assert inc == pytest.approx(97.42, abs=0.05)


@pytest.mark.parametrize("sensor", ["zy3-nadir", "zy3-fore", "spot5-hrs-aft"])
def test_injected_errors_are_tens_of_metres(simulated, sensor):
    out = simulated(sensor, seed=5, lines=64, samples=48)
    truth = SensorModel(load(out / "truth.json"))
    nominal = SensorModel(load(out / "scene.json"))
    ll = np.array([0.0, 63.0, 31.0])
    ss = np.array([0.0, 47.0, 24.0])
    d = np.linalg.norm(ground_at_height(truth, ll, ss, np.zeros(3))
                       - ground_at_height(nominal, ll, ss, np.zeros(3)), axis=1)
    assert np.all(d > 5) and np.all(d < 300), d
    inj = load(out / "truth.json").extra["injected"]
    assert {"mounting", "attitude_bias_rotvec", "look_angles", "time_offset"} <= set(inj)


def _bilinear(path):
    return lonlat_raster_sampler(path, bounds_error=True)


def test_image_is_the_texture_seen_through_the_truth(simulated):
    out = simulated("zy3-fore", seed=6, lines=64, samples=48)
    model = SensorModel(load(out / "truth.json"))
    dem = Dem.open(out / "dem.tif")
    with rasterio.open(out / "image.tif") as ds:
        img = ds.read(1)
        assert ds.dtypes[0] == "uint16" and img.shape == (64, 48)
    tex = _bilinear(out / "texture.tif")
    rng = np.random.default_rng(1)
    li, si = rng.integers(0, 64, 50), rng.integers(0, 48, 50)
    p = intersect_dem(model, li.astype(float), si.astype(float), dem)
    lon, lat, _ = ecef_to_geodetic(p)
    expect = tex(lon, lat)
    assert np.max(np.abs(img[li, si] - expect)) <= 0.5 + 1e-6
    # and the image is not flat: a real texture
    assert img.std() > 20


def test_dem_has_relief_and_covers_the_footprint(simulated):
    out = simulated("zy3-nadir", seed=7, lines=64, samples=48, relief=1800.0)
    with rasterio.open(out / "dem.tif") as ds:
        z = ds.read(1)
        assert ds.crs.to_epsg() == 4326
    assert np.ptp(z) == pytest.approx(1800.0, rel=0.01)
    model = SensorModel(load(out / "truth.json"))
    dem = Dem.open(out / "dem.tif")
    ll, ss = np.meshgrid([0.0, 63.0], [0.0, 47.0], indexing="ij")
    p = intersect_dem(model, ll.ravel(), ss.ravel(), dem)
    assert np.all(np.isfinite(p))


def test_gcps_are_truth_plus_noise(simulated):
    out = simulated("zy3-nadir", seed=8, lines=96, samples=80, n_gcps=25, n_control=5,
                    gcp_image_sigma=0.0, gcp_ground_sigma=0.0)
    with open(out / "gcps.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 25
    assert list(rows[0]) == ["id", "line", "sample", "lon", "lat", "height", "role"]
    assert sum(r["role"] == "control" for r in rows) == 5
    model = SensorModel(load(out / "truth.json"))
    line = np.array([float(r["line"]) for r in rows])
    sample = np.array([float(r["sample"]) for r in rows])
    h = np.array([float(r["height"]) for r in rows])
    lon, lat, _ = ecef_to_geodetic(ground_at_height(model, line, sample, h))
    err_m = np.hypot((lon - np.array([float(r["lon"]) for r in rows])) * 111320 * 0.7,
                     (lat - np.array([float(r["lat"]) for r in rows])) * 110574)
    assert err_m.max() < 0.01  # noise-free GCPs are exact (to the CSV's rounding)
    noisy = simulated("zy3-nadir", seed=8, lines=96, samples=80, n_gcps=25, n_control=5)
    with open(noisy / "gcps.csv") as fh:
        nrows = list(csv.DictReader(fh))
    dl = np.array([float(a["line"]) - float(b["line"]) for a, b in zip(nrows, rows, strict=True)])
    assert 0.1 < np.std(dl) < 0.6  # sigma 0.3 px by default
