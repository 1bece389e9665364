"""``orthorect bench``: orthorect beside gdalwarp and OTB (when installed) on the same synthetic
jobs, on this machine (:mod:`orthorect.benchmark`)."""

from __future__ import annotations

import click

from .options import check_paths, overwrite_option, quiet_option


@click.command("bench")
@click.option("--size", default=8000, show_default=True, type=click.IntRange(256, 40000),
              help="Lines and samples of the simulated scene (output ~1.5 x as many pixels; "
                   "8000: ~2 min with gdalwarp on 2 cores; a small scene measures mostly "
                   "the start-up).")
@click.option("--repeat", default=3, show_default=True, type=click.IntRange(1, 20),
              help="Runs of every tool, alternated; the best is kept.")
@click.option("--jobs", default="rpc,rigorous", show_default=True,
              help="Comma-separated: rpc (orthorect with the image's RPC), rigorous "
                   "(orthorect with the rigorous model); peers always take the RPC.")
@click.option("--device", default=None,
              help="OpenCL device of orthorect's runs (index P:D or a name; see "
                   "`orthorect devices`).")
@click.option("--work-dir", type=click.Path(file_okay=False), default=None,
              help="Folder for the scene and the outputs, kept (default: a temporary one, "
                   "removed). A scene of the same size already there is reused.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None,
              help="Write the report as JSON.")
@click.option("--plot", type=click.Path(dir_okay=False), default=None, metavar="PNG",
              help="Bar chart of every tool's output Mpx/s.")
@click.option("--no-peers", is_flag=True, help="Run orthorect and the I/O floor only.")
@overwrite_option
@quiet_option("No progress lines.")
def bench(size, repeat, jobs, device, work_dir, json_path, plot, no_peers, overwrite,
          quiet) -> None:
    """Time orthorect, the I/O floor and each peer found (gdalwarp, OTB) on the same jobs,
    check that the outputs agree, print a table (best seconds, Mpx/s, ratio, peak RSS,
    agreement)."""
    from ..errors import UsageError

    names = tuple(j.strip() for j in jobs.split(",") if j.strip())
    from ..benchmark import JOBS

    bad = [j for j in names if j not in JOBS]
    if not names or bad:
        raise UsageError(f"--jobs {jobs!r}: expected a comma-separated list of {', '.join(JOBS)}")
    check_paths({"--json": json_path, "--plot": plot}, {}, overwrite)
    if device:  # a bad device name is a one-line error before the scene is built
        from ..engine.device import choose_device

        choose_device(device)
    import tempfile
    from pathlib import Path

    from ..benchmark import bar_chart, find_peers, run_bench, save_json, table

    def say(text: str) -> None:
        if not quiet:
            click.echo(f"bench: {text}", err=True)

    peers = {} if no_peers else find_peers()
    say("peers found: " + (", ".join(peers) or "none"))
    with tempfile.TemporaryDirectory(prefix="orthorect-bench-") as tmp:
        folder = Path(work_dir) if work_dir else Path(tmp)
        rep = run_bench(folder, size, repeat, names, device, peers, progress=say)
    click.echo(table(rep))
    if json_path:
        save_json(rep, json_path)
    if plot:
        bar_chart(rep, plot)
