"""What every RPC reader shares: the file checks, numbers whose errors name the file and the key,
GDAL's RPC key names (and the RPB / DigitalGlobe ones), and the :class:`Rpc` built from accessor
functions for those keys."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from os import PathLike
from pathlib import Path

import numpy as np

from ..scene.limits import MAX_LINES, MAX_SAMPLES
from .model import Rpc, RpcError

PathType = str | PathLike

#: our own JSON of an RPC with its bias compensation (:mod:`orthorect.rpc.write`)
RPC_JSON = "orthorect-rpc/1"

# GDAL's RPC metadata keys, with the RPB (DigitalGlobe / GDAL keyword list) names.
RPB_NAMES = {
    "ERR_BIAS": "errBias", "ERR_RAND": "errRand",
    "LINE_OFF": "lineOffset", "SAMP_OFF": "sampOffset", "LAT_OFF": "latOffset",
    "LONG_OFF": "longOffset", "HEIGHT_OFF": "heightOffset",
    "LINE_SCALE": "lineScale", "SAMP_SCALE": "sampScale", "LAT_SCALE": "latScale",
    "LONG_SCALE": "longScale", "HEIGHT_SCALE": "heightScale",
    "LINE_NUM_COEFF": "lineNumCoef", "LINE_DEN_COEFF": "lineDenCoef",
    "SAMP_NUM_COEFF": "sampNumCoef", "SAMP_DEN_COEFF": "sampDenCoef",
}
# DigitalGlobe XML <IMAGE> element names: the RPB names upper-cased (LINEOFFSET, LINENUMCOEF...).
DG_NAMES = {key: name.upper() for key, name in RPB_NAMES.items()}

_TEXT_MAX_BYTES = 4 * 1024 * 1024

#: the largest |value| of each offset and scale of a real RPC00B (degrees, metres, pixels):
#: latitudes and longitudes on the Earth (longitudes 0..360 in some files), a terrain height
#: (the RPC's mean height; the deepest trench is -11 km, the highest summit 8.8 km) and a
#: height range far beyond any scene's, and image coordinates of at most the largest image
#: (:data:`~orthorect.scene.limits.MAX_LINES` x :data:`~orthorect.scene.limits.MAX_SAMPLES`).
#: A scale is never 0, but its sign is free (Planet's L1B RPCs have a negative LAT_SCALE).
RPC_BOUNDS = {"LINE_OFF": float(MAX_LINES), "SAMP_OFF": float(MAX_SAMPLES),
              "LAT_OFF": 90.0, "LONG_OFF": 360.0, "HEIGHT_OFF": 20_000.0,
              "LINE_SCALE": float(MAX_LINES), "SAMP_SCALE": float(MAX_SAMPLES),
              "LAT_SCALE": 90.0, "LONG_SCALE": 180.0, "HEIGHT_SCALE": 100_000.0}
COEFFICIENTS = ("LINE_NUM_COEFF", "LINE_DEN_COEFF", "SAMP_NUM_COEFF", "SAMP_DEN_COEFF")
#: where an RPC's own centre (LAT_OFF, LONG_OFF, HEIGHT_OFF) may fall in normalised image
#: coordinates, ``NUM_COEFF[0] / DEN_COEFF[0]``: in its image, i.e. within +-1 (0 for a real
#: one); 100 leaves room, a denominator of 0 (or 1e-320) does not
MAX_CENTRE = 100.0


class RpcFileNotFound(RpcError, FileNotFoundError):
    """An RPC file that is not there: a FileNotFoundError (as the readers promise) that the
    command line reports in one line, as every :class:`~orthorect.errors.OrthorectError`."""


def rpc_file(path: PathType) -> Path:
    """``path`` as a :class:`Path` to an existing file (:class:`RpcFileNotFound`, or an
    RpcError for a directory)."""
    p = Path(path)
    if not p.exists():
        raise RpcFileNotFound(f"{p}: no such file")
    if p.is_dir():
        raise RpcError(f"{p}: is a directory, not an RPC file")
    return p


def read_text(p: Path) -> str:
    """The text of a (small, not binary) RPC text file."""
    if p.stat().st_size > _TEXT_MAX_BYTES:
        raise RpcError(f"{p}: {p.stat().st_size} bytes is too large for an RPC text file")
    data = p.read_bytes()
    if b"\x00" in data:
        raise RpcError(f"{p}: binary content, not an RPC text file")
    return data.decode("utf-8", errors="replace")


def number(src: Path | str, key: str, text: object) -> float:
    """``text`` as a finite float, or an RpcError naming the file and the key."""
    if text is None:
        raise RpcError(f"{src}: {key} is empty")
    s = str(text).strip()
    # _RPC.TXT values carry a unit ("+005124.00 pixels"); IKONOS/GeoEye pad with zeros.
    token = s.split()[0] if s.split() else ""
    try:
        v = float(token)
    except ValueError:
        raise RpcError(f"{src}: {key} = {s!r} is not a number") from None
    if not math.isfinite(v):
        raise RpcError(f"{src}: {key} = {s!r} is not finite")
    return v


def numbers(src: Path | str, key: str, text: object, n: int = 20) -> np.ndarray:
    """``n`` whitespace/comma separated numbers (optionally in parentheses)."""
    s = "" if text is None else str(text)
    tokens = [t for t in re.split(r"[\s,()]+", s) if t]
    if len(tokens) != n:
        raise RpcError(f"{src}: {key} must hold {n} numbers, got {len(tokens)}")
    return np.array([number(src, f"{key}[{i}]", t) for i, t in enumerate(tokens)])


def rpc00a_to_b(c: np.ndarray) -> np.ndarray:
    """Reorder 20 RPC00A coefficients into RPC00B order.

    RPC00A: ``1 L P H LP LH PH LPH L² P² H² ...``; RPC00B: ``1 L P H LP LH PH L² P² H² PLH ...``
    (terms 11..19 are the same in both).
    """
    b = np.array(c, dtype=float)
    b[7], b[8], b[9], b[10] = c[8], c[9], c[10], c[7]
    return b


def build(src: Path, get: Callable[[str], float], coeffs: Callable[[str], np.ndarray],
          line_shift: float = 0.0, samp_shift: float = 0.0, **extra: object) -> Rpc:
    """An :class:`Rpc` from accessor functions for GDAL's keys; ours = file + shift."""
    values = {key: get(key) for key in ("LINE_OFF", "SAMP_OFF")}  # (the order of the errors
    c = {key: coeffs(key) for key in COEFFICIENTS}  # of a file with several is the order here)
    values.update((key, get(key)) for key in RPC_BOUNDS if key not in values)
    check_bounds(src, values, c)
    line_off, samp_off = values["LINE_OFF"], values["SAMP_OFF"]
    info = {k: v for k, v in extra.items() if v is not None}
    info.update(file_line_off=line_off, file_samp_off=samp_off,
                origin_shift=(line_shift, samp_shift))
    return Rpc(
        line_num=c["LINE_NUM_COEFF"], line_den=c["LINE_DEN_COEFF"],
        samp_num=c["SAMP_NUM_COEFF"], samp_den=c["SAMP_DEN_COEFF"],
        line_off=line_off + line_shift, samp_off=samp_off + samp_shift,
        lat_off=values["LAT_OFF"], lon_off=values["LONG_OFF"], h_off=values["HEIGHT_OFF"],
        line_scale=values["LINE_SCALE"], samp_scale=values["SAMP_SCALE"],
        lat_scale=values["LAT_SCALE"], lon_scale=values["LONG_SCALE"],
        h_scale=values["HEIGHT_SCALE"], source=str(src), extra=info,
    )


def check_bounds(src: Path | str, values: dict[str, float], nums: dict[str, np.ndarray]
                 ) -> None:
    """The offsets and scales of an RPC (GDAL's key names) within :data:`RPC_BOUNDS`, and
    its own centre in its image (``nums``: the coefficients by GDAL's key names)."""
    for key, top in RPC_BOUNDS.items():
        v = values[key]
        if not abs(v) <= top:  # (a zero scale: the Rpc says so)
            raise RpcError(f"{src}: {key} = {v!r} is no RPC's (|{key}| <= {top:g})")
    if values["LONG_OFF"] < -180:
        raise RpcError(f"{src}: LONG_OFF = {values['LONG_OFF']!r} is no longitude (-180 .. "
                       "360)")
    for axis in ("LINE", "SAMP"):
        num, den = nums[f"{axis}_NUM_COEFF"][0], nums[f"{axis}_DEN_COEFF"][0]
        with np.errstate(all="ignore"):
            centre = num / den if den != 0 else np.inf
        if not abs(centre) <= MAX_CENTRE:
            raise RpcError(f"{src}: {axis}_NUM_COEFF[0] / {axis}_DEN_COEFF[0] = {num!r} / "
                           f"{den!r}: the RPC's own centre (LAT_OFF, LONG_OFF, HEIGHT_OFF) "
                           f"falls {centre:.3g} {axis}_SCALEs from {axis}_OFF (a real RPC "
                           f"puts it in its image: at most {MAX_CENTRE:g})")
