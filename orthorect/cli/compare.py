"""``orthorect compare``: geometric shift and PSNR against a reference."""

from __future__ import annotations

import click

from .options import InputFile, check_paths, overwrite_option, write_json


@click.command()
@click.argument("ortho_path", metavar="ORTHO", type=InputFile())
@click.argument("reference", type=InputFile())
@click.option("--report", type=click.Path(dir_okay=False), default=None,
              help="Write the comparison (JSON) here.")
@click.option("--plot", type=click.Path(dir_okay=False), default=None, metavar="PNG",
              help="Checkerboard of ORTHO and REFERENCE, and their difference (PNG).")
@overwrite_option
def compare(ortho_path: str, reference: str, report: str | None, plot: str | None,
            overwrite: bool) -> None:
    """Geometric shift (phase correlation) and PSNR of ORTHO against a georeferenced REFERENCE."""
    check_paths({"--report": report, "--plot": plot},
                {"ORTHO": ortho_path, "REFERENCE": reference}, overwrite)
    from ..validate import compare as run

    res = run(ortho_path, reference)
    click.echo(f"{ortho_path} vs {reference}: shift {res['shift_px']:.4f} px "
               f"(rows {res['shift_rows_px']:+.4f}, cols {res['shift_cols_px']:+.4f}), "
               f"PSNR {res['psnr_db']:.2f} dB over {res['pixels']} px")
    if report:
        write_json(report, res)
    if plot:
        from ..plots import compare_plot

        compare_plot(plot, ortho_path, reference, res)
