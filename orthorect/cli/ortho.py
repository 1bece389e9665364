"""``orthorect ortho``: one image into a map-projected GeoTIFF."""

from __future__ import annotations

import sys

import click

from ..ortho.options import OCCLUSION
from .options import (
    HEIGHT,
    ORTHO_DEFAULTS,
    InputFile,
    OrthoValue,
    ProgressLine,
    check_paths,
    ortho_options,
    ortho_values,
    overwrite_option,
    quiet_option,
    threads_option,
    write_json,
)


@click.command()
@click.argument("image", type=InputFile())
@click.option("--model", "model", default=None, type=InputFile(),
              help="Scene model (orthorect-scene/1 JSON).")
@click.option("--rpc", "rpc", is_flag=False, flag_value="@image", default=None,
              help="Use an RPC: from this file (.RPB, _RPC.TXT, DIMAP/DG XML, .geom, GeoTIFF), "
                   "or from IMAGE itself when no file is named.")
@click.option("--dem", default=None, type=InputFile(),
              help="DEM (ellipsoidal heights unless --geoid, or its CRS says otherwise).")
@click.option("--height", "height", type=HEIGHT, default=None,
              help="Instead of a DEM: one height for the whole scene (m, ellipsoidal unless "
                   "--geoid).")
@click.option("--geoid", type=InputFile(), default=None,
              help="Geoid grid (.gtx or GeoTIFF): the DEM heights are orthometric.")
@click.option("-o", "--out", "out", required=True, type=click.Path(dir_okay=False),
              help="Output GeoTIFF.")
@click.option("--image-offset", type=int, nargs=2, default=None, metavar="LINE SAMPLE",
              help="IMAGE is a crop of the sensor image the model describes, starting at this "
                   "pixel (default: read from a crop's pure-translation geotransform; 0 0 to "
                   "ignore it).")
@ortho_options()
@click.option("--occlusion", default=ORTHO_DEFAULTS["occlusion"], show_default=True,
              type=OrthoValue("occlusion", "[" + "|".join(OCCLUSION) + "]"),
              help="True ortho: output pixels whose ground the DEM hides from the sensor. mask: "
                   "flagged in the dataset mask (alpha band if any), values kept; nodata: also "
                   "written as nodata. Off by default: the pass costs up to one more ortho on a "
                   "city DSM, and a DEM without buildings hides nothing but steep slopes seen "
                   "off nadir (docs/true-ortho.md).")
@click.option("--occlusion-mask", type=click.Path(dir_okay=False), default=None,
              metavar="FILE",
              help="Also write the hidden-area mask: uint8 GeoTIFF on the output grid, 0 "
                   "visible, 1 hidden, 255 outside the image or without DEM height (runs the "
                   "pass even with --occlusion off).")
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="Write the run report (JSON) here.")
@click.option("--stac", type=click.Path(dir_okay=False), default=None,
              help="Write a STAC Item (JSON) of the ortho here: footprint of the valid "
                   "pixels, datetime, projection, asset, provenance, grid error.")
@click.option("--datetime", "when", default=None, metavar="ISO",
              help="--stac: the acquisition time, for models that have none (an RPC).")
@click.option("--refine-report", "refine_report", default=None, type=InputFile(),
              metavar="JSON",
              help="--stac: the report of the refine run that made MODEL; its check points' "
                   "RMSE goes into the Item.")
@click.option("--quicklook", type=click.Path(dir_okay=False), default=None, metavar="PNG",
              help="Also write a quicklook of the ortho (PNG, at most 1024 px a side).")
@click.option("--max-output-mpx", default=ORTHO_DEFAULTS["max-output-mpx"], show_default=True,
              type=OrthoValue("max-output-mpx", "FLOAT"),
              help="Refuse an output of more megapixels than this (a typo in --res).")
@overwrite_option
@threads_option()
@quiet_option()
def ortho(image, model, rpc, dem, height, geoid, out, image_offset, occlusion, occlusion_mask,
          report, stac, when, refine_report, quicklook, max_output_mpx, overwrite, quiet,
          **values) -> None:
    """Orthorectify IMAGE with its rigorous MODEL onto DEM into a map-projected GeoTIFF.

    \b
    orthorect ortho image.tif --model truth.json --dem dem.tif --out ortho.tif
    orthorect ortho image.tif --model scene.json --dem srtm.tif --geoid egm96_15.gtx \\
        --out ortho.tif --crs EPSG:32631 --res 2 --resampling bicubic --co COMPRESS=DEFLATE
    orthorect ortho image.tif --rpc --dem srtm.tif -r near --tr 0.5 0.5 -ot Byte -o o.tif
    """
    from ..open_model import open_model
    from ..ortho import OrthoOptions, orthorectify

    if (model is None) == (rpc is None):
        raise click.UsageError("give exactly one of --model MODEL and --rpc [RPCFILE]")
    # the ortho options by their manifest names (one mapping for ortho and batch), each held
    # to its rule before any work (ortho/options.py)
    opts = OrthoOptions.from_mapping({**ortho_values(values), "quiet": quiet,
                                      "max-output-mpx": max_output_mpx,
                                      "occlusion": occlusion,
                                      "occlusion-mask": occlusion_mask})
    if (dem is None) == (height is None):
        raise click.UsageError("give exactly one of --dem DEM and --height H")
    if height is not None and opts.dem_fill is not None:  # a flat surface has no holes, no ends
        raise click.UsageError("--dem-fill fills a DEM's holes and ends; --height H has none")
    if (when or refine_report) and stac is None:
        raise click.UsageError("--datetime and --refine-report are the STAC Item's: they go "
                               "with --stac FILE")
    if when is not None:
        from ..stac import parse_time

        if parse_time(when) is None:
            raise click.UsageError(f"--datetime {when!r}: not an ISO-8601 time "
                                   "(2013-08-05T10:42:19Z)")
    accuracy = None
    if refine_report is not None:
        from ..stac import refine_accuracy

        accuracy = refine_accuracy(refine_report)
    check_paths({"--out": out, "--report": report, "--occlusion-mask": occlusion_mask,
                 "--stac": stac, "--quicklook": quicklook},
                {"IMAGE": image, "--model": model, "--rpc": None if rpc == "@image" else rpc,
                 "--dem": dem, "--geoid": geoid, "--refine-report": refine_report}, overwrite)
    from ..engine.device import prefetch_engine
    from ..io.image import read_image_info
    from ..open_model import model_for_image

    prefetch_engine(opts.device)  # the OpenCL context and program, while the inputs are read
    geomodel = open_model(model=model, rpc=rpc, image=image)
    info = read_image_info(image)  # once: the crop's offset and size, --height, the bands
    geomodel = model_for_image(geomodel, image, from_image=rpc == "@image",
                               offset=tuple(image_offset) if image_offset else None,
                               say=(lambda s: None) if quiet else
                               (lambda s: click.echo(s, err=True)), info=info)
    bar = ProgressLine("ortho", "tiles", enabled=not quiet and sys.stderr.isatty())
    bar.stage("planning")  # the model's device twin, the DEM, the output grid

    def progress(done: int, total: int) -> None:
        if bar.stage_name != "tiles":
            bar.stage("tiles", total=total)
        bar.update(done, total)
        if done == total:  # the last tiles written, then the overviews of a COG
            bar.stage("overviews" if opts.cog else "writing")

    surface, geoid_given = dem, geoid
    if height is not None:
        from ..ortho.plan import flat_dem

        surface = flat_dem(geomodel.for_image(*info.size), height, geoid)
        geoid = None
    try:
        rep = orthorectify(image, geomodel, surface, out, opts, geoid=geoid,
                           progress=progress, info=info)
    finally:
        bar.close()
    if report:
        write_json(report, rep)
    if stac:
        from ..stac import ortho_item, write_item

        write_item(ortho_item(out, rep, geomodel, stac, image=image, geoid=geoid_given,
                              when=when, accuracy=accuracy, image_tags=info.tags), stac)
    if quicklook:
        from ..plots import quicklook as draw

        draw(out, quicklook)
    if not quiet:
        err = rep["grid_error_max_px"]
        click.echo(f"{out}: {rep['width']} x {rep['height']} px at {rep['res']:g} "
                   f"({rep['crs']}), {rep['tiles']} tiles, {rep['seconds']:.2f} s, "
                   f"{rep['mpx_per_s']:.2f} Mpx/s" + (f", grid error max {err:.4f} px"
                                                        if err is not None else "")
                   + (f", hidden {100 * rep['hidden_fraction']:.2f} %"
                      if "hidden_fraction" in rep else ""))
