"""``orthorect locate``: image ↔ ground for the points of a CSV."""

from __future__ import annotations

import sys

import click

from .options import HEIGHT, POSITIVE, InputFile, check_paths, overwrite_option


@click.command()
@click.argument("model", type=InputFile())
@click.option("--to", "to", required=True, type=click.Choice(["ground", "image"]),
              help="ground: line,sample -> lon,lat,height; image: lon,lat,height -> line,sample.")
@click.option("--in", "inp", type=InputFile(allow_dash=True),
              default=None,
              help="Input CSV with a header line ('-' for standard input).")
@click.option("--out", "out", type=click.Path(dir_okay=False, allow_dash=True), default="-",
              show_default=True, help="Output CSV ('-' for standard output).")
@click.option("--dem", type=InputFile(), default=None,
              help="Intersect with this DEM (ellipsoidal heights unless --geoid).")
@click.option("--geoid", type=InputFile(), default=None,
              help="Geoid grid (.gtx or GeoTIFF): heights (CSV in and out, --height, the DEM) "
                   "are orthometric.")
@click.option("--height", type=HEIGHT, default=None,
              help="Locate every point at this height (m; ellipsoidal unless --geoid).")
@click.option("--corners", is_flag=True,
              help="Locate the four corner pixel centres and the centre (no --in needed).")
@click.option("--rpc", "use_rpc", is_flag=True,
              help="MODEL is an RPC (.RPB, _RPC.TXT, DIMAP/DG XML, .geom, or an image with one).")
@click.option("--rpc-max-iterations", default=50, show_default=True,
              type=click.IntRange(1, 10000),
              help="RPC on a DEM: height iterations (GDAL's RPC_MAX_ITERATIONS).")
@click.option("--rpc-threshold", default=1e-8, show_default=True, type=POSITIVE,
              help="RPC image -> ground: convergence in px (GDAL's RPC_PIXEL_ERROR_THRESHOLD).")
@overwrite_option
def locate(model: str, to: str, inp: str | None, out: str, dem: str | None,
           geoid: str | None, height: float | None, corners: bool, use_rpc: bool,
           rpc_max_iterations: int, rpc_threshold: float, overwrite: bool) -> None:
    """Point location with the rigorous model.

    \b
    orthorect locate truth.json --to ground --in pts.csv --out g.csv --dem dem.tif
    orthorect locate truth.json --to ground --in pts.csv --height 120
    orthorect locate truth.json --to image --in ground.csv --out img.csv
    """
    from ..dem import Dem
    from ..errors import UsageError
    from ..io.raster import atomic_path
    from ..locate_csv import locate_table, read_table, write_table

    if dem and height is not None:
        raise click.UsageError("give either --dem or --height, not both")
    check_paths({"--out": out}, {"MODEL": model, "--in": inp, "--dem": dem, "--geoid": geoid},
                overwrite)
    from ..open_model import open_model

    if use_rpc:
        import dataclasses

        m = dataclasses.replace(open_model(rpc=model), tol_px=rpc_threshold,
                                max_iter=rpc_max_iterations)
    else:
        m = open_model(model=model)
    if corners:
        if to != "ground":
            raise click.UsageError("--corners goes with --to ground")
        from ..info import corners as corner_points

        rows = [[name, f"{ls[0]:.1f}", f"{ls[1]:.1f}"] for name, ls in corner_points(m).items()]
        text = "point,line,sample\n" + "\n".join(",".join(r) for r in rows) + "\n"
        if dem is None and height is None:
            height = 0.0
        source = "<corners>"
    elif inp is None:
        raise click.UsageError("--in is required (or --corners)")
    elif inp == "-":
        text, source = sys.stdin.read(), "<stdin>"
    else:
        try:
            with open(inp, encoding="utf-8") as fh:
                text, source = fh.read(), inp
        except (OSError, UnicodeDecodeError) as exc:
            raise UsageError(f"--in {inp}: not a readable UTF-8 CSV file "
                             f"({getattr(exc, 'strerror', None) or exc})") from None
    table = read_table(text, source)
    d = Dem.open(dem, geoid) if dem else None
    g = None
    if geoid:
        from ..dem import Grid

        g = Grid.open(geoid)
    empty = locate_table(m, table, to, height=height, dem=d, geoid=g)
    result = "".join(write_table(table))
    if out == "-":
        click.echo(result, nl=False)
    else:
        with atomic_path(out) as tmp:
            tmp.write_text(result, encoding="utf-8")
    if empty:
        click.echo(f"warning: {empty} of {len(table.rows)} points outside the image or the "
                   "covered time range (left empty)", err=True)
