"""``orthorect info``: what a model says about its scene."""

from __future__ import annotations

import json

import click

from .options import HEIGHT, InputFile


@click.command()
@click.argument("model", type=InputFile())
@click.option("--height", default=0.0, show_default=True, type=HEIGHT,
              help="Reference height for the footprint and GSD (m, ellipsoidal).")
@click.option("--json", "as_json", is_flag=True, help="Print JSON instead of text.")
def info(model: str, height: float, as_json: bool) -> None:
    """Size, time span, footprint, ground sample distance and view angles of a scene."""
    from ..info import describe, format_text
    from ..open_model import open_model

    d = describe(open_model(model=model), height)
    click.echo(json.dumps(d, indent=1) if as_json else format_text(d))
