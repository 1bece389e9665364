"""Every fit composes and is centred right: refining a refined model with the same control points
changes nothing at held-out check points, and a fit on exact control points lands on the truth.

The scenes are non-square (l0 != s0, so a swap of the line and sample centres shows) and some
already carry a LOS correction (``tests/foreign_scenes.py`` kinds ``itrf_table`` and
``poly_hermite``): a fit must add to it, not mis-read it. Truth is the scene with a known affine
correction added (seed 000 eq. 14 reproduces it exactly: its residuals are affine in line and
sample); the control points are the truth model's ground points, never the code under test's
fit. The check-point positions are compared as the projection of their ground points through
each model (orthorect's Newton inverse, held to the oracle in ``test_model.py``).
"""

from __future__ import annotations

import numpy as np
import pytest
from foreign_scenes import make_scene

from orthorect.earth import ecef_to_geodetic
from orthorect.gcps import GcpSet
from orthorect.model.locate import ground_at_height, image_from_ground
from orthorect.model.sensor import SensorModel
from orthorect.refine.los import fit_los
from orthorect.scene import Correction, from_dict

# an affine LOS error, radians: a, b per line, c per sample (~1.5 m + up to ~3 m at the edges)
DELTA_X = np.array([2.5e-6, 1.5e-9, -2.0e-9])
DELTA_Y = np.array([-1.5e-6, -2.5e-9, 1.0e-9])


def _points(model: SensorModel, n_line: int = 6, n_samp: int = 5, seed: int = 0) -> GcpSet:
    """Exact points of ``model`` on a grid over the image, 0-1500 m; every other one control,
    the others held out as check points."""
    rng = np.random.default_rng(seed)
    ll, ss = np.meshgrid(np.linspace(5, model.lines - 6, n_line),
                         np.linspace(5, model.samples - 6, n_samp), indexing="ij")
    ll, ss = ll.ravel(), ss.ravel()
    p = ground_at_height(model, ll, ss, rng.uniform(0.0, 1500.0, ll.size))
    lon, lat, h = ecef_to_geodetic(p)
    role = np.where(np.arange(ll.size) % 2 == 0, "control", "check")
    ids = np.array([f"P{i:02d}" for i in range(ll.size)])
    return GcpSet(ids, ll, ss, lon, lat, h, role)


def _offset(scene, dx: np.ndarray, dy: np.ndarray):
    out = scene.copy()
    old = out.correction or Correction()
    out.correction = Correction(old.psi_x + dx, old.psi_y + dy)
    return out


def _at(scene, g: GcpSet) -> np.ndarray:
    """(n, 2) image position of the points' ground coordinates through ``scene``."""
    ln, sm = image_from_ground(SensorModel(scene), g.xyz)
    return np.stack([ln, sm], axis=1)


def _shift_px(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.hypot(*(a - b).T)))


@pytest.mark.parametrize("kind,seed", [("itrf_table", 3), ("poly_hermite", 4),
                                       ("j2000_table", 5)])
def test_los_fit_on_a_corrected_scene_lands_on_the_truth_and_composes(kind, seed):
    """A scene of a kind this code never made (non-square; ``itrf_table``/``poly_hermite``
    carry a correction already): the affine fit recovers the truth at check points (< 1e-3 px,
    exact points) and a second fit with the same points moves nothing (< 1e-3 px; the
    contract is 0.02 px)."""
    nominal = from_dict(make_scene(kind, seed))
    assert nominal.lines != nominal.samples
    truth = _offset(nominal, DELTA_X, DELTA_Y)
    g = _points(SensorModel(truth), seed=seed)
    before = _shift_px(_at(nominal, g.check), _at(truth, g.check))
    assert before > 0.3  # the planted error is visible
    once = fit_los(nominal, g, "los-affine").scene
    twice = fit_los(once, g, "los-affine").scene
    # the refined scene says how: the method and the control points it used, none rejected
    assert once.extra["refined"] == {"method": "los-affine", "rejected": [],
                                     "control_points": [str(i) for i in g.control.ids]}
    exp = np.stack([g.check.line, g.check.sample], axis=1)
    err1 = _shift_px(_at(once, g.check), exp)
    moved = _shift_px(_at(twice, g.check), _at(once, g.check))
    print(kind, f"before {before:.3f} px, after {err1:.2e} px, refit moved {moved:.2e} px")
    assert err1 < 1e-3
    assert moved < 1e-3
    # the fitted correction is the truth's, term by term (rad; 1e-11 rad/px ~ 0.01 px at 1000 px)
    np.testing.assert_allclose(once.correction.psi_x[1:], truth.correction.psi_x[1:], atol=1e-11)
    np.testing.assert_allclose(once.correction.psi_y[1:], truth.correction.psi_y[1:], atol=1e-11)


def test_los_fit_of_a_non_square_simulated_scene_composes(simulated):
    """A 600 x 500 simulated scene with noisy points: the second fit of the fitted scene moves
    the check points by < 1e-3 px (least squares is a projection: refitting adds nothing), and
    a shift fit after an affine one also leaves the affine fit's check error."""
    from orthorect.gcps import read_gcps
    from orthorect.refine.report import point_report
    from orthorect.scene import load

    out = simulated("zy3-fore", 6, lines=600, samples=500, n_gcps=30, n_control=8,
                    render=False)
    sc = load(out / "scene.json")
    g = read_gcps(out / "gcps.csv", sc.lines, sc.samples)
    once = fit_los(sc, g, "los-affine").scene
    for method in ("los-affine", "los-shift"):
        again = fit_los(once, g, method).scene
        moved = _shift_px(_at(again, g.check), _at(once, g.check))
        assert moved < 1e-3, (method, moved)
    truth = SensorModel(load(out / "truth.json"))
    e_truth = point_report(truth, g.check)["image_rmse_px"]
    e_fit = point_report(SensorModel(once), g.check)["image_rmse_px"]
    assert e_fit <= 1.5 * e_truth, (e_fit, e_truth)


def test_los_fit_is_centred_on_the_image_not_the_square(simulated):
    """The fit is centred (l0, s0) = (lines/2, samples/2) for conditioning; un-centring must
    give back ``a + b·line + c·sample``: a correction with a large line and sample slope on a
    600 x 500 scene is recovered at the image corners (exact points, < 1e-3 px)."""
    from orthorect.scene import load

    out = simulated("zy3-fore", 7, lines=600, samples=500, n_gcps=10, render=False)
    nominal = load(out / "scene.json")
    truth = _offset(nominal, np.array([1e-6, 2e-8, -3e-8]), np.array([-1e-6, -3e-8, 2e-8]))
    g = _points(SensorModel(truth), 5, 4, seed=7)
    fitted = fit_los(nominal, g, "los-affine").scene
    corners = _points(SensorModel(truth), 2, 2, seed=8)  # the four corners, all held out
    err = _shift_px(_at(fitted, corners), np.stack([corners.line, corners.sample], 1))
    assert err < 1e-3, err


@pytest.mark.parametrize("method", ["qde", "qde-ls", "qde-ridge", "qde-ym"])
def test_qde_fit_of_a_fitted_scene_composes(simulated, method):
    """Seed 001 on a 2000 x 12000 SPOT-5-like strip, 13 control points: the fitted scene
    (``to_scene``) fitted again with the same points, from its own orientation
    (``use_nominal``) or from the points alone, leaves the check points where the first fit
    put them. Least squares (LS, YM) are at their minimum already (< 1e-3 px); the regularised
    fits shrink towards their start, which moved, so they move a little (QDE measured 3e-5 px,
    generalised ridge 0.015 px): the contract, 0.02 px."""
    from test_qde import SAMPLES, spread_control

    from orthorect.gcps import read_gcps
    from orthorect.refine import qde as Q
    from orthorect.scene import load

    out = simulated("spot5-hrs-fore", 2, lines=2000, samples=SAMPLES, n_gcps=40, render=False)
    scene = load(out / "scene.json")
    g = spread_control(read_gcps(out / "gcps.csv"), 13, scene.lines, SAMPLES)
    limit = 0.02 if method == "qde-ridge" else 1e-3
    for nominal in (False, True):
        r1 = Q.fit_qde(scene, g, method, use_nominal=nominal)
        once = Q.to_scene(r1, scene)
        r2 = Q.fit_qde(once, g, method, use_nominal=nominal)
        assert r1.converged and r2.converged, (r1.message, r2.message)
        twice = Q.to_scene(r2, once)
        assert twice.extra["qde"]["method"] == method
        assert twice.extra["qde"]["control_points"] == [str(i) for i in g.control.ids]
        moved = _shift_px(_at(twice, g.check), _at(once, g.check))
        assert moved <= limit, (method, nominal, moved)


@pytest.mark.parametrize("method", ["shift", "affine"])
def test_rpc_bias_of_a_compensated_rpc_composes(method):
    """Grodecki & Dial bias compensation of an already compensated RPC with the same points
    leaves the check points where they were (< 1e-6 px), and the first fit reaches the truth
    (exact points, a planted shift or affine error: < 1e-6 px)."""
    from orthorect.rpc.bias import fit_bias
    from orthorect.rpc.model import Rpc

    rng = np.random.default_rng(12)
    num_l = np.r_[0.01, 0.02, -1.0, 0.003, np.zeros(16)]
    num_s = np.r_[-0.02, 1.0, 0.01, -0.002, np.zeros(16)]
    den = np.r_[1.0, 1e-3, -2e-3, np.zeros(17)]
    product = Rpc(num_l, den, num_s, den, 6000.0, 5000.0, 44.0, 5.0, 500.0, 6000.0, 5000.0,
                  0.05, 0.07, 500.0)
    lon, lat = rng.uniform(4.94, 5.06, 30), rng.uniform(43.96, 44.04, 30)
    h = rng.uniform(100, 900, 30)
    pl, ps = product.project(lon, lat, h)
    # the measured points: the product's projection off by a planted bias of the method's form
    line, samp = pl + 3.5, ps - 2.75
    if method == "affine":
        line, samp = line + 1e-4 * pl - 2e-4 * ps, samp + 3e-4 * pl + 1e-4 * ps
    role = np.where(np.arange(30) < 10, "control", "check")
    g = GcpSet(np.array([f"R{i}" for i in range(30)]), line, samp, lon, lat, h, role)
    once = fit_bias(product, g, method)
    twice = fit_bias(once, g, method)
    c = g.check
    a = np.stack(once.project(c.lon, c.lat, c.height), 1)
    b = np.stack(twice.project(c.lon, c.lat, c.height), 1)
    assert _shift_px(a, np.stack([c.line, c.sample], 1)) < 1e-6
    assert _shift_px(a, b) < 1e-6
