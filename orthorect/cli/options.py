"""What the commands share: ``--co`` parsing, the ortho options, the progress line, JSON
reports."""

from __future__ import annotations

import json
import math
import sys
import threading
import time

import click

from ..ortho.options import DEM_RESAMPLING, MODES, RESAMPLING, parse_creation_options

#: heights of the ground (m) an option may give: ``orthorect.gcps.HEIGHT_RANGE`` (the Dead Sea
#: shore to above Everest, with room), and the largest image
#: (``orthorect.scene.limits.MAX_LINES`` / ``MAX_SAMPLES``); named here so that the command line
#: starts without numpy (a test holds them equal)
HEIGHTS = (-1000.0, 10000.0)
MAX_LINES, MAX_SAMPLES = 10_000_000, 1_000_000


class Finite(click.ParamType):
    """A finite number in ``[lo, hi]`` (``lo_open``: ``> lo``): click's FloatRange lets NaN
    through, and an infinite ``--res`` or height means nothing. A bad value is a one-line
    :class:`~orthorect.errors.UsageError` naming the option (exit status 2)."""

    name = "float"

    def __init__(self, lo: float | None = None, hi: float | None = None,
                 lo_open: bool = False):
        self.lo, self.hi, self.lo_open = lo, hi, lo_open

    def convert(self, value, param, ctx):
        from ..errors import UsageError

        name = (param.opts[0] if param is not None and param.opts else
                getattr(param, "human_readable_name", "value"))
        try:
            x = float(value)
        except (TypeError, ValueError, OverflowError):
            raise UsageError(f"{name} {value}: not a number") from None
        if not math.isfinite(x):
            raise UsageError(f"{name} {value}: not a finite number")
        if self.lo is not None and (x < self.lo or (self.lo_open and x == self.lo)):
            raise UsageError(f"{name} {value}: must be {'>' if self.lo_open else '>='} "
                             f"{self.lo:g}")
        if self.hi is not None and x > self.hi:
            raise UsageError(f"{name} {value}: must be <= {self.hi:g}")
        return x

    def __repr__(self) -> str:
        return f"Finite({self.lo}, {self.hi})"


#: a positive finite number (``--res``, ``--tolerance``, ``--max-error`` ...)
POSITIVE = Finite(0.0, lo_open=True)
#: a height of the ground (m)
HEIGHT = Finite(*HEIGHTS)


def parse_co(values, param_hint: str = "--co") -> dict:
    """``--co KEY=VALUE`` items as a dict (keys upper-cased); a bad item is a usage error."""
    try:
        return parse_creation_options(list(values))
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint=param_hint) from None


overwrite_option = click.option(
    "--overwrite", is_flag=True,
    help="Replace outputs that exist (otherwise an existing output is refused).")


def limit_option(name: str, default: float, text: str):
    """A ``> 0`` limit with its default shown (``--max-error``, ``--max-output-mpx``)."""
    return click.option(name, default=default, show_default=True, type=POSITIVE, help=text)


def check_paths(outputs: dict, inputs: dict, overwrite: bool) -> None:
    """:func:`orthorect.io.outputs.check_outputs` before any work (a usage error, exit 2)."""
    from ..io.outputs import check_outputs

    check_outputs(outputs, inputs, overwrite)


def ortho_options(defaults: bool = True):
    """The ortho options of ``ortho`` (``defaults``: with the ortho defaults) and of ``batch``
    (without: a value left out takes each job's own or the ortho default)."""

    def d(value):
        return value if defaults else None

    def h(text: str) -> str:  # batch: the value every job takes unless its row says otherwise
        return text if defaults else "For every job without its own value: " + text

    opts = [
        click.option("--crs", default=d("utm"), show_default=defaults,
                     help=h("Output CRS: utm (zone of the scene centre) or anything pyproj "
                          "parses.")),
        click.option("--res", type=POSITIVE, default=None,
                     help=h("Output resolution in CRS units (default: the GSD, rounded).")),
        click.option("--bounds", type=Finite(), nargs=4, default=None, metavar="W S E N",
                     help=h("Output bounds in the output CRS (default: the footprint on the "
                          "DEM).")),
        click.option("--resampling", default=d("bilinear"), show_default=defaults,
                     type=click.Choice(list(RESAMPLING))),
        click.option("--mode", default=d("grid"), show_default=defaults,
                     type=click.Choice(list(MODES)),
                     help=h("grid: 3-D inverse grid with a measured error; exact: the exact "
                          "inverse per pixel.")),
        click.option("--tolerance", default=d(0.01), show_default=defaults, type=POSITIVE,
                     help=h("Grid mode: largest interpolation error allowed (px), measured per "
                          "tile.")),
        click.option("--nodata", type=float, default=None,
                     help=h("Output nodata (default 0 for integers, NaN for floats).")),
        click.option("--co", "co", multiple=True, metavar="KEY=VALUE",
                     help=h("GeoTIFF creation option (repeatable), e.g. --co COMPRESS=DEFLATE.")),
        click.option("--cog", is_flag=True, default=False if defaults else None,
                     help=h("Write a Cloud Optimized GeoTIFF.")),
        click.option("--tile", default=d(512), show_default=defaults,
                     type=click.IntRange(16, 4096), help=h("Output tile size (px).")),
        click.option("--dem-resampling", default=d("bilinear"), show_default=defaults,
                     type=click.Choice(list(DEM_RESAMPLING))),
        click.option("--device", default=None,
                     help=h("OpenCL device: P:D or a name substring (default: "
                          "ORTHORECT_DEVICE).")),
    ]

    def decorate(f):
        for o in reversed(opts):
            f = o(f)
        return f

    return decorate


class ProgressLine:
    """One line on a terminal, redrawn in place: ``label [#####.....] done/total unit`` and an
    optional tail (what runs now). Thread-safe; draws at most every 0.1 s (and at the end)."""

    def __init__(self, label: str, unit: str, total: int = 0, enabled: bool = True,
                 stream=None):
        self.label, self.unit, self.total = label, unit, total
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.done = 0
        self.extra = ""
        self.tail = ""
        self._last = 0.0
        self._lock = threading.Lock()

    def update(self, done: int, total: int | None = None, tail: str | None = None,
               extra: str | None = None, force: bool = False) -> None:
        with self._lock:
            self.done = done
            self.total = self.total if total is None else total
            self.tail = self.tail if tail is None else tail
            self.extra = self.extra if extra is None else extra
            if force or self.done == self.total or time.monotonic() - self._last > 0.1:
                self.draw()

    def draw(self) -> None:
        if not self.enabled:
            return
        self._last = time.monotonic()
        width = 30
        k = int(width * self.done / max(self.total, 1))
        line = (f"{self.label} [{'#' * k}{'.' * (width - k)}] {self.done}/{self.total} "
                f"{self.unit}{self.extra}{self.tail}")
        self.stream.write(f"\r{line}\x1b[K")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def write_json(path: str, doc: dict) -> None:
    """A JSON report, written whole or not at all."""
    from ..io.raster import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
