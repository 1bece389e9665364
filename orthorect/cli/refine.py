"""``orthorect refine``: a model fitted to ground control points."""

from __future__ import annotations

import click

REFINE_METHODS = ["los-affine", "los-shift", "qde", "qde-ls", "qde-ridge", "qde-ym", "shift",
                  "affine"]


@click.command()
@click.argument("model", type=click.Path(exists=True, dir_okay=False))
@click.option("--gcps", "gcps_path", required=True, type=click.Path(exists=True, dir_okay=False),
              help="GCP CSV: id,line,sample,lon,lat,height[,role].")
@click.option("--method", default="los-affine", show_default=True,
              type=click.Choice(REFINE_METHODS))
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False),
              help="Refined scene model (orthorect-scene/1).")
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="Accuracy report (JSON; a Markdown twin is written beside it).")
@click.option("--plot", type=click.Path(dir_okay=False), default=None,
              help="Residual vectors after refinement (PNG).")
@click.option("--geoid", type=click.Path(exists=True, dir_okay=False), default=None,
              help="GCP heights are orthometric: convert them with this geoid grid.")
@click.option("--robust", is_flag=True, help="Reject outliers (RANSAC) and name them.")
@click.option("--rpc", "use_rpc", is_flag=True,
              help="MODEL is an RPC: image-space bias compensation, --method shift|affine; "
                   "--out .RPB/_RPC.TXT (shift) or .json (either).")
def refine(model, gcps_path, method, out, report, plot, geoid, robust, use_rpc) -> None:
    """Refine MODEL from ground control points (seed 000 LOS correction, seed 001 QDE,
    Grodecki & Dial RPC bias compensation)."""
    from ..refine.run import run_refine

    if use_rpc or method in ("shift", "affine"):
        if not (use_rpc and method in ("shift", "affine")):
            raise click.UsageError("RPC bias compensation is --rpc with --method shift|affine")
        from ..refine.run import run_rpc_bias

        rep = run_rpc_bias(model, gcps_path, method, out, report=report, geoid=geoid)
        click.echo(f"RPC {method}: check points ({rep['check']['n']}) image RMSE "
                   f"{rep['check_before_px']:.3f} px -> {rep['check_after_px']:.3f} px; control "
                   f"{rep['control']['n']} -> {out}")
        return

    rep = run_refine(model, gcps_path, method, out, report=report, plot=plot, geoid=geoid,
                     robust=robust)
    b, a = rep["before"]["check"], rep["after"]["check"]
    if b.get("n"):
        click.echo(f"{method}: check points ({b['n']}) planimetric RMSE "
                   f"{b['planimetric_rmse_m']:.3f} m -> {a['planimetric_rmse_m']:.3f} m, image "
                   f"{b['image_rmse_px']:.3f} px -> {a['image_rmse_px']:.3f} px")
    c = rep["after"]["control"]
    click.echo(f"{method}: control points ({c['n']}) image RMSE {c['image_rmse_px']:.3f} px"
               + (f"; rejected {', '.join(r['id'] for r in rep['rejected'])}"
                  if rep.get("rejected") else ""))
