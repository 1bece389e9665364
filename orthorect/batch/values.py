"""The ortho options of a batch job: their defaults and the parser of each value as a manifest
cell (a string) or a JSON value gives it (see docs/batch.md)."""

from __future__ import annotations

import math

from ..ortho.options import (
    DEM_RESAMPLING,
    DTYPES,
    MODES,
    OCCLUSION,
    RESAMPLING,
    RESAMPLING_ALIASES,
    OptionError,
    OrthoOptions,
    canonical_dtype,
    canonical_resampling,
    parse_creation_options,
)

_D = OrthoOptions()
#: the ortho defaults by their command-line names (from OrthoOptions: one source of truth)
ORTHO_DEFAULTS: dict = {
    "crs": _D.crs, "res": _D.res, "bounds": _D.bounds, "resampling": _D.resampling,
    "mode": _D.mode, "tolerance": _D.tolerance, "nodata": _D.nodata,
    "co": dict(_D.creation_options), "cog": _D.cog, "tile": _D.tile,
    "dem-resampling": "bicubic" if _D.dem_bicubic else "bilinear", "device": _D.device,
    "dem-fill": _D.dem_fill,
    # --tr is res (square pixels), --te is bounds with tap false: no columns of their own;
    # --threads is the process's (PoCL reads it once per process), not a job's
    "dtype": _D.dtype, "tap": _D.tap, "dst-alpha": _D.dst_alpha,
    "stac": False,  # a STAC Item beside the output (not an OrthoOptions field: a product)
    "occlusion": _D.occlusion,  # true ortho (docs/true-ortho.md); a mask file is ortho's only
}


def _bad(what: str, v: object) -> ValueError:
    return ValueError(f"expected {what}, got {v!r}")


def _p_float(v: object, positive: bool = False, finite: bool = True) -> float:
    """A number (``finite``: not NaN or infinite; ``positive``: > 0)."""
    what = "a number" + (" > 0" if positive else "")
    try:
        x = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond float64
        raise _bad(what, v) from None
    if finite and not math.isfinite(x):
        raise _bad("a finite number" + (" > 0" if positive else ""), v)
    if isinstance(v, bool) or (positive and not x > 0):
        raise _bad(what, v)
    return x


def _p_positive(v: object) -> float:
    return _p_float(v, positive=True)


def _p_nodata(v: object) -> float:
    return _p_float(v, finite=False)  # NaN is a float output's usual nodata


def _p_bounds(v: object) -> tuple[float, float, float, float]:
    parts = v.replace(",", " ").split() if isinstance(v, str) else v
    if not isinstance(parts, list | tuple) or len(parts) != 4:
        raise _bad("4 numbers W S E N", v)
    b = tuple(_p_float(x) for x in parts)
    if not (b[0] < b[2] and b[1] < b[3]):
        raise _bad("W < E and S < N", v)
    return b  # type: ignore[return-value]


def _p_choice(choices: tuple[str, ...]):
    def parse(v: object) -> str:
        if not isinstance(v, str) or v.strip().lower() not in choices:
            raise _bad("one of " + ", ".join(choices), v)
        return v.strip().lower()

    return parse


def _p_int_range(lo: int, hi: int):
    def parse(v: object) -> int:
        try:
            x = float(v)  # type: ignore[arg-type]
        except (TypeError, ValueError, OverflowError):
            raise _bad(f"an integer {lo}..{hi}", v) from None
        if isinstance(v, bool) or not lo <= x <= hi or x != int(x):
            raise _bad(f"an integer {lo}..{hi}", v)
        return int(x)

    return parse


def _p_bool(v: object) -> bool:
    if isinstance(v, bool):
        return v
    s = str(v).strip().lower()
    if s in ("1", "true", "yes", "y", "on"):
        return True
    if s in ("0", "false", "no", "n", "off"):
        return False
    raise _bad("true or false", v)


def _p_resampling(v: object) -> str:
    """A resampling method, GDAL's names (near, cubic) accepted."""
    return canonical_resampling(
        _p_choice(RESAMPLING + tuple(RESAMPLING_ALIASES))(v))


def _p_dtype(v: object) -> str:
    """An output type by GDAL's name (Byte, UInt16, Float32 ...) or numpy's."""
    try:
        return canonical_dtype(v if isinstance(v, str) else repr(v))  # type: ignore[return-value]
    except OptionError:
        raise _bad("one of " + ", ".join(DTYPES), v) from None


def _p_str(v: object) -> str:
    if not isinstance(v, str) or not v.strip():
        raise _bad("a string", v)
    return v.strip()


OPTION_PARSERS = {
    "crs": _p_str,
    "res": _p_positive,
    "bounds": _p_bounds,
    "resampling": _p_resampling,
    "mode": _p_choice(MODES),
    "tolerance": _p_positive,
    "nodata": _p_nodata,
    "co": parse_creation_options,
    "cog": _p_bool,
    "tile": _p_int_range(16, 4096),
    "dem-resampling": _p_choice(DEM_RESAMPLING),
    "device": _p_str,
    "dem-fill": _p_float,
    "dtype": _p_dtype,
    "tap": _p_bool,
    "dst-alpha": _p_bool,
    "stac": _p_bool,
    "occlusion": _p_choice(OCCLUSION),
}
"""Each ortho option by its command-line name: value -> parsed value; ValueError names what was
expected."""
