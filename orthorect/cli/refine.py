"""``orthorect refine``: a model fitted to ground control points."""

from __future__ import annotations

import click

from ..refine.methods import METHODS, methods_for, robust_refused
from .options import InputFile, check_paths, overwrite_option

REFINE_METHODS = list(METHODS)
RPC_METHODS = methods_for("rpc")


def _save_rpc(rpc, out: str) -> None:
    """``.RPB`` or ``_RPC.TXT`` by the name (a shift only), orthorect's RPC JSON otherwise."""
    from ..rpc.read import write_rpb, write_rpc_json, write_rpc_txt

    low = str(out).lower()
    if low.endswith(".rpb"):
        write_rpb(rpc, out)
    elif low.endswith("_rpc.txt"):
        write_rpc_txt(rpc, out)
    else:
        write_rpc_json(rpc, out)


@click.command()
@click.argument("model", type=InputFile())
@click.option("--gcps", "gcps_path", required=True, type=InputFile(),
              help="GCPs: a CSV id,line,sample,lon,lat,height[,role], GeoJSON points (line/"
                   "sample or Orthority's ji properties), or a raster with GDAL GCPs.")
@click.option("--method", default="los-affine", show_default=True,
              type=click.Choice(REFINE_METHODS))
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False),
              help="Refined scene model (orthorect-scene/1).")
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="Accuracy report (JSON; a Markdown twin is written beside it).")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="Image residual vectors before and after refinement, with a 1 px key (PNG).")
@click.option("--geoid", type=InputFile(), default=None,
              help="GCP heights are orthometric: convert them with this geoid grid.")
@click.option("--robust", is_flag=True, help="Reject outliers (RANSAC) and name them.")
@click.option("--rpc", "use_rpc", is_flag=True,
              help="MODEL is an RPC: image-space bias compensation, --method shift|affine; "
                   "--out .RPB/_RPC.TXT (shift) or .json (either).")
@overwrite_option
def refine(model, gcps_path, method, out, report, plot, geoid, robust, use_rpc,
           overwrite) -> None:
    """Refine MODEL from ground control points: the line-of-sight correction of Yan, Jiang &
    Wang (2013; los-affine, los-shift), the quaternion-differential-equation exterior
    orientation of Gong, Jiang, Jiang et al. (2012; qde and its baselines), Grodecki & Dial's
    RPC bias compensation (--rpc; shift, affine)."""
    from ..dem import Grid
    from ..gcps import read_gcps
    from ..open_model import open_model
    from ..plots import residual_panels
    from ..refine.run import run_refine, write_report
    from ..scene import save

    if use_rpc or method in RPC_METHODS:
        if not (use_rpc and method in RPC_METHODS):
            raise click.UsageError("RPC bias compensation is --rpc with --method "
                                   + "|".join(RPC_METHODS))
    if robust and not METHODS[method].robust:
        from ..errors import UsageError

        raise UsageError(robust_refused(method))
    md = str(report)[:-5] + ".md" if report and str(report).endswith(".json") else None
    check_paths({"--out": out, "--report": report, "--report (Markdown)": md, "--plot": plot},
                {"MODEL": model, "--gcps": gcps_path, "--geoid": geoid}, overwrite)
    grid = Grid.open(geoid) if geoid else None
    if use_rpc:
        rpc = open_model(rpc=model)
        g = read_gcps(gcps_path, geoid=grid)
        fixed, rep = run_refine(rpc, g, method, robust=robust, names=(model, gcps_path))
        _save_rpc(fixed, out)
        if report:
            write_report(rep, report)
        if plot:
            residual_panels(plot, rpc, fixed, g, f"RPC {method}: image residuals")
        check = (f"check points ({rep['check']['n']}) image RMSE {rep['check_before_px']:.3f} "
                 f"px -> {rep['check_after_px']:.3f} px" if rep["check"]["n"] else
                 "no check points (role=check) to measure it")
        click.echo(f"RPC {method}: {check}; control {rep['control']['n']}, image RMSE "
                   f"{rep['control']['rmse_px']:.3f} px -> {out}")
        return

    scene_model = open_model(model=model)
    g = read_gcps(gcps_path, scene_model.lines, scene_model.samples, geoid=grid)
    refined, rep = run_refine(scene_model, g, method, robust=robust, names=(model, gcps_path))
    save(refined.scene, out)
    if report:
        write_report(rep, report)
    if plot:
        residual_panels(plot, scene_model, refined, g, f"{method}: image residuals")
    b, a = rep["before"]["check"], rep["after"]["check"]
    if b.get("n"):
        click.echo(f"{method}: check points ({b['n']}) planimetric RMSE "
                   f"{b['planimetric_rmse_m']:.3f} m -> {a['planimetric_rmse_m']:.3f} m, image "
                   f"{b['image_rmse_px']:.3f} px -> {a['image_rmse_px']:.3f} px")
    c = rep["after"]["control"]
    click.echo(f"{method}: control points ({c['n']}) image RMSE {c['image_rmse_px']:.3f} px"
               + (f"; rejected {', '.join(r['id'] for r in rep['rejected'])}"
                  if rep.get("rejected") else ""))
