"""The rigorous model against an independent implementation of the spec, brute force and itself.

* ``oracle.py`` was written from ``scene-model.md`` alone (per-point, brentq solves, pyproj
  geodesy, ``c2t06a`` at every time); ``foreign_scenes.py`` makes scenes this code never made.
* Brute-force searches check the inverse and the DEM ray intersection.
"""

from __future__ import annotations

import numpy as np
import oracle
import pyproj
import pytest
from foreign_scenes import KINDS, make_scene
from independent import lonlat_raster_sampler
from scipy.optimize import brentq

from orthorect.dem import Dem
from orthorect.earth import ecef_to_geodetic, geodetic_to_ecef
from orthorect.errors import OutOfRangeError
from orthorect.model.locate import (
    ground_at_height,
    image_from_ground,
    intersect_dem,
)
from orthorect.model.sensor import SensorModel
from orthorect.model.tables import Tables, table_error
from orthorect.scene import from_dict, load

TO_GEO = pyproj.Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)


def _points(model: SensorModel, n: int, seed: int):
    rng = np.random.default_rng(seed)
    line = rng.uniform(0, model.lines - 1, n)
    sample = rng.uniform(0, model.samples - 1, n)
    h = rng.uniform(-100, 3000, n)
    # the corners too
    line[:4] = [0, 0, model.lines - 1, model.lines - 1]
    sample[:4] = [0, model.samples - 1, 0, model.samples - 1]
    return line, sample, h


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", [11, 12])
def test_against_independent_oracle(kind, seed):
    doc = make_scene(kind, seed)
    model = SensorModel(from_dict(doc, source=kind))
    line, sample, h = _points(model, 8, seed)
    p = ground_at_height(model, line, sample, h)
    lon, lat, hh = ecef_to_geodetic(p)
    back_l, back_s = image_from_ground(model, p)
    for i in range(line.size):
        o = oracle.ground_from_image(doc, line[i], sample[i], h[i])
        q = oracle.ecef_from_geodetic(*o)
        assert np.linalg.norm(q - p[i]) < 1e-4, (kind, i)  # image -> ground within 0.1 mm
        ol, os_ = oracle.image_from_ground(doc, lon[i], lat[i], hh[i])
        assert abs(ol - back_l[i]) < 1e-5 and abs(os_ - back_s[i]) < 1e-5, (kind, i)


@pytest.mark.parametrize("kind", KINDS)
def test_round_trip_image_ground_image(kind):
    model = SensorModel(from_dict(make_scene(kind, 5)))
    line, sample, h = _points(model, 4000, 1)
    p = ground_at_height(model, line, sample, h)
    got_h = TO_GEO.transform(p[:, 0], p[:, 1], p[:, 2])[2]
    assert np.max(np.abs(got_h - h)) < 1e-3  # landed at the asked height (pyproj)
    back_l, back_s = image_from_ground(model, p)
    assert np.max(np.abs(back_l - line)) < 1e-6
    assert np.max(np.abs(back_s - sample)) < 1e-6


def test_inverse_against_brute_force():
    """Search the image densely for the pixel whose ray passes nearest the ground point."""
    doc = make_scene("j2000_table", 2)
    model = SensorModel(from_dict(doc))
    g = ground_at_height(model, np.array([700.3]), np.array([512.7]), np.array([1200.0]))[0]
    best = (np.inf, None)
    lc, sc = 700.0, 512.0
    for span, step in ((40.0, 1.0), (2.0, 0.02), (0.05, 0.0005)):
        ll, ss = np.meshgrid(np.arange(lc - span, lc + span + step / 2, step),
                             np.arange(sc - span, sc + span + step / 2, step), indexing="ij")
        s, v = model.los(ll.ravel(), ss.ravel())
        d = g - s
        miss = np.linalg.norm(d - np.sum(d * v, axis=1, keepdims=True) * v, axis=1)
        k = int(np.argmin(miss))
        lc, sc = ll.ravel()[k], ss.ravel()[k]
        best = (miss[k], (lc, sc))
    line, sample = image_from_ground(model, g[None])
    assert abs(line[0] - 700.3) < 1e-6 and abs(sample[0] - 512.7) < 1e-6
    assert abs(best[1][0] - line[0]) < 1e-3 and abs(best[1][1] - sample[0]) < 1e-3


@pytest.mark.parametrize("kind", KINDS)
def test_tables_agree_with_direct_model(kind):
    model = SensorModel(from_dict(make_scene(kind, 7)))
    err = table_error(model, Tables.from_model(model), n=3000)
    print(kind, err)
    # Measured: ~1e-7 m, except in the one line that straddles an attitude sample of a slerp
    # or linear attitude, whose kink the per-line table smooths: up to ~3e-9 rad (1.5 mm from
    # 500 km, 6e-4 px). Lagrange attitude has no kink.
    assert err["ground_max_m"] < 5e-3
    assert err["angle_max_rad"] < 1e-8
    assert err["position_max_m"] < 1e-5


def test_out_of_range_names_the_line():
    doc = make_scene("itrf_table", 1)
    model = SensorModel(from_dict(doc, source="scene.json"))
    far = model.covered_lines[1] + 10
    with pytest.raises(OutOfRangeError, match=r"scene.json: line .* outside the covered time"):
        model.los(np.array([far]), np.array([0.0]))


# ----------------------------------------------------------------------------------------------
# DEM ray intersection
# ----------------------------------------------------------------------------------------------


def _dem_reference(path):
    return lonlat_raster_sampler(path)


@pytest.mark.parametrize("sensor", ["zy3-fore", "zy3-aft", "zy3-nadir"])
def test_dem_intersection_brute_force_and_round_trip(simulated, sensor):
    out = simulated(sensor, seed=4, relief=1500.0)
    model = SensorModel(load(out / "truth.json"))
    dem = Dem.open(out / "dem.tif")
    ref = _dem_reference(out / "dem.tif")
    rng = np.random.default_rng(0)
    line = rng.uniform(0, model.lines - 1, 400)
    sample = rng.uniform(0, model.samples - 1, 400)
    p = intersect_dem(model, line, sample, dem)
    assert np.all(np.isfinite(p))
    # round trip: ray intersection then exact inverse returns the pixel (1e-4 px)
    bl, bs = image_from_ground(model, p)
    assert np.max(np.abs(bl - line)) < 1e-4 and np.max(np.abs(bs - sample)) < 1e-4
    # the point is on the DEM surface (1 mm) by an independent height and DEM sampler
    lon, lat, h = TO_GEO.transform(p[:, 0], p[:, 1], p[:, 2])
    assert np.max(np.abs(h - ref(lon, lat))) < 2e-3
    # and it is the FIRST crossing: march finely (0.5 m) from far above with pyproj + scipy
    s, v = model.los(line[:25], sample[:25])
    for i in range(25):
        def excess(m, i=i):
            q = s[i] + m * v[i]
            lo, la, hh = TO_GEO.transform(*q)
            return hh - ref(np.array([lo]), np.array([la]))[0]

        m_hit = np.linalg.norm(p[i] - s[i])
        ms = np.arange(m_hit - 3000, m_hit + 2.0, 0.5)
        qs = s[i] + ms[:, None] * v[i]
        lo, la, hh = TO_GEO.transform(qs[:, 0], qs[:, 1], qs[:, 2])
        d = hh - ref(lo, la)
        first = int(np.flatnonzero(d <= 0)[0])
        m_true = brentq(excess, ms[first - 1], ms[first], xtol=1e-5)
        assert abs(m_true - m_hit) < 1e-3, (i, m_true - m_hit)


def test_locate_on_dem_matches_height_locate(simulated):
    out = simulated("zy3-nadir", seed=2)
    model = SensorModel(load(out / "truth.json"))
    dem = Dem.open(out / "dem.tif")
    p = intersect_dem(model, np.array([10.0, 50.0]), np.array([20.0, 60.0]), dem)
    lon, lat, h = ecef_to_geodetic(p)
    q = ground_at_height(model, np.array([10.0, 50.0]), np.array([20.0, 60.0]), h)
    assert np.max(np.linalg.norm(p - q, axis=1)) < 2e-3
    np.testing.assert_allclose(geodetic_to_ecef(lon, lat, h), p, atol=1e-6)
