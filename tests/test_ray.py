"""The DEM ray intersection kernel (kernels/ray.cl) against its numpy twin and ERFA.

* geodesy: the kernel's ECEF -> geodetic (and common.h's) vs ``erfa.gc2gd`` (< 1e-6 m);
* ``ray_dem`` (both methods: the safe march and the max-height pyramid march) vs
  ``orthorect.model.locate.intersect_dem`` on the same tables (<= 1 mm), NaN exactly where the
  reference has NaN (also on a DEM window cut to half the scene); the pyramid march alone
  (no safe-march fallback) solves every ray of the natural, city (vertical walls) and
  30-degree off-nadir scenes; the dilated maxima against a brute-force window maximum;
* the simulator's renderer (the pyramid kernel) against the numpy reference on sampled pixels;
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
from orthorect.earth import ecef_to_geodetic
from orthorect.engine.device import get_engine
from orthorect.engine.inverse import DeviceTables, inverse_points
from orthorect.engine.ray import (
    dilated_max,
    ecef_to_geodetic_device,
    intersect_dem_device,
    upload_dem,
)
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


def _compare(p: np.ndarray, ref: np.ndarray, grazing: tuple | None = None) -> float:
    """Same NaN pattern, largest distance (m) between the finite points.

    ``grazing = (model, line, sample, dem)``: points more than 1 mm apart are accepted where the
    kernel's is a crossing the reference steps over -- on the surface (numpy's excess within
    1e-4 m of 0), earlier along the ray, the ray under the surface there for less than the
    reference's 1 cm ``min_step`` (a ray grazing a ridge; the pyramid march is first-hit exact
    on the bilinear surface, the safe march says it may miss such dips) -- at most 1 in 500.
    """
    miss, ref_miss = np.isnan(p).any(axis=-1), np.isnan(ref).any(axis=-1)
    np.testing.assert_array_equal(miss, ref_miss)
    ok = ~miss
    d = np.linalg.norm(np.where(ok[:, None], p - ref, 0.0), axis=-1)
    if grazing is not None:
        model, line, sample, dem = grazing
        far = np.flatnonzero(d > 1e-3)
        assert far.size <= max(1, ok.sum() // 500), far.size
        if far.size:
            s, v = model.los(line[far], sample[far])
            m_p = np.sum((p[far] - s) * v, axis=-1)
            m_ref = np.sum((ref[far] - s) * v, axis=-1)
            assert np.all(m_p < m_ref)

            def excess(m):
                lon, lat, h = ecef_to_geodetic(s + m[:, None] * v)
                return h - dem.sample(lon, lat)

            assert np.all(np.abs(excess(m_p)) < 1e-4)
            for k in (-1, 1):  # above the surface again within 1 cm on both sides
                assert np.all(excess(m_p + k * 0.01) > 0) or np.all(
                    np.maximum(excess(m_p - 0.005), excess(m_p + 0.005)) > 0)
            d[far] = 0.0
    return float(np.max(d[ok], initial=0.0))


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


@pytest.mark.parametrize("method", ["march", "pyramid"])
@pytest.mark.parametrize("sensor", SENSORS)
def test_kernel_matches_reference_and_round_trips(scenes, sensor, method, capsys):
    tm, dem, dev = scenes[sensor]
    line, sample = _points()
    ref = intersect_dem(tm, line, sample, dem)
    intersect_dem_device(dev, line[:64], sample[:64], dem, method=method)  # upload, build
    t0 = time.perf_counter()
    p = intersect_dem_device(dev, line, sample, dem, method=method)
    dt = time.perf_counter() - t0
    assert p.shape == (line.size, 3)
    assert np.all(np.isfinite(p))  # the DEM covers the footprint
    assert _compare(p, ref, (tm, line, sample, dem)) <= 1e-3
    # round trip through the exact inverse kernel: the start pixel within 1e-4 px
    back = inverse_points(dev, p)
    assert np.max(np.abs(back[:, 0] - line)) < 1e-4
    assert np.max(np.abs(back[:, 1] - sample)) < 1e-4
    with capsys.disabled():
        print(f"\n  ray_dem {method} {sensor}: {line.size / dt / 1e6:.3f} Mrays/s on "
              f"{dev.engine.name} (max slope {dem.max_slope:.1f}, cell {dem.cell_size_m:.1f} m,"
              f" diff to numpy {_compare(p, ref, (tm, line, sample, dem)):.1e} m)")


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
    assert _compare(p, ref, (tm, line, sample, half)) <= 1e-3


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
    assert _compare(p, ref, (tm, line, sample, with_geoid)) <= 1e-3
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


# ----------------------------------------------------------------------------------------------
# the max-height pyramid march
# ----------------------------------------------------------------------------------------------

#: scenes where the safe march is slow or the geometry hard: vertical walls of a 2 m city DSM
#: (nadir, and aft 25 deg across track), 30 deg across track on 1500 m relief, SPOT-5
HARD = {
    "city-nadir": dict(sensor="zy3-nadir", terrain="city"),
    "city-aft-roll25": dict(sensor="zy3-aft", terrain="city", roll=25.0),
    "natural-roll-30": dict(sensor="zy3-nadir", roll=-30.0, relief=1500.0),
    "spot5-fore": dict(sensor="spot5-hrs-fore", relief=1500.0),
}


@pytest.fixture(scope="module")
def hard(simulated, engine):
    out = {}
    for name, kw in HARD.items():
        d = simulated(seed=5, lines=LINES, samples=SAMPLES, render=False, **kw)
        tm = TableModel(SensorModel(load(d / "truth.json")))
        out[name] = (tm, Dem.open(d / "dem.tif"), DeviceTables.upload(tm, engine))
    return out


@pytest.mark.parametrize("name", list(HARD))
def test_pyramid_matches_reference_on_hard_scenes(hard, name, capsys):
    tm, dem, dev = hard[name]
    line, sample = _points(seed=6, n=1000)
    ref = intersect_dem(tm, line, sample, dem)
    assert np.all(np.isfinite(ref))
    p = intersect_dem_device(dev, line, sample, dem, method="pyramid")
    d = _compare(p, ref, (tm, line, sample, dem))
    assert d <= 1e-3
    # the pyramid path itself solved every ray (no safe-march fallback hides a failure)
    alone = intersect_dem_device(dev, line, sample, dem, method="pyramid-only")
    assert np.all(np.isfinite(alone))
    np.testing.assert_array_equal(alone, p)
    # the scenes are what they claim: walls (city) / steep slopes, seen obliquely or not
    assert dem.max_slope > (50.0 if "city" in name else 2.0)
    with capsys.disabled():
        print(f"\n  pyramid {name}: max |kernel - numpy| {d:.1e} m, max slope "
              f"{dem.max_slope:.0f}")


def test_pyramid_hands_rays_off_the_window_to_the_march(scenes):
    tm, dem, dev = scenes["zy3-fore"]
    g = dem.grid
    half = Dem(Grid(g.data[:, : g.data.shape[1] // 2], g.transform, g.crs, "half"))
    line, sample = _points(seed=7, n=100)
    ref = intersect_dem(tm, line, sample, half)
    alone = intersect_dem_device(dev, line, sample, half, method="pyramid-only")
    both = intersect_dem_device(dev, line, sample, half, method="pyramid")
    handed = np.isnan(alone).any(axis=-1) & np.isfinite(ref).all(axis=-1)
    assert handed.any()  # rays entering through the cut: the safe march's semantics
    assert _compare(both, ref, (tm, line, sample, half)) <= 1e-3


def test_dem_with_holes_takes_the_march(scenes):
    tm, dem, dev = scenes["zy3-nadir"]
    z = dem.grid.data.copy()
    z[20:30, 20:40] = np.nan
    holed = Dem(Grid(z, dem.grid.transform, dem.grid.crs, "holed"))
    assert upload_dem(dev, holed).pyramid is None
    line, sample = _points(seed=8, n=100)
    ref = intersect_dem(tm, line, sample, holed)
    assert np.isnan(ref).any()
    assert _compare(intersect_dem_device(dev, line, sample, holed), ref) <= 1e-3


def test_dilated_max_is_the_4x4_window_maximum():
    rng = np.random.default_rng(9)
    for shape in [(2, 2), (3, 7), (11, 6)]:
        z = rng.normal(size=shape).astype(np.float32)
        want = np.empty_like(z)
        for i in range(shape[0]):
            for j in range(shape[1]):
                want[i, j] = z[max(i - 1, 0):i + 3, max(j - 1, 0):j + 3].max()
        np.testing.assert_array_equal(dilated_max(z), want)


@pytest.mark.parametrize("name", ["city-aft-roll25", "natural-roll-30"])
def test_geodetic_output_is_the_points_conversion(hard, name):
    """``geodetic=True`` (the renderer's lon/lat: the pyramid path converts its hit relative to
    the ray's middle point, small angles by series) is ERFA's conversion of the ECEF output."""
    tm, dem, dev = hard[name]
    line, sample = _points(seed=10, n=300)
    p = intersect_dem_device(dev, line, sample, dem)
    g = intersect_dem_device(dev, line, sample, dem, geodetic=True)
    e_lon, e_lat, e_h = erfa.gc2gd(1, p)
    assert np.max(np.abs(np.radians(g[:, 0]) - e_lon)) < 1e-13  # 1e-13 rad: 0.6 um
    assert np.max(np.abs(np.radians(g[:, 1]) - e_lat)) < 1e-13
    assert np.max(np.abs(g[:, 2] - e_h)) < 1e-6


def test_unknown_method_is_refused(scenes):
    _, dem, dev = scenes["zy3-nadir"]
    with pytest.raises(ValueError, match="unknown ray method"):
        intersect_dem_device(dev, np.array([1.0]), np.array([1.0]), dem, method="fast")


# ----------------------------------------------------------------------------------------------
# the simulator's renderer
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kw", [dict(sensor="zy3-nadir"),
                                dict(sensor="zy3-fore", terrain="city", roll=20.0)],
                         ids=["natural-nadir", "city-fore-roll20"])
def test_rendered_image_is_the_reference_on_sampled_pixels(simulated, kw):
    import rasterio

    d = simulated(seed=11, lines=LINES, samples=SAMPLES, **kw)
    model = SensorModel(load(d / "truth.json"))  # the direct model, not the tables
    dem = Dem.open(d / "dem.tif")
    with rasterio.open(d / "texture.tif") as ds:
        tex = Grid(ds.read(1), ds.transform, "EPSG:4326", "texture")
    with rasterio.open(d / "image.tif") as ds:
        img = ds.read(1)
    rng = np.random.default_rng(12)
    li, si = rng.integers(0, LINES, 600), rng.integers(0, SAMPLES, 600)
    lon, lat, _ = ecef_to_geodetic(intersect_dem(model, li.astype(float), si.astype(float), dem))
    want = tex.sample(lon, lat)
    assert np.all(np.isfinite(want))
    got = img[li, si].astype(float)
    # the kernel's ground points are within ~2 mm of the direct model's (tables): the same DN
    # but where the reference value lies within 0.05 DN of a rounding boundary
    off = np.abs(got - np.rint(want))
    near = np.abs(np.abs(want - np.floor(want)) - 0.5) < 0.05
    assert np.all(off[~near] == 0), np.flatnonzero(off[~near])
    assert np.all(off <= 1)


def test_roof_texture_by_rows_and_columns_is_the_full_grid_lookup():
    """The roofs painted on the texture (city scenes) from per-row / per-column DEM cells on a
    lon/lat DEM: the same texture as the full-grid lookup (kept for projected DEMs)."""
    from orthorect.simulate import roof_texture

    rng = np.random.default_rng(13)
    roofs = rng.uniform(size=(60, 50)) < 0.4
    tex = rng.uniform(0, 1000, (130, 110)).astype(np.float32)
    ttr = Affine(0.5e-5, 0, 112.8, 0, -0.5e-5, 35.4)
    from pyproj import Transformer

    x0, y0 = Transformer.from_crs("EPSG:4326", "EPSG:32649", always_xy=True).transform(
        112.8, 35.4)
    for tr, crs in [(Affine(1e-5, 0, 112.8, 0, -1e-5, 35.4), "EPSG:4326"),
                    (Affine(1.0, 0, x0 - 5.0, 0, -1.0, y0 + 5.0), "EPSG:32649")]:
        dem = Dem(Grid(np.zeros(roofs.shape), tr, crs, "d"))
        want = tex.copy()
        lon = ttr.c + (np.arange(110) + 0.5) * ttr.a
        lat = ttr.f + (np.arange(130) + 0.5) * ttr.e
        row, col = dem.grid.pixel(*np.meshgrid(lon, lat))
        on = roofs[np.clip(np.rint(row), 0, 59).astype(int),
                   np.clip(np.rint(col), 0, 49).astype(int)]
        want[on] = 0.35 * want[on] + 600.0
        got = roof_texture(tex, ttr, dem, roofs)
        assert 0.1 < on.mean() < 0.9, crs
        np.testing.assert_array_equal(got, want)
