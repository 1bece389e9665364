"""RPC readers and writers (orthorect.rpc.read) against peers' reference values.

References (see ../shared/data/README.md):

* GDAL ``autotest/gcore/transformer.py`` RPC transformer points on ``rpc/gdal/*.vrt``;
* OTB ``otbRPCTransformTest`` points ``rpc/otb/*.gcp2`` (GDAL pixel/line = ours + 0.5) and the
  OSSIM results recorded in ``rpc/otb/*.gcp`` (OSSIM line/sample = ours);
* the CNES direct-location grids of Pléiades scenes (``GRID_*.tif``: node (i, j) at
  ``row0 + i*step_row, col0 + j*step_col`` from the geotransform, in the grid's convention of
  0.5 at the first pixel centre, so ours = grid - 0.5; bands (lon, lat) per height);
* shareloc's Ventoux localisations;
* GDAL's own metadata readers (``.RPB``, ``_RPC.TXT``, DigitalGlobe ``.XML``, Pléiades
  ``RPC_*.XML`` found beside an image) on the same files.

Test data are read in place (or linked into tmp_path), never copied into the repository.
"""

from __future__ import annotations

import os
import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest
import rasterio
from conftest import data_required, shared_data
from pyproj import Geod, Transformer

from orthorect.rpc.model import Rpc, RpcError
from orthorect.rpc.read import (
    read_digitalglobe_xml,
    read_dimap,
    read_dimap_v1,
    read_gdal,
    read_ossim_geom,
    read_rpb,
    read_rpc,
    read_rpc_txt,
)
from orthorect.rpc.write import rpc_to_rasterio, write_rpb, write_rpc_txt

DATA = shared_data()
needs_data = data_required()

GEOD = Geod(ellps="WGS84")


# -- helpers ------------------------------------------------------------------------------

def synthetic_rpc(seed: int = 0, **extra) -> Rpc:
    """A plausible RPC (near-linear, small higher-order terms), no test data needed."""
    rng = np.random.default_rng(seed)

    def poly(lead: int, sign: float) -> np.ndarray:
        c = rng.normal(0, 1e-4, 20)
        c[lead] = sign * (1 + rng.normal(0, 1e-2))
        return c

    def den() -> np.ndarray:
        c = rng.normal(0, 1e-5, 20)
        c[0] = 1.0
        return c

    return Rpc(poly(2, -1.0), den(), poly(1, 1.0), den(),
               line_off=1234.5 + seed, samp_off=2345.25, lat_off=43.6 + 0.01 * seed,
               lon_off=1.45, h_off=250.0, line_scale=1300.0, samp_scale=2400.5,
               lat_scale=0.05, lon_scale=0.07, h_scale=500.0, source="<synthetic>",
               extra=dict(extra))


def same_rpc(a: Rpc, b: Rpc, rtol: float = 0.0, atol_off: float = 0.0) -> None:
    for name in ("line_num", "line_den", "samp_num", "samp_den"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=rtol, atol=0,
                                   err_msg=name)
    for name in ("line_off", "samp_off", "lat_off", "lon_off", "h_off", "line_scale",
                 "samp_scale", "lat_scale", "lon_scale", "h_scale"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=rtol,
                                   atol=atol_off, err_msg=name)


def sample_points(rpc: Rpc, n: int = 7) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A lon/lat/h lattice over the RPC's normalised domain [-1, 1]^3."""
    u = np.linspace(-1, 1, n)
    x, y, z = np.meshgrid(u, u, u, indexing="ij")
    return (rpc.lon_off + x.ravel() * rpc.lon_scale, rpc.lat_off + y.ravel() * rpc.lat_scale,
            rpc.h_off + z.ravel() * rpc.h_scale)


def same_projection(a: Rpc, b: Rpc, tol_px: float) -> float:
    lon, lat, h = sample_points(a)
    la, sa = a.project(lon, lat, h)
    lb, sb = b.project(lon, lat, h)
    err = float(max(np.abs(la - lb).max(), np.abs(sa - sb).max()))
    assert err <= tol_px, err
    return err


def tiny_tif(folder: Path, name: str = "img.tif", rpcs=None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    p = folder / name
    kw = {} if rpcs is None else {"rpcs": rpcs}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        with rasterio.open(p, "w", driver="GTiff", width=4, height=3, count=1, dtype="uint8",
                           **kw) as ds:
            ds.write(np.zeros((1, 3, 4), np.uint8))
    return p


def link(src: Path, dst: Path) -> Path:
    """Make ``dst`` show the data file ``src`` (symlink, else a temporary copy)."""
    try:
        os.symlink(src, dst)
    except OSError:
        shutil.copyfile(src, dst)
    return dst


def gdal_sidecar(tmp_path: Path, src: Path, image: str, sidecar: str) -> Rpc:
    """What GDAL reads for a tiny image ``image`` with ``src`` beside it named ``sidecar``."""
    folder = tmp_path / re.sub(r"\W", "_", src.name)
    tif = tiny_tif(folder, image)
    link(src, folder / sidecar)
    with rasterio.open(tif) as ds:
        assert ds.rpcs is not None, f"GDAL did not find {sidecar} beside {image}"
    return read_gdal(tif)


def dimap_v2_xml(rpc: Rpc, version: str = "2.0", first: float = 1.0,
                 v3: bool = False) -> str:
    """A DIMAP v2 (or v3) RPC document for ``rpc`` (file offsets = ours + ``first``)."""
    inv = "GroundtoImage_Values" if v3 else "Inverse_Model"
    coeffs = "".join(
        f"<{k}_{i}>{float(c)!r}</{k}_{i}>"
        for k, arr in (("SAMP_NUM_COEFF", rpc.samp_num), ("SAMP_DEN_COEFF", rpc.samp_den),
                       ("LINE_NUM_COEFF", rpc.line_num), ("LINE_DEN_COEFF", rpc.line_den))
        for i, c in enumerate(arr, 1))
    dom = (f"<ImagetoGround_Validity_Domain><FIRST_ROW>{first}</FIRST_ROW>"
           f"<FIRST_COL>{first}</FIRST_COL></ImagetoGround_Validity_Domain>" if v3 else "")
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<Dimap_Document><Metadata_Identification>'
        f'<METADATA_FORMAT version="{version}">DIMAP</METADATA_FORMAT>'
        "</Metadata_Identification><Rational_Function_Model><Global_RFM>"
        f"<{inv}>{coeffs}</{inv}><RFM_Validity>{dom}"
        f"<LONG_SCALE>{rpc.lon_scale!r}</LONG_SCALE><LONG_OFF>{rpc.lon_off!r}</LONG_OFF>"
        f"<LAT_SCALE>{rpc.lat_scale!r}</LAT_SCALE><LAT_OFF>{rpc.lat_off!r}</LAT_OFF>"
        f"<HEIGHT_SCALE>{rpc.h_scale!r}</HEIGHT_SCALE><HEIGHT_OFF>{rpc.h_off!r}</HEIGHT_OFF>"
        f"<SAMP_SCALE>{rpc.samp_scale!r}</SAMP_SCALE>"
        f"<SAMP_OFF>{rpc.samp_off + first!r}</SAMP_OFF>"
        f"<LINE_SCALE>{rpc.line_scale!r}</LINE_SCALE>"
        f"<LINE_OFF>{rpc.line_off + first!r}</LINE_OFF>"
        "</RFM_Validity></Global_RFM></Rational_Function_Model></Dimap_Document>\n")


def dg_xml(rpc: Rpc, spec: str = "RPC00B") -> str:
    def lst(name: str, c: np.ndarray) -> str:
        return f"<{name}List><{name}>{' '.join(repr(float(v)) for v in c)}</{name}></{name}List>"

    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<isd><RPB><SATID>WV02</SATID>'
        f"<SPECID>{spec}</SPECID><IMAGE><ERRBIAS>1.5</ERRBIAS><ERRRAND>0.1</ERRRAND>"
        f"<LINEOFFSET>{rpc.line_off!r}</LINEOFFSET><SAMPOFFSET>{rpc.samp_off!r}</SAMPOFFSET>"
        f"<LATOFFSET>{rpc.lat_off!r}</LATOFFSET><LONGOFFSET>{rpc.lon_off!r}</LONGOFFSET>"
        f"<HEIGHTOFFSET>{rpc.h_off!r}</HEIGHTOFFSET><LINESCALE>{rpc.line_scale!r}</LINESCALE>"
        f"<SAMPSCALE>{rpc.samp_scale!r}</SAMPSCALE><LATSCALE>{rpc.lat_scale!r}</LATSCALE>"
        f"<LONGSCALE>{rpc.lon_scale!r}</LONGSCALE><HEIGHTSCALE>{rpc.h_scale!r}</HEIGHTSCALE>"
        + lst("LINENUMCOEF", rpc.line_num) + lst("LINEDENCOEF", rpc.line_den)
        + lst("SAMPNUMCOEF", rpc.samp_num) + lst("SAMPDENCOEF", rpc.samp_den)
        + "</IMAGE></RPB></isd>\n")


def geom_text(rpc: Rpc, fmt: str = "B", prefix: str = "") -> str:
    def a_order(c: np.ndarray) -> np.ndarray:
        a = np.array(c)
        a[7], a[8], a[9], a[10] = c[10], c[7], c[8], c[9]
        return a

    lines = [f"{prefix}type:  ossimRpcModel", f"{prefix}polynomial_format:  {fmt}"]
    for key, v in (("line_off", rpc.line_off), ("samp_off", rpc.samp_off),
                   ("lat_off", rpc.lat_off), ("long_off", rpc.lon_off),
                   ("height_off", rpc.h_off), ("line_scale", rpc.line_scale),
                   ("samp_scale", rpc.samp_scale), ("lat_scale", rpc.lat_scale),
                   ("long_scale", rpc.lon_scale), ("height_scale", rpc.h_scale)):
        lines.append(f"{prefix}{key}:  {float(v)!r}")
    for key, c in (("line_num_coeff", rpc.line_num), ("line_den_coeff", rpc.line_den),
                   ("samp_num_coeff", rpc.samp_num), ("samp_den_coeff", rpc.samp_den)):
        c = a_order(c) if fmt == "A" else c
        lines += [f"{prefix}{key}_{i:02d}:  {float(v)!r}" for i, v in enumerate(c)]
    return "\n".join(lines) + "\n"


# -- GDAL transformer references ------------------------------------------------------------

@needs_data
def test_gdal_transformer_reference_rpc_domain_only():
    """GDAL pixel/line (20.5, 10.5) is our (line 10, sample 20): GDAL's values, 1e-6° in GDAL's
    test; we reach 3e-10°."""
    rpc = read_rpc(DATA / "rpc/gdal/rpc_RPC_domain_only.vrt")
    assert rpc.extra["format"] == "gdal"
    for h, ref in ((0.0, (125.64830100509131, 39.869433991997553)),
                   (30.0, (125.64828521533849, 39.869345204440144))):
        lon, lat = rpc.localize(10.0, 20.0, h)
        np.testing.assert_allclose([lon, lat], ref, rtol=0, atol=1e-8)


@needs_data
def test_gdal_transformer_reference_5395():
    rpc = read_rpc(DATA / "rpc/gdal/rpc_5395.vrt")
    lon, lat = rpc.localize(0.0, 0.0, 0.0)  # GDAL pixel/line (0.5, 0.5)
    np.testing.assert_allclose([lon, lat], (28.26163232, -27.79853245), rtol=0, atol=2e-8)


# -- OTB references ---------------------------------------------------------------------------

@needs_data
@pytest.mark.parametrize("name, geom_fix", [("qb-1", 0.0), ("ikonos-1", 0.0),
                                            ("pleiades-1", 0.5)])
def test_otb_gcp2(name, geom_fix):
    """OTB's otbRPCTransformTest: the .geom keys go unchanged into GDAL's RPC transformer and
    the points are GDAL pixel/line (col, row), i.e. ours + 0.5. OTB asserts 0.024-0.04 m and
    0.1 px; we reproduce them to < 1e-6 m (QB, IKONOS: 2e-11 m; Pléiades 6e-8 m) and 1e-6 px.

    ``pleiades-1.geom`` itself is 0.5 px off (OTB issue 2293: "the baseline pleiades-1.geom
    had a shift of 0.5 pixels"); OTB's test passes lineOffset = sampleOffset = 0.5, and so
    do we here. The reader reads the file as written.
    """
    rpc = read_ossim_geom(DATA / f"rpc/otb/{name}.geom")
    rpc.line_off += geom_fix
    rpc.samp_off += geom_fix
    col, row, lon, lat, h = np.loadtxt(DATA / f"rpc/otb/{name}.gcp2", comments="#").T
    glon, glat = rpc.localize(row - 0.5, col - 0.5, h)
    dist = GEOD.inv(glon, glat, lon, lat)[2]
    assert np.all(np.isfinite(dist)) and dist.max() < 1e-6, dist.max()
    line, samp = rpc.project(lon, lat, h)
    assert np.abs(line - (row - 0.5)).max() < 1e-6
    assert np.abs(samp - (col - 0.5)).max() < 1e-6
    if geom_fix:  # without OTB's correction the file is half a pixel (0.35 m) away
        rpc.line_off -= geom_fix
        rpc.samp_off -= geom_fix
        glon, glat = rpc.localize(row - 0.5, col - 0.5, h)
        assert GEOD.inv(glon, glat, lon, lat)[2].min() > 0.3


@needs_data
@pytest.mark.parametrize("name", ["qb-1", "ikonos-1", "pleiades-1", "geoeye1-1"])
def test_otb_ossim_gcp(name):
    """``*.gcp``: ``x y lon lat h lon_ossim lat_ossim``, the last two from OSSIM's
    ``lineSampleHeightToWorld(x - 0.5, y - 0.5, h)`` on the same .geom (OTB's otbSensorModel
    test data): OSSIM's line/sample are ours. Agreement < 1e-3 m (measured 5e-7 .. 3e-4 m,
    OSSIM's iteration tolerance); no geom fix here, OSSIM read pleiades-1.geom as written."""
    rpc = read_ossim_geom(DATA / f"rpc/otb/{name}.geom")
    x, y, _, _, h, lon, lat = np.loadtxt(DATA / f"rpc/otb/{name}.gcp", comments="#").T
    glon, glat = rpc.localize(y - 0.5, x - 0.5, h)
    dist = GEOD.inv(glon, glat, lon, lat)[2]
    assert dist.max() < 1e-3, dist.max()


# -- CNES direct-location grids ---------------------------------------------------------------

def read_grid(path: Path) -> tuple[np.ndarray, list[float], np.ndarray, np.ndarray]:
    """(bands, heights, our rows, our cols) of a CNES/shareloc direct-location grid."""
    with rasterio.open(path) as ds:
        bands = ds.read()
        t = ds.transform
        tags = {**ds.tags(), **(ds.tags(ns="GTiff") if "GTiff" in ds.tag_namespaces() else {})}
    heights = []
    for k in range(bands.shape[0] // 2):
        key = next(f"{p}ALTITUDE_B{2 * k}" for p in ("", "LG_")
                   if f"{p}ALTITUDE_B{2 * k}" in tags)
        heights.append(float(tags[key]))
    rows = t.f + t.e * np.arange(bands.shape[1]) - 0.5
    cols = t.c + t.a * np.arange(bands.shape[2]) - 0.5
    return bands, heights, rows, cols


GRID_CASES = [
    # grid, RPC, max error in the RPC's height domain (px), expected constant bias (line, samp)
    ("ventoux/GRID_PHR1B_P_201308051042194_SEN_690908101-001.tif",
     "ventoux/RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML", 1.5e-3, (0.0, 0.0)),
    ("ventoux/GRID_PHR1B_P_201308051042194_SEN_690908101-001_LARGE.tif",
     "ventoux/RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML", 1.5e-3, (0.0, 0.0)),
    ("pleiades/grids/P1BP--2017092838284574CP/GRID_P1BP--2017092838284574CP.tif",
     "pleiades/RPC_P1BP--2017092838284574CP.XML", 2.5e-3, (0.0, 0.0)),
    ("pleiades/grids/P1BP--2018122638935449CP/GRID_P1BP--2018122638935449CP.tif",
     "pleiades/PHRDIMAP_P1BP--2018122638935449CP.XML", 1.5e-3, (0.0, 0.0)),
    # This scene's RPC sits (-0.19, +0.31) px from its grid at every height: not an origin
    # convention (those move both axes by 0.5 or 1); after removing it, 0.013 px remains.
    ("pleiades/grids/P1BP--2017092838319324CP/GRID_P1BP--2017092838319324CP.tif",
     "pleiades/RPC_P1BP--2017092838319324CP.XML", 0.015, (-0.1915, 0.315)),
]


@needs_data
@pytest.mark.parametrize("grid, rpc_file, tol, bias", GRID_CASES,
                         ids=[c[0].split("/")[-1][5:30] for c in GRID_CASES])
def test_dimap_rpc_matches_cnes_grid(grid, rpc_file, tol, bias):
    """project(grid lon/lat at h) = the grid node in our convention (grid - 0.5), for the
    grid heights inside the RPC's normalised height domain (|z| <= 1.5). Outside it the RPC
    extrapolates: P1BP--2018122638935449CP's RPC covers 575 ± 85 m, and its grid goes to
    4900 m (z = 51) where the error grows to 0.86 px (0.015 px at z = ±7)."""
    rpc = read_rpc(DATA / rpc_file)
    bands, heights, rows, cols = read_grid(DATA / grid)
    r, c = np.meshgrid(rows, cols, indexing="ij")
    used = 0
    for k, h in enumerate(heights):
        if abs(h - rpc.h_off) > 1.5 * abs(rpc.h_scale):
            continue
        used += 1
        line, samp = rpc.project(bands[2 * k], bands[2 * k + 1], np.full(r.shape, h))
        dl, ds = line - r, samp - c
        np.testing.assert_allclose([dl.mean(), ds.mean()], bias, atol=0.01)
        dl, ds = dl - bias[0], ds - bias[1]
        assert max(np.abs(dl).max(), np.abs(ds).max()) < tol, (h, np.abs(dl).max(),
                                                               np.abs(ds).max())
    assert used >= 1


@needs_data
def test_dimap_v1_out_of_height_domain_is_only_extrapolation():
    """The same 2018 scene at z = ±7 (-30 m and 1202.5 m): still < 0.02 px."""
    rpc = read_dimap_v1(DATA / "pleiades/PHRDIMAP_P1BP--2018122638935449CP.XML")
    bands, heights, rows, cols = read_grid(
        DATA / "pleiades/grids/P1BP--2018122638935449CP/GRID_P1BP--2018122638935449CP.tif")
    r, c = np.meshgrid(rows, cols, indexing="ij")
    for k in (heights.index(-30.0), heights.index(1202.5)):
        line, samp = rpc.project(bands[2 * k], bands[2 * k + 1], np.full(r.shape, heights[k]))
        assert max(np.abs(line - r).max(), np.abs(samp - c).max()) < 0.02


# -- shareloc Ventoux references --------------------------------------------------------------

@needs_data
@pytest.mark.parametrize("rpc_file", ["ventoux/left_image.rectification.geom",
                                      "ventoux/left_image.geom",
                                      "ventoux/RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML"])
def test_shareloc_ventoux_utm(rpc_file):
    """shareloc test_sensor_loc_utm: its (row 200, col 500) has 0.5 at the first pixel centre,
    so ours is (199.5, 499.5); at h = 10 → EPSG:32631 (672832.643, 4899552.979) ± 1e-3 m
    (we reach 1e-5 m with the geom and with the XML)."""
    rpc = read_rpc(DATA / rpc_file)
    lon, lat = rpc.localize(199.5, 499.5, 10.0)
    x, y = Transformer.from_crs(4326, 32631, always_xy=True).transform(lon, lat)
    np.testing.assert_allclose([x, y], [672832.643, 4899552.978865], rtol=0, atol=1e-3)


@needs_data
def test_shareloc_ventoux_dem_point():
    """shareloc test_localize_direct_rpc: pixel (row 0, col 0) of left_image.tif (geotransform
    origin (5000, 5000), so ours (5000, 5000)) lies on the DEM at lon 5.193406151946084,
    lat 44.20805807814395, 503.51202179 m (ellipsoidal). Projected back: < 0.01 px (shareloc's
    DEM intersection tolerance; an origin error would be >= 0.5 px)."""
    with rasterio.open(DATA / "ventoux/left_image.tif") as ds:
        col0, row0 = ds.transform.c, ds.transform.f
    rpc = read_dimap(DATA / "ventoux/RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML")
    line, samp = rpc.project(5.193406151946084, 44.20805807814395, 503.51202179)
    np.testing.assert_allclose([line, samp], [row0, col0], rtol=0, atol=0.01)


# -- the same RPC from different formats ------------------------------------------------------

@needs_data
@pytest.mark.parametrize("xml, geom", [
    ("ventoux/RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML", "ventoux/left_image.geom"),
    ("pleiades/RPC_PHR1B_P_201709281038045_SEN_PRG_FC_178608-001.XML",
     "pleiades/PHR1B_P_201709281038045_SEN_PRG_FC_178608-001.geom"),
    ("pleiades/RPC_PHR1B_P_201709281038393_SEN_PRG_FC_178609-001.XML",
     "pleiades/PHR1B_P_201709281038393_SEN_PRG_FC_178609-001.geom"),
])
def test_dimap_v2_equals_ossim_geom(xml, geom):
    """OSSIM wrote these .geom from the DIMAP XML: line_off = LINE_OFF - 1 exactly, so the
    DIMAP reader's -1 and the geom reader's pass-through land on the same model."""
    a, b = read_dimap(DATA / xml), read_ossim_geom(DATA / geom)
    assert a.extra["file_line_off"] - b.line_off == pytest.approx(1.0, abs=1e-9)
    same_rpc(a, b, rtol=1e-12, atol_off=1e-9)
    same_projection(a, b, 1e-7)  # the .geom prints 15 significant digits: 6e-9 px


@needs_data
def test_dimap_v2_equals_geotiff_tags_written_by_gdal():
    """The 128x128 Pléiades extract carries RPC tags that GDAL wrote from the DIMAP XML."""
    a = read_dimap(DATA / "pleiades/RPC_PHR1B_P_201709281038393_SEN_PRG_FC_178609-001.XML")
    b = read_rpc(DATA / "pleiades/PHR1B_P_201709281038393_SEN_PRG_FC_178609-001.tif")
    assert b.extra["format"] == "gdal"
    same_rpc(a, b, rtol=1e-13, atol_off=1e-9)


def _orthority_yaml(path: Path) -> dict:
    """Just enough YAML for orthority's rpc_param.yaml (``key: value`` / ``key: [..]``)."""
    text = path.read_text()
    out = {}
    for m in re.finditer(r"^[ \t]+(\w+):[ \t]*(\[[^\]]*\]|[^\n\[]+)$", text, re.M):
        v = m.group(2).strip()
        out[m.group(1)] = ([float(t) for t in v.strip("[]").replace(",", " ").split()]
                           if v.startswith("[") else v)
    return out


@needs_data
def test_quickbird_geotiff_tags_equal_orthority_yaml():
    rpc = read_rpc(DATA / "quickbird/qb2_basic1b.tif")
    y = _orthority_yaml(DATA / "quickbird/rpc_param.yaml")
    d = rpc_to_rasterio(rpc).to_dict()
    for key in ("line_off", "samp_off", "lat_off", "long_off", "height_off", "line_scale",
                "samp_scale", "lat_scale", "long_scale", "height_scale"):
        assert d[key] == pytest.approx(float(y[key]), rel=1e-15), key
    for key in ("line_num_coeff", "line_den_coeff", "samp_num_coeff", "samp_den_coeff"):
        np.testing.assert_allclose(d[key], y[key], rtol=1e-15, atol=0, err_msg=key)
    assert rpc.extra["err_bias"] == pytest.approx(float(y["err_bias"]))


# GDAL's own readers on the same files, found as sidecars of a tiny image.
SIDECAR_CASES = [
    ("worldview/sample.RPB", "img.tif", "img.RPB", "rpb"),
    ("rpc/rpcm/rpc_IKONOS.txt", "img.tif", "img_RPC.TXT", "rpc_txt"),
    ("rpc/rpcm/rpc_PLANET_L1A.txt", "img.tif", "img_RPC.TXT", "rpc_txt"),
    ("rpc/rpcm/rpc_PLANET_L1B.txt", "img.tif", "img_RPC.TXT", "rpc_txt"),
    ("rpc/rpcm/20191015_073816_ssc1d3_0011_basic_l1a_panchromatic_dn_RPC.TXT", "img.tif",
     "img_RPC.TXT", "rpc_txt"),
    ("zy3/zy3_rpc.txt", "img.tif", "img_rpc.txt", "rpc_txt"),
    ("rpc/rpcm/rpc_WV1.xml", "img.tif", "img.XML", "digitalglobe-xml"),
    ("rpc/rpcm/rpc_WV2.xml", "img.tif", "img.XML", "digitalglobe-xml"),
    ("rpc/rpcm/rpc_WV3.xml", "img.tif", "img.XML", "digitalglobe-xml"),
    ("worldview/wv_test1.xml", "img.tif", "img.XML", "digitalglobe-xml"),
    ("worldview/wv_mvp_1.xml", "img.tif", "img.XML", "digitalglobe-xml"),
    ("ventoux/RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML", "IMG_X_R1C1.tif",
     "RPC_X.XML", "dimap-v2"),
    ("rpc/rpcm/rpc_PLEIADES.xml", "IMG_X_R1C1.tif", "RPC_X.XML", "dimap-v2"),
    ("rpc/rpcm/rpc_SPOT6.xml", "IMG_X_R1C1.tif", "RPC_X.XML", "dimap-v2"),
    ("pleiades/oise/RPC_PHR1A_P_202503191043438_SEN_7342362101-1.XML", "IMG_X_R1C1.tif",
     "RPC_X.XML", "dimap-v2"),
]


@needs_data
@pytest.mark.parametrize("src, image, sidecar, fmt", SIDECAR_CASES,
                         ids=[c[0].split("/")[-1][:40] for c in SIDECAR_CASES])
def test_reader_equals_gdal_sidecar_reader(tmp_path, src, image, sidecar, fmt):
    """Our standalone reading of a file = GDAL's reading of it as an image's sidecar (GDAL
    subtracts 1 from DIMAP v2 offsets, leaves .RPB / _RPC.TXT / DigitalGlobe alone)."""
    ours = read_rpc(DATA / src)
    assert ours.extra["format"] == fmt
    gdal = gdal_sidecar(tmp_path, DATA / src, image, sidecar)
    # GDAL prints DIMAP offsets with %.15g: 21110.49999999999 - 1 -> 21109.5
    same_rpc(ours, gdal, rtol=1e-15, atol_off=1e-9)


@needs_data
def test_digitalglobe_xml_to_rpb_read_by_gdal(tmp_path):
    """WorldView XML → our .RPB → GDAL reads it beside an image: the same model."""
    for name in ("worldview/wv_test1.xml", "rpc/rpcm/rpc_WV2.xml"):
        xml = read_digitalglobe_xml(DATA / name)
        folder = tmp_path / Path(name).stem
        tif = tiny_tif(folder)
        write_rpb(xml, folder / "img.RPB")
        same_rpc(xml, read_gdal(tif))
        same_rpc(xml, read_rpb(folder / "img.RPB"))
        assert read_gdal(tif).extra["err_bias"] == xml.extra["err_bias"]


@needs_data
def test_nitf_rpc00b():
    rpc = read_rpc(DATA / "worldview/wv3_20.NTF")
    assert rpc.extra["format"] == "gdal"
    lon, lat, h = sample_points(rpc, 3)
    line, samp = rpc.project(lon, lat, h)
    blon, blat = rpc.localize(line, samp, h)
    np.testing.assert_allclose(blon, lon, atol=1e-9)
    np.testing.assert_allclose(blat, lat, atol=1e-9)


@needs_data
def test_read_rpc_dispatch_on_every_data_file():
    expected = {
        "rpc/gdal/rpc_5395.vrt": "gdal",
        "rpc/rpcm/rpc_unsupported.xml": "gdal",  # a VRT with an RPC domain
        "worldview/sample.RPB": "rpb",
        "zy3/zy3_rpc.txt": "rpc_txt",
        "rpc/otb/qb-1.geom": "ossim-geom",
        "rpc/otb/phr_pan.geom": "ossim-geom",
        "pleiades/gizeh/img1.geom": "ossim-geom",
        "ventoux/lowres_color_image.geom": "ossim-geom",
        "pleiades/RPC_P1BP--2017092838319324CP.XML": "dimap-v2",
        "pleiades/PHRDIMAP_P1BP--2018122638935449CP.XML": "dimap-v1",
        "worldview/wv_mvp_2.xml": "digitalglobe-xml",
        "worldview/wv_test2.xml": "digitalglobe-xml",
        "quickbird/qb2_basic1b.tif": "gdal",
    }
    for name, fmt in expected.items():
        rpc = read_rpc(DATA / name)
        assert rpc.extra["format"] == fmt, name
        assert rpc.source == str(DATA / name)
    # DigitalGlobe's example XML says SPECID RPC00Y: read as RPC00B, with a warning.
    with pytest.warns(UserWarning, match="RPC00Y"):
        assert read_rpc(DATA / "worldview/dg_example1.xml").extra["spec_id"] == "RPC00Y"


@needs_data
def test_dimap_offsets_are_file_minus_one():
    rpc = read_dimap(DATA / "pleiades/RPC_P1BP--2017092838284574CP.XML")
    assert (rpc.extra["file_line_off"], rpc.extra["file_samp_off"]) == (11470.5, 20000.5)
    assert (rpc.line_off, rpc.samp_off) == (11469.5, 19999.5)
    v1 = read_dimap_v1(DATA / "pleiades/PHRDIMAP_P1BP--2018122638935449CP.XML")
    assert (v1.line_off, v1.samp_off) == (19123.5, 19999.5)  # Row/Col B = 19124.5, 20000.5


@needs_data
@pytest.mark.parametrize("name", ["spot5/spot5-1.geom", "spot5/SPOT5_ROI_1000_100.geom"])
def test_physical_geom_is_refused(name):
    with pytest.raises(RpcError, match=r"spot5.*not an RPC geom: type ossimSpot5Model"):
        read_rpc(DATA / name)


@needs_data
def test_dimap_product_without_rfm_is_refused():
    with pytest.raises(RpcError, match=r"hrs_antarctica.*no <Global_RFM>"):
        read_rpc(DATA / "spot5/hrs_antarctica_METADATA.DIM.xml")


@needs_data
def test_raster_without_rpc_is_refused():
    with pytest.raises(RpcError, match=r"left_image\.tif: the raster has no RPC metadata"):
        read_rpc(DATA / "ventoux/left_image.tif")


# -- round trips ------------------------------------------------------------------------------

def _round_trip_sources():
    out = [pytest.param(None, id="synthetic")]
    for name in ("worldview/sample.RPB", "zy3/zy3_rpc.txt", "rpc/otb/qb-1.geom",
                 "ventoux/RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML",
                 "rpc/rpcm/rpc_PLANET_L1A.txt"):
        out.append(pytest.param(name, id=Path(name).name[:30], marks=needs_data))
    return out


@pytest.mark.parametrize("name", _round_trip_sources())
def test_round_trip_rpb_rpc_txt_geotiff(tmp_path, name):
    rpc = synthetic_rpc(3, err_bias=2.5, err_rand=0.25) if name is None else read_rpc(
        DATA / name)
    # .RPB beside a GeoTIFF: GDAL reads it back; so do we, bit for bit
    tif = tiny_tif(tmp_path / "rpb")
    write_rpb(rpc, tmp_path / "rpb" / "img.RPB")
    same_rpc(read_gdal(tif), rpc)
    same_rpc(read_rpc(tmp_path / "rpb" / "img.RPB"), rpc)
    # _RPC.TXT beside a GeoTIFF
    tif = tiny_tif(tmp_path / "txt")
    write_rpc_txt(rpc, tmp_path / "txt" / "img_RPC.TXT")
    same_rpc(read_gdal(tif), rpc)
    same_rpc(read_rpc(tmp_path / "txt" / "img_RPC.TXT"), rpc)
    # GeoTIFF RPC tags (GDAL reports them with %.15g: 1e-15 relative)
    tif = tiny_tif(tmp_path / "tags", rpcs=rpc_to_rasterio(rpc))
    back = read_rpc(tif)
    same_rpc(back, rpc, rtol=1e-14)
    same_projection(back, rpc, 1e-7)  # 15 digits: up to 6e-9 px
    with rasterio.open(tif) as ds:
        np.testing.assert_allclose(ds.rpcs.line_num_coeff, rpc.line_num, rtol=1e-14)


def test_err_bias_round_trip(tmp_path):
    rpc = synthetic_rpc(1, err_bias=3.31, err_rand=0.5)
    tif = tiny_tif(tmp_path)
    write_rpc_txt(rpc, tmp_path / "img_RPC.TXT")
    back = read_gdal(tif)
    assert (back.extra["err_bias"], back.extra["err_rand"]) == (3.31, 0.5)
    # GDAL requires errBias/errRand in an RPB and writes 0.0 when unknown; so do we
    write_rpb(synthetic_rpc(1), tmp_path / "x.RPB")
    assert read_rpb(tmp_path / "x.RPB").extra["err_bias"] == 0.0


def test_rpc_to_rasterio_keys():
    rpc = synthetic_rpc(2, err_bias=1.0)
    r = rpc_to_rasterio(rpc)
    assert (r.line_off, r.samp_off, r.long_off, r.height_scale, r.err_bias, r.err_rand) == (
        rpc.line_off, rpc.samp_off, rpc.lon_off, rpc.h_scale, 1.0, None)
    assert r.samp_den_coeff == list(rpc.samp_den)


# -- conventions on synthetic documents -------------------------------------------------------

def test_dimap_v2_synthetic_subtracts_one(tmp_path):
    rpc = synthetic_rpc(4)
    p = tmp_path / "RPC_SYN.XML"
    p.write_text(dimap_v2_xml(rpc, "2.15"))
    back = read_rpc(p)
    assert back.extra["format"] == "dimap-v2" and back.extra["dimap_version"] == "2.15"
    same_rpc(back, rpc, atol_off=1e-12)


@pytest.mark.parametrize("first", [0.0, 1.0])
def test_dimap_v3_uses_first_row_col(tmp_path, first):
    """DIMAP v3 (Pléiades Neo): GDAL's rule, ours = file - FIRST_ROW/FIRST_COL of
    ImagetoGround_Validity_Domain (no real v3 sample to verify it: flagged unverified)."""
    rpc = synthetic_rpc(5)
    p = tmp_path / "RPC_NEO.XML"
    p.write_text(dimap_v2_xml(rpc, "3.0", first=first, v3=True))
    back = read_dimap(p)
    assert back.extra["format"] == "dimap-v3" and back.extra["origin_verified"] is False
    same_rpc(back, rpc, atol_off=1e-12)


def test_digitalglobe_synthetic_and_rpc00a(tmp_path):
    rpc = synthetic_rpc(6)
    p = tmp_path / "dg.xml"
    p.write_text(dg_xml(rpc))
    back = read_rpc(p)
    same_rpc(back, rpc)
    assert back.extra["err_bias"] == 1.5 and back.extra["sat_id"] == "WV02"
    # RPC00A term order (1 L P H LP LH PH LPH L² P² H² ...) is reordered to RPC00B
    a = Rpc(*[np.array(c) for c in (rpc.line_num, rpc.line_den, rpc.samp_num, rpc.samp_den)],
            **{k: getattr(rpc, k) for k in ("line_off", "samp_off", "lat_off", "lon_off",
                                            "h_off", "line_scale", "samp_scale", "lat_scale",
                                            "lon_scale", "h_scale")})
    for name in ("line_num", "line_den", "samp_num", "samp_den"):
        c = getattr(rpc, name)
        getattr(a, name)[7:11] = [c[10], c[7], c[8], c[9]]
    p.write_text(dg_xml(a, "RPC00A"))
    same_rpc(read_rpc(p), rpc)


@pytest.mark.parametrize("fmt, prefix", [("B", ""), ("A", ""), ("B", "projection.")])
def test_ossim_geom_synthetic(tmp_path, fmt, prefix):
    rpc = synthetic_rpc(7)
    p = tmp_path / "x.geom"
    p.write_text(geom_text(rpc, fmt, prefix))
    back = read_rpc(p)
    assert back.extra["format"] == "ossim-geom" and back.extra["polynomial_format"] == fmt
    same_rpc(back, rpc)


def test_rpc_txt_one_line_coefficients(tmp_path):
    rpc = synthetic_rpc(8)
    p = write_rpc_txt(rpc, tmp_path / "a_RPC.TXT")
    text = p.read_text()
    for key, c in (("LINE_NUM_COEFF", rpc.line_num),):
        text = re.sub(rf"^{key}_\d+: .*\n", "", text, flags=re.M)
        text += f"{key}: {' '.join(repr(float(v)) for v in c)}\n"
    p.write_text(text)
    same_rpc(read_rpc_txt(p), rpc)


# -- XML safety -------------------------------------------------------------------------------

BOMB = ('<?xml version="1.0"?>\n<!DOCTYPE Dimap_Document [\n <!ENTITY a "aaaaaaaaaa">\n'
        + "".join(f' <!ENTITY {chr(98 + i)} "{("&" + chr(97 + i) + ";") * 10}">\n'
                  for i in range(8))
        + ']>\n<Dimap_Document><x>&i;</x></Dimap_Document>\n')
XXE = ('<?xml version="1.0"?>\n<!DOCTYPE isd [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>\n'
       "<isd><RPB><IMAGE><LINEOFFSET>&xxe;</LINEOFFSET></IMAGE></RPB></isd>\n")
EXTERNAL_DTD = ('<?xml version="1.0"?>\n'
                '<!DOCTYPE Dimap_Document SYSTEM "http://example.invalid/dimap.dtd">\n'
                "<Dimap_Document/>\n")


@pytest.mark.parametrize("doc", [BOMB, XXE, EXTERNAL_DTD], ids=["bomb", "xxe", "dtd"])
@pytest.mark.parametrize("reader", [read_rpc, read_dimap, read_dimap_v1, read_digitalglobe_xml])
def test_unsafe_xml_is_refused(tmp_path, doc, reader):
    for name in ("RPC_EVIL.XML", "evil.vrt"):
        p = tmp_path / name
        p.write_text(doc)
        if reader is not read_rpc and name.endswith(".vrt"):
            continue
        with pytest.raises(RpcError, match=rf"{re.escape(name)}: refused unsafe XML"):
            reader(p)


# -- malformed input --------------------------------------------------------------------------

def _edit(path: Path, pattern: str, repl: str) -> Path:
    text = path.read_text()
    new = re.sub(pattern, repl, text, count=1, flags=re.M)
    assert new != text, pattern
    path.write_text(new)
    return path


RPC_TXT_BAD = [
    (r"^SAMP_DEN_COEFF_7: .*\n", "", "missing SAMP_DEN_COEFF_7"),
    (r"^LINE_OFF: .*\n", "", "missing LINE_OFF"),
    (r"^LAT_SCALE: .*$", "LAT_SCALE: abc", r"LAT_SCALE = 'abc' is not a number"),
    (r"^HEIGHT_OFF: .*$", "HEIGHT_OFF: nan", r"HEIGHT_OFF = 'nan' is not finite"),
    (r"^LINE_SCALE: .*$", "LINE_SCALE: 0", "line_scale must be a non-zero number"),
    (r"^LINE_NUM_COEFF_3: .*$", "LINE_NUM_COEFF_3:", "LINE_NUM_COEFF_3 = '' is not a number"),
    (r"^SAMP_NUM_COEFF_20: (.*)$", r"SAMP_NUM_COEFF_20: \1\nSAMP_NUM_COEFF_21: 1",
     "more than 20 coefficients"),
]


@pytest.mark.parametrize("pattern, repl, message", RPC_TXT_BAD,
                         ids=[m for _, _, m in RPC_TXT_BAD])
def test_bad_rpc_txt(tmp_path, pattern, repl, message):
    p = _edit(write_rpc_txt(synthetic_rpc(), tmp_path / "bad_RPC.TXT"), pattern, repl)
    with pytest.raises(RpcError, match=rf"bad_RPC\.TXT.*{message}"):
        read_rpc(p)


RPB_BAD = [
    (r"^\tlineScale = .*\n", "", "missing lineScale in the IMAGE group"),
    (r"^\t\t\t(\S+),\n(\t\t\t\S+\);)", r"\2", "lineNumCoef must hold 20 numbers, got 19"),
    (r"^\tlatOffset = .*;", "\tlatOffset = 4x;", r"latOffset = '4x' is not a number"),
    (r"BEGIN_GROUP = IMAGE", "BEGIN_GROUP = OTHER", "not an RPB file"),
]


@pytest.mark.parametrize("pattern, repl, message", RPB_BAD, ids=[m for _, _, m in RPB_BAD])
def test_bad_rpb(tmp_path, pattern, repl, message):
    p = _edit(write_rpb(synthetic_rpc(), tmp_path / "bad.RPB"), pattern, repl)
    with pytest.raises(RpcError, match=rf"bad\.RPB.*{message}"):
        read_rpb(p)


DIMAP_BAD = [
    (r"<LINE_OFF>[^<]*</LINE_OFF>", "", "missing <LINE_OFF> in <RFM_Validity>"),
    (r"<SAMP_NUM_COEFF_20>[^<]*</SAMP_NUM_COEFF_20>", "",
     "missing <SAMP_NUM_COEFF_20> in <Inverse_Model>"),
    (r"<LAT_OFF>[^<]*</LAT_OFF>", "<LAT_OFF>north</LAT_OFF>",
     r"RFM_Validity/LAT_OFF = 'north' is not a number"),
    (r"<Inverse_Model>", "<Direct_Model>", "not well-formed XML"),
    (r"<Inverse_Model>.*</Inverse_Model>", "", "missing <Inverse_Model>"),
    (r"<Global_RFM>.*</Global_RFM>", "", "no <Global_RFM>"),
]


@pytest.mark.parametrize("pattern, repl, message", DIMAP_BAD, ids=[m for _, _, m in DIMAP_BAD])
def test_bad_dimap(tmp_path, pattern, repl, message):
    p = tmp_path / "RPC_BAD.XML"
    p.write_text(dimap_v2_xml(synthetic_rpc()))
    p.write_text(re.sub(pattern, repl, p.read_text(), count=1, flags=re.S))
    with pytest.raises(RpcError, match=rf"RPC_BAD\.XML.*{re.escape(message)}"):
        read_rpc(p)


def test_bad_dimap_v1(tmp_path):
    terms = " ".join(["1"] * 39)
    p = tmp_path / "PHRDIMAP_BAD.XML"
    p.write_text(
        "<PHR_Dimap_Document><Geoposition><Rational_Sensor_Model><Global_RFM><Inverse_Model>"
        f"<F_COL>{terms}</F_COL><F_ROW>{terms} 1</F_ROW></Inverse_Model><RFM_Validity/>"
        "</Global_RFM></Rational_Sensor_Model></Geoposition></PHR_Dimap_Document>")
    with pytest.raises(RpcError, match=r"PHRDIMAP_BAD\.XML: Inverse_Model/F_COL must hold 40 "
                                       r"numbers, got 39"):
        read_rpc(p)
    p.write_text(p.read_text().replace(terms + "<", terms + " 1<", 1))
    with pytest.raises(RpcError, match=r"PHRDIMAP_BAD\.XML: missing <Row> in <RFM_Validity>"):
        read_dimap_v1(p)


DG_BAD = [
    (r"<LINESCALE>[^<]*</LINESCALE>", "", "missing <LINESCALE> in <IMAGE>"),
    (r"<SAMPDENCOEF>[^<]*</SAMPDENCOEF>", "", "missing <SAMPDENCOEF> in <IMAGE/SAMPDENCOEFList>"),
    (r"<RPB>.*</RPB>", "", "no <RPB> element"),
    (r"(<LINENUMCOEF>)\S+ ", r"\1", "IMAGE/LINENUMCOEFList must hold 20 numbers, got 19"),
]


@pytest.mark.parametrize("pattern, repl, message", DG_BAD, ids=[m for _, _, m in DG_BAD])
def test_bad_digitalglobe_xml(tmp_path, pattern, repl, message):
    p = tmp_path / "bad_dg.xml"
    p.write_text(re.sub(pattern, repl, dg_xml(synthetic_rpc()), count=1, flags=re.S))
    with pytest.raises(RpcError, match=rf"bad_dg\.xml.*{re.escape(message)}"):
        read_rpc(p)


GEOM_BAD = [
    (r"^samp_num_coeff_19:.*\n", "", "missing samp_num_coeff_19"),
    (r"^height_scale:.*\n", "", "missing height_scale"),
    (r"^polynomial_format:.*$", "polynomial_format:  C", "polynomial_format = 'C'"),
    (r"^lat_off:.*$", "lat_off:  ???", r"lat_off = '\?\?\?' is not a number"),
]


@pytest.mark.parametrize("pattern, repl, message", GEOM_BAD, ids=[m for _, _, m in GEOM_BAD])
def test_bad_geom(tmp_path, pattern, repl, message):
    p = tmp_path / "bad.geom"
    p.write_text(geom_text(synthetic_rpc()))
    _edit(p, pattern, repl)
    with pytest.raises(RpcError, match=rf"bad\.geom.*{message}"):
        read_rpc(p)


def test_physical_geom_synthetic(tmp_path):
    p = tmp_path / "phys.geom"
    p.write_text("type:  ossimSpot5Model\nsupport_data.line_period:  0.00075\n")
    with pytest.raises(RpcError, match=r"phys\.geom: not an RPC geom: type ossimSpot5Model"):
        read_rpc(p)


def test_unrecognised_and_empty_and_missing(tmp_path):
    p = tmp_path / "notes.txt"
    p.write_text("just some text\nwith: a colon\n")
    with pytest.raises(RpcError, match=r"notes\.txt: unrecognised RPC format"):
        read_rpc(p)
    (tmp_path / "empty.rpb").write_bytes(b"")
    with pytest.raises(RpcError, match=r"empty\.rpb: empty file"):
        read_rpc(tmp_path / "empty.rpb")
    (tmp_path / "junk.bin").write_bytes(b"\x00\x01\x02garbage" * 10)
    with pytest.raises(RpcError, match=r"junk\.bin: GDAL cannot open it as a raster"):
        read_rpc(tmp_path / "junk.bin")
    (tmp_path / "other.xml").write_text("<svg><g/></svg>")
    with pytest.raises(RpcError, match=r"other\.xml: XML root <svg> is not a supported"):
        read_rpc(tmp_path / "other.xml")
    with pytest.raises(FileNotFoundError, match="nowhere"):
        read_rpc(tmp_path / "nowhere_RPC.TXT")
    with pytest.raises(RpcError, match="is a directory"):
        read_rpc(tmp_path)
    with pytest.raises(RpcError, match=r"img\.tif: the raster has no RPC metadata"):
        read_rpc(tiny_tif(tmp_path / "plain"))
    with pytest.raises(RpcError, match=r"notes\.txt: not an RPB file"):
        read_rpb(p)
    with pytest.raises(RpcError, match=r"notes\.txt: not an _RPC.TXT file"):
        read_rpc_txt(p)


def test_rpb_keys_case_insensitive_and_rpc00a(tmp_path):
    """GDAL looks RPB keys up case-insensitively; SpecId RPC00A is reordered to B."""
    rpc = synthetic_rpc(9)
    p = write_rpb(rpc, tmp_path / "x.RPB")
    p.write_text(p.read_text().replace("lineOffset", "LINEOFFSET"))
    same_rpc(read_rpb(p), rpc)
    a = synthetic_rpc(9)
    for name in ("line_num", "line_den", "samp_num", "samp_den"):
        c = getattr(rpc, name)
        getattr(a, name)[7:11] = [c[10], c[7], c[8], c[9]]
    p = write_rpb(a, tmp_path / "a.RPB")
    p.write_text(p.read_text().replace('SpecId = "RPC00B"', 'SpecId = "RPC00A"'))
    back = read_rpc(p)
    assert back.extra["spec_id"] == "RPC00A"
    same_rpc(back, rpc)
