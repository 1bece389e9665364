"""The SPOT-5 DIMAP ``METADATA.DIM`` reader (orthorect.readers.spot5_dimap).

References, all in ``spot5/hrs_antarctica_METADATA.DIM.xml`` itself (a real HRS-1 segment,
96168 rows, look angles cropped to the first 300 of 12000 detectors, NCOLS 300):

* its ground points: the ``Dataset_Frame`` vertices (= ``Tie_Point`` s, ``TIE_POINT_CRS_Z`` 0 m)
  at column 1, rows 1 and 96168, given to 1e-6 deg (0.11 m in latitude). The rigorous model
  reproduces them to 0.027 m and 0.037 m (0.005 row, 0.003 column). The other two corners and the
  scene centre lie at columns 6000-12000, outside the cropped detectors;
* its ``Simplified_Location_Model``: the file states no accuracy for it (its only
  ``ERROR_ESTIMATION`` elements are the DORIS orbit points'); what it shows of itself is that the
  direct polynomial misses the file's four corner tie points by 0.79-1.05 km and that the direct
  → reverse round trip drifts by up to 243 rows / 118 columns over the scene. Measured, rigorous
  model at 0 m over 49 x 7 points of the 300 columns: vs the direct polynomial 1073 m max, 651 m
  median (156 / 97 rows, 89 / 45 columns); vs the reverse polynomial 107 / 58 rows, 26 / 17
  columns (574 / 343 m; max / median) -- less than the polynomials' disagreement with each
  other. (The raw AOCS attitudes would give 1812 / 1237 m and 314 / 212 rows.)

Test data are read in place, never copied into the repository.
"""

from __future__ import annotations

import json
import logging
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import data_required, shared_data

from orthorect.cli import main
from orthorect.earth import ecef_to_geodetic, geodetic_to_ecef
from orthorect.errors import SceneError
from orthorect.model.locate import ground_at_height, image_from_ground
from orthorect.model.sensor import SensorModel
from orthorect.readers import _conventions
from orthorect.readers.detect import detect_product
from orthorect.readers.spot5_dimap import READER, read_spot5_dimap
from orthorect.scene import load

DATA = shared_data()
DIM = DATA / "spot5" / "hrs_antarctica_METADATA.DIM.xml"
POUPEES = DATA / "spot5" / "poupees_METADATA.DIM"
PHR = DATA / "pleiades" / "PHRDIMAP_P1BP--2018122638935449CP.XML"

needs_data = data_required("spot5/hrs_antarctica_METADATA.DIM.xml",
                           "spot5/poupees_METADATA.DIM")

# Dataset_Frame vertices at column 1 (1-based row, col, lon, lat; height 0 m)
CORNERS = [(1, 1, -75.519946, -76.636309), (96168, 1, -91.818476, -79.298919)]
# the four Tie_Points of the full 12000-column scene (col, row, lon, lat)
TIE_POINTS = [(1, 1, -75.519946, -76.636309), (12000, 1, -71.924271, -77.389028),
              (12000, 96168, -88.569672, -80.241112), (1, 96168, -91.818476, -79.298919)]


@pytest.fixture(scope="module")
def text() -> str:
    return DIM.read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def model() -> SensorModel:
    return SensorModel(read_spot5_dimap(DIM))


def _write(tmp_path: Path, text: str, name: str = "edited_METADATA.DIM") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _edit(text: str, old: str, new: str, after: str = "") -> str:
    """``text`` with the first ``old`` after the marker ``after`` replaced by ``new``."""
    start = text.index(after) if after else 0
    i = text.index(old, start)
    return text[:i] + new + text[i + len(old):]


def _polynomials(text: str) -> dict[str, np.ndarray]:
    out = {}
    for block in ("Direct", "Reverse"):
        body = re.search(f"<{block}_Location_Model>(.*?)</{block}_Location_Model>", text, re.S)
        for c in ("lc", "pc"):
            out[block + c] = np.array([float(x) for x in
                                       re.findall(f"<{c}>([^<]*)</{c}>", body.group(1))])
    return out


def _direct(poly: dict, row: np.ndarray, col: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.stack([np.ones_like(row), row, col, row * col, row * row, col * col], axis=-1)
    return t @ poly["Directlc"], t @ poly["Directpc"]


def _reverse(poly: dict, lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    g = np.stack([np.ones_like(lat), lat, lon, lat * lon, lat * lat, lon * lon], axis=-1)
    return g @ poly["Reverselc"], g @ poly["Reversepc"]


# ----------------------------------------------------------------------------------------------
# the scene and its proof
# ----------------------------------------------------------------------------------------------


@needs_data
def test_scene_fields():
    sc = read_spot5_dimap(DIM)
    assert (sc.lines, sc.samples) == (96168, 300)
    assert sc.sensor == "SPOT5-HRS1"
    assert sc.epoch == "2008-03-04T12:31:39.000000Z"
    assert sc.line_time.reference_line == 48084.0  # SCENE_CENTER_LINE 48085, 1-based
    assert sc.line_time.reference_time == pytest.approx(0.349737, abs=1e-9)
    assert sc.line_time.line_period == 7.5199705115e-04
    assert sc.look_angles.kind == "table" and sc.look_angles.psi_x.size == 300
    assert sc.look_angles.psi_x[0] == 3.4977750140e-01  # DETECTOR_ID 1
    assert sc.look_angles.psi_y[-1] == -6.7833967300e-02  # DETECTOR_ID 300
    assert sc.ephemeris.frame == "ITRF" and sc.ephemeris.times.size == 13
    assert sc.ephemeris.times[0] == pytest.approx(-192.0, abs=1e-9)  # 12:28:27
    assert sc.ephemeris.interpolation.name == "lagrange8"
    # 578 corrected samples, plus one extrapolated at each end
    assert sc.attitude.frame == "ITRF" and sc.attitude.quaternions.shape == (580, 4)
    assert sc.attitude.interpolation.name == "slerp"
    ext = sc.extra["attitude_extrapolated_s"]
    assert ext["start"] == pytest.approx(0.0166, abs=1e-3)
    assert ext["end"] == pytest.approx(0.1766, abs=1e-3)
    np.testing.assert_allclose(np.linalg.norm(sc.attitude.quaternions, axis=1), 1.0, atol=1e-12)
    assert sc.extra["detector_ids"] == [1, 300]


@needs_data
def test_reproduces_the_files_corner_points(model):
    """Rows 1 and 96168 at column 1: the file's own ground points, to 1e-6 deg."""
    for row, col, lon, lat in CORNERS:
        line, sample = np.array([row - 1.0]), np.array([col - 1.0])
        p = ground_at_height(model, line, sample, np.zeros(1))
        q = geodetic_to_ecef(np.array([lon]), np.array([lat]), np.zeros(1))
        err = float(np.linalg.norm(p - q))
        assert err < 0.08, f"row {row}: {err:.3f} m"  # measured 0.027 m, 0.037 m
        li, si = image_from_ground(model, q)
        assert abs(li[0] - line[0]) < 0.01 and abs(si[0] - sample[0]) < 0.01


@needs_data
def test_corner_points_tell_the_line_origin(tmp_path, text):
    """A half-line shift of SCENE_CENTER_LINE moves the corners by 2.5 m: the test has the power
    to see the pixel-origin convention (0.5-based rows would fail it)."""
    edited = _edit(text, "<SCENE_CENTER_LINE>48085</SCENE_CENTER_LINE>",
                   "<SCENE_CENTER_LINE>48084.5</SCENE_CENTER_LINE>")
    m = SensorModel(read_spot5_dimap(_write(tmp_path, edited)))
    row, col, lon, lat = CORNERS[0]
    p = ground_at_height(m, np.array([row - 1.0]), np.array([col - 1.0]), np.zeros(1))
    err = float(np.linalg.norm(p - geodetic_to_ecef(np.array([lon]), np.array([lat]),
                                                    np.zeros(1))))
    assert 2.0 < err < 3.0


@needs_data
def test_location_polynomials(model, text):
    """Rigorous model vs the Simplified_Location_Model at 0 m, within what the polynomials show
    of their own accuracy (the file states none)."""
    poly = _polynomials(text)
    assert all(v.size == 6 for v in poly.values())

    # what the polynomials show of themselves: the file's tie points, and each other
    for col, row, lon, lat in TIE_POINTS:
        plon, plat = _direct(poly, np.array(float(row)), np.array(float(col)))
        miss = np.linalg.norm(geodetic_to_ecef(plon, plat, 0.0) - geodetic_to_ecef(lon, lat, 0.0))
        assert 700 < miss < 1100  # measured 0.79-1.05 km
    rows, cols = (a.ravel() for a in np.meshgrid(np.linspace(1, 96168, 49),
                                                 np.linspace(1, 12000, 25), indexing="ij"))
    back_r, back_c = _reverse(poly, *_direct(poly, rows, cols))
    drift_rows, drift_cols = np.abs(back_r - rows).max(), np.abs(back_c - cols).max()
    assert 200 < drift_rows < 260 and 100 < drift_cols < 130  # measured 243, 118

    # the rigorous model over the scene's 300 columns
    line, sample = (a.ravel() for a in np.meshgrid(np.linspace(0, 96167, 49),
                                                   np.linspace(0, 299, 7), indexing="ij"))
    h = np.zeros(line.size)
    p = ground_at_height(model, line, sample, h)
    lon, lat, _ = ecef_to_geodetic(p)

    plon, plat = _direct(poly, line + 1, sample + 1)
    q = geodetic_to_ecef(plon, plat, h)
    metres = np.linalg.norm(q - p, axis=1)
    li, si = image_from_ground(model, q)
    d_rows, d_cols = np.abs(li - line), np.abs(si - sample)
    assert metres.max() < 1150 and np.median(metres) < 700  # measured 1073 m, 651 m
    assert d_rows.max() < drift_rows and d_cols.max() < drift_cols  # measured 156, 89

    r_row, r_col = _reverse(poly, lon, lat)
    e_rows, e_cols = np.abs(r_row - 1 - line), np.abs(r_col - 1 - sample)
    assert e_rows.max() < 120 and e_cols.max() < 30  # measured 107, 26 (median 58, 17)
    assert e_rows.max() < drift_rows and e_cols.max() < drift_cols


@needs_data
def test_sub_image_offsets(tmp_path, text):
    """A Region_Of_Interest (COL_MIN, ROW_MIN) maps the sub-image to the scene's detectors and
    line times: sub-image (l, s) is scene (l + ROW_MIN - 1, s + COL_MIN - 1)."""
    edited = _edit(text, "<Data_Processing>", "<Data_Processing><Regions_Of_Interest>"
                   "<Region_Of_Interest><COL_MIN>101</COL_MIN><ROW_MIN>1001</ROW_MIN>"
                   "</Region_Of_Interest></Regions_Of_Interest>")
    edited = _edit(edited, "<NCOLS>300</NCOLS>", "<NCOLS>200</NCOLS>")
    edited = _edit(edited, "<NROWS>96168</NROWS>", "<NROWS>1000</NROWS>")
    sub = read_spot5_dimap(_write(tmp_path, edited))
    full = read_spot5_dimap(DIM)
    assert (sub.lines, sub.samples) == (1000, 200)
    np.testing.assert_array_equal(sub.look_angles.psi_x, full.look_angles.psi_x[100:])
    line, sample = np.array([0.0, 500.25, 999.0]), np.array([0.0, 77.5, 199.0])
    a = ground_at_height(SensorModel(sub), line, sample, np.zeros(3))
    b = ground_at_height(SensorModel(full), line + 1000, sample + 100, np.zeros(3))
    assert np.abs(a - b).max() < 1e-6


@needs_data
def test_band_choice(tmp_path, text):
    """Several Instrument_Look_Angles (multispectral): band= picks one, None is refused."""
    block = re.search(r"<Instrument_Look_Angles>.*?</Instrument_Look_Angles>", text, re.S).group(0)
    second = block.replace("<BAND_INDEX>1</BAND_INDEX>", "<BAND_INDEX>2</BAND_INDEX>").replace(
        "<PSI_X>3.4977750140e-01</PSI_X>", "<PSI_X>3.4e-01</PSI_X>")
    path = _write(tmp_path, text.replace(block, block + second))
    with pytest.raises(SceneError, match=r"Instrument_Look_Angles_List: look angles for several "
                                         r"bands \(BAND_INDEX \[1, 2\]\): choose one"):
        read_spot5_dimap(path)
    assert read_spot5_dimap(path, band=2).look_angles.psi_x[0] == 0.34
    assert read_spot5_dimap(path, band=1).look_angles.psi_x[0] == 3.4977750140e-01
    with pytest.raises(SceneError, match=r"no look angles for band 3 \(BAND_INDEX \[1, 2\]\)"):
        read_spot5_dimap(path, band=3)


@needs_data
def test_out_of_range_attitude_samples_are_left_out(tmp_path, text, caplog):
    _conventions.forget()
    edited = _edit(text, "<OUT_OF_RANGE>N</OUT_OF_RANGE>", "<OUT_OF_RANGE>Y</OUT_OF_RANGE>",
                   after="<Corrected_Attitudes>")
    with caplog.at_level(logging.INFO, logger="orthorect.readers"):
        sc = read_spot5_dimap(_write(tmp_path, edited))
    assert sc.extra["attitude_samples_out_of_range_dropped"] == 1
    assert sc.attitude.quaternions.shape == (579, 4)
    assert "OUT_OF_RANGE" in caplog.text


@needs_data
def test_conventions_are_logged_once(caplog):
    _conventions.forget()
    with caplog.at_level(logging.INFO, logger="orthorect.readers"):
        read_spot5_dimap(DIM)
        read_spot5_dimap(DIM)
    lines = [r.getMessage() for r in caplog.records if r.name == "orthorect.readers"]
    assert len(lines) == len(set(lines)) == 4  # pixel origin, detectors, attitude, extrapolation
    assert all(m.startswith(f"{READER} convention: ") for m in lines)
    assert any("PIXEL_ORIGIN" in m for m in lines) and any("DETECTOR_ID" in m for m in lines)
    assert {r for r, _ in _conventions.said()} == {READER}


# ----------------------------------------------------------------------------------------------
# refused input: every error names the file, the element path and the value
# ----------------------------------------------------------------------------------------------


@needs_data
def test_poupees_template_is_refused(tmp_path):
    mission = "Dimap_Document/Dataset_Sources/Source_Information/Scene_Source/MISSION"
    with pytest.raises(SceneError, match=rf"poupees_METADATA\.DIM: {mission}: empty"):
        read_spot5_dimap(POUPEES)
    # with the mission filled in, the next empty element is named
    filled = POUPEES.read_text(encoding="utf-8").replace(
        "<MISSION></MISSION>", "<MISSION>SPOT</MISSION>").replace(
        "<MISSION_INDEX></MISSION_INDEX>", "<MISSION_INDEX>5</MISSION_INDEX>")
    with pytest.raises(SceneError, match=r"poupees_METADATA\.DIM: Dimap_Document/Dataset_Sources/"
                                         r"Source_Information/Scene_Source/INSTRUMENT: empty"):
        read_spot5_dimap(_write(tmp_path, filled, "poupees_METADATA.DIM"))
    filled = filled.replace("<INSTRUMENT></INSTRUMENT>", "<INSTRUMENT>HRG</INSTRUMENT>")
    with pytest.raises(SceneError, match=r"Sensor_Configuration/Time_Stamp/LINE_PERIOD: empty"):
        read_spot5_dimap(_write(tmp_path, filled, "poupees_METADATA.DIM"))


@needs_data
def test_truncated_file_is_refused(tmp_path, text):
    half = _write(tmp_path, text[: len(text) // 2], "half_METADATA.DIM")
    with pytest.raises(SceneError, match=r"half_METADATA\.DIM: not well-formed XML \(.*line"):
        read_spot5_dimap(half)


LA = (r"Dimap_Document/Data_Strip/Sensor_Configuration/Instrument_Look_Angles_List/"
      r"Instrument_Look_Angles\[1\]/Look_Angles_List")
ATT = r"Dimap_Document/Data_Strip/Satellite_Attitudes/Corrected_Attitudes"
EPH = r"Dimap_Document/Data_Strip/Ephemeris/Points"

MALFORMED = {
    "psi_x not a number": (
        lambda t: _edit(t, "<PSI_X>3.4977750140e-01</PSI_X>", "<PSI_X>abc</PSI_X>"),
        rf"{LA}/Look_Angles\[1\]/PSI_X: not a number: 'abc'"),
    "psi_y missing": (
        lambda t: _edit(t, "<PSI_Y>-7.1359536900e-02</PSI_Y>", ""),
        rf"{LA}/Look_Angles\[2\]: missing <PSI_Y>"),
    "detector ids not consecutive": (
        lambda t: _edit(t, "<DETECTOR_ID>5</DETECTOR_ID>", "<DETECTOR_ID>7</DETECTOR_ID>"),
        rf"{LA}/Look_Angles\[5\]/DETECTOR_ID: 7 does not follow 4"),
    "more columns than detectors": (
        lambda t: _edit(t, "<NCOLS>300</NCOLS>", "<NCOLS>301</NCOLS>"),
        rf"{LA}: detectors 1..300 do not cover the 301 columns"),
    "ephemeris missing": (
        lambda t: re.sub(r"<Ephemeris>.*?</Ephemeris>", "", t, count=1, flags=re.S),
        r"Dimap_Document/Data_Strip: missing <Ephemeris>"),
    "ephemeris times not increasing": (
        lambda t: _edit(t, "<TIME>2008-03-04T12:29:27.000000</TIME>",
                        "<TIME>2008-03-04T12:28:57.000000</TIME>"),
        rf"{EPH}/Point\[3\]/TIME: times not increasing: '2008-03-04T12:28:57.000000' follows "
        r"'2008-03-04T12:28:57.000000'"),
    "ephemeris in centimetres": (
        lambda t: _edit(t, "<X>1.7495691231e+06</X>", "<X>1.7495691231e+08</X>"),
        rf"{EPH}/Point\[1\]/Location: .* m from the geocentre is no SPOT orbit"),
    "attitude times not increasing": (
        lambda t: _edit(t, "<TIME>2008-03-04T12:31:03.331912</TIME>",
                        "<TIME>2008-03-04T12:31:03.206912</TIME>", after="<Corrected_Attitudes>"),
        rf"{ATT}/Corrected_Attitude/Angles\[2\]/TIME: times not increasing"),
    "attitude flag unknown": (
        lambda t: _edit(t, "<OUT_OF_RANGE>N</OUT_OF_RANGE>", "<OUT_OF_RANGE>?</OUT_OF_RANGE>",
                        after="<Corrected_Attitudes>"),
        rf"{ATT}/Corrected_Attitude/Angles\[1\]/OUT_OF_RANGE: not N or Y: '\?'"),
    "no corrected attitudes": (
        lambda t: re.sub(r"<Corrected_Attitudes>.*?</Corrected_Attitudes>", "", t, count=1,
                         flags=re.S),
        r"Dimap_Document/Data_Strip/Satellite_Attitudes: missing <Corrected_Attitudes>"),
    "lines far past the attitude": (
        lambda t: _edit(t, "<NROWS>96168</NROWS>", "<NROWS>100000</NROWS>"),
        rf"{ATT}: the image lines run 3\.058 s past the end of the corrected attitude"),
    "negative line period": (
        lambda t: _edit(t, "<LINE_PERIOD>7.5199705115e-04</LINE_PERIOD>",
                        "<LINE_PERIOD>-7.5199705115e-04</LINE_PERIOD>"),
        r"Time_Stamp/LINE_PERIOD: not a positive period: -0\.000751"),
    "bad scene centre time": (
        lambda t: _edit(t, "<SCENE_CENTER_TIME>2008-03-04T12:31:39.349737</SCENE_CENTER_TIME>",
                        "<SCENE_CENTER_TIME>2008-03-04 12:31:39</SCENE_CENTER_TIME>"),
        r"Time_Stamp/SCENE_CENTER_TIME: not a date and time: '2008-03-04 12:31:39'"),
    "ncols not an integer": (
        lambda t: _edit(t, "<NCOLS>300</NCOLS>", "<NCOLS>3e2</NCOLS>"),
        r"Dimap_Document/Raster_Dimensions/NCOLS: not an integer: '3e2'"),
    "not spot 5": (
        lambda t: _edit(t, "<MISSION_INDEX>5</MISSION_INDEX>", "<MISSION_INDEX>4</MISSION_INDEX>"),
        r"Scene_Source/MISSION_INDEX: not a SPOT-5 product \(MISSION 'SPOT', MISSION_INDEX '4'\)"),
    "unsafe xml": (
        lambda t: t.replace("<?xml-stylesheet", '<!DOCTYPE d [<!ENTITY e "x">]>\n<?xml-stylesheet',
                            1),
        r"refused unsafe XML"),
}


@needs_data
@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_input(tmp_path, text, case):
    edit, message = MALFORMED[case]
    bad = _write(tmp_path, edit(text))
    with pytest.raises(SceneError, match=rf"edited_METADATA\.DIM: .*{message}") as info:
        read_spot5_dimap(bad)
    assert str(bad) in str(info.value)


@data_required("pleiades/PHRDIMAP_P1BP--2018122638935449CP.XML")
def test_not_a_spot_dimap():
    with pytest.raises(SceneError, match=r"PHR_Dimap_Document: not a SPOT DIMAP document"):
        read_spot5_dimap(PHR)


# ----------------------------------------------------------------------------------------------
# orthorect import
# ----------------------------------------------------------------------------------------------


@needs_data
def test_cli_import(tmp_path):
    _conventions.forget()
    handlers = list(logging.getLogger("orthorect.readers").handlers)
    out = tmp_path / "x.json"
    res = CliRunner().invoke(main, ["import", str(DIM), "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert res.stdout.startswith(f"spot5-dimap: 96168 lines x 300 samples -> {out}")
    assert "spot5-dimap convention: image (row, col) of the DIMAP" in res.stderr
    assert res.stderr.count("spot5-dimap convention: ") == 4
    raw = json.loads(out.read_text())
    assert raw["format"] == "orthorect-scene/1" and raw["image"] == {"lines": 96168,
                                                                   "samples": 300}
    sc = load(out)
    assert sc.line_time.reference_line == 48084.0 and sc.look_angles.psi_x.size == 300
    # the stderr handler is gone after the command
    assert logging.getLogger("orthorect.readers").handlers == handlers


@needs_data
def test_cli_import_refuses_the_template(tmp_path):
    res = CliRunner().invoke(main, ["import", str(POUPEES), "-o", str(tmp_path / "x.json")])
    assert res.exit_code == 1
    assert "poupees_METADATA.DIM: Dimap_Document/Dataset_Sources/Source_Information/" \
           "Scene_Source/MISSION: empty" in res.output
    assert not (tmp_path / "x.json").exists()


@needs_data
def test_detect_product():
    assert detect_product(str(DIM)) == "spot5-dimap"  # Dimap_Document, MISSION SPOT
    assert detect_product(str(POUPEES)) == "spot5-dimap"  # by its name: the reader says why not
    assert detect_product(str(DATA / "spot5" / "spot5-1.geom")) == "spot5-geom"
    if PHR.exists():
        assert detect_product(str(PHR)) == "pleiades"
