"""Read RPC00B models from every common file format: :func:`read_rpc` picks the reader.

Every reader returns an :class:`~orthorect.rpc.model.Rpc` in OUR image convention: 0-based,
integer values at pixel centres (``line 0`` is the centre of the first line). Each reader
documents the convention of its format and how it was checked; the checks are in
``tests/test_rpc_read.py``.

Formats, readers and the conversion file -> ours:

* GDAL rasters (GeoTIFF RPC tags, NITF RPC00B, VRT RPC domain, and the sidecars GDAL finds
  beside an image: ``.RPB``, ``_RPC.TXT``, DigitalGlobe ``.XML``, Pléiades ``RPC_*.XML``):
  :func:`read_gdal` (here), unchanged (GDAL's RPC domain is already 0 at the first pixel
  centre, and GDAL's DIMAP reader has already subtracted 1).
* standalone ``.RPB``: :func:`~orthorect.rpc.read_text.read_rpb`, unchanged.
* standalone ``_RPC.TXT``: :func:`~orthorect.rpc.read_text.read_rpc_txt`, unchanged.
* DIMAP v2 ``RPC_*.XML`` (Pléiades 1A/1B, SPOT 6/7): :func:`~orthorect.rpc.read_xml.read_dimap`,
  LINE_OFF - 1, SAMP_OFF - 1.
* DIMAP v3 (Pléiades Neo): :func:`~orthorect.rpc.read_xml.read_dimap`, minus FIRST_ROW /
  FIRST_COL of ``ImagetoGround_Validity_Domain`` (GDAL's rule; no sample available to verify it).
* DIMAP v1.4 ``Global_RFM`` (``PHRDIMAP_*.XML``): :func:`~orthorect.rpc.read_xml.read_dimap_v1`,
  Row/Col B - 1.
* DigitalGlobe XML (``<isd><RPB><IMAGE>``): :func:`~orthorect.rpc.read_xml.read_digitalglobe_xml`,
  unchanged.
* OSSIM ``.geom`` keyword lists: :func:`~orthorect.rpc.read_text.read_ossim_geom`, unchanged.
* our own ``orthorect-rpc/1`` JSON (:func:`~orthorect.rpc.write.write_rpc_json`):
  :func:`read_rpc_json` (here), unchanged.

What GDAL reads, and why our readers stay. An image (or a VRT) goes to GDAL (:func:`read_gdal`):
its own RPC (GeoTIFF ``RPCCoefficientTag``, NITF ``RPC00B`` TRE, a VRT's ``RPC`` domain) and
the sidecars GDAL looks for beside it under the image's own name (``NAME.RPB``,
``NAME_RPC.TXT``, DigitalGlobe ``NAME.XML``; Pléiades/SPOT ``RPC_*.XML`` through its DIMAP
product), checked here: a ``_RPC.TXT`` and a DigitalGlobe ``.XML`` beside a GeoTIFF of the same
stem are read. GDAL does not open an RPC file by itself: ``rasterio.open`` refuses a standalone
``RPC_PHR1B_*.XML`` ("Failed to find <Dataset_Components>": DIMAP wants the whole product), a
``*_RPC.TXT``, a DigitalGlobe ``.xml`` and an OSSIM ``.geom`` ("not recognized as being in a
supported file format"; checked on the samples in ``../shared/data``), and it reads neither
OSSIM ``.geom`` nor our JSON at all. So the readers below stay for the files given on their
own (``--rpc FILE`` of an image named otherwise, a product's RPC without its images, ``batch``
rows), and also because they name the bad key and value of a malformed file, where GDAL drops
RPC metadata it cannot parse without a word (an image whose ``_RPC.TXT`` lacks ``LAT_SCALE``
has no RPC domain: checked).

The readers and the writers (:mod:`orthorect.rpc.write`) can all be imported from here too.

XML is parsed with :mod:`defusedxml` and DTDs are refused outright, so no entity is ever
expanded and no external resource is ever fetched. Bad files raise
:class:`~orthorect.rpc.model.RpcError` naming the file and the missing or bad key; a missing
file raises :class:`~orthorect.rpc.parse.RpcFileNotFound`, a :class:`FileNotFoundError`.
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import numpy as np
import rasterio
import rasterio.errors
import rasterio.rpc

from ..io.xml import find, local
from .model import Rpc, RpcError
from .parse import (
    RPC_BOUNDS,
    RPC_JSON,
    PathType,
    build,
    number,
    numbers,
    read_text,
    rpc_file,
)
from .read_text import read_ossim_geom, read_rpb, read_rpc_txt
from .read_xml import (
    digitalglobe_from_root,
    dimap_from_root,
    parse_rpc_xml,
    read_digitalglobe_xml,
    read_dimap,
    read_dimap_v1,
)
from .write import rpc_to_rasterio, write_rpb, write_rpc_json, write_rpc_txt

__all__ = [
    "read_rpc",
    "read_gdal",
    "read_rpb",
    "read_rpc_txt",
    "read_dimap",
    "read_dimap_v1",
    "read_digitalglobe_xml",
    "read_ossim_geom",
    "read_rpc_json",
    "rpc_from_rasterio",
    "rpc_to_rasterio",
    "write_rpb",
    "write_rpc_txt",
    "write_rpc_json",
    "RPC_JSON",
]


# -- GDAL -----------------------------------------------------------------------------------

def rpc_from_gdal_tags(tags: dict, source: str = "<rasterio>") -> Rpc:
    """Our :class:`Rpc` from GDAL's RPC metadata domain (``LINE_OFF`` ... ``LINE_NUM_COEFF``
    as strings; GDAL convention = ours): every key and value checked here, so that a
    malformed one is named (rasterio's own parser stops at the first with a bare
    ValueError or KeyError)."""

    def raw(key: str) -> object:
        if key not in tags:
            raise RpcError(f"{source}: RPC metadata lacks {key}")
        return tags[key]

    def get(key: str) -> float:
        return number(source, key, raw(key))

    def coeffs(key: str) -> np.ndarray:
        return numbers(source, key, raw(key))

    def opt(key: str) -> float | None:
        return number(source, key, tags[key]) if key in tags else None

    return build(Path(source), get, coeffs, format="gdal", err_bias=opt("ERR_BIAS"),
                 err_rand=opt("ERR_RAND"))


def rpc_from_rasterio(rpcs: rasterio.rpc.RPC, source: str = "<rasterio>") -> Rpc:
    """Our :class:`Rpc` from a :class:`rasterio.rpc.RPC` (GDAL convention = ours)."""
    return rpc_from_gdal_tags({k: v if not isinstance(v, list) else " ".join(map(repr, v))
                               for k, v in rpcs.to_gdal().items() if v is not None}, source)


def read_gdal(path: PathType) -> Rpc:
    """RPC of any raster GDAL opens (GeoTIFF RPC tags, NITF RPC00B TRE, VRT RPC domain, or a
    sidecar GDAL finds beside the image: ``.RPB``, ``_RPC.TXT``, DigitalGlobe ``.XML``,
    Pléiades/SPOT ``RPC_*.XML``); ``rpc.size`` is the raster's ``(height, width)``.

    Convention: GDAL's RPC domain is RPC00B with 0 at the first pixel centre (GDAL itself adds
    0.5 to reach its corner-based pixel/line space), i.e. ours: passed through unchanged.
    GDAL's DIMAP reader has already subtracted 1 from the Pléiades offsets. Checked on GDAL's
    transformer references (``rpc_RPC_domain_only.vrt``, ``rpc_5395.vrt``, 1e-8°).
    """
    p = rpc_file(path)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            with rasterio.open(p) as ds:
                tags, size = ds.tags(ns="RPC"), (ds.height, ds.width)
    except rasterio.errors.RasterioIOError as e:
        raise RpcError(f"{p}: GDAL cannot open it as a raster ({e})") from None
    if not tags:
        raise RpcError(f"{p}: the raster has no RPC metadata (no RPC tags, no RPC domain, "
                       f"and GDAL found no .RPB / _RPC.TXT / RPC_*.XML sidecar)")
    rpc = rpc_from_gdal_tags(tags, str(p))
    rpc.size = size  # the image the RPC came with
    return rpc


# -- orthorect-rpc/1 JSON -------------------------------------------------------------------

#: the largest affine term of a bias compensation (``a1``, ``a2``, ``b1``, ``b2``: fitted ones
#: are ~1e-5; 1 would double the image coordinates)
MAX_BIAS_AFFINE = 1.0


def read_rpc_json(path: PathType) -> Rpc:
    """Our own ``orthorect-rpc/1`` JSON (:func:`~orthorect.rpc.write.write_rpc_json`), with
    its bias compensation; values unchanged."""
    p = rpc_file(path)
    try:
        d = json.loads(read_text(p))
    except json.JSONDecodeError as exc:
        raise RpcError(f"{p}: not valid JSON: {exc}") from None
    except RecursionError:
        raise RpcError(f"{p}: JSON nested too deeply to be an RPC") from None
    if not isinstance(d, dict) or d.get("format") != RPC_JSON:
        fmt = d.get("format") if isinstance(d, dict) else None
        raise RpcError(f"{p}: not an {RPC_JSON} file (format {fmt!r})")
    c, o = d.get("coefficients"), d.get("offsets_scales")
    if not isinstance(c, dict) or not isinstance(o, dict):
        raise RpcError(f"{p}: bad {RPC_JSON} file: 'coefficients' and 'offsets_scales' must "
                       "be objects")

    def get(key: str) -> float:
        if key not in o:
            raise RpcError(f"{p}: missing offsets_scales.{key}")
        if isinstance(o[key], bool) or not isinstance(o[key], int | float):
            raise RpcError(f"{p}: offsets_scales.{key} = {o[key]!r} is not a number")
        return number(p, f"offsets_scales.{key}", o[key])

    def coeffs(key: str) -> np.ndarray:
        v = c.get(key)
        if not isinstance(v, list) or not all(
                isinstance(x, int | float) and not isinstance(x, bool) for x in v):
            raise RpcError(f"{p}: coefficients.{key} must be a list of 20 numbers")
        return numbers(p, f"coefficients.{key}", " ".join(map(repr, v)))

    rpc = build(p, get, coeffs, format="orthorect-rpc")
    try:
        bias = np.asarray(d.get("bias", np.zeros((2, 3))), dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        bias = np.full(1, np.nan)
    if bias.shape != (2, 3) or not np.all(np.isfinite(bias)):
        raise RpcError(f"{p}: bias must be 2 rows of 3 finite numbers, got "
                       f"{str(d.get('bias'))[:60]}")
    if not (np.all(np.abs(bias[:, 0]) <= RPC_BOUNDS["LINE_SCALE"])
            and np.all(np.abs(bias[:, 1:]) <= MAX_BIAS_AFFINE)):
        raise RpcError(f"{p}: bias {bias.tolist()} is no bias compensation (shifts of at most "
                       f"{RPC_BOUNDS['LINE_SCALE']:g} px, affine terms of at most "
                       f"{MAX_BIAS_AFFINE:g})")
    rpc.bias = bias
    return rpc


# -- dispatch -------------------------------------------------------------------------------

_GDAL_EXTENSIONS = {".tif", ".tiff", ".ntf", ".nitf", ".r0", ".jp2", ".vrt", ".img", ".til",
                    ".ntif"}


def read_rpc(path: PathType) -> Rpc:
    """Read an RPC from any supported file, choosing the reader from content and extension.

    * ``.json``: our ``orthorect-rpc/1``.
    * XML: the root decides: ``Dimap_Document`` / ``PHR_Dimap_Document`` (DIMAP v1.4/v2/v3),
      ``isd`` (DigitalGlobe), ``VRTDataset`` (GDAL); parsed safely first in every case.
    * text: ``BEGIN_GROUP = IMAGE`` → ``.RPB``; ``line_num_coeff_00`` → OSSIM ``.geom``;
      ``LINE_NUM_COEFF_1`` / ``LINE_OFF:`` → ``_RPC.TXT``.
    * anything else (GeoTIFF, NITF, JP2...): GDAL, which also finds sidecars beside images.
    """
    p = rpc_file(path)
    if p.suffix.lower() == ".json":
        return read_rpc_json(p)
    if p.suffix.lower() in _GDAL_EXTENSIONS - {".vrt"}:
        return read_gdal(p)
    with p.open("rb") as f:
        head = f.read(4096)
    stripped = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if stripped.startswith(b"<"):
        root = parse_rpc_xml(p)
        tag = local(root.tag)
        if tag in ("Dimap_Document", "PHR_Dimap_Document"):
            return dimap_from_root(p, root)
        if tag in ("isd", "RPB"):
            return digitalglobe_from_root(p, root)
        if tag == "VRTDataset":
            return read_gdal(p)
        if find(root, "Global_RFM") is not None:
            return dimap_from_root(p, root)
        if find(root, "RPB") is not None:
            return digitalglobe_from_root(p, root)
        raise RpcError(f"{p}: XML root <{tag}> is not a supported RPC format (DIMAP, "
                       f"DigitalGlobe <isd>, GDAL VRT)")
    if b"\x00" not in head and head:
        text = read_text(p)
        if re.search(r"BEGIN_GROUP\s*=\s*IMAGE", text):
            return read_rpb(p)
        # (blanks, not \s: from every line start \s* ran over all the empty lines after it)
        if re.search(r"^[ \t]*([\w.]+\.)?line_num_coeff_00[ \t]*:", text, re.M) or (
                p.suffix.lower() == ".geom"):
            return read_ossim_geom(p)
        if re.search(r"^[ \t]*(LINE_NUM_COEFF_1|LINE_OFF)[ \t]*:", text, re.M):
            return read_rpc_txt(p)
        if p.suffix.lower() == ".rpb":
            return read_rpb(p)
        raise RpcError(f"{p}: unrecognised RPC format (not .RPB, _RPC.TXT, OSSIM .geom, "
                       f"DIMAP or DigitalGlobe XML)")
    if not head:
        raise RpcError(f"{p}: empty file")
    return read_gdal(p)
