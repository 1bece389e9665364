"""The options of an ortho job, and the ``--co`` parser every front end shares (light: no
numpy, no GDAL; the command line imports it at start-up)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import OrthoError, UsageError


class OptionError(OrthoError, UsageError):
    """An ortho option whose value cannot be used (exit status 2 on the command line)."""


RESAMPLING = ("nearest", "bilinear", "bicubic", "lanczos")
MODES = ("grid", "exact")
DEM_RESAMPLING = ("bilinear", "bicubic")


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
                   max_output_mpx=o.get("max-output-mpx") or d.max_output_mpx)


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
