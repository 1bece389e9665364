"""The papers' experiments on simulated scenes, rerun and written as tables.

Usage: python bench/experiments.py zy3-los|spot5-qde [--out docs/experiments] [--size N]
[--seed S]

* ``zy3-los``: seed 000, ZY-3 scenes 109/110/111, direct location, LOS correction from 3 GCPs.
* ``spot5-qde``: seed 001, a SPOT-5 HRS fore/aft pair, LS / GR / YM / QDE with 6-27 GCPs.

The tables in ``docs/experiments/`` are this script's output (the tests rerun them).

Seed 000 (Yan, Jiang & Wang 2013): three ZY-3 scenes (109 plains with a small town, 110 flat north
and mountainous south, 111 mostly mountains), direct location tens of metres off (table 1), then
the linear LOS correction from 3 control points, the rest as check points (tables 2-3). The
paper's X/Y/Z are ground errors; we report east/north of single-image location at the points'
known heights and east/north/up of the three-line (nadir + fore + aft) forward intersection.
Our scenes are simulated, not the paper's data: what must agree is the kind (tens of metres
before, the noise floor after), not the digits.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orthorect.dem import Dem
from orthorect.earth import ecef_to_geodetic, up_vector
from orthorect.gcps import GcpSet
from orthorect.model.locate import image_from_ground, intersect_dem
from orthorect.model.sensor import SensorModel
from orthorect.refine.intersect import forward_intersection
from orthorect.refine.los import fit_los
from orthorect.refine.qde import fit_qde, to_scene
from orthorect.refine.report import point_report
from orthorect.scene import load
from orthorect.simulate import SimulationOptions, simulate, spread_order

# seed 000 tables 1-3 (metres): RMSE X, Y, Z and planimetric error
PAPER_ZY3 = {
    "110 direct": {"X": 52.948, "Y": 12.602, "Z": 83.597},
    "110 corrected": {"X": 2.348, "Y": 2.276, "Z": 1.264, "plan": 3.270},
    "109 corrected": {"X": 2.153, "Y": 2.066, "Z": 2.200, "plan": 2.984},
    "111 corrected": {"X": 2.471, "Y": 3.044, "Z": 2.600, "plan": 3.921},
}


@dataclass
class SceneSetup:
    name: str
    relief: float
    n_check: int


ZY3_SCENES = [SceneSetup("109", 60.0, 21), SceneSetup("110", 900.0, 14),
              SceneSetup("111", 1600.0, 20)]


def _enu(p: np.ndarray, ref: np.ndarray) -> np.ndarray:
    lon, lat, _ = ecef_to_geodetic(ref)
    lo, la = np.radians(lon), np.radians(lat)
    east = np.stack([-np.sin(lo), np.cos(lo), np.zeros_like(lo)], -1)
    north = np.stack([-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)], -1)
    d = p - ref
    return np.stack([np.sum(d * east, -1), np.sum(d * north, -1),
                     np.sum(d * up_vector(lon, lat), -1)], -1)


def _stats(e: np.ndarray) -> dict:
    r = {ax: float(np.sqrt(np.mean(e[:, i] ** 2))) for i, ax in enumerate("ENU")}
    r["plan"] = float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2)))
    return r


def zy3_los(outdir: str | Path | None = None, size: int = 2048, seed: int = 0,
            image_sigma: float = 0.3, ground_sigma: float = 0.5) -> dict:
    """Run seed 000's experiment; returns the tables (and writes them under ``outdir``)."""
    rng = np.random.default_rng(seed)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for k, setup in enumerate(ZY3_SCENES):
            lon, lat = float(rng.uniform(100, 120)), float(rng.uniform(28, 45))
            views = {}
            for j, sensor in enumerate(("zy3-nadir", "zy3-fore", "zy3-aft")):
                d = Path(tmp) / f"{setup.name}-{sensor}"
                # one epoch, orbit and terrain (seed); each camera its own errors (error_seed)
                simulate(d, SimulationOptions(sensor=sensor, seed=seed * 10 + k, lines=size,
                                              samples=size, n_gcps=0, relief=setup.relief,
                                              lon=lon, lat=lat, render=False,
                                              error_seed=1000 * (j + 1) + seed * 10 + k))
                views[sensor] = d
            nadir_dir = views["zy3-nadir"]
            dem = Dem.open(nadir_dir / "dem.tif")
            truth = {s: SensorModel(load(d / "truth.json")) for s, d in views.items()}
            nominal = {s: SensorModel(load(d / "scene.json")) for s, d in views.items()}
            # true ground points: random nadir pixels on the DEM, seen by all three views
            n_pts = 3 + setup.n_check
            cand = 40 * n_pts
            li = rng.uniform(50, size - 50, cand)
            si = rng.uniform(50, size - 50, cand)
            p = intersect_dem(truth["zy3-nadir"], li, si, dem)
            ok = np.all(np.isfinite(p), axis=1)
            coords = {}
            for s_, m in truth.items():
                ll, ss = image_from_ground(m, np.where(ok[:, None], p, 0.0))
                coords[s_] = np.stack([ll, ss], axis=1)
                ok &= (ll > 10) & (ll < size - 10) & (ss > 10) & (ss < size - 10)
            keep = np.flatnonzero(ok)[:n_pts]
            if keep.size < n_pts:
                raise RuntimeError(f"scene {setup.name}: only {keep.size} points are seen by "
                                   "all three views")
            pts = p[keep]
            img = {s_: coords[s_][keep] for s_ in views}
            noisy = pts + rng.normal(0, ground_sigma, pts.shape)
            lon_g, lat_g, h_g = ecef_to_geodetic(noisy)
            spread = spread_order(img["zy3-nadir"][:, 0], img["zy3-nadir"][:, 1], 3)[:3]
            role = np.array(["check"] * n_pts, dtype=object)
            role[spread] = "control"
            gsets = {}
            for s in views:
                c = img[s] + rng.normal(0, image_sigma, (n_pts, 2))
                gsets[s] = GcpSet(np.array([f"P{i:02d}" for i in range(n_pts)]), c[:, 0],
                                  c[:, 1], lon_g, lat_g, h_g, role.astype(str), f"{setup.name}/{s}")
            corrected = {s: SensorModel(fit_los(nominal[s].scene, gsets[s], "los-affine").scene)
                         for s in views}
            chk = role == "check"
            row = {}
            for label, models in (("direct", nominal), ("corrected", corrected)):
                mono = point_report(models["zy3-nadir"], gsets["zy3-nadir"].check)
                p3, _ = forward_intersection(
                    [models[s] for s in views], [gsets[s].line[chk] for s in views],
                    [gsets[s].sample[chk] for s in views])
                stereo = _stats(_enu(p3, noisy[chk]))
                row[label] = {"mono": {"E": mono["E"]["rmse"], "N": mono["N"]["rmse"],
                                       "plan": mono["planimetric_rmse_m"],
                                       "image_px": mono["image_rmse_px"]},
                              "stereo": stereo}
            row["points"] = {"control": 3, "check": int(chk.sum())}
            results[setup.name] = row
    out = {"experiment": "zy3-los", "size": size, "seed": seed, "image_sigma_px": image_sigma,
           "ground_sigma_m": ground_sigma, "scenes": results, "paper": PAPER_ZY3}
    _write(outdir, "zy3-los", out, zy3_markdown)
    return out


def _write(outdir, name: str, result: dict, markdown) -> None:
    """``<outdir>/<name>.json`` and ``.md`` (nothing when ``outdir`` is None)."""
    if outdir is None:
        return
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    (outdir / f"{name}.json").write_text(json.dumps(result, indent=1) + "\n")
    (outdir / f"{name}.md").write_text(markdown(result))


def zy3_markdown(r: dict) -> str:
    lines = [
        "# Seed 000 on simulated ZY-3 scenes: direct location, then the linear LOS correction",
        "",
        f"`python bench/experiments.py zy3-los` — {r['size']} x {r['size']} px nadir, fore and aft "
        f"views (three-line), image noise {r['image_sigma_px']} px and survey noise "
        f"{r['ground_sigma_m']} m per axis on the points, 3 well-spread control points per "
        "view, the rest check points. Mono: nadir image located at the points' known heights "
        "(E/N). Stereo: nadir + fore + aft forward intersection (E/N/U). RMSE in metres.",
        "",
        "| scene | model | mono E | mono N | mono plan | stereo E | stereo N | stereo U | "
        "stereo plan | paper X / Y / Z (plan) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, row in r["scenes"].items():
        for label in ("direct", "corrected"):
            m, s = row[label]["mono"], row[label]["stereo"]
            p = r["paper"].get(f"{name} {label}")
            ptxt = (f"{p['X']:.2f} / {p['Y']:.2f} / {p['Z']:.2f}"
                    + (f" ({p['plan']:.2f})" if "plan" in p else "")) if p else "—"
            lines.append(f"| {name} | {label} | {m['E']:.2f} | {m['N']:.2f} | {m['plan']:.2f} | "
                         f"{s['E']:.2f} | {s['N']:.2f} | {s['U']:.2f} | {s['plan']:.2f} | "
                         f"{ptxt} |")
    lines += [
        "",
        "What agrees in kind: direct location is tens of metres off (our injected mounting, "
        "attitude bias, look-angle bias and time offset are drawn with seed 000 table 1's "
        "magnitudes), and 3 control points bring it to the measurement noise floor. What differs:",
        "the paper's corrected errors (2-4 m) are larger than ours because its points were "
        "measured on 1:10 000 maps and in the field (metre-level survey and pointing noise), "
        "ours carry "
        f"{r['image_sigma_px']} px / {r['ground_sigma_m']} m; and its scenes are 24k x 24k px, "
        "over which the linear terms of the correction matter more than over our simulated "
        "extents. The paper gives X/Y/Z without saying how Z was measured; our U column is "
        "from the three-line intersection.",
        "",
    ]
    return "\n".join(lines)


# seed 001 table 2, check points (m): planimetric / Z RMSE, None = 不收敛 (did not converge)
PAPER_SPOT5_CHECK = {
    6: {"qde-ls": None, "qde-ridge": None, "qde-ym": "-", "qde": (21.251, 14.249)},
    7: {"qde-ls": None, "qde-ridge": (18.173, 14.594), "qde-ym": (19.551, 12.116),
        "qde": (17.445, 11.719)},
    13: {"qde-ls": None, "qde-ridge": (10.805, 8.580), "qde-ym": (13.034, 8.244),
         "qde": (10.849, 8.654)},
    20: {"qde-ls": (29.201, 19.873), "qde-ridge": (7.909, 4.966), "qde-ym": (12.036, 8.850),
         "qde": (8.179, 5.159)},
    27: {"qde-ls": "-", "qde-ridge": "-", "qde-ym": "-", "qde": "-"},
}
QDE_METHODS = ("qde-ls", "qde-ridge", "qde-ym", "qde")


def spot5_qde(outdir: str | Path | None = None, size: int | None = None, seed: int = 2,
              image_sigma: float = 0.3, ground_sigma: float = 0.5) -> dict:
    """Seed 001's experiment: a SPOT-5 HRS fore/aft pair, 27 points, 6/7/13/20/27 of them as
    control, LS / GR / YM / QDE, convergence, check-point image RMSE and the ground errors of
    the stereo forward intersection (seed 001 tables 1-2)."""
    lines = size or 2000
    rng = np.random.default_rng(seed)
    views = ("spot5-hrs-fore", "spot5-hrs-aft")
    with tempfile.TemporaryDirectory() as tmp:
        dirs = {}
        for j, sensor in enumerate(views):
            d = Path(tmp) / sensor
            simulate(d, SimulationOptions(sensor=sensor, seed=seed, lines=lines, samples=12000,
                                          n_gcps=0, relief=1500.0, lon=5.3, lat=44.2,
                                          render=False, error_seed=100 + j))
            dirs[sensor] = d
        dem = Dem.open(dirs[views[0]] / "dem.tif")
        truth = {s: SensorModel(load(d / "truth.json")) for s, d in dirs.items()}
        nominal = {s: load(d / "scene.json") for s, d in dirs.items()}
        n_pts = 27
        cand = 60 * n_pts
        li = rng.uniform(20, lines - 20, cand)
        si = rng.uniform(200, 11800, cand)
        p = intersect_dem(truth[views[0]], li, si, dem)
        ok = np.all(np.isfinite(p), axis=1)
        coords = {}
        for s, m in truth.items():
            ll, ss = image_from_ground(m, np.where(ok[:, None], p, 0.0))
            coords[s] = np.stack([ll, ss], axis=1)
            ok &= (ll > 10) & (ll < lines - 10) & (ss > 10) & (ss < 11990)
        keep = np.flatnonzero(ok)
        if keep.size < n_pts:
            raise RuntimeError(f"only {keep.size} points are seen by both views")
        order = keep[spread_order(coords[views[0]][keep, 0], coords[views[0]][keep, 1],
                                  n_pts)][:n_pts]
        pts = p[order]
        noisy = pts + rng.normal(0, ground_sigma, pts.shape)
        lon_g, lat_g, h_g = ecef_to_geodetic(noisy)
        obs = {s: coords[s][order] + rng.normal(0, image_sigma, (n_pts, 2)) for s in views}
        true_img = {s: coords[s][order] for s in views}
        ids = np.array([f"P{i:02d}" for i in range(n_pts)])
        # the 27 points in the order that spreads the first n best: control = first n
        rows = {}
        for n in (6, 7, 13, 20, 27):
            role = np.array(["control"] * n + ["check"] * (n_pts - n))
            rows[n] = {}
            for method in QDE_METHODS:
                fits, entry = {}, {"converged": True}
                for s in views:
                    g = GcpSet(ids, obs[s][:, 0], obs[s][:, 1], lon_g, lat_g, h_g, role, s)
                    try:
                        res = fit_qde(nominal[s], g, method)
                    except Exception as exc:  # noqa: BLE001 - too few points for YM: a cell
                        entry = {"converged": False, "message": str(exc).split("\n")[0]}
                        break
                    if not res.converged:
                        entry = {"converged": False, "message": res.message}
                        break
                    fits[s] = (res, SensorModel(to_scene(res, nominal[s])))
                    entry.setdefault("iterations", {})[s] = res.iterations
                if entry["converged"]:
                    chk = role == "check"
                    img = []
                    for s in views:
                        if chk.any():
                            pl, ps = image_from_ground(fits[s][1], pts[chk])
                            img.append(np.hypot(pl - true_img[s][chk, 0],
                                                ps - true_img[s][chk, 1]))
                    p3, _ = forward_intersection([fits[s][1] for s in views],
                                                 [obs[s][:, 0] for s in views],
                                                 [obs[s][:, 1] for s in views])
                    e = _enu(p3, noisy)
                    entry["control"] = _stats(e[~chk])
                    entry["check"] = _stats(e[chk]) if chk.any() else None
                    entry["check_image_rmse_px"] = (float(np.sqrt(np.mean(np.concatenate(
                        img) ** 2))) if img else None)
                rows[n][method] = entry
    out = {"experiment": "spot5-qde", "lines": lines, "samples": 12000, "seed": seed,
           "image_sigma_px": image_sigma, "ground_sigma_m": ground_sigma, "rows": rows,
           "paper_check_plan_z": {str(k): v for k, v in PAPER_SPOT5_CHECK.items()}}
    out = json.loads(json.dumps(out))
    _write(outdir, "spot5-qde", out, spot5_markdown)
    return out


def spot5_markdown(r: dict) -> str:
    names = {"qde-ls": "LS", "qde-ridge": "GR", "qde-ym": "YM", "qde": "QDE"}
    lines = [
        "# Seed 001 on a simulated SPOT-5 HRS stereo pair: LS, GR, YM and QDE",
        "",
        f"`python bench/experiments.py spot5-qde` — fore and aft views, {r['lines']} lines x "
        f"{r['samples']} samples each (~{r['lines'] * 0.00075:.1f} s), 1500 m relief, 27 points "
        f"with {r['image_sigma_px']} px image and {r['ground_sigma_m']} m survey noise; n of "
        "them (spread over the image) are control points, the other 27 - n check points. Per "
        "view: exterior orientation from the control points only (no attitude/ephemeris data "
        "used). Ground errors: stereo forward intersection, RMSE in metres; image: check points "
        "against their true projection, px. 不收敛 = did not converge.",
        "",
        "| n | method | converged | iterations (fore/aft) | check image px | check plan m | "
        "check U m | control plan m | paper check plan / Z m |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for n, row in r["rows"].items():
        for m, e in row.items():
            paper = r["paper_check_plan_z"][str(n)][m]
            ptxt = ("不收敛" if paper is None else paper if isinstance(paper, str)
                    else f"{paper[0]:.2f} / {paper[1]:.2f}")
            if not e["converged"]:
                lines.append(f"| {n} | {names[m]} | 不收敛 | — | — | — | — | — | {ptxt} |")
                continue
            it = "/".join(str(v) for v in e["iterations"].values())
            ck = e["check"]
            img = e["check_image_rmse_px"]
            img_t = "—" if img is None else f"{img:.3f}"
            plan_t = "—" if ck is None else f"{ck['plan']:.2f}"
            up_t = "—" if ck is None else f"{ck['U']:.2f}"
            lines.append(f"| {n} | {names[m]} | yes | {it} | {img_t} | {plan_t} | {up_t} | "
                         f"{e['control']['plan']:.2f} | {ptxt} |")
    lines += [
        "",
        "What agrees in kind with the paper: plain least squares is the fragile one (it fails "
        "where the problem has no redundancy and is the least accurate elsewhere), QDE "
        "converges with 6 points, and the check-point errors fall as control points are added "
        "and then level off. What differs: the paper's errors are metres to tens of metres "
        "because its 27 points were measured by hand in a stereo viewer on real SPOT-5 HRS "
        "images (its own explanation of its residuals' systematic part), ours carry sub-pixel "
        "noise; our strip is short (the position-linear-in-time model has an along-track floor "
        "of ~0.0115 px x D^2 for a strip of D seconds, measured: 0.23 line at 3 s, 2 lines at "
        "9 s), and YM equals LS here because the quaternion's length drops out of the image "
        "coordinates, so its unit-norm condition only removes a null direction.",
        "",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description="Re-run a paper's experiment on simulated scenes "
                                 "and write its tables.")
    ap.add_argument("name", choices=["zy3-los", "spot5-qde"])
    ap.add_argument("--out", default="docs/experiments",
                    help="folder for the JSON and Markdown tables (default: docs/experiments)")
    ap.add_argument("--size", type=int, default=None,
                    help="image size (px) of the simulated scenes")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")
    if args.name == "zy3-los":
        md = zy3_markdown(zy3_los(args.out, size=args.size or 2048, seed=args.seed))
    else:
        md = spot5_markdown(spot5_qde(args.out, size=args.size, seed=args.seed))
    print(md)
    print(f"tables written to {args.out}/{args.name}.json and {args.out}/{args.name}.md")


if __name__ == "__main__":
    main()
