"""The papers' experiments on simulated scenes: ``orthorect experiment zy3-los``.

Seed 000 (Yan, Jiang & Wang 2013): three ZY-3 scenes (109 plains with a small town, 110 flat north
and mountainous south, 111 mostly mountains), direct location tens of metres off (table 1), then
the linear LOS correction from 3 control points, the rest as check points (tables 2-3). The
paper's X/Y/Z are ground errors; we report east/north of single-image location at the points'
known heights and east/north/up of the three-line (nadir + fore + aft) forward intersection.
Our scenes are simulated, not the paper's data: what must agree is the kind (tens of metres
before, the noise floor after), not the digits.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..dem import Dem
from ..earth import ecef_to_geodetic, up_vector
from ..model.locate import image_from_ground, intersect_dem
from ..model.sensor import SensorModel
from ..scene import load
from .gcps import GcpSet
from .intersect import forward_intersection
from .los import fit_los
from .report import point_report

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
    from ..simulate import SimulationOptions, simulate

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
            spread = _spread3(img["zy3-nadir"])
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
    if outdir is not None:
        outdir = Path(outdir)
        outdir.mkdir(parents=True, exist_ok=True)
        (outdir / "zy3-los.json").write_text(json.dumps(out, indent=1) + "\n")
        (outdir / "zy3-los.md").write_text(zy3_markdown(out))
    return out


def _spread3(xy: np.ndarray) -> list[int]:
    """The three points of the largest triangle (well-spread control, as the paper's 3 GPS)."""
    best, trio = -1.0, [0, 1, 2]
    n = len(xy)
    for a in range(n):
        for b in range(a + 1, n):
            u = xy[b] - xy[a]
            v = xy[b + 1:] - xy[a]
            if v.size == 0:
                continue
            area = np.abs(u[0] * v[:, 1] - u[1] * v[:, 0])
            c = int(np.argmax(area))
            if area[c] > best:
                best, trio = float(area[c]), [a, b, b + 1 + c]
    return trio


def zy3_markdown(r: dict) -> str:
    lines = [
        "# Seed 000 on simulated ZY-3 scenes: direct location, then the linear LOS correction",
        "",
        f"`orthorect experiment zy3-los` — {r['size']} x {r['size']} px nadir, fore and aft "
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
