"""``orthorect refine``: read, fit, write the refined model and the before/after report."""

from __future__ import annotations

import json
from pathlib import Path

from ..dem import Grid
from ..gcps import read_gcps
from ..io.raster import atomic_path
from ..model.sensor import SensorModel
from ..scene import load, save
from .report import markdown_table, point_report, residual_plot


def fit(scene, gcps, method: str, robust: bool = False):
    """(refined scene, extra report fields) for any refine method."""
    if method.startswith("los"):
        from .los import fit_los

        f = fit_los(scene, gcps, method, robust=robust)
        return f.scene, {"rejected": f.rejected, "psi_x": f.psi_x.tolist(),
                         "psi_y": f.psi_y.tolist()}
    from .qde import fit_qde, to_scene

    if robust:
        raise ValueError("--robust is implemented for the LOS methods only")
    res = fit_qde(scene, gcps, method=method)
    if not res.converged:
        from .los import RefineError

        raise RefineError(f"{gcps.source}: {method} did not converge (不收敛) after "
                          f"{res.iterations} iterations")
    return to_scene(res, scene), {"iterations": res.iterations}


def run_refine(model_path: str, gcps_path: str, method: str, out: str,
               report: str | None = None, plot: str | None = None, geoid: str | None = None,
               robust: bool = False) -> dict:
    scene = load(model_path)
    g = read_gcps(gcps_path, scene.lines, scene.samples,
                  geoid=Grid.open(geoid) if geoid else None)
    before = SensorModel(scene)
    refined, extra = fit(scene, g, method, robust)
    after = SensorModel(refined)
    rep = {
        "model": str(model_path), "gcps": str(gcps_path), "method": method, **extra,
        "before": {"control": point_report(before, g.control),
                   "check": point_report(before, g.check)},
        "after": {"control": point_report(after, g.control),
                  "check": point_report(after, g.check)},
    }
    save(refined, out)
    if report:
        with atomic_path(report) as tmp:
            tmp.write_text(json.dumps(rep, indent=1) + "\n", encoding="utf-8")
        md = Path(report).with_suffix(".md")
        text = (f"# {method} on {model_path}\n\n"
                + markdown_table("check points, before", rep["before"]["check"]) + "\n"
                + markdown_table("check points, after", rep["after"]["check"]) + "\n"
                + markdown_table("control points, after", rep["after"]["control"]))
        with atomic_path(md) as tmp:
            tmp.write_text(text, encoding="utf-8")
    if plot:
        residual_plot(plot, after, g, f"{method}: residuals after refinement")
    return rep


def run_rpc_bias(rpc_path: str, gcps_path: str, method: str, out: str,
                 report: str | None = None, geoid: str | None = None) -> dict:
    """RPC bias compensation (Grodecki & Dial) and its before/after image statistics."""
    import numpy as np

    from ..rpc.bias import fit_bias
    from ..rpc.read import read_rpc, write_rpb, write_rpc_json, write_rpc_txt

    rpc = read_rpc(rpc_path)
    g = read_gcps(gcps_path, geoid=Grid.open(geoid) if geoid else None)
    fixed = fit_bias(rpc, g, method)

    def rmse(m, s):
        if len(s) == 0:
            return float("nan")
        pl, ps = m.project(s.lon, s.lat, s.height)
        return float(np.sqrt(np.mean((pl - s.line) ** 2 + (ps - s.sample) ** 2)))

    rep = {"rpc": str(rpc_path), "method": method, "bias": fixed.bias.tolist(),
           "control": {"n": len(g.control), "rmse_px": rmse(fixed, g.control)},
           "check": {"n": len(g.check)}, "check_before_px": rmse(rpc, g.check),
           "check_after_px": rmse(fixed, g.check)}
    low = str(out).lower()
    if low.endswith(".rpb"):
        write_rpb(fixed, out)
    elif low.endswith("_rpc.txt"):
        write_rpc_txt(fixed, out)
    else:
        write_rpc_json(fixed, out)
    if report:
        with atomic_path(report) as tmp:
            tmp.write_text(json.dumps(rep, indent=1) + "\n", encoding="utf-8")
    return rep
