"""What the commands share: ``--co`` parsing, the ortho options, the progress line, JSON
reports."""

from __future__ import annotations

import logging
import math

import click

from ..ortho.options import (
    DEM_RESAMPLING,
    DTYPES,
    HEIGHTS,
    MODES,
    RESAMPLING,
    RESAMPLING_ALIASES,
    TILE_RANGE,
    OrthoOptions,
    check_together,
    check_value,
    parse_creation_options,
    parse_number,
    parse_value,
)
from ..progress import ProgressBar

#: the largest image (``orthorect.scene.limits.MAX_LINES`` / ``MAX_SAMPLES``); named here so
#: that the command line starts without numpy (a test holds them equal, and ``HEIGHTS``, from
#: ortho/options.py, equal to ``orthorect.gcps.HEIGHT_RANGE``)
MAX_LINES, MAX_SAMPLES = 10_000_000, 1_000_000
#: the ortho defaults (the command line's are OrthoOptions', not literals of their own)
ORTHO_DEFAULTS = OrthoOptions().by_name()


class InputFile(click.Path):
    """An input file: it exists, is not a folder, and is a regular file (a FIFO or a device
    would block the reader for ever or be read as garbage); ``-`` with ``allow_dash``."""

    def __init__(self, allow_dash: bool = False):
        super().__init__(exists=True, dir_okay=False, allow_dash=allow_dash)

    def convert(self, value, param, ctx):
        import os
        import stat

        rv = super().convert(value, param, ctx)
        if not (self.allow_dash and str(value) == "-"):
            if not stat.S_ISREG(os.stat(rv).st_mode):
                self.fail(f"{click.format_filename(value)!r} is not a regular file (a FIFO, "
                          "socket or device cannot be read as an input)", param, ctx)
        return rv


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


class OrthoValue(click.ParamType):
    """An ortho option's value: parsed only (text -> number, canonical names) by
    :func:`orthorect.ortho.options.parse_value`; its rules are the options' own
    (:func:`~orthorect.ortho.options.check_value`, applied by :func:`ortho_values`), so that
    ``ortho``, ``batch`` and a manifest cell say the same of a bad value."""

    def __init__(self, key: str, metavar: str | None = None, element: bool = False):
        self.key, self.metavar, self.name, self.element = key, metavar, key, element

    def convert(self, value, param, ctx):
        if value is None or not isinstance(value, str):
            return value  # a default, already a value
        name = param.opts[0] if param is not None and param.opts else None
        if self.element:  # one number of --bounds W S E N / --tr XRES YRES
            return parse_number(self.key, value, name)
        return parse_value(self.key, value, name)

    def get_metavar(self, param, ctx=None) -> str | None:
        return self.metavar

    def __repr__(self) -> str:
        return f"OrthoValue({self.key!r})"


def _choices(*names) -> str:
    return "[" + "|".join(n for group in names for n in group) + "]"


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
    (without: a value left out takes each job's own or the ortho default); GDAL's names
    (``gdalwarp -r -tr -te -tap -ot -dstalpha``) beside ours. :func:`ortho_values` turns the
    parsed values into the options by their manifest names."""

    def d(key: str):
        return ORTHO_DEFAULTS[key] if defaults else None

    def h(text: str) -> str:  # batch: the value every job takes unless its row says otherwise
        return text if defaults else "For every job without its own value: " + text

    opts = [
        click.option("--crs", default=d("crs"), show_default=defaults,
                     help=h("Output CRS: utm (zone of the scene centre) or anything pyproj "
                          "parses.")),
        click.option("--res", type=OrthoValue("res", "FLOAT"), default=None,
                     help=h("Output resolution in CRS units (default: the GSD, rounded).")),
        click.option("--tr", type=OrthoValue("res", element=True), nargs=2, default=None,
                     metavar="XRES YRES",
                     help=h("As gdalwarp -tr: the pixels' width and height in CRS units.")),
        click.option("--bounds", type=OrthoValue("bounds", element=True), nargs=4, default=None,
                     metavar="W S E N",
                     help=h("Output bounds in the output CRS, snapped outward to multiples of "
                          "the resolution (as gdalwarp -te -tap; default: the footprint on "
                          "the DEM, snapped).")),
        click.option("--te", type=OrthoValue("bounds", element=True), nargs=4, default=None,
                     metavar="W S E N",
                     help=h("Exact output bounds, as gdalwarp -te: the grid starts at W N, "
                          "round((E-W)/res) pixels across; snapped with --tap.")),
        click.option("--tap", is_flag=True, default=None,
                     help=h("Target-aligned pixels: --te snapped outward to multiples of the "
                          "resolution (what --bounds and the default footprint do).")),
        click.option("-r", "--resampling", default=d("resampling"), show_default=defaults,
                     type=OrthoValue("resampling", _choices(RESAMPLING, RESAMPLING_ALIASES)),
                     help=h("Resampling of the image (near = nearest, cubic = bicubic: Keys "
                          "a = -0.5; lanczos: Lanczos-3).")),
        click.option("-ot", "--dtype", default=None, metavar="TYPE",
                     type=OrthoValue("dtype", "TYPE"),
                     help=h("Output type, as gdalwarp -ot: " + ", ".join(DTYPES) + " (or "
                          "numpy's names; default: the image's); integers clip to their "
                          "range.")),
        click.option("--dst-alpha", is_flag=True, default=None,
                     help=h("An alpha band (255, or the type's largest value, where valid) "
                          "instead of nodata; an image's own alpha band is kept as one.")),
        click.option("--mode", default=d("mode"), show_default=defaults,
                     type=OrthoValue("mode", _choices(MODES)),
                     help=h("grid: 3-D inverse grid with a measured error; exact: the exact "
                          "inverse per pixel.")),
        click.option("--tolerance", default=d("tolerance"), show_default=defaults,
                     type=OrthoValue("tolerance", "FLOAT"),
                     help=h("Grid mode: largest interpolation error allowed (px), measured per "
                          "tile.")),
        click.option("--nodata", type=OrthoValue("nodata", "FLOAT"), default=None,
                     help=h("Output nodata (default 0 for integers, NaN for floats).")),
        click.option("--co", "co", multiple=True, metavar="KEY=VALUE",
                     help=h("GeoTIFF creation option (repeatable), e.g. --co COMPRESS=DEFLATE.")),
        click.option("--cog", is_flag=True, default=False if defaults else None,
                     help=h("Write a Cloud Optimized GeoTIFF.")),
        click.option("--tile", default=d("tile"), show_default=defaults,
                     type=OrthoValue("tile", "{}..{}".format(*TILE_RANGE)),
                     help=h("Tile the engine computes at a time (px a side); the GeoTIFF's "
                            "blocks are 512 px, a COG's too (or --tile when smaller).")),
        click.option("--dem-resampling", default=d("dem-resampling"), show_default=defaults,
                     type=OrthoValue("dem-resampling", _choices(DEM_RESAMPLING))),
        click.option("--device", default=None,
                     help=h("OpenCL device: P:D or a name substring (default: "
                          "ORTHORECT_DEVICE).")),
        click.option("--dem-fill", type=OrthoValue("dem-fill", "H"), default=None,
                     help=h("Height (m, in the DEM's datum) where the DEM has holes or ends "
                          "(default: those pixels are nodata, counted and said).")),
    ]

    def decorate(f):
        for o in reversed(opts):
            f = o(f)
        return f

    return decorate


#: click's names of the :func:`ortho_options` -> their manifest names (``ortho_values``)
_ORTHO_NAMES = {"crs": "crs", "resampling": "resampling", "mode": "mode",
                "tolerance": "tolerance", "nodata": "nodata", "cog": "cog", "tile": "tile",
                "dem_resampling": "dem-resampling", "device": "device", "dtype": "dtype",
                "dst_alpha": "dst-alpha", "dem_fill": "dem-fill"}


def ortho_values(v: dict) -> dict:
    """The ortho options by their manifest names (what ``OrthoOptions.from_mapping`` and the
    batch defaults take) from the values :func:`ortho_options` parsed, those given only:
    ``--tr X Y`` is ``res`` (and ``res-y`` when Y is not X), ``--te`` is ``bounds`` exactly
    (``tap`` false unless ``--tap``), ``--co`` items a dict. Each value is held to its rule
    here, before any work (:func:`~orthorect.ortho.options.check_value`, the manifest's and
    the library's); disagreeing options are a usage error."""
    from ..errors import UsageError

    out = {_ORTHO_NAMES[k]: v[k] for k in _ORTHO_NAMES if v.get(k) is not None}
    res, tr = v.get("res"), v.get("tr")
    if tr:
        x, y = (check_value("res", t, "--tr") for t in tr)
        if res is not None and res != x:
            raise UsageError(f"--res {res:g} and --tr {x:g} {y:g} disagree; give one")
        out["res"] = x
        if abs(x - y) > 1e-12 * max(x, y):  # rectangular pixels
            out["res-y"] = y
    elif res is not None:
        out["res"] = res
    bounds, te = v.get("bounds"), v.get("te")
    if bounds and te:
        raise UsageError("give --bounds (snapped) or --te (exact), not both")
    if bounds:
        out["bounds"] = tuple(bounds)
    elif te:
        out["bounds"], out["tap"] = check_value("bounds", tuple(te), "--te"), bool(v.get("tap"))
    if v.get("co"):
        out["co"] = parse_co(v["co"])
    for key, value in out.items():
        check_value(key, value)
    check_together(out)
    return out


def _set_verbosity(ctx: click.Context, param: click.Parameter, value):
    """``-q`` / ``-v`` / ``-vv``: the level of the ``orthorect`` loggers' messages on stderr
    (errors only / info / debug; warnings by default)."""
    key = f"orthorect.{param.name}"  # the group's -v and the command's add up
    ctx.meta[key] = max(ctx.meta.get(key) or 0, value or 0)
    quiet, verbose = ctx.meta.get("orthorect.quiet"), ctx.meta.get("orthorect.verbose") or 0
    level = (logging.ERROR if quiet else logging.DEBUG if verbose >= 2 else
             logging.INFO if verbose == 1 else logging.WARNING)
    setup_logging(level)
    return value


class _EchoHandler(logging.Handler):
    """A logging handler writing through click (the stderr of the moment, as CliRunner swaps
    it): ``orthorect: warning: ...`` for warnings and errors, the message for info."""

    def emit(self, record: logging.LogRecord) -> None:
        msg = record.getMessage()
        if record.levelno >= logging.WARNING:
            msg = f"orthorect: {record.levelname.lower()}: {msg}"
        elif record.levelno < logging.INFO:
            msg = f"[{record.name}] {msg}"
        click.echo(msg, err=True)


def setup_logging(level: int) -> None:
    """One handler on the ``orthorect`` logger at ``level`` (installed once per process)."""
    log = logging.getLogger("orthorect")
    handler = next((h for h in log.handlers if getattr(h, "_orthorect", False)), None)
    if handler is None:
        handler = _EchoHandler(level)
        handler._orthorect = True  # type: ignore[attr-defined]
        log.addHandler(handler)
    handler.setLevel(level)
    log.setLevel(min(level, logging.INFO))  # the handler's level filters


def quiet_option(text: str = "Errors only: no warnings, no progress bar, no summary."):
    """``-q/--quiet`` (its value passed on: the commands with a progress bar read it)."""
    return click.option("-q", "--quiet", is_flag=True, callback=_set_verbosity,
                        is_eager=True, help=text)


def add_verbosity(cmd: click.Command) -> click.Command:
    """``-v/--verbose`` (repeatable) on ``cmd``, and ``-q/--quiet`` unless it has its own."""
    names = {p.name for p in cmd.params}
    if "verbose" not in names:
        cmd.params.append(click.Option(["-v", "--verbose"], count=True, expose_value=False,
                                       callback=_set_verbosity, is_eager=True,
                                       help="More messages on stderr (-vv: debug)."))
    if "quiet" not in names:
        cmd.params.append(click.Option(["-q", "--quiet"], is_flag=True, expose_value=False,
                                       callback=_set_verbosity, is_eager=True,
                                       help="Errors only on stderr."))
    return cmd


def _set_threads(ctx: click.Context, param: click.Parameter, value):
    if value is not None:
        from ..engine.device import set_threads

        set_threads(value)
    return value


def threads_option(*names: str):
    """``--threads N``: PoCL's CPU threads for this run (set before any device is used)."""
    return click.option(*(names or ("--threads",)), "threads", type=click.IntRange(1, 1024),
                        default=None, callback=_set_threads, expose_value=False,
                        help="CPU threads of the OpenCL CPU device (PoCL; default: all "
                             "cores).")


#: the command line's progress bar (tqdm; one implementation: :mod:`orthorect.progress`)
ProgressLine = ProgressBar


def write_json(path: str, doc: dict) -> None:
    """A JSON report, written whole or not at all."""
    from ..io.outputs import write_json as write

    write(path, doc)
