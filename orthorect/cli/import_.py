"""``orthorect import``: a vendor product's metadata into a scene model."""

from __future__ import annotations

import sys

import click


@click.command("import")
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

    from ..readers import read_dimap_physical, read_spot5_dimap, read_spot5_geom, read_zy3
    from ..readers.detect import ProductError, detect_product
    from ..scene import save

    log = logging.getLogger("orthorect.readers")
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    handler.setLevel(logging.INFO)
    level = log.level
    log.addHandler(handler)
    if log.getEffectiveLevel() > logging.INFO:
        log.setLevel(logging.INFO)
    try:
        try:
            kind = fmt if fmt != "auto" else detect_product(product)
        except ProductError as exc:
            raise click.UsageError(str(exc)) from None
        readers = {"zy3": read_zy3, "pleiades": read_dimap_physical,
                   "spot5-geom": read_spot5_geom, "spot5-dimap": read_spot5_dimap}
        scene = readers[kind](product)
    finally:
        log.removeHandler(handler)
        log.setLevel(level)
    save(scene, out)
    click.echo(f"{kind}: {scene.lines} lines x {scene.samples} samples -> {out}")
