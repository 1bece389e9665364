"""``orthorect experiment``: the papers' experiments on simulated scenes."""

from __future__ import annotations

import click


@click.command()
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
    from ..refine import experiments

    if name == "zy3-los":
        r = experiments.zy3_los(out, size=size or 2048, seed=seed)
        md = experiments.zy3_markdown(r)
    else:
        r = experiments.spot5_qde(out, size=size, seed=seed)
        md = experiments.spot5_markdown(r)
    click.echo(md)
    click.echo(f"tables written to {out}/{name}.json and {out}/{name}.md")
