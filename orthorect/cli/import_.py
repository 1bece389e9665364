"""``orthorect import``: a vendor product's metadata into a scene model."""

from __future__ import annotations

import logging

import click

from .options import check_paths, overwrite_option

#: the formats of :data:`orthorect.readers.READERS` (named here so that the command line starts
#: without loading the readers; a test holds the two equal)
FORMATS = ("zy3", "pleiades", "spot5-geom", "spot5-dimap")


@click.command("import")
@click.argument("product", type=click.Path(exists=True))
@click.option("-o", "--out", "out", required=True, type=click.Path(dir_okay=False),
              help="The scene model to write (orthorect-scene/1 JSON).")
@click.option("--format", "fmt", default="auto", show_default=True,
              type=click.Choice(["auto", *FORMATS]),
              help="Force the product format instead of detecting it from the files.")
@overwrite_option
def import_(product: str, out: str, fmt: str, overwrite: bool) -> None:
    """Read a vendor product's metadata into an orthorect-scene/1 model.

    \b
    zy3          a folder with ZY-3's *_att.txt, *_gps.txt, *_imagingTime.txt, *.cbr, NAD.txt
    pleiades     a DIMAP v1.4 PHRDIMAP_*.XML (physical model)
    spot5-geom   an OSSIM keyword list of a SPOT-5 scene (ossimSpot5Model)
    spot5-dimap  a SPOT-5 DIMAP METADATA.DIM (Dimap_Document, MISSION SPOT)

    The conventions a reader had to choose are printed on stderr.
    """
    check_paths({"--out": out}, {"PRODUCT": product}, overwrite)
    from ..readers import ProductError, read_product
    from ..scene import save

    log = logging.getLogger("orthorect.readers")
    handler = _Kept()  # the conventions are said once the product has been read
    level = log.level
    log.addHandler(handler)
    if log.getEffectiveLevel() > logging.INFO:
        log.setLevel(logging.INFO)
    try:
        kind, scene = read_product(product, fmt)
    except ProductError as exc:
        raise click.UsageError(str(exc)) from None
    finally:
        log.removeHandler(handler)
        log.setLevel(level)
    save(scene, out)
    for line in handler.lines:
        click.echo(line, err=True)
    click.echo(f"{kind}: {scene.lines} lines x {scene.samples} samples -> {out}")


class _Kept(logging.Handler):
    """The log lines of a reader, kept to be shown after it succeeded (a product it refuses
    gets its one error line alone)."""

    def __init__(self):
        super().__init__(logging.INFO)
        self.setFormatter(logging.Formatter("%(message)s"))
        self.lines: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append(self.format(record))
