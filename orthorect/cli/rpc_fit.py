"""``orthorect rpc-fit``: an RPC00B fitted to a rigorous model."""

from __future__ import annotations

import sys

import click

from .options import (
    HEIGHT,
    InputFile,
    ProgressLine,
    check_paths,
    limit_option,
    overwrite_option,
    write_json,
)


@click.command("rpc-fit")
@click.argument("model", type=InputFile())
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False),
              help="RPC file: .RPB, _RPC.TXT, or .tif (a copy of --image with RPC tags).")
@click.option("--heights", nargs=2, type=HEIGHT, default=None, metavar="MIN MAX",
              help="Height range (m, ellipsoidal; default: the --dem range, else -100 3000).")
@click.option("--dem", type=InputFile(), default=None)
@click.option("--image", type=InputFile(), default=None,
              help="The raw image, for a GeoTIFF output.")
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="Residuals at the fit grid and an independent check grid (JSON).")
@click.option("--plot", type=click.Path(dir_okay=False), default=None, metavar="PNG",
              help="Map of the fitted RPC's error against MODEL over the image (PNG).")
@limit_option("--max-error", 0.1, "Refuse a fit whose check-grid error exceeds this (px).")
@overwrite_option
def rpc_fit(model, out, heights, dem, image, report, plot, max_error, overwrite) -> None:
    """Fit a terrain-independent RPC00B to the rigorous MODEL."""
    check_paths({"--out": out, "--report": report, "--plot": plot},
                {"MODEL": model, "--dem": dem, "--image": image}, overwrite)
    from ..rpc.fit import fit_rpc

    if heights is None:
        if dem:
            from ..dem import Dem

            d = Dem.open(dem)
            heights = (d.min_height - 50.0, d.max_height + 50.0)
        else:
            heights = (-100.0, 3000.0)
    from ..open_model import open_model

    bar = ProgressLine("rpc-fit", "", enabled=sys.stderr.isatty())
    bar.stage("fitting")  # the fit grid and the independent check grid
    try:
        rigorous = open_model(model=model)
        rpc, rep = fit_rpc(rigorous, *heights)
        bar.stage("writing")
        _write(rpc, rep, out, image, max_error)
        if plot:
            from ..plots import rpc_error_map

            rep["map"] = rpc_error_map(plot, rigorous, rpc, heights)
    finally:
        bar.close()
    if report:
        write_json(report, rep)
    click.echo(f"RPC fitted over {heights[0]:g}..{heights[1]:g} m: fit grid max "
               f"{rep['fit']['max_px']:.2e} px, check grid max {rep['check']['max_px']:.2e} px "
               f"-> {out}")


def _write(rpc, rep: dict, out: str, image: str | None, max_error: float) -> None:
    """Check the fit, then write the RPC in the form the output's name asks."""
    from ..rpc.fit import check_fit

    check_fit(rep, max_error)
    low = str(out).lower()
    if low.endswith(".rpb"):
        from ..rpc.write import write_rpb

        write_rpb(rpc, out)
    elif low.endswith("_rpc.txt"):
        from ..rpc.write import write_rpc_txt

        write_rpc_txt(rpc, out)
    elif low.endswith((".tif", ".tiff")):
        if not image:
            raise click.UsageError("a GeoTIFF output needs --image (the raw image to tag)")
        from ..io.raster import atomic_path
        from ..rpc.gdal import attach_rpc

        with atomic_path(out) as tmp:
            attach_rpc(image, tmp, rpc)
    else:
        raise click.UsageError(f"--out {out!r}: use a .RPB, _RPC.TXT or .tif name")
