"""The per-pixel Newton of exact mode (inverse.cl ``inverse_newton_fast``: analytic Jacobian,
polynomial trigonometry, a step inside the tables' segments accepted at once) against numpy,
ERFA and the twin's root (``image_from_ground`` on the same tables, forward differences)."""

from __future__ import annotations

import dataclasses

import erfa
import numpy as np
import pytest
from foreign_scenes import KINDS, make_scene

from orthorect.engine.inverse import (
    EXACT_STEP_TOL,
    DeviceTables,
    arith_ecef,
    arith_points,
    inverse_points,
)
from orthorect.model.locate import ground_at_height, image_from_ground
from orthorect.model.sensor import SensorModel
from orthorect.model.tables import TableModel
from orthorect.scene import from_dict
from orthorect.scene.camera import Correction


def test_polynomial_trigonometry_against_numpy():
    x = np.concatenate([np.linspace(-4.0, 4.0, 100001), np.linspace(-1e3, 1e3, 10001),
                        [0.0, -0.0, np.pi / 4, -np.pi / 4, np.pi / 2, np.pi]])
    got = arith_points(x)
    for j, f in enumerate((np.sin, np.cos)):
        ref = f(x)
        # within 2 ulp of the value (of 1 for |value| < 1: absolute)
        assert np.all(np.abs(got[:, j] - ref) <= 2 * np.spacing(np.maximum(np.abs(ref), 1.0)))
    ok = np.abs(np.cos(x)) > 1e-3
    t = np.tan(x[ok])
    assert np.all(np.abs(got[ok, 2] - t) <= 1e-15 * np.maximum(np.abs(t), 1.0))
    assert got[x.size - 6, 0] == 0.0 and got[x.size - 6, 1] == 1.0


def test_polynomial_ecef_against_erfa():
    rng = np.random.default_rng(0)
    n = 50000
    lon, lat = rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi / 2, np.pi / 2, n)
    h = rng.uniform(-500.0, 9000.0, n)
    assert np.max(np.abs(arith_ecef(lon, lat, h) - erfa.gd2gc(1, lon, lat, h))) < 1e-8


# LOS corrections (seed 000 eq. 14, a + b line + c sample): none; a and c only (the per-pixel
# tangent from the table of each detector's tangent); with a b term (a full tangent per pixel)
CORRECTIONS = {"none": None, "a+c": ([2e-5, 0.0, 3e-8], [-1e-5, 0.0, 2e-8]),
               "a+b+c": ([2e-5, 4e-9, 3e-8], [-1e-5, -3e-9, 2e-8])}


@pytest.mark.parametrize("kind,corr", [(k, "none") for k in KINDS]
                         + [(KINDS[0], "a+c"), (KINDS[0], "a+b+c")])
def test_fast_newton_lands_on_the_twins_root(kind, corr):
    scene = from_dict(make_scene(kind, 31))
    if CORRECTIONS[corr] is not None:
        scene = dataclasses.replace(scene, correction=Correction(
            *(np.array(c) for c in CORRECTIONS[corr])))
    model = SensorModel(scene)
    tm = TableModel(model)
    rng = np.random.default_rng(5)
    n = 4000
    line = rng.uniform(-20, model.lines + 20, n)  # a little outside the image too
    sample = rng.uniform(-20, model.samples + 20, n)
    p = ground_at_height(model, line, sample, rng.uniform(-100, 3000, n), extrapolate=True)
    dev = DeviceTables.upload(tm)
    root = np.stack(image_from_ground(tm, p), axis=1)
    assert np.all(np.isfinite(root))
    # from the affine guess, and from starts as far off as an unrefined grid (0.05 px: most
    # steps end in their segments and are accepted after one step; some cross a segment's end,
    # where one step alone is off by up to 2.5e-5 px on these scenes) and farther (3 px)
    got = [inverse_points(dev, p, fast=True),
           inverse_points(dev, p, EXACT_STEP_TOL, fast=True)]
    for off in (0.05, 3.0):
        start = root + rng.uniform(-off, off, root.shape)
        got.append(inverse_points(dev, p, EXACT_STEP_TOL, start=start, fast=True))
    for g in got:
        assert np.max(np.abs(g - root)) < 2e-8
    # a start that is not finite is the affine guess
    start = root.copy()
    start[::2] = np.nan
    g = inverse_points(dev, p, EXACT_STEP_TOL, start=start, fast=True)
    assert np.max(np.abs(g - root)) < 2e-8


def test_exact_kernel_from_the_grid_inside(simulated):
    """ortho_exact with the tile's 3-D grid interpolated in the kernel (what exact mode runs)
    gives what it gives from the grid's coordinate image, and its numpy twin's root."""
    from orthorect.dem import Dem
    from orthorect.engine import reference_ortho as ref
    from orthorect.engine.grids import Geodesy, coarse_grids
    from orthorect.engine.inverse import RigorousDevice
    from orthorect.engine.tile import TileKernels
    from orthorect.model.tables import Tables, detector_table, line_table
    from orthorect.ortho import OrthoOptions, plan_output
    from orthorect.ortho.tiles import grid_nodes
    from orthorect.scene import load

    out = simulated("zy3-fore", seed=3, lines=160, samples=140)
    sm = SensorModel(load(out / "truth.json"))
    dem = Dem.open(out / "dem.tif")
    tm = TableModel(sm, Tables(line_table(sm, margin=64), detector_table(sm)))
    geo = Geodesy(plan_output(sm, dem, OrthoOptions()), dem)
    h, w = 72, 90
    cg = coarse_grids(geo, 20, 10, h, w)
    k = TileKernels(RigorousDevice(DeviceTables.upload(tm)), dem.grid.data)
    for levels in (2, 3):
        hs = np.linspace(float(np.nanmin(dem.grid.data)) - 1,
                         float(np.nanmax(dem.grid.data)) + 1, levels)
        nodes = grid_nodes(k, geo, 20, 10, h, w, 32.0, hs)
        start = k.grid_buffer(cg, h, w, nodes, 32.0, hs[0], hs[1] - hs[0])
        a = k.exact(cg, h, w, start=start)
        b = k.exact(cg, h, w, grid=(nodes, 32.0, hs[0], hs[1] - hs[0]))
        assert np.mean(np.isfinite(b[..., 0])) > 0.9
        np.testing.assert_array_equal(a, b)
    twin = ref.ortho_exact(tm, cg, dem.grid.data, h, w)
    assert np.nanmax(np.abs(b - twin)) < 1e-6
    np.testing.assert_array_equal(np.isnan(b), np.isnan(twin))
