"""Seed 001: QDE exterior orientation from GCPs alone, its baselines, and its scene model.

Scenes are SPOT-5 HRS-like (focal plane f = 0.58 m, 6.5 µm, ±20° along track, 822 km) with the
full 12000-detector swath. The strips are short (1000-2000 lines, 0.76-1.5 s) because the
12-unknown model has a floor that grows with the square of the duration (measured below:
position linear in time ≈ 0.1 line·s⁻² × T², T the half duration, ~2 lines RMS over a 9 s
scene; the simulator's attitude wobble adds more), and the accuracy bounds here are sub-pixel.
Check-point errors are measured against the truth model's projection of the same ground
coordinates (the model error); the noisy check observations themselves carry σ = 0.3 px a
coordinate, 0.42 px 2-D, so ~0.45 px is the least an "observed − fitted" RMSE can show.
"""

from __future__ import annotations

import numpy as np
import pytest

from orthorect.earth import ecef_to_geodetic
from orthorect.gcps import GcpError, GcpSet, read_gcps
from orthorect.geometry import matrix_quaternion, qmul, rotation_matrix, rotation_vector
from orthorect.model.locate import ground_at_height, image_from_ground
from orthorect.model.los import quaternion_matrix
from orthorect.model.sensor import SensorModel
from orthorect.refine import qde as Q
from orthorect.refine.baselines import ridge_parameters
from orthorect.scene import Attitude, Interpolation, load, save

SENSOR = "spot5-hrs-fore"
SEED = 2
SAMPLES = 12000
COUNTS = (6, 7, 13, 20, 27)


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------


def spread_control(g: GcpSet, k: int, lines: int, samples: int) -> GcpSet:
    """Make ``k`` well-spread points control, the rest check: greedy farthest-point selection
    in normalised image coordinates from the point nearest the first corner."""
    x = np.stack([g.line / (lines - 1), g.sample / (samples - 1)], axis=1)
    chosen = [int(np.argmin(np.sum(x**2, axis=1)))]
    d = np.linalg.norm(x - x[chosen[0]], axis=1)
    while len(chosen) < k:
        i = int(np.argmax(d))
        chosen.append(i)
        d = np.minimum(d, np.linalg.norm(x - x[i], axis=1))
    role = np.full(len(g), "check", dtype=object)
    role[chosen] = "control"
    return GcpSet(g.ids, g.line, g.sample, g.lon, g.lat, g.height, role.astype(str), g.source)


def truth_error(result: Q.QdeResult, truth: SensorModel, g: GcpSet) -> np.ndarray:
    """Fitted − truth image coordinates (px, (n, 2)) of the points' ground coordinates."""
    tl, ts = image_from_ground(truth, g.xyz)
    pl, ps = result.predict(g.xyz, g.line)
    return np.stack([tl - pl, ts - ps], axis=1)


def synthetic_points(scene, lines: int, nl: int = 15, ns: int = 9, seed: int = 0) -> GcpSet:
    """Exact control points of a scene model: a grid over ``lines`` centred lines, 0-2000 m."""
    model = SensorModel(scene)
    rng = np.random.default_rng(seed)
    c = (scene.lines - 1) / 2.0
    ll, ss = np.meshgrid(np.linspace(c - lines / 2, c + lines / 2, nl),
                         np.linspace(0, scene.samples - 1, ns), indexing="ij")
    ll, ss = ll.ravel(), ss.ravel()
    p = ground_at_height(model, ll, ss, rng.uniform(0.0, 2000.0, ll.size))
    lon, lat, h = ecef_to_geodetic(p)
    ids = np.array([f"S{i:03d}" for i in range(ll.size)])
    return GcpSet(ids, ll, ss, lon, lat, h, np.full(ll.size, "control"))


@pytest.fixture(scope="module")
def noisy(simulated):
    out = simulated(SENSOR, SEED, lines=2000, samples=SAMPLES, n_gcps=40, render=False)
    return load(out / "scene.json"), load(out / "truth.json"), read_gcps(out / "gcps.csv")


@pytest.fixture(scope="module")
def exact(simulated):
    out = simulated(SENSOR, SEED, lines=1000, samples=SAMPLES, n_gcps=40, render=False,
                    gcp_image_sigma=0.0, gcp_ground_sigma=0.0)
    return load(out / "scene.json"), load(out / "truth.json"), read_gcps(out / "gcps.csv")


# ----------------------------------------------------------------------------------------------
# conventions: eqs. 1, 2, 4, 5, 9
# ----------------------------------------------------------------------------------------------


def test_quaternion_conventions():
    rng = np.random.default_rng(5)
    p = rng.normal(size=(20, 4))
    q = rng.normal(size=(20, 4))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    # eq. 1 is the Hamilton product: R(p ⊗ q) = R(p) R(q) with eq. 2's R
    np.testing.assert_allclose(quaternion_matrix(qmul(p, q)),
                               quaternion_matrix(p) @ quaternion_matrix(q), atol=1e-14)
    np.testing.assert_allclose(rotation_matrix(q), quaternion_matrix(q), atol=1e-15)
    # eq. 9 (second, legible form): Δq = ½ (−w·q_v, w1q0 − w2q3 + w3q2, w1q3 + w2q0 − w3q1,
    # −w1q2 + w2q1 + w3q0), then re-normalised
    w = rng.normal(scale=1e-3, size=(20, 3))
    q0, q1, q2, q3 = q.T
    w1, w2, w3 = w.T
    dq = 0.5 * np.stack([-w1 * q1 - w2 * q2 - w3 * q3, w1 * q0 - w2 * q3 + w3 * q2,
                         w1 * q3 + w2 * q0 - w3 * q1, -w1 * q2 + w2 * q1 + w3 * q0], axis=1)
    paper = (q + dq) / np.linalg.norm(q + dq, axis=1, keepdims=True)
    np.testing.assert_allclose(Q.rotation_parameters_quaternion(q, w), paper, atol=1e-15)
    # ... which turns R(q) in the body frame by 2·atan(|w|/2) about w
    big = rng.normal(scale=0.5, size=3)
    r = quaternion_matrix(q[0]).T @ quaternion_matrix(Q.rotation_parameters_quaternion(q[0], big))
    angle = np.arccos((np.trace(r) - 1) / 2)
    assert angle == pytest.approx(2 * np.arctan(np.linalg.norm(big) / 2), abs=1e-12)
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    np.testing.assert_allclose(axis / np.linalg.norm(axis), big / np.linalg.norm(big), atol=1e-12)
    # eq. 4's matrix: dq/dt at τ = 0 of eq. 5
    om = rng.normal(scale=1e-3, size=3)
    ox, oy, oz = om
    m4 = 0.5 * np.array([[0, -ox, -oy, -oz], [ox, 0, oz, -oy], [oy, -oz, 0, ox],
                         [oz, oy, -ox, 0]])
    h = 1e-4
    deriv = (Q.qde_quaternion(q[0], om, h) - Q.qde_quaternion(q[0], om, -h)) / (2 * h)
    np.testing.assert_allclose(deriv, m4 @ q[0], atol=1e-12)


def test_design_matrix_is_the_derivative_of_the_residuals(noisy):
    scene, _, g = noisy
    _, prob, _ = Q.setup(scene, spread_control(g, 13, scene.lines, SAMPLES), "w", False, 6,
                         "qde")
    z = np.random.default_rng(1).normal(scale=5.0, size=12)
    r, tau = prob.residuals(z)
    c = prob.jacobian(z, tau)
    for j in range(12):
        e = np.zeros(12)
        e[j] = 1e-3
        num = -(prob.residuals(z + e)[0] - prob.residuals(z - e)[0]) / 2e-3
        np.testing.assert_allclose(c[:, j], num, atol=2e-6 * np.abs(c).max())


# ----------------------------------------------------------------------------------------------
# accuracy
# ----------------------------------------------------------------------------------------------


def test_noise_free_short_strip_recovers_the_truth(exact):
    """Exact GCPs, 1000 lines (0.76 s): the check points' truth projection to <= 0.05 px."""
    scene, truth, g = exact
    tm = SensorModel(truth)
    out = []
    for k in (13, 20):
        gk = spread_control(g, k, scene.lines, SAMPLES)
        res = Q.fit_qde(scene, gk)
        assert res.converged, res.message
        err = truth_error(res, tm, gk.check)
        rl, rs, r2 = Q.rmse(err)
        out.append(f"{k} GCPs: {res.iterations} it, λ {res.lam:.2g}, control {res.rmse()[2]:.4f}"
                   f" px, check vs truth RMSE line {rl:.4f} sample {rs:.4f} 2-D {r2:.4f} px, "
                   f"max {np.abs(err).max():.4f}")
        assert r2 <= 0.05
    print("\nnoise-free, 1000 lines:\n  " + "\n  ".join(out))


def _smooth_attitude(scene, t_ref: float, span: float = 10.0):
    """The scene with its attitude replaced by an exact QDE path (so only X(t) is non-linear)."""
    model = SensorModel(scene)
    r0 = model.body_rotation(np.array(t_ref))
    ts = np.linspace(-0.5, 0.5, 11)
    rv = rotation_vector(np.einsum("ji,njk->nik", r0, model.body_rotation(ts + t_ref)))
    omega = np.linalg.lstsq(ts[:, None], rv, rcond=None)[0][0]
    tt = np.arange(-span, span + 1e-9, 0.05)
    out = scene.copy()
    out.attitude = Attitude("ITRF", tt + t_ref,
                            Q.qde_quaternion(matrix_quaternion(r0), omega, tt),
                            Interpolation("slerp"))
    return out


def test_floor_of_position_linear_in_time():
    """The model floor vs strip duration, measured on exact points of a SPOT-5 HRS orbit.

    With the attitude made exactly QDE (``smooth``) only the orbit's curvature (7.7 m/s² at
    822 km) is left: the along-track RMS grows as T² (T half the duration). Printed in lines and
    in focal-plane (IFOV) pixels, the paper's y unit (``η`` at the observed line), per D²
    (D the duration) for comparison with the ≈ 0.013 px·s⁻² of the issue. ``as simulated``
    keeps the simulator's attitude wobble (µrad at 0.05-0.4 Hz) too.
    """
    from orthorect.simulate import sensors
    from orthorect.simulate.orbit import make_scene

    scene = make_scene(sensors.get(SENSOR), np.random.default_rng(SEED), 12000, SAMPLES)
    cam = Q.Camera.from_scene(scene)
    smooth = _smooth_attitude(scene, cam.t_ref)
    rows, coef = [], []
    for lines in (1000, 2000, 4000, 8000, 12000):
        dur = lines * scene.line_time.line_period
        cells = []
        for name, sc in (("smooth", smooth), ("as simulated", scene)):
            g = synthetic_points(sc, lines)
            res = Q.fit_qde(sc, g)
            assert res.converged, res.message
            rl, rs, _ = res.rmse()
            d = Q.camera_directions(cam, res.pose, cam.tau(g.line), g.xyz)
            eta = np.sqrt(np.mean(Q.focal_coordinates(cam, d)[0] ** 2))
            cells.append(f"{name}: line {rl:7.4f} sample {rs:6.4f} η {eta:7.4f} px")
            if name == "smooth":
                coef.append((rl / (dur / 2) ** 2, eta / dur**2))
        rows.append(f"{lines:5d} lines {dur:5.2f} s | " + " | ".join(cells)
                    + f" | smooth/T² {coef[-1][0]:.4f} line·s⁻², η/D² {coef[-1][1]:.4f} px·s⁻²")
    print("\nfloor (RMS over exact points) vs duration:\n  " + "\n  ".join(rows))
    c_line = np.array([c[0] for c in coef])
    c_eta = np.array([c[1] for c in coef])
    # quadratic growth: the coefficient is the same at every duration
    assert np.ptp(c_line) < 0.15 * c_line.mean()
    assert 0.05 < c_line.mean() < 0.2
    assert 0.005 < c_eta.mean() < 0.03


def test_noisy_control_points(noisy):
    """σ 0.3 px / 0.5 m, 2000 lines: converges with 6 and 13 points, check RMSE vs truth
    <= 0.6 px (6) and <= 0.4 px (13), not worse with more points. The baselines as seed 001's
    table 1 has them: with 6 points LS and GR do not converge (不收敛) where QDE does; with
    13 or more LS, GR and YM converge and reach the noise (truth RMSE <= 0.3 px, <= 0.2 px with
    20 or more; measured 0.24 / 0.16 / 0.10 px), QDE in fewer iterations (measured 3-4
    against 9-11)."""
    scene, truth, g = noisy
    tm = SensorModel(truth)
    table, qde_rmse, fits = [], {}, {}
    for k in COUNTS:
        gk = spread_control(g, k, scene.lines, SAMPLES)
        row = [f"{k:2d}"]
        for method in Q.METHODS:
            try:
                res = Q.fit_qde(scene, gk, method)
            except GcpError as exc:
                assert method == "qde-ym" and k < 7, exc
                row.append(f"{method}: —")
                continue
            fits[method, k] = (res.converged, res.iterations)
            if not res.converged:
                assert res.message.startswith(Q.NOT_CONVERGED)
                with pytest.raises(Q.QdeError, match="不收敛"):
                    res.predict(gk.check.xyz)
                row.append(f"{method}: 不收敛 ({res.iterations} it)")
                continue
            assert np.all(np.isfinite(res.control_residuals))
            obs = Q.rmse(Q.check_residuals(res, scene, gk.check))[2]
            tru = Q.rmse(truth_error(res, tm, gk.check))[2]
            if method == "qde":
                qde_rmse[k] = tru
            fits[method, k] = (True, res.iterations, tru)
            row.append(f"{method}: {res.iterations:2d} it ctl {res.rmse()[2]:.3f} "
                       f"chk {obs:.3f} true {tru:.3f}")
        table.append(" | ".join(row))
    print("\n2-D RMSE px (ctl: control, chk: check observed − fitted, true: check truth − fitted)"
          "\n  " + "\n  ".join(table))
    assert set(qde_rmse) == set(COUNTS)  # QDE converged every time
    assert qde_rmse[6] <= 0.6
    assert qde_rmse[13] <= 0.4
    margin = 0.05
    assert qde_rmse[13] <= qde_rmse[6] + margin
    assert qde_rmse[20] <= qde_rmse[13] + margin
    assert qde_rmse[27] <= qde_rmse[13] + margin
    # the baselines (seed 001 table 1): not converged with 6 points, converged with 13+
    assert not fits["qde-ls", 6][0] and not fits["qde-ridge", 6][0]
    assert ("qde-ym", 6) not in fits  # 13 unknowns need 7 points (GcpError above)
    for k in (13, 20, 27):
        for method in ("qde-ls", "qde-ridge", "qde-ym"):
            ok, it, tru = fits[method, k]
            assert ok and it <= 30, (method, k, it)
            assert tru <= (0.3 if k == 13 else 0.2), (method, k, tru)
            assert fits["qde", k][1] < it, (method, k)  # QDE converges faster


def test_generalised_ridge_needs_redundancy(noisy):
    scene, _, g = noisy
    res = Q.fit_qde(scene, spread_control(g, 6, scene.lines, SAMPLES), "qde-ridge")
    assert not res.converged and "redundancy" in res.message
    c = np.random.default_rng(0).normal(size=(20, 4))
    v, k, s2 = ridge_parameters(c, c @ np.array([1.0, -2.0, 0.5, 3.0]) + 0.1)
    assert v.shape == (4, 4) and np.all(k > 0) and s2 > 0


def test_check_points_never_enter_the_fit(noisy):
    scene, _, g = noisy
    gk = spread_control(g, 13, scene.lines, SAMPLES)
    for method in Q.METHODS:
        a = Q.fit_qde(scene, gk, method)
        b = Q.fit_qde(scene, gk.control, method)
        assert a.converged == b.converged and a.iterations == b.iterations
        assert np.array_equal(a.parameters, b.parameters), method
        assert np.array_equal(a.control_residuals, b.control_residuals, equal_nan=True)


def test_start_from_nominal_and_paper_start(noisy):
    scene, truth, g = noisy
    gk = spread_control(g, 13, scene.lines, SAMPLES)
    tm = SensorModel(truth)
    nominal = Q.fit_qde(scene, gk, use_nominal=True)
    assert nominal.converged, nominal.message
    assert Q.rmse(truth_error(nominal, tm, gk.check))[2] <= 0.4
    paper = Q.fit_qde(scene, gk, initial="paper")
    assert paper.converged, paper.message
    assert paper.initial.omega.tolist() == [0.0, 0.0, 0.0]
    print(f"\n13 GCPs: from nominal {nominal.iterations} it, "
          f"{Q.rmse(truth_error(nominal, tm, gk.check))[2]:.3f} px; paper start (ω = 0) "
          f"{paper.iterations} it, {Q.rmse(truth_error(paper, tm, gk.check))[2]:.3f} px")
    with pytest.raises(Q.QdeError, match="initial"):
        Q.fit_qde(scene, gk, initial="zero")


# ----------------------------------------------------------------------------------------------
# the scene model of a fit
# ----------------------------------------------------------------------------------------------


def test_to_scene_reproduces_the_fit(noisy, tmp_path):
    scene, _, g = noisy
    gk = spread_control(g, 13, scene.lines, SAMPLES)
    res = Q.fit_qde(scene, gk)
    assert res.converged
    fitted = Q.to_scene(res, scene)
    save(fitted, tmp_path / "fitted.json")
    reread = load(tmp_path / "fitted.json")
    assert reread.extra["qde"]["method"] == "qde"
    assert reread.attitude.frame == "ITRF" and reread.attitude.interpolation.name == "slerp"
    assert reread.ephemeris.interpolation.name == "hermite"
    # control points, the image corners and centre at 0 and 2000 m: orthorect's own inverse
    # location through the written model equals the solver's prediction
    model = SensorModel(reread)
    ll = np.array([0, 0, scene.lines - 1, scene.lines - 1, (scene.lines - 1) / 2])
    ss = np.array([0, SAMPLES - 1, 0, SAMPLES - 1, (SAMPLES - 1) / 2])
    corners = np.concatenate([ground_at_height(model, ll, ss, np.full(5, h)) for h in (0, 2e3)])
    for xyz in (gk.control.xyz, corners):
        pl, ps = res.predict(xyz)
        ol, os_ = image_from_ground(model, xyz)
        assert np.max(np.abs(ol - pl)) < 1e-6 and np.max(np.abs(os_ - ps)) < 1e-6
    # and the control residuals are those of the fitted model
    ol, os_ = image_from_ground(model, gk.control.xyz)
    np.testing.assert_allclose(np.stack([gk.control.line - ol, gk.control.sample - os_], 1),
                               res.control_residuals, atol=1e-6)


# ----------------------------------------------------------------------------------------------
# errors and failures
# ----------------------------------------------------------------------------------------------


def test_too_few_control_points(noisy):
    scene, _, g = noisy
    with pytest.raises(GcpError, match="at least 6 control points"):
        Q.fit_qde(scene, spread_control(g, 5, scene.lines, SAMPLES))
    with pytest.raises(GcpError, match="at least 6 control points"):
        Q.fit_qde(scene, spread_control(g, 5, scene.lines, SAMPLES), "qde-ls")
    with pytest.raises(GcpError, match="qde-ym .*at least 7 control points"):
        Q.fit_qde(scene, spread_control(g, 6, scene.lines, SAMPLES), "qde-ym")
    with pytest.raises(Q.QdeError, match="unknown method"):
        Q.fit_qde(scene, g, "qde-lm")


def test_needs_a_focal_plane_camera(simulated):
    out = simulated("zy3-nadir", 0, lines=64, samples=64, render=False)
    scene = load(out / "scene.json")
    with pytest.raises(Q.QdeError, match="focal_plane"):
        Q.fit_qde(scene, read_gcps(out / "gcps.csv"))


@pytest.mark.parametrize("method", ["qde-ls", "qde-ridge", "qde-ym"])
def test_baselines_out_of_iterations_are_reported(noisy, method):
    """A baseline stopped after one iteration is a result that did not converge (不收敛, the
    iterations named), not an exception and not a fit."""
    from orthorect.refine import baselines as B

    scene, _, g = noisy
    gk = spread_control(g, 13, scene.lines, SAMPLES)
    how = Q.METHODS[method]
    _, prob, init = Q.setup(scene, gk, how.parameters, False, how.min_points, method)
    solve = {"qde-ls": B.solve_least_squares, "qde-ridge": B.solve_generalised_ridge,
             "qde-ym": B.solve_quaternion_condition}[method]
    sol = solve(prob, max_iter=1)
    assert not sol.converged and sol.iterations == 1
    assert sol.message.startswith(Q.NOT_CONVERGED) and "1 iteration" in sol.message
    res = Q.make_result(method, prob, sol, init)
    assert not res.converged and np.all(np.isnan(res.control_residuals))


def test_a_singular_step_is_reported(noisy, monkeypatch):
    """A Gauss-Newton step that cannot be solved (non-finite normal equations) ends the fit as
    not converged, saying why."""
    from orthorect.refine import qde_solvers

    scene, _, g = noisy
    gk = spread_control(g, 13, scene.lines, SAMPLES)
    _, prob, _ = Q.setup(scene, gk, "w", False, 6, "qde")
    monkeypatch.setattr(qde_solvers, "regularised_step", lambda *a: None)
    sol = Q.solve_tikhonov_gcv(prob)
    assert not sol.converged and sol.message == f"{Q.NOT_CONVERGED}: singular normal matrix"


def test_non_convergence_is_reported_not_returned(noisy):
    scene, _, g = noisy
    gk = spread_control(g, 13, scene.lines, SAMPLES)
    _, prob, init = Q.setup(scene, gk, "w", False, 6, "qde")
    res = Q.make_result("qde", prob, Q.solve_tikhonov_gcv(prob, max_iter=2), init)
    assert not res.converged and res.message.startswith(Q.NOT_CONVERGED)
    assert np.all(np.isnan(res.control_residuals))
    with pytest.raises(Q.QdeError, match="不收敛"):
        res.predict(gk.check.xyz)
    with pytest.raises(Q.QdeError, match="不收敛"):
        Q.to_scene(res, scene)
    with pytest.raises(Q.QdeError, match="不收敛"):
        Q.check_residuals(res, scene, gk.check)


def test_spot5_experiment_tables_match_the_code(tmp_path):
    """docs/experiments/spot5-qde.* are what `bench/experiments.py spot5-qde` writes now."""
    import json
    import runpy
    from pathlib import Path

    spot5_qde = runpy.run_path(str(Path(__file__).parents[1] / "bench" / "experiments.py"))[
        "spot5_qde"]

    committed = Path(__file__).parents[1] / "docs" / "experiments" / "spot5-qde.json"
    ref = json.loads(committed.read_text())
    now = spot5_qde(tmp_path, size=ref["lines"], seed=ref["seed"])
    assert (tmp_path / "spot5-qde.md").read_text() == committed.with_suffix(".md").read_text()
    qde = now["rows"]
    # QDE converges with 6 points and reaches sub-pixel check errors; more points do not hurt.
    # (On this seed the simulator's attitude wobble, which q(t) = q0 + ½ ω⊗q0 t cannot follow,
    # keeps 13 points at ~0.57 px: the 0.4 px holds on 10 of 12 seeds, see test_qde.)
    for n in ("6", "7", "13", "20"):
        assert qde[n]["qde"]["converged"]
        assert qde[n]["qde"]["check_image_rmse_px"] < 0.6
    assert qde["20"]["qde"]["check_image_rmse_px"] <= qde["6"]["qde"][
        "check_image_rmse_px"] + 0.05
