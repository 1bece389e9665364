"""RPC readers of the keyword text formats: ``.RPB``, ``_RPC.TXT`` and OSSIM ``.geom``.

All three put the centre of the first pixel at 0 (ours): values pass through unchanged; each
reader says how that was checked.
"""

from __future__ import annotations

import re

import numpy as np

from .model import Rpc, RpcError
from .parse import RPB_NAMES, PathType, build, number, numbers, read_text, rpc00a_to_b, rpc_file

__all__ = ["read_rpb", "read_rpc_txt", "read_ossim_geom"]

# -- .RPB -----------------------------------------------------------------------------------

# (a key starts where a word starts: matched from inside a long word, it took quadratic time)
_RPB_ITEM = re.compile(r"(?<!\w)(\w+)\s*=\s*(\([^)]*\)|\"[^\"]*\"|[^;\n]*)\s*;?", re.S)


def _parse_rpb(text: str) -> dict[str, str]:
    """GDAL's keyword list: ``key = value;`` inside ``BEGIN_GROUP = IMAGE .. END_GROUP``;
    keys lower-cased (GDAL looks them up case-insensitively)."""
    out: dict[str, str] = {}
    group = ""
    for m in _RPB_ITEM.finditer(text):
        key, value = m.group(1), m.group(2).strip()
        if key == "BEGIN_GROUP":
            group = value.strip('"') + "."
        elif key == "END_GROUP":
            group = ""
        else:
            out[(group + key).lower()] = value
    return out


def read_rpb(path: PathType) -> Rpc:
    """A standalone DigitalGlobe/GDAL ``.RPB`` keyword file (``lineOffset = ...;`` etc.).

    GDAL reads ``.RPB`` only as the sidecar of an image; this parses the file itself, with the
    same rules as GDAL's ``GDALLoadRPBFile`` (keys under ``IMAGE.``; ``errBias`` and ``errRand``
    optional here). Convention: 0 at the first pixel centre = ours, unchanged (checked: same
    values as GDAL reading the file as a sidecar). ``SpecId = "RPC00A"`` is reordered to B.
    """
    p = rpc_file(path)
    kv = _parse_rpb(read_text(p))
    if not any(k.startswith("image.") for k in kv):
        raise RpcError(f"{p}: not an RPB file (no BEGIN_GROUP = IMAGE block)")
    spec = kv.get("specid", '"RPC00B"').strip('"').upper()

    def raw(key: str) -> str:
        name = "image." + RPB_NAMES[key].lower()
        if name not in kv:
            raise RpcError(f"{p}: missing {RPB_NAMES[key]} in the IMAGE group")
        return kv[name]

    def get(key: str) -> float:
        return number(p, RPB_NAMES[key], raw(key))

    def coeffs(key: str) -> np.ndarray:
        c = numbers(p, RPB_NAMES[key], raw(key))
        return rpc00a_to_b(c) if spec == "RPC00A" else c

    def opt(key: str) -> float | None:
        name = "image." + RPB_NAMES[key].lower()
        return number(p, RPB_NAMES[key], kv[name]) if name in kv else None

    return build(p, get, coeffs, format="rpb", spec_id=spec,
                 err_bias=opt("ERR_BIAS"), err_rand=opt("ERR_RAND"),
                 sat_id=kv.get("satid", "").strip('"') or None)


# -- _RPC.TXT -------------------------------------------------------------------------------

def _parse_keyvalue(text: str, sep: str = ":") -> dict[str, str]:
    out: dict[str, str] = {}
    for raw in text.splitlines():
        line = raw.strip()
        if not line or line.startswith("#") or sep not in line:
            continue
        k, v = line.split(sep, 1)
        out[k.strip()] = v.strip()
    return out


def read_rpc_txt(path: PathType) -> Rpc:
    """A standalone ``_RPC.TXT`` file (GeoEye/IKONOS, SkySat, Planet, ZY-3...):
    ``LINE_OFF: +005124.00 pixels`` ... ``LINE_NUM_COEFF_1: ...`` .. ``_20``.

    Same rules as GDAL's ``GDALLoadRPCFile`` (the number is the first token after the colon;
    ``ERR_BIAS``/``ERR_RAND`` optional); a one-line ``LINE_NUM_COEFF: c1 .. c20`` is also
    accepted. Convention: 0 at the first pixel centre = ours, unchanged (checked: same values
    as GDAL reading the file as a sidecar).
    """
    p = rpc_file(path)
    kv = {k.upper(): v for k, v in _parse_keyvalue(read_text(p)).items()}
    if "LINE_OFF" not in kv and "LINE_NUM_COEFF_1" not in kv:
        raise RpcError(f"{p}: not an _RPC.TXT file (no LINE_OFF / LINE_NUM_COEFF_1 key)")

    def get(key: str) -> float:
        if key not in kv:
            raise RpcError(f"{p}: missing {key}")
        return number(p, key, kv[key])

    def coeffs(key: str) -> np.ndarray:
        if f"{key}_1" not in kv and key in kv:
            return numbers(p, key, kv[key])
        vals = [get(f"{key}_{i}") for i in range(1, 21)]
        if f"{key}_21" in kv:
            raise RpcError(f"{p}: {key} has more than 20 coefficients ({key}_21)")
        return np.array(vals)

    def opt(key: str) -> float | None:
        return number(p, key, kv[key]) if key in kv else None

    return build(p, get, coeffs, format="rpc_txt",
                 err_bias=opt("ERR_BIAS"), err_rand=opt("ERR_RAND"))


# -- OSSIM .geom ----------------------------------------------------------------------------

def read_ossim_geom(path: PathType) -> Rpc:
    """An OSSIM keyword list (``key: value``) holding an RPC: ``type`` ``ossimRpcModel``,
    ``ossimPleiadesModel``, ``ossimIkonosRpcModel``, ``ossimQuickbirdRpcModel``... with
    ``line_off`` .. ``height_scale`` and ``line_num_coeff_00`` .. ``_19`` (keys may carry a
    common prefix such as ``projection.``). ``polynomial_format: A`` is reordered to RPC00B.

    Convention: OSSIM's, 0 at the first pixel centre = ours, unchanged. OTB 8 reads these keys
    unchanged into GDAL's RPC transformer and its reference points (``otb/*.gcp2``) are in
    GDAL pixel/line, i.e. ours + 0.5: QuickBird and IKONOS reproduce to 1e-10 m. The Pléiades
    ``.geom`` of a scene equals its DIMAP v2 XML minus 1, exactly. OTB's own
    ``pleiades-1.geom`` is known to be 0.5 px off (OTB issue 2293: OTB's test adds 0.5 to its
    offsets); this reader does not guess such fixes.
    """
    p = rpc_file(path)
    kv = _parse_keyvalue(read_text(p))
    off_keys = [k for k in kv if k == "line_off" or k.endswith(".line_off")]
    if not off_keys:
        kind = kv.get("type") or next((v for k, v in kv.items() if k.endswith(".type")), None)
        what = f"type {kind}" if kind else "it"
        raise RpcError(f"{p}: not an RPC geom: {what} has no line_off / line_num_coeff_00 "
                       f"keys (a physical sensor model?)")
    prefix = off_keys[0][: -len("line_off")]
    fmt = kv.get(prefix + "polynomial_format", "B").strip().upper()
    if fmt not in ("A", "B"):
        raise RpcError(f"{p}: {prefix}polynomial_format = {fmt!r} is neither A nor B")

    def value(k: str) -> float:
        if k not in kv:
            raise RpcError(f"{p}: missing {k}")
        return number(p, k, kv[k])

    def get(key: str) -> float:  # GDAL's key lower-cased: line_off .. height_scale
        return value(prefix + key.lower())

    def coeffs(key: str) -> np.ndarray:
        c = np.array([value(f"{prefix}{key.lower()}_{i:02d}") for i in range(20)])
        return rpc00a_to_b(c) if fmt == "A" else c

    rpc = build(p, get, coeffs, format="ossim-geom", polynomial_format=fmt,
                ossim_type=kv.get(prefix + "type"))
    rpc.size = _geom_size(p, kv, prefix)
    return rpc


#: no sensor image has more lines or samples than this (the longest Pléiades / WorldView
#: strips are ~10^5 lines)
_MAX_SIDE = 10_000_000


def _geom_size(p, kv: dict[str, str], prefix: str) -> tuple[int, int] | None:
    """The image size a ``.geom`` states (``number_lines``, ``number_samples``: OSSIM writes
    them for the image it describes), None when it states none."""
    keys = [(k + "number_lines", k + "number_samples") for k in (prefix, "")]
    lk, sk = next(((a, b) for a, b in keys if a in kv and b in kv), (None, None))
    if lk is None:
        return None
    size = []
    for k in (lk, sk):
        v = number(p, k, kv[k])
        if not (v == int(v) and 1 <= v <= _MAX_SIDE):
            raise RpcError(f"{p}: {k} = {kv[k]!r} is not an image size (1..{_MAX_SIDE})")
        size.append(int(v))
    return size[0], size[1]
