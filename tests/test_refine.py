"""GCP files and seed 000's LOS correction: back to the noise floor, checks never in the fit."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from orthorect.cli import main
from orthorect.gcps import GcpError, read_gcps, write_gcps
from orthorect.model.sensor import SensorModel
from orthorect.refine.los import fit_los
from orthorect.refine.report import point_report
from orthorect.scene import load


@pytest.fixture(scope="module")
def zy3(tmp_path_factory):
    from orthorect.simulate import SimulationOptions, simulate

    d = tmp_path_factory.mktemp("los")
    simulate(d, SimulationOptions(sensor="zy3-nadir", seed=21, lines=1024, samples=1024,
                                  n_gcps=30, n_control=3, render=False))
    return d


def test_direct_location_is_tens_of_metres_off(zy3):
    sc = load(zy3 / "scene.json")
    g = read_gcps(zy3 / "gcps.csv", sc.lines, sc.samples)
    rep = point_report(SensorModel(sc), g.check)
    assert 10 < rep["planimetric_rmse_m"] < 200


@pytest.mark.parametrize("method", ["los-shift", "los-affine"])
def test_los_correction_reaches_the_noise_floor(zy3, method):
    sc = load(zy3 / "scene.json")
    g = read_gcps(zy3 / "gcps.csv", sc.lines, sc.samples)
    fit = fit_los(sc, g, method)
    after = point_report(SensorModel(fit.scene), g.check)
    truth = point_report(SensorModel(load(zy3 / "truth.json")), g.check)
    print(method, after["image_rmse_px"], "truth model:", truth["image_rmse_px"])
    # noise: 0.3 px per axis in the image, 0.5 m per axis on the ground (~0.24 px at 2.1 m)
    noise_2d = np.hypot(0.3, 0.5 / 2.1) * np.sqrt(2)
    assert after["image_rmse_px"] <= 1.5 * noise_2d
    assert after["image_rmse_px"] <= 1.5 * truth["image_rmse_px"]
    assert fit.scene.correction is not None


def test_exact_gcps_are_fitted_exactly(tmp_path):
    from orthorect.simulate import SimulationOptions, simulate

    simulate(tmp_path, SimulationOptions(sensor="zy3-fore", seed=3, lines=600, samples=500,
                                         n_gcps=20, n_control=3, gcp_image_sigma=0.0,
                                         gcp_ground_sigma=0.0, render=False))
    sc = load(tmp_path / "scene.json")
    g = read_gcps(tmp_path / "gcps.csv", sc.lines, sc.samples)
    fit = fit_los(sc, g, "los-affine")
    after = point_report(SensorModel(fit.scene), g.check)
    # the injected errors (mounting, attitude bias, look bias, time offset) are, to first
    # order, constant + linear in the look angles: noise-free points leave millimetres
    assert after["image_rmse_px"] < 0.01
    assert point_report(SensorModel(fit.scene), g.control)["image_rmse_px"] < 1e-4


def test_check_points_never_enter_the_fit(zy3, tmp_path):
    sc = load(zy3 / "scene.json")
    g = read_gcps(zy3 / "gcps.csv", sc.lines, sc.samples)
    write_gcps(tmp_path / "control_only.csv", g.control)
    g2 = read_gcps(tmp_path / "control_only.csv", sc.lines, sc.samples)
    a = fit_los(sc, g, "los-affine").scene.correction
    b = fit_los(sc, g2, "los-affine").scene.correction
    # the CSV rounds to 1e-4 px / 1e-10 deg; the fits agree to what that rounding moves
    np.testing.assert_allclose(a.psi_x, b.psi_x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a.psi_y, b.psi_y, rtol=0, atol=1e-9)
    c = fit_los(sc, g.control, "los-affine").scene.correction
    np.testing.assert_array_equal(a.psi_x, c.psi_x)


def test_robust_fit_names_the_outlier(zy3):
    sc = load(zy3 / "scene.json")
    g = read_gcps(zy3 / "gcps.csv", sc.lines, sc.samples)
    g.role[:12] = "control"
    bad = str(g.ids[5])
    g.line[5] += 25.0  # a 25-pixel blunder
    plain = fit_los(sc, g, "los-affine")
    rob = fit_los(sc, g, "los-affine", robust=True)
    assert [r["id"] for r in rob.rejected] == [bad]
    assert rob.rejected[0]["residual_m"] > 30
    e_plain = point_report(SensorModel(plain.scene), g.check)["image_rmse_px"]
    e_rob = point_report(SensorModel(rob.scene), g.check)["image_rmse_px"]
    assert e_rob < 0.7 < e_plain


def test_focal_plane_scene_is_converted_to_look_angles(tmp_path):
    from orthorect.simulate import SimulationOptions, simulate

    simulate(tmp_path, SimulationOptions(sensor="spot5-hrs-fore", seed=2, lines=400,
                                         samples=300, n_gcps=20, n_control=4,
                                         gcp_image_sigma=0.0, gcp_ground_sigma=0.0,
                                         render=False))
    sc = load(tmp_path / "scene.json")
    g = read_gcps(tmp_path / "gcps.csv", sc.lines, sc.samples)
    fit = fit_los(sc, g, "los-shift")
    assert fit.scene.look_angles.kind == "table"
    assert point_report(SensorModel(fit.scene), g.check)["image_rmse_px"] < 0.05


GOOD = "id,line,sample,lon,lat,height,role\nA,10,20,5.1,44.2,300,control\n"


@pytest.mark.parametrize("text,expect", [
    ("id,line,sample,lon,lat\nA,1,2,3,4\n", "missing column(s) height"),
    (GOOD + "B,10,x,5.1,44.2,300,check\n", "B: sample is not a number: 'x'"),
    (GOOD + "A,11,21,5.1,44.2,300,check\n", "A: duplicate id (rows 2 and 3)"),
    (GOOD + "C,5000,20,5.1,44.2,300,check\n", "C: (5000, 20) is outside the 1000 x 800 image"),
    (GOOD + "D,1,2,5.1,44.2,300,reference\n", "D: role 'reference'"),
    (GOOD + "E,1,2,5.1,95,300,\n", "E: lat 95.0 outside"),
    ("", "no GCP rows"),
])
def test_bad_gcp_rows_are_named(tmp_path, text, expect):
    p = tmp_path / "g.csv"
    p.write_text(text)
    with pytest.raises(GcpError) as err:
        read_gcps(p, 1000, 800)
    assert expect in str(err.value)


def test_too_few_control_points(tmp_path, zy3):
    sc = load(zy3 / "scene.json")
    p = tmp_path / "g.csv"
    p.write_text(GOOD.replace("5.1,44.2", "0,0"))
    with pytest.raises(GcpError, match="los-affine needs at least 3 control points, the file "
                                       "has 1"):
        fit_los(sc, read_gcps(p, sc.lines, sc.samples), "los-affine")


def test_refine_cli_writes_model_report_plot(zy3, tmp_path):
    out = tmp_path / "refined.json"
    rep = tmp_path / "rep.json"
    png = tmp_path / "res.png"
    res = CliRunner().invoke(main, ["refine", str(zy3 / "scene.json"), "--gcps",
                                    str(zy3 / "gcps.csv"), "--method", "los-affine", "--out",
                                    str(out), "--report", str(rep), "--plot", str(png)])
    assert res.exit_code == 0, res.output
    assert "planimetric RMSE" in res.output
    r = json.loads(rep.read_text())
    assert r["after"]["check"]["planimetric_rmse_m"] < r["before"]["check"][
        "planimetric_rmse_m"] / 10
    assert (tmp_path / "rep.md").read_text().count("| planimetric (m) |") == 3
    assert png.stat().st_size > 10000
    assert load(out).correction is not None


def test_method_table_refuses_the_wrong_model_kind(zy3):
    from orthorect.cli.refine import REFINE_METHODS
    from orthorect.open_model import open_model
    from orthorect.refine.errors import RefineError
    from orthorect.refine.methods import METHODS, methods_for, refine
    from orthorect.rpc.model import Rpc

    assert REFINE_METHODS == list(METHODS)
    assert methods_for("rpc") == ["shift", "affine"]
    model = open_model(model=zy3 / "scene.json")
    g = read_gcps(zy3 / "gcps.csv", model.lines, model.samples)
    with pytest.raises(RefineError, match="'shift' applies to models of kind 'rpc', this one "
                                          "is of kind 'rigorous'"):
        refine(model, g, "shift")
    rpc = Rpc(np.r_[0, 0, -1.0, np.zeros(17)], np.r_[1.0, np.zeros(19)],
              np.r_[0, 1.0, np.zeros(18)], np.r_[1.0, np.zeros(19)],
              500.0, 500.0, 44.0, 5.0, 500.0, 500.0, 500.0, 0.05, 0.07, 500.0)
    with pytest.raises(RefineError, match="'qde' applies to models of kind 'rigorous'"):
        refine(rpc, g, "qde")
    with pytest.raises(RefineError, match="unknown refinement method 'lsq'"):
        refine(model, g, "lsq")
    refined, extra = refine(model, g, "los-shift")
    assert refined.kind == model.kind and refined.scene.correction is not None
    assert extra["rejected"] == []


def test_forward_intersection_of_exact_rays(tmp_path):
    from orthorect.model.locate import ground_at_height, image_from_ground
    from orthorect.refine.intersect import forward_intersection
    from orthorect.simulate import SimulationOptions, simulate

    models = []
    for j, sensor in enumerate(("zy3-fore", "zy3-aft")):
        simulate(tmp_path / sensor, SimulationOptions(sensor=sensor, seed=4, lines=400,
                                                      samples=400, n_gcps=0, lon=100.0,
                                                      lat=30.0, render=False, error_seed=j))
        models.append(SensorModel(load(tmp_path / sensor / "truth.json")))
    a, b = models
    p = ground_at_height(a, np.array([150.0, 250.0]), np.array([120.0, 300.0]),
                         np.array([250.0, 1800.0]))
    lb, sb = image_from_ground(b, p)
    assert np.all(np.isfinite(lb))
    la, sa = image_from_ground(a, p)
    q, miss = forward_intersection([a, b], [la, lb], [sa, sb])
    assert np.max(np.linalg.norm(q - p, axis=1)) < 1e-3 and np.max(miss) < 1e-3


def test_experiment_tables_match_the_code(tmp_path):
    """docs/experiments/zy3-los.* are what `bench/experiments.py zy3-los` writes now."""
    import runpy
    from pathlib import Path

    zy3_los = runpy.run_path(str(Path(__file__).parents[1] / "bench" / "experiments.py"))[
        "zy3_los"]

    committed = Path(__file__).parents[1] / "docs" / "experiments" / "zy3-los.json"
    ref = json.loads(committed.read_text())
    now = zy3_los(tmp_path, size=ref["size"], seed=ref["seed"])
    for name, row in ref["scenes"].items():
        for label in ("direct", "corrected"):
            for kind in ("mono", "stereo"):
                for k, v in row[label][kind].items():
                    assert now["scenes"][name][label][kind][k] == pytest.approx(v, rel=1e-6)
        # direct: tens of metres; corrected: at the noise floor
        assert now["scenes"][name]["direct"]["mono"]["plan"] > 10
        assert now["scenes"][name]["corrected"]["mono"]["plan"] < 2.5
    assert (tmp_path / "zy3-los.md").read_text() == committed.with_suffix(".md").read_text()
