"""``orthorect ortho``: one image into a map-projected GeoTIFF."""

from __future__ import annotations

import sys

import click

from .options import (
    HEIGHT,
    ProgressLine,
    check_paths,
    limit_option,
    ortho_options,
    overwrite_option,
    parse_co,
    write_json,
)


def _size(image: str) -> tuple[int, int]:
    import rasterio
    import rasterio.errors

    from ..errors import UsageError

    try:
        with rasterio.open(image) as ds:
            return ds.height, ds.width
    except rasterio.errors.RasterioIOError as exc:
        raise UsageError(f"IMAGE {image}: not a raster GDAL can read ({exc})") from None


@click.command()
@click.argument("image", type=click.Path(exists=True, dir_okay=False))
@click.option("--model", "model", default=None, type=click.Path(exists=True, dir_okay=False),
              help="Scene model (orthorect-scene/1 JSON).")
@click.option("--rpc", "rpc", is_flag=False, flag_value="@image", default=None,
              help="Use an RPC: from this file (.RPB, _RPC.TXT, DIMAP/DG XML, .geom, GeoTIFF), "
                   "or from IMAGE itself when no file is named.")
@click.option("--dem", default=None, type=click.Path(exists=True, dir_okay=False),
              help="DEM (ellipsoidal heights unless --geoid, or its CRS says otherwise).")
@click.option("--height", "height", type=HEIGHT, default=None,
              help="Instead of a DEM: one height for the whole scene (m, ellipsoidal unless "
                   "--geoid).")
@click.option("--geoid", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Geoid grid (.gtx or GeoTIFF): the DEM heights are orthometric.")
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False),
              help="Output GeoTIFF.")
@click.option("--image-offset", type=int, nargs=2, default=None, metavar="LINE SAMPLE",
              help="IMAGE is a crop of the sensor image the model describes, starting at this "
                   "pixel (default: read from a crop's pure-translation geotransform; 0 0 to "
                   "ignore it).")
@ortho_options()
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="Write the run report (JSON) here.")
@limit_option("--max-output-mpx", 20000.0,
              "Refuse an output of more megapixels than this (a typo in --res).")
@overwrite_option
@click.option("--quiet", is_flag=True, help="No progress bar, no summary.")
def ortho(image, model, rpc, dem, height, geoid, out, image_offset, crs, res, bounds,
          resampling, mode, tolerance, nodata, co, cog, tile, dem_resampling, device, report,
          max_output_mpx, overwrite, quiet) -> None:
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
    if (dem is None) == (height is None):
        raise click.UsageError("give exactly one of --dem DEM and --height H")
    check_paths({"--out": out, "--report": report},
                {"IMAGE": image, "--model": model, "--rpc": None if rpc == "@image" else rpc,
                 "--dem": dem, "--geoid": geoid}, overwrite)
    from ..open_model import model_for_image

    geomodel = model_for_image(open_model(model=model, rpc=rpc, image=image), image,
                               from_image=rpc == "@image",
                               offset=tuple(image_offset) if image_offset else None,
                               say=lambda s: click.echo(s, err=True))
    opts = OrthoOptions.from_mapping({
        "crs": crs, "res": res, "bounds": bounds, "resampling": resampling, "mode": mode,
        "tolerance": tolerance, "nodata": nodata, "co": parse_co(co), "cog": cog,
        "tile": tile, "dem-resampling": dem_resampling, "device": device, "quiet": quiet,
        "max-output-mpx": max_output_mpx})
    bar = ProgressLine("ortho", "tiles", enabled=not quiet and sys.stderr.isatty())

    def progress(done: int, total: int) -> None:
        bar.update(done, total)

    surface = dem
    if height is not None:
        from ..ortho.plan import flat_dem

        surface = flat_dem(geomodel.for_image(*_size(image)), height, geoid)
        geoid = None
    rep = orthorectify(image, geomodel, surface, out, opts, geoid=geoid, progress=progress)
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
