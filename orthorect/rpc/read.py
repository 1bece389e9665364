"""Read RPC00B models from every common file format, and write GDAL's sidecar formats.

Every reader returns an :class:`~orthorect.rpc.model.Rpc` in OUR image convention: 0-based,
integer values at pixel centres (``line 0`` is the centre of the first line). Each reader
documents the convention of its format and how it was checked; the checks are in
``tests/test_rpc_read.py``.

Formats, readers and the conversion file -> ours:

* GDAL rasters (GeoTIFF RPC tags, NITF RPC00B, VRT RPC domain, and the sidecars GDAL finds
  beside an image: ``.RPB``, ``_RPC.TXT``, DigitalGlobe ``.XML``, Pléiades ``RPC_*.XML``):
  :func:`read_gdal`, unchanged (GDAL's RPC domain is already 0 at the first pixel centre, and
  GDAL's DIMAP reader has already subtracted 1).
* standalone ``.RPB``: :func:`read_rpb`, unchanged.
* standalone ``_RPC.TXT``: :func:`read_rpc_txt`, unchanged.
* DIMAP v2 ``RPC_*.XML`` (Pléiades 1A/1B, SPOT 6/7): :func:`read_dimap`, LINE_OFF - 1,
  SAMP_OFF - 1.
* DIMAP v3 (Pléiades Neo): :func:`read_dimap`, minus FIRST_ROW / FIRST_COL of
  ``ImagetoGround_Validity_Domain`` (GDAL's rule; no sample available to verify it).
* DIMAP v1.4 ``Global_RFM`` (``PHRDIMAP_*.XML``): :func:`read_dimap_v1`, Row/Col B - 1.
* DigitalGlobe XML (``<isd><RPB><IMAGE>``): :func:`read_digitalglobe_xml`, unchanged.
* OSSIM ``.geom`` keyword lists: :func:`read_ossim_geom`, unchanged.

:func:`read_rpc` picks the reader from the content (and the extension for images).

XML is parsed with :mod:`defusedxml` and DTDs are refused outright, so no entity is ever
expanded and no external resource is ever fetched. Bad files raise
:class:`~orthorect.rpc.model.RpcError` naming the file and the missing or bad key; a missing
file raises :class:`FileNotFoundError`.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Callable
from os import PathLike
from pathlib import Path
from xml.etree.ElementTree import Element, ParseError

import numpy as np
import rasterio
import rasterio.errors
import rasterio.rpc
from defusedxml import DefusedXmlException
from defusedxml import ElementTree as SafeET

from .model import Rpc, RpcError

__all__ = [
    "read_rpc",
    "read_gdal",
    "read_rpb",
    "read_rpc_txt",
    "read_dimap",
    "read_dimap_v1",
    "read_digitalglobe_xml",
    "read_ossim_geom",
    "rpc_from_rasterio",
    "rpc_to_rasterio",
    "write_rpb",
    "write_rpc_txt",
]

PathType = str | PathLike

# GDAL's RPC metadata keys, with the RPB (DigitalGlobe / GDAL keyword list) names.
_RPB_NAMES = {
    "ERR_BIAS": "errBias", "ERR_RAND": "errRand",
    "LINE_OFF": "lineOffset", "SAMP_OFF": "sampOffset", "LAT_OFF": "latOffset",
    "LONG_OFF": "longOffset", "HEIGHT_OFF": "heightOffset",
    "LINE_SCALE": "lineScale", "SAMP_SCALE": "sampScale", "LAT_SCALE": "latScale",
    "LONG_SCALE": "longScale", "HEIGHT_SCALE": "heightScale",
    "LINE_NUM_COEFF": "lineNumCoef", "LINE_DEN_COEFF": "lineDenCoef",
    "SAMP_NUM_COEFF": "sampNumCoef", "SAMP_DEN_COEFF": "sampDenCoef",
}
# DigitalGlobe XML <IMAGE> element names.
_DG_NAMES = {
    "LINE_OFF": "LINEOFFSET", "SAMP_OFF": "SAMPOFFSET", "LAT_OFF": "LATOFFSET",
    "LONG_OFF": "LONGOFFSET", "HEIGHT_OFF": "HEIGHTOFFSET",
    "LINE_SCALE": "LINESCALE", "SAMP_SCALE": "SAMPSCALE", "LAT_SCALE": "LATSCALE",
    "LONG_SCALE": "LONGSCALE", "HEIGHT_SCALE": "HEIGHTSCALE",
    "LINE_NUM_COEFF": "LINENUMCOEF", "LINE_DEN_COEFF": "LINEDENCOEF",
    "SAMP_NUM_COEFF": "SAMPNUMCOEF", "SAMP_DEN_COEFF": "SAMPDENCOEF",
}

_XML_MAX_BYTES = 64 * 1024 * 1024
_TEXT_MAX_BYTES = 4 * 1024 * 1024


# -- small helpers --------------------------------------------------------------------------

def _path(path: PathType) -> Path:
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file")
    if p.is_dir():
        raise RpcError(f"{p}: is a directory, not an RPC file")
    return p


def _number(src: Path | str, key: str, text: object) -> float:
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


def _numbers(src: Path | str, key: str, text: object, n: int = 20) -> np.ndarray:
    """``n`` whitespace/comma separated numbers (optionally in parentheses)."""
    s = "" if text is None else str(text)
    tokens = [t for t in re.split(r"[\s,()]+", s) if t]
    if len(tokens) != n:
        raise RpcError(f"{src}: {key} must hold {n} numbers, got {len(tokens)}")
    return np.array([_number(src, f"{key}[{i}]", t) for i, t in enumerate(tokens)])


def _rpc00a_to_b(c: np.ndarray) -> np.ndarray:
    """Reorder 20 RPC00A coefficients into RPC00B order.

    RPC00A: ``1 L P H LP LH PH LPH L² P² H² ...``; RPC00B: ``1 L P H LP LH PH L² P² H² PLH ...``
    (terms 11..19 are the same in both).
    """
    b = np.array(c, dtype=float)
    b[7], b[8], b[9], b[10] = c[8], c[9], c[10], c[7]
    return b


def _build(src: Path, get: Callable[[str], float], coeffs: Callable[[str], np.ndarray],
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


def _read_text(p: Path) -> str:
    if p.stat().st_size > _TEXT_MAX_BYTES:
        raise RpcError(f"{p}: {p.stat().st_size} bytes is too large for an RPC text file")
    data = p.read_bytes()
    if b"\x00" in data:
        raise RpcError(f"{p}: binary content, not an RPC text file")
    return data.decode("utf-8", errors="replace")


# -- XML ------------------------------------------------------------------------------------

def _local(tag: object) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _parse_xml(p: Path) -> Element:
    """The root element of an XML file, parsed safely (no DTD, no entity, nothing fetched)."""
    if p.stat().st_size > _XML_MAX_BYTES:
        raise RpcError(f"{p}: {p.stat().st_size} bytes is too large for an RPC XML file")
    data = p.read_bytes()
    try:
        return SafeET.fromstring(data, forbid_dtd=True, forbid_entities=True,
                                 forbid_external=True)
    except DefusedXmlException as e:
        raise RpcError(f"{p}: refused unsafe XML ({type(e).__name__}: DTDs, entity "
                       f"declarations and external references are not accepted)") from None
    except ParseError as e:
        raise RpcError(f"{p}: not well-formed XML ({e})") from None


def _find(node: Element, *names: str) -> Element | None:
    """First descendant (any depth) whose local tag is the last of ``names``, reached through
    the others in order (namespaces ignored)."""
    current: list[Element] = [node]
    for name in names:
        nxt = [e for c in current for e in c.iter() if e is not c and _local(e.tag) == name]
        if not nxt:
            return None
        current = nxt
    return current[0]


def _child(node: Element, name: str) -> Element | None:
    for c in node:
        if _local(c.tag) == name:
            return c
    return None


def _need(src: Path, node: Element | None, where: str, name: str) -> Element:
    el = None if node is None else _child(node, name)
    if el is None:
        raise RpcError(f"{src}: missing <{name}> in <{where}>")
    return el


# -- GDAL -----------------------------------------------------------------------------------

def rpc_from_rasterio(rpcs: rasterio.rpc.RPC, source: str = "<rasterio>") -> Rpc:
    """Our :class:`Rpc` from a :class:`rasterio.rpc.RPC` (GDAL convention = ours)."""
    d = rpcs.to_gdal()

    def get(key: str) -> float:
        if key not in d:
            raise RpcError(f"{source}: RPC metadata lacks {key}")
        return _number(source, key, d[key])

    def coeffs(key: str) -> np.ndarray:
        if key not in d:
            raise RpcError(f"{source}: RPC metadata lacks {key}")
        return _numbers(source, key, d[key])

    return _build(Path(source), get, coeffs, format="gdal",
                  err_bias=rpcs.err_bias, err_rand=rpcs.err_rand)


def read_gdal(path: PathType) -> Rpc:
    """RPC of any raster GDAL opens (GeoTIFF RPC tags, NITF RPC00B TRE, VRT RPC domain, or a
    sidecar GDAL finds beside the image: ``.RPB``, ``_RPC.TXT``, DigitalGlobe ``.XML``,
    Pléiades/SPOT ``RPC_*.XML``).

    Convention: GDAL's RPC domain is RPC00B with 0 at the first pixel centre (GDAL itself adds
    0.5 to reach its corner-based pixel/line space), i.e. ours: passed through unchanged.
    GDAL's DIMAP reader has already subtracted 1 from the Pléiades offsets. Checked on GDAL's
    transformer references (``rpc_RPC_domain_only.vrt``, ``rpc_5395.vrt``, 1e-8°).
    """
    p = _path(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            with rasterio.open(p) as ds:
                rpcs, size = ds.rpcs, (ds.height, ds.width)
    except rasterio.errors.RasterioIOError as e:
        raise RpcError(f"{p}: GDAL cannot open it as a raster ({e})") from None
    if rpcs is None:
        raise RpcError(f"{p}: the raster has no RPC metadata (no RPC tags, no RPC domain, "
                       f"and GDAL found no .RPB / _RPC.TXT / RPC_*.XML sidecar)")
    rpc = rpc_from_rasterio(rpcs, str(p))
    rpc.size = size  # the image the RPC came with
    return rpc


# -- .RPB -----------------------------------------------------------------------------------

_RPB_ITEM = re.compile(r"(\w+)\s*=\s*(\([^)]*\)|\"[^\"]*\"|[^;\n]*)\s*;?", re.S)


def _parse_rpb(p: Path, text: str) -> dict[str, str]:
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
    p = _path(path)
    kv = _parse_rpb(p, _read_text(p))
    if not any(k.startswith("image.") for k in kv):
        raise RpcError(f"{p}: not an RPB file (no BEGIN_GROUP = IMAGE block)")
    spec = kv.get("specid", '"RPC00B"').strip('"').upper()

    def raw(key: str) -> str:
        name = "image." + _RPB_NAMES[key].lower()
        if name not in kv:
            raise RpcError(f"{p}: missing {_RPB_NAMES[key]} in the IMAGE group")
        return kv[name]

    def get(key: str) -> float:
        return _number(p, _RPB_NAMES[key], raw(key))

    def coeffs(key: str) -> np.ndarray:
        c = _numbers(p, _RPB_NAMES[key], raw(key))
        return _rpc00a_to_b(c) if spec == "RPC00A" else c

    def opt(key: str) -> float | None:
        name = "image." + _RPB_NAMES[key].lower()
        return _number(p, _RPB_NAMES[key], kv[name]) if name in kv else None

    return _build(p, get, coeffs, format="rpb", spec_id=spec,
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
    p = _path(path)
    kv = {k.upper(): v for k, v in _parse_keyvalue(_read_text(p)).items()}
    if "LINE_OFF" not in kv and "LINE_NUM_COEFF_1" not in kv:
        raise RpcError(f"{p}: not an _RPC.TXT file (no LINE_OFF / LINE_NUM_COEFF_1 key)")

    def get(key: str) -> float:
        if key not in kv:
            raise RpcError(f"{p}: missing {key}")
        return _number(p, key, kv[key])

    def coeffs(key: str) -> np.ndarray:
        if f"{key}_1" not in kv and key in kv:
            return _numbers(p, key, kv[key])
        vals = []
        for i in range(1, 21):
            k = f"{key}_{i}"
            if k not in kv:
                raise RpcError(f"{p}: missing {k}")
            vals.append(_number(p, k, kv[k]))
        if f"{key}_21" in kv:
            raise RpcError(f"{p}: {key} has more than 20 coefficients ({key}_21)")
        return np.array(vals)

    def opt(key: str) -> float | None:
        return _number(p, key, kv[key]) if key in kv else None

    return _build(p, get, coeffs, format="rpc_txt",
                  err_bias=opt("ERR_BIAS"), err_rand=opt("ERR_RAND"))


# -- DIMAP ----------------------------------------------------------------------------------

def _dimap_version(root: Element) -> str | None:
    mi = _find(root, "Metadata_Identification")
    if mi is None:
        return None
    fmt = _child(mi, "METADATA_FORMAT")
    if fmt is not None and (fmt.text or "").strip() == "DIMAP_PHR":
        prof = _child(mi, "METADATA_PROFILE")
        return None if prof is None else prof.get("version")
    return None if fmt is None else fmt.get("version")


def read_dimap(path: PathType) -> Rpc:
    """A DIMAP v2 ``RPC_*.XML`` (Pléiades 1A/1B, SPOT 6/7) or DIMAP v3 (Pléiades Neo) RPC.

    The ground → image model is ``Global_RFM/Inverse_Model`` (v2) or ``GroundtoImage_Values``
    (v3), offsets and scales in ``RFM_Validity``. Terms in RPC00B order.

    Convention: DIMAP v2 puts the centre of the first pixel at (1, 1), so ours =
    ``LINE_OFF - 1``, ``SAMP_OFF - 1``, as GDAL, rpcm and shareloc do. Checked: the CNES
    direct-location grids of three Pléiades scenes (ventoux, P1BP--2017092838284574CP, 1e-3 px),
    shareloc's Ventoux DEM location (row 0, col 0 with the crop's (5000, 5000) origin, 0.01 px),
    the OSSIM ``.geom`` of the same scenes (= file - 1 exactly), GDAL's own reading in a
    GeoTIFF's RPC tags. DIMAP v3: GDAL's rule, ours = file - FIRST_ROW / FIRST_COL of
    ``ImagetoGround_Validity_Domain`` (1 when absent); no v3 sample was available to check it
    (shareloc instead subtracts 0.5 and rpcm nothing), so ``extra["origin_verified"]`` is False.
    """
    p = _path(path)
    root = _parse_xml(p)
    return _dimap_from_root(p, root)


def _dimap_from_root(p: Path, root: Element) -> Rpc:
    rfm = _find(root, "Global_RFM")
    if rfm is None:
        raise RpcError(f"{p}: no <Global_RFM> (a DIMAP v2 product keeps its RPC in the "
                       f"RPC_*.XML beside DIM_*.XML)")
    if _find(rfm, "F_COL") is not None:
        return _dimap_v1_from_root(p, root)
    version = _dimap_version(root)
    inv = _child(rfm, "Inverse_Model")
    v3 = inv is None and _child(rfm, "GroundtoImage_Values") is not None
    if v3:
        inv = _child(rfm, "GroundtoImage_Values")
    if inv is None:
        raise RpcError(f"{p}: missing <Inverse_Model> (or <GroundtoImage_Values>) in "
                       f"<Global_RFM>")
    validity = _need(p, rfm, "Global_RFM", "RFM_Validity")
    inv_name = _local(inv.tag)

    def get(key: str) -> float:
        return _number(p, f"RFM_Validity/{key}", _need(p, validity, "RFM_Validity", key).text)

    def coeffs(key: str) -> np.ndarray:
        return np.array([
            _number(p, f"{inv_name}/{key}_{i}", _need(p, inv, inv_name, f"{key}_{i}").text)
            for i in range(1, 21)])

    if v3:
        dom = _find(root, "ImagetoGround_Validity_Domain")
        first_row = first_col = 1.0
        if dom is not None:
            fr, fc = _child(dom, "FIRST_ROW"), _child(dom, "FIRST_COL")
            if fc is not None:
                first_col = _number(p, "ImagetoGround_Validity_Domain/FIRST_COL", fc.text)
            first_row = (first_col if fr is None else
                         _number(p, "ImagetoGround_Validity_Domain/FIRST_ROW", fr.text))
        return _build(p, get, coeffs, -first_row, -first_col, format="dimap-v3",
                      dimap_version=version, origin_verified=False)
    return _build(p, get, coeffs, -1.0, -1.0, format="dimap-v2", dimap_version=version,
                  origin_verified=True)


def read_dimap_v1(path: PathType) -> Rpc:
    """The ``Global_RFM`` of a Pléiades DIMAP v1.4 ``PHRDIMAP_*.XML`` (``PHR_Dimap_Document``).

    ``Inverse_Model/F_ROW`` and ``F_COL`` hold 40 numbers each: the 20 numerator then the 20
    denominator coefficients, in RPC00B order; ``RFM_Validity/{Lon,Lat,Alt,Row,Col}`` hold
    ``A`` = scale and ``B`` = offset.

    Convention: 1-based like DIMAP v2 (``Col/B`` = 20000.5 for 40000 columns), so ours =
    ``B - 1`` (as shareloc). Checked against the CNES grid of the same scene,
    ``grids/P1BP--2018122638935449CP``: 1e-3 px inside the RPC's height domain.
    """
    p = _path(path)
    return _dimap_v1_from_root(p, _parse_xml(p))


def _dimap_v1_from_root(p: Path, root: Element) -> Rpc:
    rfm = _find(root, "Global_RFM")
    if rfm is None:
        raise RpcError(f"{p}: no <Global_RFM>")
    inv = _need(p, rfm, "Global_RFM", "Inverse_Model")
    validity = _need(p, rfm, "Global_RFM", "RFM_Validity")
    row = _numbers(p, "Inverse_Model/F_ROW", _need(p, inv, "Inverse_Model", "F_ROW").text, 40)
    col = _numbers(p, "Inverse_Model/F_COL", _need(p, inv, "Inverse_Model", "F_COL").text, 40)
    names = {"LINE": "Row", "SAMP": "Col", "LAT": "Lat", "LONG": "Lon", "HEIGHT": "Alt"}

    def get(key: str) -> float:
        axis, kind = key.rsplit("_", 1)
        node = _need(p, validity, "RFM_Validity", names[axis])
        letter = "B" if kind == "OFF" else "A"
        where = f"RFM_Validity/{names[axis]}"
        return _number(p, f"{where}/{letter}", _need(p, node, where, letter).text)

    def coeffs(key: str) -> np.ndarray:
        c = row if key.startswith("LINE") else col
        return c[:20] if "_NUM_" in key else c[20:]

    return _build(p, get, coeffs, -1.0, -1.0, format="dimap-v1",
                  dimap_version=_dimap_version(root), origin_verified=True)


# -- DigitalGlobe XML -----------------------------------------------------------------------

def read_digitalglobe_xml(path: PathType) -> Rpc:
    """The ``<RPB><IMAGE>`` block of a DigitalGlobe/Maxar ``.XML`` (``<isd>`` root).

    Coefficients are in ``LINENUMCOEFList/LINENUMCOEF`` (20 numbers in one element, or one per
    element). Convention: the same numbers as the product's ``.RPB`` (0 at the first pixel
    centre) = ours, unchanged, as GDAL's DigitalGlobe reader does (checked: same values as GDAL
    reading the XML as the sidecar of an image). ``SPECID`` RPC00A is reordered to B; another
    unknown SPECID is read as RPC00B with a warning.
    """
    p = _path(path)
    return _dg_from_root(p, _parse_xml(p))


def _dg_from_root(p: Path, root: Element) -> Rpc:
    rpb = root if _local(root.tag) == "RPB" else _find(root, "RPB")
    if rpb is None:
        raise RpcError(f"{p}: no <RPB> element (not a DigitalGlobe XML with an RPC)")
    image = _need(p, rpb, "RPB", "IMAGE")
    spec_el = _child(rpb, "SPECID")
    spec = (spec_el.text or "").strip().upper() if spec_el is not None else "RPC00B"
    if spec not in ("RPC00A", "RPC00B"):
        warnings.warn(f"{p}: SPECID {spec!r} is neither RPC00A nor RPC00B; read as RPC00B",
                      stacklevel=3)

    def get(key: str) -> float:
        name = _DG_NAMES[key]
        return _number(p, f"IMAGE/{name}", _need(p, image, "IMAGE", name).text)

    def coeffs(key: str) -> np.ndarray:
        name = _DG_NAMES[key]
        lst = _need(p, image, "IMAGE", name + "List")
        parts = [e.text or "" for e in lst if _local(e.tag) == name]
        if not parts:
            raise RpcError(f"{p}: missing <{name}> in <IMAGE/{name}List>")
        c = _numbers(p, f"IMAGE/{name}List", " ".join(parts))
        return _rpc00a_to_b(c) if spec == "RPC00A" else c

    def opt(name: str) -> float | None:
        el = _child(image, name)
        return None if el is None else _number(p, f"IMAGE/{name}", el.text)

    sat = _child(rpb, "SATID")
    return _build(p, get, coeffs, format="digitalglobe-xml", spec_id=spec,
                  err_bias=opt("ERRBIAS"), err_rand=opt("ERRRAND"),
                  sat_id=None if sat is None else (sat.text or "").strip())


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
    p = _path(path)
    kv = _parse_keyvalue(_read_text(p))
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
    geom_names = {"LINE_OFF": "line_off", "SAMP_OFF": "samp_off", "LAT_OFF": "lat_off",
                  "LONG_OFF": "long_off", "HEIGHT_OFF": "height_off",
                  "LINE_SCALE": "line_scale", "SAMP_SCALE": "samp_scale",
                  "LAT_SCALE": "lat_scale", "LONG_SCALE": "long_scale",
                  "HEIGHT_SCALE": "height_scale"}

    def get(key: str) -> float:
        k = prefix + geom_names[key]
        if k not in kv:
            raise RpcError(f"{p}: missing {k}")
        return _number(p, k, kv[k])

    def coeffs(key: str) -> np.ndarray:
        vals = []
        for i in range(20):
            k = f"{prefix}{key.lower()}_{i:02d}"
            if k not in kv:
                raise RpcError(f"{p}: missing {k}")
            vals.append(_number(p, k, kv[k]))
        c = np.array(vals)
        return _rpc00a_to_b(c) if fmt == "A" else c

    return _build(p, get, coeffs, format="ossim-geom", polynomial_format=fmt,
                  ossim_type=kv.get(prefix + "type"))


# -- dispatch -------------------------------------------------------------------------------

_GDAL_EXTENSIONS = {".tif", ".tiff", ".ntf", ".nitf", ".r0", ".jp2", ".vrt", ".img", ".til",
                    ".ntif"}


RPC_JSON = "orthorect-rpc/1"


def write_rpc_json(rpc: Rpc, path: PathType) -> None:
    """Our own JSON of an RPC with its bias compensation (an affine bias has no RPC00B form)."""
    import json

    d = {"format": RPC_JSON, "coefficients": {k: v.tolist() for k, v in _coefficients(
        rpc).items()}, "bias": np.asarray(rpc.bias).tolist(),
        "offsets_scales": {"LINE_OFF": rpc.line_off, "SAMP_OFF": rpc.samp_off,
                           "LAT_OFF": rpc.lat_off, "LONG_OFF": rpc.lon_off,
                           "HEIGHT_OFF": rpc.h_off, "LINE_SCALE": rpc.line_scale,
                           "SAMP_SCALE": rpc.samp_scale, "LAT_SCALE": rpc.lat_scale,
                           "LONG_SCALE": rpc.lon_scale, "HEIGHT_SCALE": rpc.h_scale}}
    from ..io.raster import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(d, indent=1) + "\n", encoding="utf-8")


def read_rpc_json(path: PathType) -> Rpc:
    import json

    p = _path(path)
    try:
        d = json.loads(_read_text(p))
        if d.get("format") != RPC_JSON:
            raise RpcError(f"{p}: not an {RPC_JSON} file (format {d.get('format')!r})")
        c, o = d["coefficients"], d["offsets_scales"]
        return Rpc(c["LINE_NUM_COEFF"], c["LINE_DEN_COEFF"], c["SAMP_NUM_COEFF"],
                   c["SAMP_DEN_COEFF"], o["LINE_OFF"], o["SAMP_OFF"], o["LAT_OFF"],
                   o["LONG_OFF"], o["HEIGHT_OFF"], o["LINE_SCALE"], o["SAMP_SCALE"],
                   o["LAT_SCALE"], o["LONG_SCALE"], o["HEIGHT_SCALE"], source=str(p),
                   bias=d.get("bias", np.zeros((2, 3))))
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, RpcError):
            raise
        raise RpcError(f"{p}: bad {RPC_JSON} file: {exc}") from None


def read_rpc(path: PathType) -> Rpc:
    """Read an RPC from any supported file, choosing the reader from content and extension.

    * XML: the root decides: ``Dimap_Document`` / ``PHR_Dimap_Document`` (DIMAP v1.4/v2/v3),
      ``isd`` (DigitalGlobe), ``VRTDataset`` (GDAL); parsed safely first in every case.
    * text: ``BEGIN_GROUP = IMAGE`` → ``.RPB``; ``line_num_coeff_00`` → OSSIM ``.geom``;
      ``LINE_NUM_COEFF_1`` / ``LINE_OFF:`` → ``_RPC.TXT``.
    * anything else (GeoTIFF, NITF, JP2...): GDAL, which also finds sidecars beside images.
    """
    p = _path(path)
    if p.suffix.lower() == ".json":
        return read_rpc_json(p)
    if p.suffix.lower() in _GDAL_EXTENSIONS - {".vrt"}:
        return read_gdal(p)
    with p.open("rb") as f:
        head = f.read(4096)
    stripped = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if stripped.startswith(b"<"):
        root = _parse_xml(p)
        tag = _local(root.tag)
        if tag in ("Dimap_Document", "PHR_Dimap_Document"):
            return _dimap_from_root(p, root)
        if tag in ("isd", "RPB"):
            return _dg_from_root(p, root)
        if tag == "VRTDataset":
            return read_gdal(p)
        if _find(root, "Global_RFM") is not None:
            return _dimap_from_root(p, root)
        if _find(root, "RPB") is not None:
            return _dg_from_root(p, root)
        raise RpcError(f"{p}: XML root <{tag}> is not a supported RPC format (DIMAP, "
                       f"DigitalGlobe <isd>, GDAL VRT)")
    if b"\x00" not in head and head:
        text = _read_text(p)
        if re.search(r"BEGIN_GROUP\s*=\s*IMAGE", text):
            return read_rpb(p)
        if re.search(r"^\s*([\w.]+\.)?line_num_coeff_00\s*:", text, re.M) or (
                p.suffix.lower() == ".geom"):
            return read_ossim_geom(p)
        if re.search(r"^\s*(LINE_NUM_COEFF_1|LINE_OFF)\s*:", text, re.M):
            return read_rpc_txt(p)
        if p.suffix.lower() == ".rpb":
            return read_rpb(p)
        raise RpcError(f"{p}: unrecognised RPC format (not .RPB, _RPC.TXT, OSSIM .geom, "
                       f"DIMAP or DigitalGlobe XML)")
    if not head:
        raise RpcError(f"{p}: empty file")
    return read_gdal(p)


# -- writers --------------------------------------------------------------------------------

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
        lines.append(f"\t{_RPB_NAMES[key]} = {_fmt(0.0 if v is None else v)};")
    lines += [f"\t{_RPB_NAMES[k]} = {_fmt(v)};" for k, v in _values(rpc).items()]
    for key, coeffs in _coefficients(rpc).items():
        vals = [_fmt(c) for c in coeffs]
        lines.append(f"\t{_RPB_NAMES[key]} = (")
        lines += [f"\t\t\t{v}," for v in vals[:-1]] + [f"\t\t\t{vals[-1]});"]
    lines += ["END_GROUP = IMAGE", "END;"]
    p.write_text("\n".join(lines) + "\n", encoding="ascii")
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
    p.write_text("\n".join(lines) + "\n", encoding="ascii")
    return p
