"""``orthorect ortho``: one image into a map-projected GeoTIFF."""

from __future__ import annotations

import sys

import click

from .options import (
    ProgressLine,
    check_paths,
    ortho_options,
    overwrite_option,
    parse_co,
    write_json,
)


@click.command()
@click.argument("image", type=click.Path(exists=True, dir_okay=False))
@click.option("--model", "model", default=None, type=click.Path(exists=True, dir_okay=False),
              help="Scene model (orthorect-scene/1 JSON).")
@click.option("--rpc", "rpc", is_flag=False, flag_value="@image", default=None,
              help="Use an RPC: from this file (.RPB, _RPC.TXT, DIMAP/DG XML, .geom, GeoTIFF), "
                   "or from IMAGE itself when no file is named.")
@click.option("--dem", required=True, type=click.Path(exists=True, dir_okay=False),
              help="DEM (ellipsoidal heights unless --geoid).")
@click.option("--geoid", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Geoid grid (.gtx or GeoTIFF): the DEM heights are orthometric.")
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False),
              help="Output GeoTIFF.")
@ortho_options()
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="Write the run report (JSON) here.")
@overwrite_option
@click.option("--quiet", is_flag=True, help="No progress bar, no summary.")
def ortho(image, model, rpc, dem, geoid, out, crs, res, bounds, resampling, mode, tolerance,
          nodata, co, cog, tile, dem_resampling, device, report, overwrite, quiet) -> None:
    """Orthorectify IMAGE with its rigorous MODEL onto DEM into a map-projected GeoTIFF.

    \b
    orthorect ortho image.tif --model truth.json --dem dem.tif --out ortho.tif
    orthorect ortho image.tif --model scene.json --dem srtm.tif --geoid egm96_15.gtx \\
        --out ortho.tif --crs EPSG:32631 --res 2 --resampling bicubic --co COMPRESS=DEFLATE
    """
    from ..open_model import open_model
    from ..ortho import OrthoOptions, orthorectify

    if (model is None) == (rpc is None):
        raise click.UsageError("give exactly one of --model MODEL and --rpc [RPCFILE]")
    check_paths({"--out": out, "--report": report},
                {"IMAGE": image, "--model": model, "--rpc": None if rpc == "@image" else rpc,
                 "--dem": dem, "--geoid": geoid}, overwrite)
    geomodel = open_model(model=model, rpc=rpc, image=image)
    opts = OrthoOptions.from_mapping({
        "crs": crs, "res": res, "bounds": bounds, "resampling": resampling, "mode": mode,
        "tolerance": tolerance, "nodata": nodata, "co": parse_co(co), "cog": cog,
        "tile": tile, "dem-resampling": dem_resampling, "device": device, "quiet": quiet})
    bar = ProgressLine("ortho", "tiles", enabled=not quiet and sys.stderr.isatty())

    def progress(done: int, total: int) -> None:
        bar.update(done, total)

    rep = orthorectify(image, geomodel, dem, out, opts, geoid=geoid, progress=progress)
    if bar.done:
        bar.close()
    if report:
        write_json(report, rep)
    if not quiet:
        err = rep["grid_error_max_px"]
        click.echo(f"{out}: {rep['width']} x {rep['height']} px at {rep['res']:g} "
                   f"({rep['crs']}), {rep['tiles']} tiles, {rep['seconds']:.2f} s, "
                   f"{rep['mpx_per_s']:.2f} Mpx/s" + (f", grid error max {err:.4f} px"
                                                        if err is not None else ""))
