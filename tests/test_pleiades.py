"""The Pléiades DIMAP v1.4 physical-model reader (orthorect.readers.pleiades).

References, both shipped with the scene ``P1BP--2018122638935449CP``:

* the CNES direct-location grid ``grids/P1BP--2018122638935449CP/GRID_*.tif``: 65 x 65 nodes,
  18 float64 bands = (lon, lat) at each of 9 heights (tags ``ALTITUDE_B<band-1>``, -30 to
  4900 m), EPSG:4269 degrees; node (i, j) at row = 0.5 + i*597.609375, col = 0.5 +
  j*624.984375 (the GeoTIFF transform), i.e. our line = row - 0.5, sample = col - 0.5.
  Measured: 0.20 mm max over all 4225 nodes x 9 heights (a near-constant 0.2 mm offset).
* the scene's own RPC (``Global_RFM`` in the same file, :func:`orthorect.rpc.read.read_rpc`),
  valid for 490-660 m: measured 0.0012 px from the rigorous model at the grid nodes at 586.25,
  490, 575 and 660 m.

Test data are read in place, never copied into the repository.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import data_required, shared_data

from orthorect.earth import ecef_to_geodetic as lonlat_from_ecef
from orthorect.earth import geodetic_to_ecef
from orthorect.errors import SceneError
from orthorect.model.locate import ground_at_height
from orthorect.model.sensor import SensorModel
from orthorect.readers.pleiades import read_dimap_physical
from orthorect.rpc.read import read_rpc

DATA = shared_data() / "pleiades"
DIMAP = DATA / "PHRDIMAP_P1BP--2018122638935449CP.XML"
GRID = DATA / "grids" / "P1BP--2018122638935449CP" / "GRID_P1BP--2018122638935449CP.tif"

needs_data = data_required("pleiades/PHRDIMAP_P1BP--2018122638935449CP.XML",
                           "pleiades/grids/P1BP--2018122638935449CP/"
                           "GRID_P1BP--2018122638935449CP.tif")


@pytest.fixture(scope="module")
def model() -> SensorModel:
    return SensorModel(read_dimap_physical(DIMAP))


@pytest.fixture(scope="module")
def grid():
    rasterio = pytest.importorskip("rasterio")
    with rasterio.open(GRID) as ds:
        bands = ds.read()
        tags = ds.tags()
        tr = ds.transform
    assert bands.shape[0] % 2 == 0
    assert (tr.c, tr.f) == (0.5, 0.5)
    ny, nx = bands.shape[1:]
    i, j = np.meshgrid(np.arange(ny), np.arange(nx), indexing="ij")
    row = (0.5 + i * tr.e).ravel()
    col = (0.5 + j * tr.a).ravel()
    assert tr.e == 597.609375 and tr.a == 624.984375
    layers = []
    for k in range(bands.shape[0] // 2):
        h = float(tags[f"ALTITUDE_B{2 * k}"])
        assert float(tags[f"ALTITUDE_B{2 * k + 1}"]) == h
        layers.append((h, bands[2 * k].ravel(), bands[2 * k + 1].ravel()))
    return row, col, layers


@needs_data
def test_scene_fields():
    sc = read_dimap_physical(DIMAP)
    assert (sc.lines, sc.samples) == (38248, 40000)
    assert sc.epoch == "2018-12-26T10:48:55.000000Z"
    assert sc.line_time.reference_line == 0.0
    assert sc.line_time.reference_time == pytest.approx(0.449, abs=1e-9)
    assert sc.line_time.line_period == pytest.approx(0.0735e-3, rel=1e-12)
    assert sc.look_angles.kind == "look_vectors"
    v = sc.look_angles.vectors
    assert v.shape == (40000, 3)
    # (psi_Y, -psi_X, 1) with psi_X = -0.01422 + 7.11e-7 s, psi_Y = 8e-5 (values, not tangents)
    np.testing.assert_allclose(v[0], [8e-5, 0.01422, 1.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(v[39999], [8e-5, 0.01422 - 7.11e-7 * 39999, 1.0], atol=1e-15)
    assert sc.attitude.frame == "ITRF" and sc.ephemeris.frame == "ITRF"
    assert sc.ephemeris.interpolation.name == "lagrange8"
    assert (sc.mounting.roll, sc.mounting.pitch, sc.mounting.yaw) == (0.0, 0.0, 0.0)
    np.testing.assert_allclose(np.linalg.norm(sc.attitude.quaternions, axis=1), 1.0, atol=1e-12)


@needs_data
def test_reproduces_cnes_grid(model, grid):
    row, col, layers = grid
    worst = 0.0
    for h, lon, lat in layers:
        hh = np.full(row.size, h)
        p = ground_at_height(model, row - 0.5, col - 0.5, hh)
        ref = geodetic_to_ecef(lon, lat, hh)
        worst = max(worst, float(np.max(np.linalg.norm(p - ref, axis=1))))
    assert len(layers) == 9
    assert worst < 0.25e-3, f"{worst * 1e3:.3f} mm"  # measured 0.203 mm


@needs_data
def test_agrees_with_scene_rpc(model, grid):
    rpc = read_rpc(DIMAP)
    row, col, layers = grid
    h_lo, h_hi = rpc.h_off - rpc.h_scale, rpc.h_off + rpc.h_scale
    inside = [layer for layer in layers if h_lo <= layer[0] <= h_hi]
    assert [layer[0] for layer in inside] == [586.25]
    # the grid nodes at the grid's height within the RPC's domain, plus the domain's ends
    line, samp = row - 0.5, col - 0.5
    worst = 0.0
    for h in [layer[0] for layer in inside] + [h_lo, rpc.h_off, h_hi]:
        hh = np.full(line.size, h)
        lon, lat, _ = lonlat_from_ecef(ground_at_height(model, line, samp, hh))
        ll, ss = rpc.project(lon, lat, hh)
        worst = max(worst, float(np.max(np.abs(ll - line))), float(np.max(np.abs(ss - samp))))
    assert worst < 0.005, f"{worst:.4f} px"  # measured 0.0012 px (line 0.0006)


def test_malformed_xml(tmp_path):
    bad = tmp_path / "PHRDIMAP_bad.XML"
    bad.write_text("<PHR_Dimap_Document><Raster_Dimensions><NROWS>10</NROWS>")
    with pytest.raises(SceneError, match="not well-formed XML"):
        read_dimap_physical(bad)


def test_unsafe_xml_refused(tmp_path):
    bad = tmp_path / "PHRDIMAP_dtd.XML"
    bad.write_text('<?xml version="1.0"?><!DOCTYPE x [<!ENTITY e "boom">]>'
                   "<PHR_Dimap_Document>&e;</PHR_Dimap_Document>")
    with pytest.raises(SceneError, match="unsafe XML"):
        read_dimap_physical(bad)


def test_not_dimap_and_missing_element(tmp_path):
    other = tmp_path / "other.xml"
    other.write_text("<Dimap_Document/>")
    with pytest.raises(SceneError, match="PHR_Dimap_Document"):
        read_dimap_physical(other)
    partial = tmp_path / "partial.xml"
    partial.write_text("<PHR_Dimap_Document><Raster_Dimensions><NROWS>10</NROWS>"
                       "<NCOLS>20</NCOLS></Raster_Dimensions></PHR_Dimap_Document>")
    with pytest.raises(SceneError, match="missing <Geometric_Data>"):
        read_dimap_physical(partial)
