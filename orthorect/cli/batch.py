"""``orthorect batch``: many scenes, in-process or on Dask (:mod:`orthorect.batch`,
docs/batch.md). Parses the options and calls the package."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import click

from .options import ProgressLine, ortho_options, ortho_values, quiet_option

__all__ = ["batch"]

def _jobs(jobs_arg, out_dir, model_pattern, rpc_pattern, dem, geoid, out_pattern, defaults):
    from ..batch import glob_jobs, read_manifest

    if model_pattern is not None or rpc_pattern is not None:
        if dem is None:
            raise click.UsageError("the glob form needs --dem (a path or a pattern)")
        return glob_jobs(jobs_arg, out_dir, model_pattern, rpc_pattern, dem, geoid,
                         out_pattern, defaults)
    if dem or geoid:
        raise click.UsageError("--dem and --geoid go with the glob form "
                               "(--model-pattern / --rpc-pattern); a manifest names them "
                               "per row")
    if not os.path.isfile(jobs_arg):
        raise click.UsageError(f"{jobs_arg!r} is not a manifest file; for a glob of images "
                               "give --model-pattern or --rpc-pattern")
    return read_manifest(jobs_arg, out_dir, defaults)


@click.command()
@click.argument("jobs_arg", metavar="MANIFEST|IMAGES")
@click.option("--out-dir", required=True, type=click.Path(file_okay=False),
              help="Folder of the relative outputs and of the report.")
@click.option("--model-pattern", default=None,
              help="Glob form: scene model path per image, e.g. '{dir}/truth.json'.")
@click.option("--rpc-pattern", default=None,
              help="Glob form: RPC path per image ('{path}': the RPC inside the image).")
@click.option("--dem", default=None, help="Glob form: DEM path or pattern ('{dir}/dem.tif').")
@click.option("--geoid", default=None, help="Glob form: geoid grid path or pattern.")
@click.option("--out-pattern", default="{reldir}/{stem}_ortho.tif", show_default=True,
              help="Glob form: output path per image, under --out-dir.")
@ortho_options(defaults=False)
@click.option("--workers", default=None, type=click.IntRange(1, None),
              help="Start a Dask LocalCluster of N processes (1 thread each).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Submit to this running dask.distributed scheduler (tcp://host:8786).")
@click.option("--retries", default=2, show_default=True, type=click.IntRange(0, None),
              help="Reruns of a task whose worker died (LocalCluster: Dask's allowed-failures; "
                   "an external scheduler keeps its own).")
@click.option("--threads", "--pocl-threads", "pocl_threads", default=None,
              type=click.IntRange(1, 1024),
              help="PoCL threads of this process and, with --workers, of each worker "
                   "(default: PoCL's own, all cores).")
@click.option("--split-mpx", default=64.0, show_default=True, type=click.FloatRange(0, None),
              help="On a cluster, split scenes of at least this many source Mpx into tile "
                   "tasks (assembled by one writer here).")
@click.option("--chunk-mpx", default=4.0, show_default=True,
              type=click.FloatRange(0, None, min_open=True),
              help="Output Mpx per tile task of a split scene.")
@click.option("--resume", is_flag=True,
              help="Skip jobs whose output is complete (verified against its sidecar).")
@click.option("--report", "report_path", default=None, type=click.Path(dir_okay=False),
              help="JSON report (and a .md twin); default OUT_DIR/batch-report.json.")
@click.option("--dry-run", is_flag=True, help="Validate and list the jobs, run nothing.")
@click.option("--stac", is_flag=True, default=None,
              help="A STAC Item beside each output (NAME.stac.json), for every job without "
                   "its own stac column.")
@quiet_option()
def batch(jobs_arg, out_dir, model_pattern, rpc_pattern, dem, geoid, out_pattern, workers,
          scheduler, retries, pocl_threads, split_mpx, chunk_mpx, resume, report_path, dry_run,
          quiet, stac, **ortho) -> None:
    """Orthorectify many scenes: from a MANIFEST (CSV or JSON) or the IMAGES glob.

    \b
    orthorect batch jobs.csv --out-dir ortho/
    orthorect batch 'scenes/*/image.tif' --model-pattern '{dir}/truth.json' \\
        --dem '{dir}/dem.tif' --out-dir ortho/ --workers 4 --resume

    Manifest columns: image, model or rpc, dem, out; optional id, geoid and any ortho option
    by its long name (crs, res, bounds, tap, resampling, mode, tolerance, nodata, co, cog,
    tile, dem-resampling, device, dem-fill, dtype, dst-alpha, stac). Pattern fields: {path}
    {dir} {name} {stem} {ext} {parent} {reldir}. Exit status 1 when any job failed, 2 when the
    jobs are invalid (nothing ran).
    """
    from ..batch import check_complete, run_batch  # (Dask loads only when a batch runs)
    from ..batch.report import fmt

    if workers and scheduler:
        raise click.UsageError("give --workers or --scheduler, not both")
    if pocl_threads:
        from ..engine.device import set_threads

        set_threads(pocl_threads)
    # the jobs' defaults: the ortho options given, by their manifest names
    jobs = _jobs(jobs_arg, out_dir, model_pattern, rpc_pattern, dem, geoid, out_pattern,
                 {**ortho_values(ortho), **({"stac": True} if stac else {})})
    if dry_run:
        for j in jobs:
            done = "  (complete)" if resume and check_complete(j)[0] else ""
            click.echo(f"{j.id}: {j.image} -> {j.out}{done}")
        return
    echo = (lambda s: None) if quiet else (lambda s: click.echo(s, err=True))
    rp = report_path or str(Path(out_dir) / "batch-report.json")
    line = ProgressLine("batch", "jobs", enabled=not quiet and sys.stderr.isatty())
    rep = run_batch(jobs, report_path=rp, resume=resume, workers=workers, scheduler=scheduler,
                    retries=retries, progress=line, echo=echo, pocl_threads=pocl_threads,
                    split_mpx=split_mpx, chunk_mpx=chunk_mpx)
    t = rep["totals"]
    if not quiet:
        click.echo(f"{t['jobs']} jobs: {t['ok']} ok, {t['failed']} failed, {t['skipped']} "
                   f"skipped; {t['wall_seconds']:.2f} s, {fmt(t['mpx_per_s'], '.2f')} Mpx/s, "
                   f"{fmt(t['scenes_per_hour'], '.0f')} scenes/hour; report {rp}")
    if t["failed"]:
        failed = [r for r in rep["jobs"] if r["status"] == "failed"]
        lines = "\n  ".join(f"{r['id']} ({r['where']}): {r['error']}" for r in failed[:20])
        raise click.ClickException(f"{len(failed)} of {t['jobs']} jobs failed:\n  {lines}")
