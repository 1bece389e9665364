"""The output planner (orthorect/ortho/plan.py) at its edges, values by hand: bounds against the
scene's footprint on every side, the output size limit, exact bounds (gdalwarp -te without -tap)
and target-aligned ones, the GeoTIFF profile of the one writer. Written for the mutants that
survived ``make mutation`` (docs/mutation.md)."""

from __future__ import annotations

import numpy as np
import pytest
from pyproj import CRS, Transformer

from orthorect.dem import Dem
from orthorect.engine.grids import OutputGrid
from orthorect.model.sensor import SensorModel
from orthorect.ortho import OrthoOptions, plan_output
from orthorect.ortho.options import OptionError
from orthorect.ortho.plan import OutputPlan
from orthorect.scene import load

CRS_ = "EPSG:32650"


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    """A small simulated scene, its DEM, and its footprint's extent in the output CRS."""
    from orthorect.simulate import SimulationOptions, simulate

    d = tmp_path_factory.mktemp("plan")
    simulate(d, SimulationOptions(sensor="zy3-nadir", seed=13, lines=64, samples=64, n_gcps=0,
                                  render=False))
    model, dem = SensorModel(load(d / "truth.json")), Dem.open(d / "dem.tif")
    lon, lat = model.footprint(dem)
    zone = int((np.mean(lon) + 180) // 6) + 1
    crs = f"EPSG:{32600 + zone}"
    x, y = Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lon, lat)
    return model, dem, crs, (float(np.min(x)), float(np.min(y)), float(np.max(x)),
                             float(np.max(y)))


def _plan(scene, **kw):
    model, dem, crs, _ = scene
    return plan_output(model, dem, OrthoOptions(crs=crs, **kw))


def test_bounds_outside_the_footprint_on_each_side_are_refused(scene):
    """Bounds that only touch the footprint's extent (W = its east, E = its west, S = its
    north, N = its south), or lie wholly beyond one side, are outside; 1 m of overlap is in."""
    w, s, e, n = scene[3]
    cx, cy = (w + e) / 2, (s + n) / 2
    outside = [(e, cy - 10, e + 50, cy + 10), (w - 50, cy - 10, w, cy + 10),
               (cx - 10, n, cx + 10, n + 50), (cx - 10, s - 50, cx + 10, s),
               (w - 90, cy - 10, w - 40, cy + 10), (cx - 10, n + 40, cx + 10, n + 90)]
    crs = scene[2]
    says = (f"outside the scene, whose footprint spans x {w:.1f}..{e:.1f}, y {s:.1f}..{n:.1f} "
            f"in {crs}")
    for b in outside:
        with pytest.raises(OptionError) as info:
            _plan(scene, bounds=b, res=2.0)
        assert says in str(info.value), str(info.value)
    for b in [(e - 1, cy - 10, e + 50, cy + 10), (w - 50, cy - 10, w + 1, cy + 10),
              (cx - 10, n - 1, cx + 10, n + 50), (cx - 10, s - 50, cx + 10, s + 1)]:
        assert _plan(scene, bounds=b, res=2.0).width > 0


def test_output_size_limit_is_inclusive(scene):
    """300 m x 200 m at 1 m is 0.06 Mpx: allowed at --max-output-mpx 0.06, refused below."""
    w, s, e, n = scene[3]
    x0, y0 = round((w + e) / 2), round((s + n) / 2)
    b = (x0 - 150.0, y0 - 100.0, x0 + 150.0, y0 + 100.0)
    g = _plan(scene, bounds=b, res=1.0, max_output_mpx=0.06)
    assert (g.width, g.height) == (300, 200)
    with pytest.raises(OptionError, match="0.06 Mpx, more than --max-output-mpx 0.0599"):
        _plan(scene, bounds=b, res=1.0, max_output_mpx=0.0599)


def test_exact_and_target_aligned_bounds(scene):
    """``tap=False``: the first pixel's corner is (W, N) exactly and the size is gdalwarp's
    ``(int)((E − W)/res + 0.5)``; ``tap=True``: W, N snapped outward to multiples of res."""
    w, s, e, n = scene[3]
    x0, y0 = round((w + e) / 2) + 0.3, round((s + n) / 2) + 0.7
    b = (x0 - 150.0, y0 - 100.2, x0 + 151.7, y0 + 100.0)
    g = _plan(scene, bounds=b, res=1.0, tap=False)
    assert (g.west, g.north, g.width, g.height) == (b[0], b[3], 302, 200)
    g = _plan(scene, bounds=b, res=2.0, tap=True)
    assert g.west == 2.0 * np.floor(b[0] / 2.0) and g.north == 2.0 * np.ceil(b[3] / 2.0)
    assert g.west + 2.0 * g.width >= b[2] and g.north - 2.0 * g.height <= b[1]


def test_writer_profile_by_hand():
    """The GeoTIFF profile: CRS, transform, nodata, tiled 512, RGB photometric and an
    unassociated alpha from the bands' colours, ``--co`` with COMPRESS / TILED in rasterio's
    lower case and other keys as given; the plan's bounds are the grid's extent."""
    grid = OutputGrid(CRS.from_user_input(CRS_), 500000.0, 4400000.0, 2.0, 30, 20)
    opts = OrthoOptions(creation_options={"COMPRESS": "DEFLATE", "TILED": "YES",
                                          "PREDICTOR": "2"}, tile=16)
    p = OutputPlan.build(grid, opts, 4, "uint16", 0.0, {"model": "m"},
                         colorinterp=["red", "green", "blue", "alpha"])
    prof = p.profile
    assert CRS.from_user_input(prof["crs"]) == CRS.from_user_input(CRS_)
    assert prof["nodata"] == 0.0 and prof["count"] == 4 and prof["dtype"] == "uint16"
    assert tuple(prof["transform"])[:6] == (2.0, 0.0, 500000.0, 0.0, -2.0, 4400000.0)
    assert prof["photometric"] == "RGB" and prof["alpha"] == "NON-PREMULTIPLIED"
    assert prof["compress"] == "DEFLATE" and prof["tiled"] == "YES" and prof["PREDICTOR"] == "2"
    assert "COMPRESS" not in prof and "TILED" not in prof
    assert (prof["blockxsize"], prof["blockysize"]) == (512, 512)
    assert p.bounds == [500000.0, 4400000.0 - 40.0, 500060.0, 4400000.0]
    assert (p.width, p.height, p.res) == (30, 20, 2.0) and len(p.tiles) == 2 * 2
    q = OutputPlan.build(grid, OrthoOptions(), 1, "float32", None, {}, colorinterp=["gray"])
    assert "photometric" not in q.profile and "alpha" not in q.profile
    assert q.profile["nodata"] is None


def test_grid_error_sample_density_by_hand():
    """The grid error is measured at ``error_samples`` pixels per 512 x 512 px of tile, never
    fewer than ``error_samples`` (tiles.error_sample_count)."""
    from orthorect.ortho.tiles import error_sample_count

    assert error_sample_count(64, 512, 512) == 64
    assert error_sample_count(64, 1024, 1024) == 256
    assert error_sample_count(64, 1024, 512) == 128
    assert error_sample_count(64, 128, 128) == 64  # the floor
    assert error_sample_count(100, 2048, 512) == 400
