"""The options of an ortho job, and the ``--co`` parser every front end shares (light: no
numpy, no GDAL; the command line imports it at start-up)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import OrthoError, UsageError


class OptionError(OrthoError, UsageError):
    """An ortho option whose value cannot be used (exit status 2 on the command line)."""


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


def canonical_resampling(name: str) -> str:
    """A resampling name as :data:`RESAMPLING` spells it (GDAL's ``near``, ``cubic`` mapped;
    any case); an unknown name is returned as given (refused later, naming the choices)."""
    key = str(name).strip().lower()
    return RESAMPLING_ALIASES.get(key, key)


def canonical_dtype(name: str | None) -> str | None:
    """An output type as numpy names it, from GDAL's name (``Byte``, ``Float32``, any case) or
    numpy's (``uint8``); None stays None (the image's own type).

    Raises OptionError naming the types.
    """
    if name is None:
        return None
    key = str(name).strip().lower()
    for gdal, npy in DTYPES.items():
        if key in (gdal.lower(), npy):
            return npy
    raise OptionError(f"-ot {name}: expected one of {', '.join(DTYPES)}")


@dataclass
class OrthoOptions:
    crs: str = "utm"
    res: float | None = None
    bounds: tuple[float, float, float, float] | None = None  # in the output CRS
    resampling: str = "bilinear"
    mode: str = "grid"  # grid | exact
    tolerance: float = 0.01  # px, grid mode
    nodata: float | None = None
    creation_options: dict = field(default_factory=dict)
    cog: bool = False
    device: str | None = None
    tile: int = 512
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

    @classmethod
    def from_mapping(cls, o: dict) -> OrthoOptions:
        """From the options by their command-line names (``co``, ``dem-resampling``, ...) as
        ``ortho`` and the batch manifest give them; missing ones take the defaults."""
        d = cls()
        bounds = o.get("bounds")
        return cls(crs=o.get("crs") or d.crs, res=o.get("res"),
                   bounds=tuple(bounds) if bounds else None,
                   resampling=o.get("resampling") or d.resampling,
                   mode=o.get("mode") or d.mode,
                   tolerance=d.tolerance if o.get("tolerance") is None else o["tolerance"],
                   nodata=o.get("nodata"), creation_options=dict(o.get("co") or {}),
                   cog=bool(o.get("cog")), device=o.get("device"),
                   tile=o.get("tile") or d.tile,
                   dem_bicubic=o.get("dem-resampling") == "bicubic",
                   quiet=o.get("quiet", True),
                   max_output_mpx=o.get("max-output-mpx") or d.max_output_mpx,
                   occlusion=o.get("occlusion") or d.occlusion,
                   occlusion_mask=o.get("occlusion-mask"),
                   dtype=o.get("dtype"), tap=d.tap if o.get("tap") is None else bool(o["tap"]),
                   dst_alpha=bool(o.get("dst-alpha")), dem_fill=o.get("dem-fill"))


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
