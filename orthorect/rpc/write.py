"""Write an RPC: GDAL's sidecar formats (``.RPB``, ``_RPC.TXT``), GeoTIFF RPC tags (through
:mod:`rasterio`), and our own ``orthorect-rpc/1`` JSON (which keeps an affine bias compensation).

Our image convention is GDAL's RPC one (0 at the first pixel centre): no origin shift is written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rasterio.rpc

from ..io.outputs import write_json, write_text
from .model import Rpc
from .parse import RPB_NAMES, RPC_JSON, PathType

__all__ = ["rpc_to_rasterio", "write_rpb", "write_rpc_txt", "write_rpc_json"]


def _fmt(v: float) -> str:
    return repr(float(v))


def _values(rpc: Rpc) -> dict[str, float]:
    """GDAL's single-valued RPC keys of ``rpc`` (our convention = GDAL's; a shift bias
    compensation folded into the offsets, an affine one refused by :meth:`Rpc.as_dict`)."""
    d = rpc.as_dict()
    return {k: d[k] for k in ("LINE_OFF", "SAMP_OFF", "LAT_OFF", "LONG_OFF", "HEIGHT_OFF",
                              "LINE_SCALE", "SAMP_SCALE", "LAT_SCALE", "LONG_SCALE",
                              "HEIGHT_SCALE")}


def _coefficients(rpc: Rpc) -> dict[str, np.ndarray]:
    return {"LINE_NUM_COEFF": rpc.line_num, "LINE_DEN_COEFF": rpc.line_den,
            "SAMP_NUM_COEFF": rpc.samp_num, "SAMP_DEN_COEFF": rpc.samp_den}


def rpc_to_rasterio(rpc: Rpc) -> rasterio.rpc.RPC:
    """A :class:`rasterio.rpc.RPC` (GDAL convention = ours) to write GeoTIFF RPC tags:
    ``rasterio.open(path, "w", ..., rpcs=rpc_to_rasterio(rpc))``."""
    eb, er = rpc.extra.get("err_bias"), rpc.extra.get("err_rand")
    v = _values(rpc)
    return rasterio.rpc.RPC(
        height_off=float(rpc.h_off), height_scale=float(rpc.h_scale),
        lat_off=float(rpc.lat_off), lat_scale=float(rpc.lat_scale),
        line_den_coeff=[float(c) for c in rpc.line_den],
        line_num_coeff=[float(c) for c in rpc.line_num],
        line_off=float(v["LINE_OFF"]), line_scale=float(rpc.line_scale),
        long_off=float(rpc.lon_off), long_scale=float(rpc.lon_scale),
        samp_den_coeff=[float(c) for c in rpc.samp_den],
        samp_num_coeff=[float(c) for c in rpc.samp_num],
        samp_off=float(v["SAMP_OFF"]), samp_scale=float(rpc.samp_scale),
        err_bias=None if eb is None else float(eb),
        err_rand=None if er is None else float(er),
    )


def write_rpb(rpc: Rpc, path: PathType) -> Path:
    """Write ``rpc`` as a GDAL/DigitalGlobe ``.RPB`` keyword file at ``path`` (name it
    ``<image stem>.RPB`` for GDAL to find it beside the image). Same layout as GDAL's
    ``GDALWriteRPBFile``; values are written with full precision (``repr``). ``errBias`` /
    ``errRand`` come from ``rpc.extra`` or are 0.0, as GDAL writes when unknown."""
    p = Path(path)
    lines = [f'satId = "{rpc.extra.get("sat_id") or "UNKNOWN"}";', 'bandId = "P";',
             'SpecId = "RPC00B";', "BEGIN_GROUP = IMAGE"]
    for key in ("ERR_BIAS", "ERR_RAND"):
        v = rpc.extra.get(key.lower())
        lines.append(f"\t{RPB_NAMES[key]} = {_fmt(0.0 if v is None else v)};")
    lines += [f"\t{RPB_NAMES[k]} = {_fmt(v)};" for k, v in _values(rpc).items()]
    for key, coeffs in _coefficients(rpc).items():
        vals = [_fmt(c) for c in coeffs]
        lines.append(f"\t{RPB_NAMES[key]} = (")
        lines += [f"\t\t\t{v}," for v in vals[:-1]] + [f"\t\t\t{vals[-1]});"]
    lines += ["END_GROUP = IMAGE", "END;"]
    write_text(p, "\n".join(lines) + "\n")  # whole or not at all
    return p


def write_rpc_txt(rpc: Rpc, path: PathType) -> Path:
    """Write ``rpc`` as a GeoEye-style ``_RPC.TXT`` at ``path`` (name it
    ``<image stem>_RPC.TXT`` for GDAL to find it beside the image). Same layout as GDAL's
    ``GDALWriteRPCTXTFile``, values with full precision."""
    p = Path(path)
    lines = [f"{key}: {_fmt(rpc.extra[key.lower()])}" for key in ("ERR_BIAS", "ERR_RAND")
             if rpc.extra.get(key.lower()) is not None]
    lines += [f"{k}: {_fmt(v)}" for k, v in _values(rpc).items()]
    for key, coeffs in _coefficients(rpc).items():
        lines += [f"{key}_{i}: {_fmt(c)}" for i, c in enumerate(coeffs, 1)]
    write_text(p, "\n".join(lines) + "\n")  # whole or not at all
    return p


def write_rpc_json(rpc: Rpc, path: PathType) -> None:
    """Our own JSON of an RPC with its bias compensation (an affine bias has no RPC00B form);
    read back by :func:`orthorect.rpc.read.read_rpc_json`."""
    d = {"format": RPC_JSON, "coefficients": {k: v.tolist() for k, v in _coefficients(
        rpc).items()}, "bias": np.asarray(rpc.bias).tolist(),
        "offsets_scales": {"LINE_OFF": rpc.line_off, "SAMP_OFF": rpc.samp_off,
                           "LAT_OFF": rpc.lat_off, "LONG_OFF": rpc.lon_off,
                           "HEIGHT_OFF": rpc.h_off, "LINE_SCALE": rpc.line_scale,
                           "SAMP_SCALE": rpc.samp_scale, "LAT_SCALE": rpc.lat_scale,
                           "LONG_SCALE": rpc.lon_scale, "HEIGHT_SCALE": rpc.h_scale}}
    write_json(path, d)
