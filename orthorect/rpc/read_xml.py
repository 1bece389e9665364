"""RPC readers of the XML formats: DIMAP v1.4 / v2 / v3 (Pléiades, SPOT 6/7, Pléiades Neo) and
DigitalGlobe ``<isd>``.

XML is parsed by :func:`orthorect.io.xml.parse` (defusedxml, DTDs refused outright, so no entity
is ever expanded and no external resource is ever fetched); every error is an
:class:`~orthorect.rpc.model.RpcError` naming the file and the missing or bad element.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from xml.etree.ElementTree import Element

import numpy as np

from ..io.xml import child, find, local, parse
from .model import Rpc, RpcError
from .parse import DG_NAMES, PathType, build, number, numbers, rpc00a_to_b, rpc_file

__all__ = ["read_dimap", "read_dimap_v1", "read_digitalglobe_xml", "parse_rpc_xml",
           "dimap_from_root", "digitalglobe_from_root"]


def parse_rpc_xml(p: Path) -> Element:
    """The root element of an RPC XML file, parsed safely (no DTD, no entity, nothing fetched)."""
    return parse(p, error=RpcError, what="an RPC XML file")


def _need(src: Path, node: Element | None, where: str, name: str) -> Element:
    el = None if node is None else child(node, name)
    if el is None:
        raise RpcError(f"{src}: missing <{name}> in <{where}>")
    return el


# -- DIMAP ----------------------------------------------------------------------------------

def _dimap_version(root: Element) -> str | None:
    mi = find(root, "Metadata_Identification")
    if mi is None:
        return None
    fmt = child(mi, "METADATA_FORMAT")
    if fmt is not None and (fmt.text or "").strip() == "DIMAP_PHR":
        prof = child(mi, "METADATA_PROFILE")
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
    p = rpc_file(path)
    return dimap_from_root(p, parse_rpc_xml(p))


def dimap_from_root(p: Path, root: Element) -> Rpc:
    """The RPC of a parsed DIMAP document (v1.4 ``F_ROW``/``F_COL``, v2 or v3)."""
    rfm = find(root, "Global_RFM")
    if rfm is None:
        raise RpcError(f"{p}: no <Global_RFM> (a DIMAP v2 product keeps its RPC in the "
                       f"RPC_*.XML beside DIM_*.XML)")
    if find(rfm, "F_COL") is not None:
        return _dimap_v1_from_root(p, root)
    version = _dimap_version(root)
    inv = child(rfm, "Inverse_Model")
    v3 = inv is None and child(rfm, "GroundtoImage_Values") is not None
    if v3:
        inv = child(rfm, "GroundtoImage_Values")
    if inv is None:
        raise RpcError(f"{p}: missing <Inverse_Model> (or <GroundtoImage_Values>) in "
                       f"<Global_RFM>")
    validity = _need(p, rfm, "Global_RFM", "RFM_Validity")
    inv_name = local(inv.tag)

    def get(key: str) -> float:
        return number(p, f"RFM_Validity/{key}", _need(p, validity, "RFM_Validity", key).text)

    def coeffs(key: str) -> np.ndarray:
        return np.array([
            number(p, f"{inv_name}/{key}_{i}", _need(p, inv, inv_name, f"{key}_{i}").text)
            for i in range(1, 21)])

    if v3:
        dom = find(root, "ImagetoGround_Validity_Domain")
        first_row = first_col = 1.0
        if dom is not None:
            fr, fc = child(dom, "FIRST_ROW"), child(dom, "FIRST_COL")
            if fc is not None:
                first_col = number(p, "ImagetoGround_Validity_Domain/FIRST_COL", fc.text)
            first_row = (first_col if fr is None else
                         number(p, "ImagetoGround_Validity_Domain/FIRST_ROW", fr.text))
        return build(p, get, coeffs, -first_row, -first_col, format="dimap-v3",
                     dimap_version=version, origin_verified=False)
    return build(p, get, coeffs, -1.0, -1.0, format="dimap-v2", dimap_version=version,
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
    p = rpc_file(path)
    return _dimap_v1_from_root(p, parse_rpc_xml(p))


def _dimap_v1_from_root(p: Path, root: Element) -> Rpc:
    rfm = find(root, "Global_RFM")
    if rfm is None:
        raise RpcError(f"{p}: no <Global_RFM>")
    inv = _need(p, rfm, "Global_RFM", "Inverse_Model")
    validity = _need(p, rfm, "Global_RFM", "RFM_Validity")
    row = numbers(p, "Inverse_Model/F_ROW", _need(p, inv, "Inverse_Model", "F_ROW").text, 40)
    col = numbers(p, "Inverse_Model/F_COL", _need(p, inv, "Inverse_Model", "F_COL").text, 40)
    names = {"LINE": "Row", "SAMP": "Col", "LAT": "Lat", "LONG": "Lon", "HEIGHT": "Alt"}

    def get(key: str) -> float:
        axis, kind = key.rsplit("_", 1)
        node = _need(p, validity, "RFM_Validity", names[axis])
        letter = "B" if kind == "OFF" else "A"
        where = f"RFM_Validity/{names[axis]}"
        return number(p, f"{where}/{letter}", _need(p, node, where, letter).text)

    def coeffs(key: str) -> np.ndarray:
        c = row if key.startswith("LINE") else col
        return c[:20] if "_NUM_" in key else c[20:]

    return build(p, get, coeffs, -1.0, -1.0, format="dimap-v1",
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
    p = rpc_file(path)
    return digitalglobe_from_root(p, parse_rpc_xml(p))


def digitalglobe_from_root(p: Path, root: Element) -> Rpc:
    """The RPC of a parsed DigitalGlobe document (``<isd>`` or ``<RPB>`` root)."""
    rpb = root if local(root.tag) == "RPB" else find(root, "RPB")
    if rpb is None:
        raise RpcError(f"{p}: no <RPB> element (not a DigitalGlobe XML with an RPC)")
    image = _need(p, rpb, "RPB", "IMAGE")
    spec_el = child(rpb, "SPECID")
    spec = (spec_el.text or "").strip().upper() if spec_el is not None else "RPC00B"
    if spec not in ("RPC00A", "RPC00B"):
        warnings.warn(f"{p}: SPECID {spec!r} is neither RPC00A nor RPC00B; read as RPC00B",
                      stacklevel=3)

    def get(key: str) -> float:
        name = DG_NAMES[key]
        return number(p, f"IMAGE/{name}", _need(p, image, "IMAGE", name).text)

    def coeffs(key: str) -> np.ndarray:
        name = DG_NAMES[key]
        lst = _need(p, image, "IMAGE", name + "List")
        parts = [e.text or "" for e in lst if local(e.tag) == name]
        if not parts:
            raise RpcError(f"{p}: missing <{name}> in <IMAGE/{name}List>")
        c = numbers(p, f"IMAGE/{name}List", " ".join(parts))
        return rpc00a_to_b(c) if spec == "RPC00A" else c

    def opt(key: str) -> float | None:
        name = DG_NAMES[key]
        el = child(image, name)
        return None if el is None else number(p, f"IMAGE/{name}", el.text)

    sat = child(rpb, "SATID")
    return build(p, get, coeffs, format="digitalglobe-xml", spec_id=spec,
                 err_bias=opt("ERR_BIAS"), err_rand=opt("ERR_RAND"),
                 sat_id=None if sat is None else (sat.text or "").strip())
