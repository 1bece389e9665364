"""The DEM ray intersection kernel (kernels/ray.cl) against its numpy twin and ERFA.

* geodesy: the kernel's ECEF -> geodetic (and common.h's) vs ``erfa.gc2gd`` (< 1e-6 m);
* ``ray_dem`` vs ``orthorect.model.locate.intersect_dem`` on the same tables (<= 1 mm), NaN
  exactly where the reference has NaN (also on a DEM window cut to half the scene);
* round trip: kernel intersection then the exact inverse kernel gives the pixel back (1e-4 px)
  for the nadir and the +-22 degree cameras;
* a geoid is added on the host; a projected DEM is refused; the DEM is uploaded once;
* throughput (Mrays/s) is printed, not asserted.
"""

from __future__ import annotations

import time

import erfa
import numpy as np
import pytest
from affine import Affine

from orthorect.dem import Dem, DemError, Grid
from orthorect.engine.device import get_engine
from orthorect.engine.inverse import DeviceTables, inverse_points
from orthorect.engine.ray import ecef_to_geodetic_device, intersect_dem_device, upload_dem
from orthorect.model.locate import intersect_dem
from orthorect.model.sensor import SensorModel
from orthorect.model.tables import TableModel
from orthorect.scene import load

SENSORS = ["zy3-nadir", "zy3-fore", "zy3-aft"]
LINES, SAMPLES = 96, 80


@pytest.fixture(scope="module")
def engine():
    return get_engine()


@pytest.fixture(scope="module")
def scenes(simulated, engine):
    """sensor -> (TableModel, Dem, DeviceTables) of small scenes with 1500 m relief."""
    out = {}
    for sensor in SENSORS:
        d = simulated(sensor, seed=4, lines=LINES, samples=SAMPLES, relief=1500.0)
        tm = TableModel(SensorModel(load(d / "truth.json")))
        out[sensor] = (tm, Dem.open(d / "dem.tif"), DeviceTables.upload(tm, engine))
    return out


def _points(seed: int = 0, n: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Every pixel centre plus random fractional points (a few half a pixel outside)."""
    ll, ss = np.meshgrid(np.arange(LINES, dtype=float), np.arange(SAMPLES, dtype=float),
                         indexing="ij")
    rng = np.random.default_rng(seed)
    line = np.concatenate([ll.ravel(), rng.uniform(-0.5, LINES - 0.5, n)])
    sample = np.concatenate([ss.ravel(), rng.uniform(-0.5, SAMPLES - 0.5, n)])
    return line, sample


def _compare(p: np.ndarray, ref: np.ndarray) -> float:
    """Same NaN pattern, largest distance (m) between the finite points."""
    miss, ref_miss = np.isnan(p).any(axis=-1), np.isnan(ref).any(axis=-1)
    np.testing.assert_array_equal(miss, ref_miss)
    ok = ~miss
    return float(np.max(np.linalg.norm(p[ok] - ref[ok], axis=-1), initial=0.0))


# ----------------------------------------------------------------------------------------------
# geodesy
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("common", [False, True], ids=["ray.cl", "common.h"])
def test_ecef_to_geodetic_matches_erfa(engine, common):
    rng = np.random.default_rng(1)
    n = 20000
    lat = np.concatenate([rng.uniform(-np.pi / 2, np.pi / 2, n),
                          np.radians([-90.0, -89.9999, -45.0, 0.0, 45.0, 89.9999, 90.0])])
    m = lat.size
    lon = rng.uniform(-np.pi, np.pi, m)
    h = rng.uniform(-500.0, 9000.0, m)
    h[:6], h[-6:] = -500.0, 9000.0
    xyz = erfa.gd2gc(1, lon, lat, h)
    g = ecef_to_geodetic_device(engine, xyz, common=common)
    e_lon, e_lat, e_h = erfa.gc2gd(1, xyz)
    r = np.hypot(xyz[:, 0], xyz[:, 1])
    dlon = np.angle(np.exp(1j * (g[:, 0] - e_lon)))  # wrapped at +-pi
    err = np.stack([np.abs(dlon) * r, np.abs(g[:, 1] - e_lat) * 6.4e6, np.abs(g[:, 2] - e_h)])
    assert np.all(np.isfinite(g))
    assert err.max() < 1e-6, err.max(axis=1)


def test_ray_geodetic_is_common_geodetic(engine):
    rng = np.random.default_rng(2)
    xyz = erfa.gd2gc(1, rng.uniform(-np.pi, np.pi, 5000), rng.uniform(-1.57, 1.57, 5000),
                     rng.uniform(-500.0, 9000.0, 5000))
    a = ecef_to_geodetic_device(engine, xyz)
    b = ecef_to_geodetic_device(engine, xyz, common=True)
    assert np.max(np.abs(a[:, :2] - b[:, :2])) < 1e-15
    assert np.max(np.abs(a[:, 2] - b[:, 2])) < 1e-8


# ----------------------------------------------------------------------------------------------
# ray intersection
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("sensor", SENSORS)
def test_kernel_matches_reference_and_round_trips(scenes, sensor, capsys):
    tm, dem, dev = scenes[sensor]
    line, sample = _points()
    ref = intersect_dem(tm, line, sample, dem)
    intersect_dem_device(dev, line[:64], sample[:64], dem)  # DEM upload, kernel retrieval
    t0 = time.perf_counter()
    p = intersect_dem_device(dev, line, sample, dem)
    dt = time.perf_counter() - t0
    assert p.shape == (line.size, 3)
    assert np.all(np.isfinite(p))  # the DEM covers the footprint
    assert _compare(p, ref) <= 1e-3
    # round trip through the exact inverse kernel: the start pixel within 1e-4 px
    back = inverse_points(dev, p)
    assert np.max(np.abs(back[:, 0] - line)) < 1e-4
    assert np.max(np.abs(back[:, 1] - sample)) < 1e-4
    with capsys.disabled():
        print(f"\n  ray_dem {sensor}: {line.size / dt / 1e6:.3f} Mrays/s on "
              f"{dev.engine.name} (max slope {dem.max_slope:.1f}, cell {dem.cell_size_m:.1f} m,"
              f" diff to numpy {_compare(p, ref):.1e} m)")


def test_broadcast_shapes_and_non_finite_points(scenes):
    tm, dem, dev = scenes["zy3-nadir"]
    line = np.array([[10.0], [50.0], [np.nan]])
    sample = np.array([5.0, 40.0])
    p = intersect_dem_device(dev, line, sample, dem)
    assert p.shape == (3, 2, 3)
    assert np.all(np.isnan(p[2]))
    ref = intersect_dem(tm, *np.broadcast_arrays(line[:2], sample), dem)
    assert _compare(p[:2].reshape(-1, 3), ref.reshape(-1, 3)) <= 1e-3
    assert intersect_dem_device(dev, np.zeros(0), np.zeros(0), dem).shape == (0, 3)


@pytest.mark.parametrize("sensor", ["zy3-nadir", "zy3-fore"])
def test_rays_missing_a_half_dem_are_nan_in_both(scenes, sensor):
    tm, dem, dev = scenes[sensor]
    g = dem.grid
    half = Dem(Grid(g.data[:, : g.data.shape[1] // 2], g.transform, g.crs, "half"))
    line, sample = _points(seed=3, n=200)
    ref = intersect_dem(tm, line, sample, half)
    p = intersect_dem_device(dev, line, sample, half)
    miss = np.isnan(ref).any(axis=-1)
    assert 0.2 < miss.mean() < 0.8  # a real cut through the scene
    assert _compare(p, ref) <= 1e-3


def test_geoid_is_added_on_the_host(scenes):
    tm, dem, dev = scenes["zy3-aft"]
    g = dem.grid
    t = g.transform
    # a 15' geoid grid around the window (EGM96-like gradients, up to ~1e-4 m/m). The kernel
    # interpolates the geoid sampled at the DEM cell centres, the reference the geoid itself:
    # the same to ~1e-5 m for grids this coarse (a geoid with nodes a few DEM cells apart
    # would make them differ by centimetres on these 20:1 slopes).
    step = 0.25
    lon0, lat0 = np.floor(t.c / step) * step - step, np.ceil(t.f / step) * step + step
    jj, ii = np.meshgrid(np.arange(4), np.arange(4))
    n_geoid = 25.0 + 1.7 * jj - 2.3 * ii + 0.8 * np.sin(1.3 * jj) * np.cos(0.9 * ii)
    geoid = Grid(n_geoid, Affine(step, 0, lon0, 0, -step, lat0), "EPSG:4326", "geoid")
    with_geoid = Dem(g, geoid)
    line, sample = _points(seed=4, n=200)
    ref = intersect_dem(tm, line, sample, with_geoid)
    p = intersect_dem_device(dev, line, sample, with_geoid)
    assert _compare(p, ref) <= 1e-3
    # the points lie on H + N, some 25 m above the plain DEM surface
    lon, lat, h = erfa.gc2gd(1, p)
    lon, lat = np.degrees(lon), np.degrees(lat)
    n_at = geoid.sample(lon, lat)
    assert np.min(n_at) > 20.0
    assert np.max(np.abs(h - g.sample(lon, lat) - n_at)) < 1e-3


def test_projected_dem_is_refused(scenes):
    _, dem, dev = scenes["zy3-nadir"]
    utm = Dem(Grid(dem.grid.data, Affine(10.0, 0, 500000.0, 0, -10.0, 4000000.0),
                   "EPSG:32650", "utm.tif"))
    with pytest.raises(DemError, match="lon/lat"):
        intersect_dem_device(dev, np.array([1.0]), np.array([1.0]), utm)


def test_dem_is_uploaded_once_per_dem(scenes):
    _, dem, dev = scenes["zy3-fore"]
    a = upload_dem(dev, dem)
    intersect_dem_device(dev, np.array([3.0]), np.array([4.0]), dem)
    assert upload_dem(dev, dem) is a
    other = Dem(dem.grid)
    assert upload_dem(dev, other) is not a
