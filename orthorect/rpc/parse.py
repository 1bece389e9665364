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


def rpc_file(path: PathType) -> Path:
    """``path`` as a :class:`Path` to an existing file (FileNotFoundError, or an RpcError for a
    directory)."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file")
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
    line_off, samp_off = get("LINE_OFF"), get("SAMP_OFF")
    info = {k: v for k, v in extra.items() if v is not None}
    info.update(file_line_off=line_off, file_samp_off=samp_off,
                origin_shift=(line_shift, samp_shift))
    return Rpc(
        line_num=coeffs("LINE_NUM_COEFF"), line_den=coeffs("LINE_DEN_COEFF"),
        samp_num=coeffs("SAMP_NUM_COEFF"), samp_den=coeffs("SAMP_DEN_COEFF"),
        line_off=line_off + line_shift, samp_off=samp_off + samp_shift,
        lat_off=get("LAT_OFF"), lon_off=get("LONG_OFF"), h_off=get("HEIGHT_OFF"),
        line_scale=get("LINE_SCALE"), samp_scale=get("SAMP_SCALE"),
        lat_scale=get("LAT_SCALE"), lon_scale=get("LONG_SCALE"), h_scale=get("HEIGHT_SCALE"),
        source=str(src), extra=info,
    )
