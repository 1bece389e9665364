"""The ``orthorect`` command line: a click group, one sub-command per job."""

from __future__ import annotations

import json
import sys

import click

from .errors import OrthorectError


def _load_model(path: str):
    from .model.sensor import SensorModel
    from .scene import load

    return SensorModel(load(path))


class _Group(click.Group):
    """Report orthorect's own errors as one line, not a traceback."""

    def invoke(self, ctx: click.Context):
        try:
            return super().invoke(ctx)
        except OrthorectError as exc:
            raise click.ClickException(str(exc)) from None


@click.group(cls=_Group)
@click.version_option(package_name="orthorect")
def main() -> None:
    """Orthorectification of pushbroom satellite scenes (rigorous models, OpenCL kernels)."""
    from ._warnings import quiet_warnings

    quiet_warnings()


@main.command()
@click.argument("outdir", type=click.Path(file_okay=False))
@click.option("--sensor", default="zy3-nadir", show_default=True,
              type=click.Choice(["zy3-nadir", "zy3-fore", "zy3-aft", "spot5-hrs-fore",
                                 "spot5-hrs-aft"]))
@click.option("--seed", default=0, show_default=True, type=int)
@click.option("--lines", default=512, show_default=True, type=click.IntRange(16, None))
@click.option("--samples", default=512, show_default=True, type=click.IntRange(16, None))
@click.option("--gcps", "n_gcps", default=30, show_default=True, type=click.IntRange(0, None),
              help="Number of ground control + check points.")
@click.option("--control", "n_control", default=6, show_default=True,
              type=click.IntRange(0, None), help="How many of them are control points.")
@click.option("--gcp-image-sigma", default=0.3, show_default=True, type=float,
              help="Image measurement noise of the GCPs (px).")
@click.option("--gcp-ground-sigma", default=0.5, show_default=True, type=float,
              help="Survey noise of the GCPs (m, each axis).")
@click.option("--relief", default=None, type=float,
              help="Terrain relief in m (default: up to 2000 m, limited by the footprint).")
@click.option("--lon", default=None, type=float, help="Target longitude (deg).")
@click.option("--lat", default=None, type=float, help="Target latitude (deg).")
@click.option("--dem-cell", default=None, type=float,
              help="DEM cell size in m (default: 4 GSD, clipped to 8..30 m).")
@click.option("--no-render", is_flag=True,
              help="Procedural raw image instead of the rendered texture (benchmark scenes).")
@click.option("--zy3-aux", "zy3_aux", default=None, type=click.Path(file_okay=False),
              help="zy3-* sensors: also write the truth scene as ZY-3 auxiliary files "
                   "(*_att.txt, *_gps.txt, *_imagingTime.txt, NAD.cbr, NAD.txt) into this "
                   "folder, for 'orthorect import'.")
def simulate(outdir: str, sensor: str, seed: int, lines: int, samples: int, n_gcps: int,
             n_control: int, gcp_image_sigma: float, gcp_ground_sigma: float,
             relief: float | None, lon: float | None, lat: float | None,
             dem_cell: float | None, no_render: bool, zy3_aux: str | None) -> None:
    """Simulate a scene with known truth into OUTDIR.

    Writes scene.json (nominal model), truth.json (with injected errors), dem.tif, texture.tif,
    image.tif and gcps.csv; with --zy3-aux DIR also truth.json as ZY-3 auxiliary files.
    """
    from .simulate import SimulationOptions
    from .simulate import simulate as run

    if zy3_aux is not None and not sensor.startswith("zy3-"):
        raise click.UsageError(f"--zy3-aux writes ZY-3 auxiliary files: it needs a zy3-* "
                               f"sensor, not {sensor}")
    opts = SimulationOptions(sensor=sensor, seed=seed, lines=lines, samples=samples,
                             n_gcps=n_gcps, n_control=n_control,
                             gcp_image_sigma=gcp_image_sigma,
                             gcp_ground_sigma=gcp_ground_sigma, relief=relief, lon=lon, lat=lat,
                             dem_cell=dem_cell, render=not no_render)
    summary = run(outdir, opts)
    inj = summary["injected"]
    click.echo(f"simulated {sensor} seed {seed}: {lines} x {samples} px, relief "
               f"{summary['relief_m']:.0f} m, {summary['gcps']} GCPs -> {outdir}")
    click.echo(f"injected: time offset {inj['time_offset'] * 1e3:+.3f} ms, attitude bias "
               f"{[round(x * 1e6, 1) for x in inj['attitude_bias_rotvec']]} urad, mounting "
               f"{ {k: round(v * 1e6, 1) for k, v in inj['mounting'].items()} } urad")
    if zy3_aux is not None:
        from pathlib import Path

        from .scene import load
        from .simulate.zy3_aux import write_zy3_aux

        paths = write_zy3_aux(load(Path(outdir) / "truth.json"), zy3_aux)
        names = ", ".join(p.name for p in paths.values())
        click.echo(f"ZY-3 auxiliary files of truth.json ({names}) -> {zy3_aux}")


@main.command()
@click.argument("model", type=click.Path(exists=True, dir_okay=False))
@click.option("--height", default=0.0, show_default=True, type=float,
              help="Reference height for the footprint and GSD (m, ellipsoidal).")
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
def info(model: str, height: float, as_json: bool) -> None:
    """Size, time span, footprint, ground sample distance and view angles of a scene."""
    from .info import describe, format_text

    d = describe(_load_model(model), height)
    click.echo(json.dumps(d, indent=1) if as_json else format_text(d))


@main.command()
@click.argument("model", type=click.Path(exists=True, dir_okay=False))
@click.option("--to", "to", required=True, type=click.Choice(["ground", "image"]),
              help="ground: line,sample -> lon,lat,height; image: lon,lat,height -> line,sample.")
@click.option("--in", "inp", type=click.Path(dir_okay=False, allow_dash=True), default=None,
              help="Input CSV with a header line ('-' for standard input).")
@click.option("--out", "out", type=click.Path(dir_okay=False, allow_dash=True), default="-",
              show_default=True, help="Output CSV ('-' for standard output).")
@click.option("--dem", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Intersect with this DEM (ellipsoidal heights unless --geoid).")
@click.option("--geoid", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Geoid grid (.gtx or GeoTIFF): heights (CSV in and out, --height, the DEM) "
                   "are orthometric.")
@click.option("--height", type=float, default=None,
              help="Locate every point at this height (m; ellipsoidal unless --geoid).")
@click.option("--corners", is_flag=True,
              help="Locate the four corner pixel centres and the centre (no --in needed).")
@click.option("--rpc", "use_rpc", is_flag=True,
              help="MODEL is an RPC (.RPB, _RPC.TXT, DIMAP/DG XML, .geom, or an image with one).")
@click.option("--rpc-max-iterations", default=50, show_default=True, type=int,
              help="RPC on a DEM: height iterations (GDAL's RPC_MAX_ITERATIONS).")
@click.option("--rpc-threshold", default=1e-8, show_default=True, type=float,
              help="RPC image -> ground: convergence in px (GDAL's RPC_PIXEL_ERROR_THRESHOLD).")
def locate(model: str, to: str, inp: str | None, out: str, dem: str | None,
           geoid: str | None, height: float | None, corners: bool, use_rpc: bool,
           rpc_max_iterations: int, rpc_threshold: float) -> None:
    """Point location with the rigorous model.

    \b
    orthorect locate truth.json --to ground --in pts.csv --out g.csv --dem dem.tif
    orthorect locate truth.json --to ground --in pts.csv --height 120
    orthorect locate truth.json --to image --in ground.csv --out img.csv
    """
    from .dem import Dem
    from .io.raster import atomic_path
    from .locate_csv import locate_table, read_table, write_table

    if dem and height is not None:
        raise click.UsageError("give either --dem or --height, not both")
    from .open_model import open_model

    if use_rpc:
        import dataclasses

        m = dataclasses.replace(open_model(rpc=model), tol_px=rpc_threshold,
                                max_iter=rpc_max_iterations)
    else:
        m = open_model(model=model)
    if corners:
        if to != "ground":
            raise click.UsageError("--corners goes with --to ground")
        from .info import corners as corner_points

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
        with open(inp, encoding="utf-8") as fh:
            text, source = fh.read(), inp
    table = read_table(text, source)
    d = Dem.open(dem, geoid) if dem else None
    g = None
    if geoid:
        from .dem import Grid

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


def _parse_co(values: tuple[str, ...]) -> dict:
    out = {}
    for v in values:
        if "=" not in v:
            raise click.BadParameter(f"expected KEY=VALUE, got {v!r}", param_hint="--co")
        k, val = v.split("=", 1)
        out[k.strip().upper()] = val.strip()
    return out


@main.command()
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
@click.option("--crs", default="utm", show_default=True,
              help="Output CRS: utm (zone of the scene centre) or anything pyproj parses.")
@click.option("--res", type=float, default=None,
              help="Output resolution in CRS units (default: the GSD, rounded).")
@click.option("--bounds", type=float, nargs=4, default=None, metavar="W S E N",
              help="Output bounds in the output CRS (default: the footprint on the DEM).")
@click.option("--resampling", default="bilinear", show_default=True,
              type=click.Choice(["nearest", "bilinear", "bicubic", "lanczos"]))
@click.option("--mode", default="grid", show_default=True, type=click.Choice(["grid", "exact"]),
              help="grid: 3-D inverse grid with a measured error; exact: Newton per pixel.")
@click.option("--tolerance", default=0.01, show_default=True, type=float,
              help="Grid mode: largest interpolation error allowed (px), measured per tile.")
@click.option("--nodata", type=float, default=None,
              help="Output nodata (default 0 for integers, NaN for floats).")
@click.option("--co", "co", multiple=True, metavar="KEY=VALUE",
              help="GeoTIFF creation option (repeatable), e.g. --co COMPRESS=DEFLATE.")
@click.option("--cog", is_flag=True, help="Write a Cloud Optimized GeoTIFF.")
@click.option("--tile", default=512, show_default=True, type=click.IntRange(16, 4096),
              help="Output tile size (px).")
@click.option("--dem-resampling", default="bilinear", show_default=True,
              type=click.Choice(["bilinear", "bicubic"]))
@click.option("--device", default=None,
              help="OpenCL device: P:D or a name substring (default: ORTHORECT_DEVICE).")
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="Write the run report (JSON) here.")
@click.option("--quiet", is_flag=True, help="No progress bar, no summary.")
def ortho(image, model, rpc, dem, geoid, out, crs, res, bounds, resampling, mode, tolerance,
          nodata, co, cog, tile, dem_resampling, device, report, quiet) -> None:
    """Orthorectify IMAGE with its rigorous MODEL onto DEM into a map-projected GeoTIFF.

    \b
    orthorect ortho image.tif --model truth.json --dem dem.tif --out ortho.tif
    orthorect ortho image.tif --model scene.json --dem srtm.tif --geoid egm96_15.gtx \\
        --out ortho.tif --crs EPSG:32631 --res 2 --resampling bicubic --co COMPRESS=DEFLATE
    """
    from .open_model import open_model
    from .ortho import OrthoOptions, orthorectify

    if (model is None) == (rpc is None):
        raise click.UsageError("give exactly one of --model MODEL and --rpc [RPCFILE]")
    model = open_model(model=model, rpc=rpc, image=image)

    opts = OrthoOptions(crs=crs, res=res, bounds=tuple(bounds) if bounds else None,
                        resampling=resampling, mode=mode, tolerance=tolerance, nodata=nodata,
                        creation_options=_parse_co(co), cog=cog, device=device, tile=tile,
                        dem_bicubic=dem_resampling == "bicubic", quiet=quiet)
    progress = None
    if not quiet and sys.stderr.isatty():
        def progress(done: int, total: int) -> None:
            width = 30
            k = int(width * done / max(total, 1))
            sys.stderr.write(f"\rortho [{'#' * k}{'.' * (width - k)}] {done}/{total} tiles")
            if done == total:
                sys.stderr.write("\n")
            sys.stderr.flush()
    rep = orthorectify(image, model, dem, out, opts, geoid=geoid, progress=progress)
    if report:
        from .io.raster import atomic_path

        with atomic_path(report) as tmp:
            tmp.write_text(json.dumps(rep, indent=1) + "\n", encoding="utf-8")
    if not quiet:
        err = rep["grid_error_max_px"]
        click.echo(f"{out}: {rep['width']} x {rep['height']} px at {rep['res']:g} "
                   f"({rep['crs']}), {rep['tiles']} tiles, {rep['seconds']:.2f} s, "
                   f"{rep['mpx_per_s']:.2f} Mpx/s" + (f", grid error max {err:.4f} px"
                                                        if err is not None else ""))


@main.command()
@click.argument("ortho_path", metavar="ORTHO", type=click.Path(exists=True, dir_okay=False))
@click.argument("reference", type=click.Path(exists=True, dir_okay=False))
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="Write the comparison (JSON) here.")
def compare(ortho_path: str, reference: str, report: str | None) -> None:
    """Geometric shift (phase correlation) and PSNR of ORTHO against a georeferenced REFERENCE."""
    from .validate import compare as run

    res = run(ortho_path, reference)
    click.echo(f"{ortho_path} vs {reference}: shift {res['shift_px']:.4f} px "
               f"(rows {res['shift_rows_px']:+.4f}, cols {res['shift_cols_px']:+.4f}), "
               f"PSNR {res['psnr_db']:.2f} dB over {res['pixels']} px")
    if report:
        from .io.raster import atomic_path

        with atomic_path(report) as tmp:
            tmp.write_text(json.dumps(res, indent=1) + "\n", encoding="utf-8")


REFINE_METHODS = ["los-affine", "los-shift", "qde", "qde-ls", "qde-ridge", "qde-ym", "shift",
                  "affine"]


@main.command()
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
    from .refine.run import run_refine

    if use_rpc or method in ("shift", "affine"):
        if not (use_rpc and method in ("shift", "affine")):
            raise click.UsageError("RPC bias compensation is --rpc with --method shift|affine")
        from .refine.run import run_rpc_bias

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


@main.command()
@click.argument("name", type=click.Choice(["zy3-los", "spot5-qde"]))
@click.option("--out", "out", default="docs/experiments", show_default=True,
              type=click.Path(file_okay=False), help="Folder for the JSON and Markdown tables.")
@click.option("--size", default=None, type=int, help="Image size (px) of the simulated scenes.")
@click.option("--seed", default=0, show_default=True, type=int)
def experiment(name: str, out: str, size: int | None, seed: int) -> None:
    """Re-run a paper's experiment on simulated scenes and write its tables.

    \b
    zy3-los    seed 000: ZY-3 scenes 109/110/111, direct location, LOS correction from 3 GCPs
    spot5-qde  seed 001: SPOT-5 HRS fore/aft pair, LS / GR / YM / QDE with 6-27 GCPs
    """
    from .refine import experiments

    if name == "zy3-los":
        r = experiments.zy3_los(out, size=size or 2048, seed=seed)
        md = experiments.zy3_markdown(r)
    else:
        r = experiments.spot5_qde(out, size=size, seed=seed)
        md = experiments.spot5_markdown(r)
    click.echo(md)
    click.echo(f"tables written to {out}/{name}.json and {out}/{name}.md")


@main.command("rpc-fit")
@click.argument("model", type=click.Path(exists=True, dir_okay=False))
@click.option("--out", "out", required=True, type=click.Path(dir_okay=False),
              help="RPC file: .RPB, _RPC.TXT, or .tif (a copy of --image with RPC tags).")
@click.option("--heights", nargs=2, type=float, default=None, metavar="MIN MAX",
              help="Height range (m, ellipsoidal; default: the --dem range, else -100 3000).")
@click.option("--dem", type=click.Path(exists=True, dir_okay=False), default=None)
@click.option("--image", type=click.Path(exists=True, dir_okay=False), default=None,
              help="The raw image, for a GeoTIFF output.")
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="Residuals at the fit grid and an independent check grid (JSON).")
def rpc_fit(model, out, heights, dem, image, report) -> None:
    """Fit a terrain-independent RPC00B to the rigorous MODEL."""
    from .rpc.fit import fit_rpc

    if heights is None:
        if dem:
            from .dem import Dem

            d = Dem.open(dem)
            heights = (d.min_height - 50.0, d.max_height + 50.0)
        else:
            heights = (-100.0, 3000.0)
    rpc, rep = fit_rpc(_load_model(model), *heights)
    low = str(out).lower()
    if low.endswith(".rpb"):
        from .rpc.read import write_rpb

        write_rpb(rpc, out)
    elif low.endswith("_rpc.txt"):
        from .rpc.read import write_rpc_txt

        write_rpc_txt(rpc, out)
    elif low.endswith((".tif", ".tiff")):
        if not image:
            raise click.UsageError("a GeoTIFF output needs --image (the raw image to tag)")
        from .io.raster import atomic_path
        from .rpc.gdal import attach_rpc

        with atomic_path(out) as tmp:
            attach_rpc(image, tmp, rpc)
    else:
        raise click.UsageError(f"--out {out!r}: use a .RPB, _RPC.TXT or .tif name")
    if report:
        from .io.raster import atomic_path

        with atomic_path(report) as tmp:
            tmp.write_text(json.dumps(rep, indent=1) + "\n", encoding="utf-8")
    click.echo(f"RPC fitted over {heights[0]:g}..{heights[1]:g} m: fit grid max "
               f"{rep['fit']['max_px']:.2e} px, check grid max {rep['check']['max_px']:.2e} px "
               f"-> {out}")


@main.command("import")
@click.argument("product", type=click.Path(exists=True))
@click.option("-o", "--out", "out", required=True, type=click.Path(dir_okay=False),
              help="The scene model to write (orthorect-scene/1 JSON).")
@click.option("--format", "fmt", default="auto", show_default=True,
              type=click.Choice(["auto", "zy3", "pleiades", "spot5-geom", "spot5-dimap"]),
              help="Force the product format instead of detecting it from the files.")
def import_(product: str, out: str, fmt: str) -> None:
    """Read a vendor product's metadata into an orthorect-scene/1 model.

    \b
    zy3          a folder with ZY-3's *_att.txt, *_gps.txt, *_imagingTime.txt, *.cbr, NAD.txt
    pleiades     a DIMAP v1.4 PHRDIMAP_*.XML (physical model)
    spot5-geom   an OSSIM keyword list of a SPOT-5 scene (ossimSpot5Model)
    spot5-dimap  a SPOT-5 DIMAP METADATA.DIM (Dimap_Document, MISSION SPOT)

    The conventions a reader had to choose are printed on stderr.
    """
    import logging

    from .readers import read_dimap_physical, read_spot5_dimap, read_spot5_geom, read_zy3
    from .scene import save

    log = logging.getLogger("orthorect.readers")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    handler.setLevel(logging.INFO)
    level = log.level
    log.addHandler(handler)
    if log.getEffectiveLevel() > logging.INFO:
        log.setLevel(logging.INFO)
    try:
        kind = fmt if fmt != "auto" else detect_product(product)
        readers = {"zy3": read_zy3, "pleiades": read_dimap_physical,
                   "spot5-geom": read_spot5_geom, "spot5-dimap": read_spot5_dimap}
        scene = readers[kind](product)
    finally:
        log.removeHandler(handler)
        log.setLevel(level)
    save(scene, out)
    click.echo(f"{kind}: {scene.lines} lines x {scene.samples} samples -> {out}")


def detect_product(path: str) -> str:
    """The product format of a file or folder, from its content."""
    import re
    from pathlib import Path

    p = Path(path)
    if p.is_dir():
        if list(p.glob("*_att.txt")) and list(p.glob("*.cbr")):
            return "zy3"
        raise click.UsageError(f"{p}: a folder, but not a ZY-3 product (no *_att.txt / *.cbr); "
                               "use --format")
    text = p.read_bytes()[:1 << 20].decode("utf-8", "replace")
    if "PHR_Dimap_Document" in text[:4096]:
        return "pleiades"
    if re.search(r"<Dimap_Document[\s>]", text[:4096]) and (
            re.search(r"<MISSION>\s*SPOT\s*</MISSION>", text)
            or "METADATA.DIM" in p.name.upper()):
        return "spot5-dimap"  # the reader refuses other SPOT missions, naming the element
    if "ossimSpot5Model" in text:
        return "spot5-geom"
    raise click.UsageError(f"{p}: unrecognised product (ZY-3 folder, Pléiades DIMAP v1.4, "
                           "SPOT-5 OSSIM geom, SPOT-5 DIMAP METADATA.DIM); use --format")


try:  # the batch command lives with its engine (orthorect/batch.py)
    from .batch import batch as _batch_command

    main.add_command(_batch_command, "batch")
except ImportError:  # pragma: no cover - while batch.py is being written
    pass


if __name__ == "__main__":  # pragma: no cover
    main()
