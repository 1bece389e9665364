"""The options of an ortho job: each option's value type, default and rules in one place
(:class:`OrthoOptions`, :func:`parse_value`, :func:`check_value`), and the ``--co`` parser every
front end shares (light: no numpy, no GDAL; the command line imports it at start-up).

The command line and the batch manifest only turn text into values (:func:`parse_value`); every
range and choice rule is :func:`check_value` / :meth:`OrthoOptions.validate`, so that a bad
value gets the same one-line message from ``ortho``, ``batch`` and the library (``--res 0:
expected a number > 0``) and a manifest cell (``jobs.csv row 3, key 'res': expected a number >
0, got 0``), and the library refuses it before any work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import OrthoError, UsageError


class OptionError(OrthoError, UsageError):
    """An ortho option whose value cannot be used (exit status 2 on the command line).

    ``key``: the option's long name (``res``, ``dem-fill``; None when not one option);
    ``detail``: the message as a manifest cell's error says it after its row and key
    (``expected a number > 0, got 0``; the message: ``--res 0: expected a number > 0``).
    """

    def __init__(self, message: str, key: str | None = None, detail: str | None = None):
        super().__init__(message)
        self.key, self.detail = key, detail if detail is not None else message


#: the image resampling methods (the order is :data:`orthorect.engine.resample.METHODS`'
#: kernel codes 0..3, a test holds them equal)
RESAMPLING = ("nearest", "bilinear", "bicubic", "lanczos")
#: GDAL's names of the same methods (``gdalwarp -r near|cubic``), accepted everywhere
RESAMPLING_ALIASES = {"near": "nearest", "cubic": "bicubic"}
MODES = ("grid", "exact")
DEM_RESAMPLING = ("bilinear", "bicubic")
#: --occlusion: off (no hidden-area pass, the default: see docs/true-ortho.md), mask (hidden
#: pixels flagged in the dataset mask, values kept), nodata (flagged and written as nodata)
OCCLUSION = ("off", "mask", "nodata")
#: output types by GDAL's name (``-ot``) -> numpy's name; numpy's names are accepted too
DTYPES = {"Byte": "uint8", "Int8": "int8", "UInt16": "uint16", "Int16": "int16",
          "UInt32": "uint32", "Int32": "int32", "Float32": "float32", "Float64": "float64"}
#: the integer output types' ranges and the float types' largest values (numpy's ``iinfo`` /
#: ``finfo``, written out so that this module needs no numpy; a test holds them equal)
INT_RANGES = {"uint8": (0, 255), "int8": (-128, 127), "uint16": (0, 65535),
              "int16": (-32768, 32767), "uint32": (0, 2**32 - 1),
              "int32": (-(2**31), 2**31 - 1)}
FLOAT_MAX = {"float32": 3.4028234663852886e38, "float64": 1.7976931348623157e308}
#: --tile: the output's tile size (px; with --cog also the COG's block size)
TILE_RANGE = (16, 4096)
COG_BLOCK = 512  # a COG's block size (px) for --tile 512 and over; a smaller --tile's own
#: heights of the ground (m) an option may give (``--dem-fill``, ``--height``):
#: ``orthorect.gcps.HEIGHT_RANGE`` (the Dead Sea shore to above Everest, with room), named here
#: so that the command line starts without numpy (a test holds them equal)
HEIGHTS = (-1000.0, 10000.0)


def canonical_resampling(name: str) -> str:
    """A resampling name as :data:`RESAMPLING` spells it (GDAL's ``near``, ``cubic`` mapped;
    any case); an unknown name is returned as given (refused later, naming the choices)."""
    key = str(name).strip().lower()
    return RESAMPLING_ALIASES.get(key, key)


def canonical_dtype(name: str | None) -> str | None:
    """An output type as numpy names it, from GDAL's name (``Byte``, ``Float32``, any case) or
    numpy's (``uint8``); None stays None (the image's own type); an unknown name is returned
    as given (refused by :func:`check_value`, naming the types)."""
    if name is None:
        return None
    key = str(name).strip().lower()
    for gdal, npy in DTYPES.items():
        if key in (gdal.lower(), npy):
            return npy
    return str(name).strip()


#: each option by its long name -> (its kind, what its values are): the one table the parser,
#: the rules and their messages read
_POSITIVE = "a number > 0"
_SPECS: dict[str, tuple[str, str]] = {
    "crs": ("str", "a CRS (utm or anything pyproj parses)"),
    "res": ("number", _POSITIVE),
    "res-y": ("number", _POSITIVE),
    "bounds": ("bounds", "4 numbers W S E N"),
    "resampling": ("choice", "one of " + ", ".join(RESAMPLING + tuple(RESAMPLING_ALIASES))),
    "mode": ("choice", "one of " + ", ".join(MODES)),
    "tolerance": ("number", _POSITIVE),
    "nodata": ("number", "a number"),
    "co": ("co", "KEY=VALUE pairs"),
    "cog": ("bool", "true or false"),
    "tile": ("int", f"an integer {TILE_RANGE[0]}..{TILE_RANGE[1]}"),
    "dem-resampling": ("choice", "one of " + ", ".join(DEM_RESAMPLING)),
    "device": ("str", "a device (P:D or a name substring)"),
    "dem-fill": ("number", f"a height {HEIGHTS[0]:g}..{HEIGHTS[1]:g} m"),
    "dtype": ("choice", "one of " + ", ".join(DTYPES)),
    "tap": ("bool", "true or false"),
    "dst-alpha": ("bool", "true or false"),
    "occlusion": ("choice", "one of " + ", ".join(OCCLUSION)),
    "occlusion-mask": ("str", "a file name"),
    "max-output-mpx": ("number", _POSITIVE),
}
#: the options with a rule, by long name (``--KEY`` on the command line, ``KEY`` in a manifest)
OPTION_NAMES = tuple(_SPECS)


def show(v: object, quote: bool = True) -> str:
    """A value as the messages show it: numbers as ``%g``, bounds spaced, text quoted (not
    with ``quote`` false: as typed on a command line)."""
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, list | tuple):
        return " ".join(show(x, quote) for x in v)
    return repr(v) if quote or not isinstance(v, str) else v


def option_error(key: str, what: str, value: object, name: str | None = None) -> OptionError:
    """The one message of a bad value, in its two forms: ``--KEY VALUE: expected WHAT`` (the
    command line's and the library's: ``name`` the option as given, ``--tr``) and, as its
    ``detail``, ``expected WHAT, got VALUE`` (a manifest cell's, after its row and key)."""
    return OptionError(f"{name or '--' + key} {show(value, quote=False)}: expected {what}",
                       key=key, detail=f"expected {what}, got {show(value)}")


def parse_bool(v: object, key: str = "value") -> bool:
    """``true/false, yes/no, on/off, 1/0`` (any case) or a JSON boolean."""
    if isinstance(v, bool):
        return v
    s = str(v).strip().lower()
    if s in ("1", "true", "yes", "y", "on"):
        return True
    if s in ("0", "false", "no", "n", "off"):
        return False
    raise option_error(key, "true or false", v)


def _to_float(key: str, v: object, what: str, name: str | None = None) -> float:
    if isinstance(v, bool):
        raise option_error(key, what, v, name)
    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond float64
        raise option_error(key, what, v, name) from None


def parse_number(key: str, v: object, name: str | None = None) -> float:
    """One number of option ``key`` (one of the 4 of ``--bounds W S E N``) from text."""
    return _to_float(key, v, _SPECS[key][1], name)


def parse_value(key: str, v: object, name: str | None = None) -> object:
    """An option's value from text (a command-line word, a manifest cell) or a JSON value:
    parsing only (numbers, the 4 numbers of bounds, names in their canonical spelling, booleans,
    ``KEY=VALUE`` pairs); the rules are :func:`check_value`'s. None stays None.

    Raises OptionError ``--KEY VALUE: expected WHAT``.
    """
    kind, what = _SPECS[key]
    if v is None:
        return None
    if kind == "number":
        return _to_float(key, v, what, name)
    if kind == "int":
        x = _to_float(key, v, what, name)
        if not math.isfinite(x) or x != int(x):
            raise option_error(key, what, v, name)
        return int(x)
    if kind == "bounds":
        parts = v.replace(",", " ").split() if isinstance(v, str) else v
        if not isinstance(parts, list | tuple) or len(parts) != 4:
            raise option_error(key, what, v, name)
        return tuple(_to_float(key, x, what, name) for x in parts)
    if kind == "bool":
        return parse_bool(v, key)
    if kind == "co":
        try:
            return parse_creation_options(v)
        except ValueError as exc:
            raise OptionError(f"--co {show(v, quote=False)}: {exc}", key=key,
                              detail=str(exc)) from None
    if not isinstance(v, str) or not v.strip():
        raise option_error(key, what, v, name)
    if key == "resampling":
        return canonical_resampling(v)
    if key == "dtype":
        return canonical_dtype(v)
    return v.strip().lower() if kind == "choice" else v.strip()


def check_value(key: str, v: object, name: str | None = None) -> object:
    """The rule of option ``key`` on its (parsed) value ``v``, which is returned; None (the
    default) passes. ``name``: the option as the user gave it (``--tr`` for ``res``).

    Raises OptionError ``--KEY VALUE: expected WHAT``.
    """
    kind, what = _SPECS[key]
    if v is None:
        return v
    bad = option_error(key, what, v, name)
    if kind == "number":
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise bad
        if key == "nodata":  # NaN is a float output's usual nodata; the type's range later
            return v
        if not math.isfinite(v):
            raise option_error(key, "a finite " + what.removeprefix("a "), v, name)
        if (what == _POSITIVE and not v > 0) or (
                key == "dem-fill" and not HEIGHTS[0] <= v <= HEIGHTS[1]):
            raise bad
    elif kind == "int":
        if isinstance(v, bool) or not isinstance(v, int) or not (
                TILE_RANGE[0] <= v <= TILE_RANGE[1]):
            raise bad
    elif kind == "bounds":
        if not (isinstance(v, list | tuple) and len(v) == 4 and all(
                isinstance(x, int | float) and math.isfinite(x) for x in v)):
            raise option_error(key, "4 finite numbers W S E N", v, name)
        w, s, e, n = v
        if not (w < e and s < n):
            raise option_error(key, "W < E and S < N", v, name)
    elif kind == "choice":
        allowed = {"resampling": RESAMPLING, "mode": MODES, "dem-resampling": DEM_RESAMPLING,
                   "occlusion": OCCLUSION, "dtype": tuple(DTYPES.values())}[key]
        if v not in allowed:
            raise bad
    elif kind == "bool":
        if not isinstance(v, bool):
            raise bad
    elif kind == "co":
        if not isinstance(v, dict):
            raise bad
    elif not isinstance(v, str) or not v.strip():
        raise bad
    return v


def check_nodata(nodata: float | None, dtype: str | None) -> None:
    """``--nodata`` must be a value of the output type (numpy's name; None: not known yet)."""
    if nodata is None or dtype is None:
        return
    if dtype in INT_RANGES:
        lo, hi = INT_RANGES[dtype]
        if not (math.isfinite(nodata) and nodata == int(nodata) and lo <= nodata <= hi):
            raise option_error("nodata", f"a value of the output type {dtype} (integers "
                                         f"{lo}..{hi})", nodata)
    elif dtype in FLOAT_MAX and not math.isnan(nodata) and abs(nodata) > FLOAT_MAX[dtype]:
        raise option_error("nodata", f"a value within the range of the output type {dtype}",
                           nodata)


def check_together(values: dict) -> None:
    """The rules between options (by long name; those absent or None are not known yet):
    ``--nodata`` a value of ``--dtype``; ``--tile`` under 512 with ``--cog`` (the COG's blocks
    then) a multiple of 16 unless a ``BLOCKSIZE`` creation option says the COG's own."""
    check_nodata(values.get("nodata"), values.get("dtype"))
    tile = values.get("tile")
    if (values.get("cog") and isinstance(tile, int) and tile < COG_BLOCK and tile % 16
            and "BLOCKSIZE" not in (values.get("co") or {})):
        raise OptionError(f"--tile {tile} with --cog: a COG's tiles are a multiple of 16 px",
                          key="tile", detail=f"{tile} with cog: a COG's tiles are a multiple "
                          "of 16 px")
    bs = (values.get("co") or {}).get("BLOCKSIZE")  # the COG's own tile size (GDAL's COG)
    if values.get("cog") and bs is not None and not (
            str(bs).isdigit() and int(bs) > 0 and int(bs) % 16 == 0):
        raise OptionError(f"--co BLOCKSIZE={bs} with --cog: a COG's tiles are a multiple of "
                          "16 px", key="co", detail=f"BLOCKSIZE={bs} with cog: a COG's tiles "
                          "are a multiple of 16 px")


@dataclass
class OrthoOptions:
    crs: str = "utm"
    res: float | None = None
    # the pixels' height (CRS units) when not res (gdalwarp -tr XRES YRES); None: square
    res_y: float | None = None
    bounds: tuple[float, float, float, float] | None = None  # in the output CRS
    resampling: str = "bilinear"
    mode: str = "grid"  # grid | exact
    tolerance: float = 0.01  # px, grid mode
    nodata: float | None = None
    creation_options: dict = field(default_factory=dict)
    cog: bool = False
    device: str | None = None
    # the tile the engine computes at a time (px a side): 1024 measured 15 % faster end to
    # end than 512 on 2 cores (a fourth of the per-tile host work and launches; 2048 no
    # faster, 768 between); the GeoTIFF's blocks stay 512 (plan.py), a COG's too
    tile: int = 1024
    dem_bicubic: bool = False
    error_samples: int = 64  # grid error: pixels sampled per 512 x 512 px of tile (>= 64)
    gdal_cache_mb: int = 256  # GDAL block cache while writing (MB)
    quiet: bool = True
    max_output_mpx: float = 20000.0  # refuse larger outputs (20 Gpx: 141k x 141k px)
    occlusion: str = "off"  # off | mask | nodata: pixels the DEM hides (true ortho)
    occlusion_mask: str | None = None  # uint8 GeoTIFF: 0 visible, 1 hidden, 255 no value
    # output type (numpy name; None: the image's); integer types clip to their range
    dtype: str | None = None
    # given bounds snapped outward to multiples of res (target-aligned pixels, gdalwarp -tap);
    # False: exactly the bounds (gdalwarp -te without -tap). The footprint is always snapped.
    tap: bool = True
    dst_alpha: bool = False  # an alpha band (255 where valid) instead of nodata
    # a height (m, in the DEM's datum) for the DEM's holes and beyond its ends; None: their
    # output pixels are nodata (counted and said)
    dem_fill: float | None = None

    def __post_init__(self) -> None:
        self.resampling = canonical_resampling(self.resampling)
        self.dtype = canonical_dtype(self.dtype)

    def by_name(self) -> dict:
        """The options by their long names (``res``, ``dem-resampling``, ``co`` ...), as
        :meth:`from_mapping` takes them."""
        out = {key: getattr(self, attr) for key, attr in FIELDS.items()}
        out["dem-resampling"] = "bicubic" if self.dem_bicubic else "bilinear"
        return out

    def validate(self) -> OrthoOptions:
        """Every option's rule (:func:`check_value`) and the rules between them
        (:func:`check_together`); returns self.

        Raises OptionError naming the first bad option by its command-line name and value.
        """
        values = self.by_name()
        for key, v in values.items():
            check_value(key, v)
        check_together(values)
        return self

    @classmethod
    def from_mapping(cls, o: dict) -> OrthoOptions:
        """From the options by their command-line names (``co``, ``dem-resampling``, ...) as
        ``ortho`` and the batch manifest give them, validated (:meth:`validate`); missing ones
        (or None) take the defaults."""
        d = cls().by_name()

        def get(key: str):
            return d[key] if o.get(key) is None else o[key]

        bounds = o.get("bounds")
        return cls(crs=get("crs"), res=o.get("res"), res_y=o.get("res-y"),
                   bounds=tuple(bounds) if bounds else None,
                   resampling=get("resampling"), mode=get("mode"), tolerance=get("tolerance"),
                   nodata=o.get("nodata"), creation_options=dict(o.get("co") or {}),
                   cog=bool(o.get("cog")), device=o.get("device"), tile=get("tile"),
                   dem_bicubic=get("dem-resampling") == "bicubic",
                   quiet=o.get("quiet", True), max_output_mpx=get("max-output-mpx"),
                   occlusion=get("occlusion"), occlusion_mask=o.get("occlusion-mask"),
                   dtype=o.get("dtype"), tap=bool(get("tap")),
                   dst_alpha=bool(o.get("dst-alpha")), dem_fill=o.get("dem-fill")).validate()


#: the :class:`OrthoOptions` fields by the options' long names (``dem-resampling`` is
#: ``dem_bicubic``, in :meth:`OrthoOptions.by_name`)
FIELDS = {"crs": "crs", "res": "res", "res-y": "res_y", "bounds": "bounds",
          "resampling": "resampling", "mode": "mode", "tolerance": "tolerance", "nodata": "nodata",
          "co": "creation_options", "cog": "cog", "tile": "tile", "device": "device",
          "dem-fill": "dem_fill", "dtype": "dtype", "tap": "tap", "dst-alpha": "dst_alpha",
          "occlusion": "occlusion", "occlusion-mask": "occlusion_mask",
          "max-output-mpx": "max_output_mpx"}


def defaults_by_name() -> dict:
    """The ortho defaults by the options' long names: the command line's and the manifest's
    defaults (one source: :class:`OrthoOptions`)."""
    return OrthoOptions().by_name()


def parse_creation_options(v: object) -> dict:
    """GeoTIFF creation options from ``KEY=VALUE`` items: a list, a dict, or one string with
    the items separated by ``;`` or white space. Keys are upper-cased.

    Raises ValueError naming the item that is not ``KEY=VALUE``.
    """
    if isinstance(v, dict):
        items = [f"{k}={val}" for k, val in v.items()]
    elif isinstance(v, list | tuple):
        items = [str(x) for x in v]
    elif isinstance(v, str):
        items = [x for x in v.replace(";", " ").split() if x]
    else:
        raise ValueError(f"expected KEY=VALUE pairs, got {v!r}")
    out = {}
    for it in items:
        if "=" not in it:
            raise ValueError(f"expected KEY=VALUE, got {it!r}")
        k, val = it.split("=", 1)
        out[k.strip().upper()] = val.strip()
    return out
