"""``orthorect simulate``: a scene with known truth."""

from __future__ import annotations

import sys

import click

from .options import MAX_LINES, MAX_SAMPLES, Finite, ProgressLine, quiet_option, threads_option

#: what the simulator writes into OUTDIR (removed again when a run fails)
OUTPUTS = ("scene.json", "truth.json", "dem.tif", "texture.tif", "image.tif", "gcps.csv")


@click.command()
@click.argument("outdir", type=click.Path(file_okay=False))
@click.option("--sensor", default="zy3-nadir", show_default=True,
              type=click.Choice(["zy3-nadir", "zy3-fore", "zy3-aft", "spot5-hrs-fore",
                                 "spot5-hrs-aft"]))
@click.option("--seed", default=0, show_default=True, type=int,
              help="Scene seed: the same files bit for bit within one version of orthorect "
                   "(not across versions).")
@click.option("--lines", default=512, show_default=True, type=click.IntRange(16, MAX_LINES))
@click.option("--samples", default=512, show_default=True,
              type=click.IntRange(16, MAX_SAMPLES))
@click.option("--gcps", "n_gcps", default=30, show_default=True, type=click.IntRange(0, None),
              help="Number of ground control + check points.")
@click.option("--control", "n_control", default=6, show_default=True,
              type=click.IntRange(0, None), help="How many of them are control points.")
@click.option("--gcp-image-sigma", default=0.3, show_default=True, type=Finite(0, 100),
              help="Image measurement noise of the GCPs (px).")
@click.option("--gcp-ground-sigma", default=0.5, show_default=True, type=Finite(0, 1000),
              help="Survey noise of the GCPs (m, each axis).")
@click.option("--relief", default=None, type=Finite(0, 9000),
              help="Terrain relief in m (default: up to 2000 m, limited by the footprint).")
@click.option("--lon", default=None, type=Finite(-180, 360), help="Target longitude (deg).")
@click.option("--lat", default=None, type=Finite(-80, 80),
              help="Target latitude (deg; the sun-synchronous orbits reach about 81 deg).")
@click.option("--dem-cell", default=None, type=Finite(1, 1000),
              help="DEM cell size in m (default: 4 GSD, clipped to 8..30 m).")
@click.option("--terrain", default="natural", show_default=True,
              type=click.Choice(["natural", "city"]),
              help="natural: plains and mountains; city: flat-roofed box buildings (8-150 m) "
                   "on gentle terrain, a 2 m DSM by default (true-ortho scenes).")
@click.option("--roll", default=0.0, show_default=True, type=Finite(-45, 45),
              help="View angle across track (deg, + right of track; zy3-* sensors).")
@click.option("--pitch", default=None, type=Finite(-45, 45),
              help="View angle along track (deg, + forward; default: the sensor's own).")
@click.option("--dem-crs", default="EPSG:4326", show_default=True,
              type=click.Choice(["EPSG:4326", "utm"], case_sensitive=False),
              help="CRS of dem.tif: lon/lat, or the scene's UTM zone (a projected DSM).")
@click.option("--no-render", is_flag=True,
              help="Procedural raw image instead of the rendered texture (benchmark scenes).")
@click.option("--zy3-aux", "zy3_aux", default=None, type=click.Path(file_okay=False),
              help="zy3-* sensors: also write the truth scene as ZY-3 auxiliary files "
                   "(*_att.txt, *_gps.txt, *_imagingTime.txt, NAD.cbr, NAD.txt) into this "
                   "folder, for 'orthorect import'.")
@threads_option()
@quiet_option("Errors only: nothing on stdout, no progress bar.")
def simulate(outdir: str, sensor: str, seed: int, lines: int, samples: int, n_gcps: int,
             n_control: int, gcp_image_sigma: float, gcp_ground_sigma: float,
             relief: float | None, lon: float | None, lat: float | None,
             dem_cell: float | None, terrain: str, roll: float, pitch: float | None,
             dem_crs: str, no_render: bool, zy3_aux: str | None, quiet: bool = False) -> None:
    """Simulate a scene with known truth into OUTDIR.

    Writes scene.json (nominal model), truth.json (with injected errors), dem.tif, texture.tif,
    image.tif and gcps.csv; with --zy3-aux DIR also truth.json as ZY-3 auxiliary files.
    """
    from ..simulate import SimulationOptions
    from ..simulate import simulate as run

    if zy3_aux is not None and not sensor.startswith("zy3-"):
        raise click.UsageError(f"--zy3-aux writes ZY-3 auxiliary files: it needs a zy3-* "
                               f"sensor, not {sensor}")
    if roll and not sensor.startswith("zy3-"):
        raise click.UsageError(f"--roll turns a zy3-* look-angle table, not {sensor}")
    if n_control > n_gcps:
        from ..errors import UsageError

        raise UsageError(f"--control {n_control}: more control points than the {n_gcps} "
                         "GCPs (--gcps)")
    opts = SimulationOptions(sensor=sensor, seed=seed, lines=lines, samples=samples,
                             n_gcps=n_gcps, n_control=n_control,
                             gcp_image_sigma=gcp_image_sigma,
                             gcp_ground_sigma=gcp_ground_sigma, relief=relief, lon=lon, lat=lat,
                             dem_cell=dem_cell, render=not no_render, terrain=terrain,
                             roll=roll, pitch=pitch, dem_crs=dem_crs)
    bar = ProgressLine("simulate", "lines", enabled=not quiet and sys.stderr.isatty())

    def say(text: str) -> None:  # the summary on stdout, unless -q
        if not quiet:
            click.echo(text)


    def progress(stage: str, done: int, total: int) -> None:
        if stage != bar.stage_name:
            bar.stage(stage, total=total or 0, unit="lines" if total else "")
        if total:
            bar.update(done, total)

    try:
        summary = _run_or_clean(outdir, lambda: run(outdir, opts, progress=progress))
    finally:
        bar.close()
    inj = summary["injected"]
    say(f"simulated {sensor} seed {seed}: {lines} x {samples} px, relief "
               f"{summary['relief_m']:.0f} m, {summary['gcps']} GCPs -> {outdir}")
    say(f"injected: time offset {inj['time_offset'] * 1e3:+.3f} ms, attitude bias "
               f"{[round(x * 1e6, 1) for x in inj['attitude_bias_rotvec']]} urad, mounting "
               f"{ {k: round(v * 1e6, 1) for k, v in inj['mounting'].items()} } urad")
    if zy3_aux is not None:
        from pathlib import Path

        from ..scene import load
        from ..simulate.zy3_aux import write_zy3_aux

        paths = write_zy3_aux(load(Path(outdir) / "truth.json"), zy3_aux)
        names = ", ".join(p.name for p in paths.values())
        say(f"ZY-3 auxiliary files of truth.json ({names}) -> {zy3_aux}")


def _run_or_clean(outdir: str, work):
    """``work()``; when it fails, what it wrote into ``outdir`` goes again (the files of
    :data:`OUTPUTS` that were not there before, and the folder if it made it)."""
    from pathlib import Path

    folder = Path(outdir)
    made = not folder.exists()
    before = {n for n in OUTPUTS if (folder / n).exists()}
    try:
        return work()
    except BaseException:
        for n in set(OUTPUTS) - before:
            (folder / n).unlink(missing_ok=True)
        if made and folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
        raise
