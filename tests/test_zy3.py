"""The ZY-3 nadir reader (orthorect.readers.zy3) against the provider's RPC of the same scene.

``shared/data/zy3/zy3_rpc.txt`` was fitted by the data provider to its own rigorous model of the
scene; a correct reading of the auxiliary files (times, quaternion order and sign, look-angle
mapping, pixel origin, Earth orientation) reproduces it to < 0.01 px over the image at 0-3000 m.
Measured: 0.0030 px in line, 0.0025 px in sample (11 x 11 grid, heights 0/1500/3000 m).
Test data are read in place (or linked into tmp_path), never copied into the repository.
"""

from __future__ import annotations

import dataclasses
import shutil
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest
from conftest import data_required, shared_data

from orthorect.earth import ecef_to_geodetic
from orthorect.errors import SceneError
from orthorect.model.locate import ground_at_height
from orthorect.model.sensor import SensorModel
from orthorect.readers import read_zy3
from orthorect.readers.zy3 import timecode_to_utc
from orthorect.rpc.read import read_rpc
from orthorect.scene import EarthOrientation, LookAngles, from_dict, to_dict

DATA = shared_data()
ZY3 = DATA / "zy3"
AUX = ("DX_ZY3_NAD_att.txt", "DX_ZY3_NAD_gps.txt", "DX_ZY3_NAD_imagingTime.txt", "NAD.cbr",
       "NAD.txt")

pytestmark = data_required("zy3/zy3_rpc.txt", *(f"zy3/{a}" for a in AUX))


@pytest.fixture(scope="module")
def scene():
    return read_zy3(ZY3)


@pytest.fixture(scope="module")
def rpc():
    return read_rpc(ZY3 / "zy3_rpc.txt")


def rpc_residuals(scene, rpc, n: int = 11, heights=(0.0, 1500.0, 3000.0)):
    """(line, sample) of RPC(rigorous ground point) minus the image point, per height."""
    model = SensorModel(scene)
    line, samp = np.meshgrid(np.linspace(0, scene.lines - 1, n),
                             np.linspace(0, scene.samples - 1, n), indexing="ij")
    dl, ds = [], []
    for h in heights:
        p = ground_at_height(model, line, samp, np.full(line.shape, h))
        lon, lat, hh = ecef_to_geodetic(p)
        assert np.allclose(hh, h, atol=1e-3)
        rl, rs = rpc.project(lon, lat, hh)
        dl.append(rl - line)
        ds.append(rs - samp)
    return np.array(dl), np.array(ds)


def test_scene_shape_and_epoch(scene):
    assert (scene.lines, scene.samples) == (5378, 8192)
    assert scene.epoch == "2013-03-07T04:26:45.000000Z"
    assert scene.attitude.frame == "J2000" and scene.ephemeris.frame == "ITRF"
    assert scene.earth_orientation.source == "iers"
    # a valid orthorect-scene/1 document
    again = from_dict(to_dict(scene))
    assert np.array_equal(again.look_angles.psi_x, scene.look_angles.psi_x)
    # line 0 at timeCode 131862405.00037193 s = 04:26:45.000372 UTC
    assert scene.line_time.times[0] == pytest.approx(0.00037193, abs=1e-8)


def test_timecode_is_utc_calendar_seconds():
    # the records' own dateTime: 131862356.25 -> "2013 03 07 04:25:56.250000"
    assert timecode_to_utc(131862356.25) == datetime(2013, 3, 7, 4, 25, 56, 250000)
    # the format note's example (2012, before the 2012-06-30 leap second)
    assert timecode_to_utc(97499268.0) == datetime(2012, 2, 3, 11, 7, 48)


def test_rigorous_model_reproduces_provider_rpc(scene, rpc):
    dl, ds = rpc_residuals(scene, rpc)
    worst = max(np.abs(dl).max(), np.abs(ds).max())
    assert worst < 0.01, (np.abs(dl).max(), np.abs(ds).max())
    # what is reached (the RPC's own fit residual, by all appearances): 0.0030 / 0.0025 px
    assert np.abs(dl).max() < 0.005 and np.abs(ds).max() < 0.005
    assert abs(dl.mean()) < 1e-3 and abs(ds.mean()) < 2e-3  # no half-pixel origin shift


def test_conventions_are_pinned_by_the_rpc(scene, rpc):
    # the across-track angle the other way round mirrors the image: thousands of pixels off
    flipped = dataclasses.replace(scene, look_angles=LookAngles(
        "table", psi_x=-scene.look_angles.psi_x, psi_y=scene.look_angles.psi_y))
    _, ds = rpc_residuals(flipped, rpc, n=3, heights=(0.0,))
    assert np.abs(ds).max() > 1000
    # without UT1-UTC and polar motion the scene moves by pixels (~2.6 px across, ~1 px along)
    no_eop = dataclasses.replace(scene, earth_orientation=EarthOrientation("fixed", 0.0, 0, 0))
    dl, ds = rpc_residuals(no_eop, rpc, n=3, heights=(0.0,))
    assert np.abs(ds).max() > 1.0


def _folder(tmp_path: Path, broken: str | None = None, edit=None) -> Path:
    """The aux files linked into tmp_path, ``broken`` rewritten through ``edit(text)``."""
    for name in AUX:
        if name == broken:
            text = (ZY3 / name).read_text(encoding="utf-8")
            (tmp_path / name).write_text(edit(text), encoding="utf-8")
        else:
            try:
                (tmp_path / name).symlink_to(ZY3 / name)
            except OSError:
                shutil.copyfile(ZY3 / name, tmp_path / name)
    return tmp_path


def test_linked_folder_reads(tmp_path):
    s = read_zy3(_folder(tmp_path))
    assert s.lines == 5378


@pytest.mark.parametrize("name, edit, match", [
    ("DX_ZY3_NAD_att.txt", lambda t: t.replace("q4 = -0.46829495", "q4 = abc", 1),
     r"DX_ZY3_NAD_att\.txt: attData_01\.q4: not a number: 'abc'"),
    ("DX_ZY3_NAD_att.txt", lambda t: t.replace("    q2 = 0.87711718 ;\n", "", 1),
     r"DX_ZY3_NAD_att\.txt: attData_01\.q2: missing"),
    ("DX_ZY3_NAD_gps.txt", lambda t: t.replace("PY = 5315041.8949657725", "PY = nan", 1),
     r"DX_ZY3_NAD_gps\.txt: gpsData_01\.PY: not a finite number"),
    ("DX_ZY3_NAD_gps.txt", lambda t: t.replace('"2013 03 07 04:25:56.000000"',
                                               '"2013 03 07 04:25:57.000000"', 1),
     r"DX_ZY3_NAD_gps\.txt: gpsData_01\.dateTime: .* disagrees with timeCode"),
    ("DX_ZY3_NAD_imagingTime.txt", lambda t: t.replace("131862405.00111580000000000000", "x", 1),
     r"DX_ZY3_NAD_imagingTime\.txt: line 4 Time: not a number: 'x'"),
    ("NAD.cbr", lambda t: t.replace("0.0168560504608485", "0.01685605o4", 1),
     r"NAD\.cbr: line 4 Fx: not a number"),
    ("NAD.cbr", lambda t: t.replace("8192", "8193", 1),
     r"NAD\.cbr: count: says 8193 detectors, the file holds 8192"),
    ("NAD.txt", lambda t: t.replace("roll = ", "rol = ", 1), r"NAD\.txt: roll: missing"),
])
def test_malformed_files_name_file_and_field(tmp_path, name, edit, match):
    folder = _folder(tmp_path, name, edit)
    with pytest.raises(SceneError, match=match):
        read_zy3(folder)


def test_missing_file(tmp_path):
    _folder(tmp_path)
    (tmp_path / "NAD.cbr").unlink()
    with pytest.raises(SceneError, match=r"no look angle \(\.cbr\) file"):
        read_zy3(tmp_path)


def test_import_command(tmp_path):
    from click.testing import CliRunner

    from orthorect.cli import main
    from orthorect.scene import load

    out = tmp_path / "zy3.json"
    res = CliRunner().invoke(main, ["import", str(ZY3), "-o", str(out)])
    assert res.exit_code == 0, res.output
    sc = load(out)
    assert (sc.lines, sc.samples) == (5378, 8192)


def _tif(path: Path, lines: int, samples: int) -> None:
    import rasterio

    with rasterio.open(path, "w", driver="GTiff", width=samples, height=lines, count=1,
                       dtype="uint8") as ds:
        ds.write(np.zeros((1, lines, samples), np.uint8))


def test_image_size_comes_from_the_products_image(tmp_path):
    """The format note: the image may be narrower than the .cbr (first sample = detector 0) and
    starts at imaging-time row 0; the one image of the folder gives the size."""
    folder = _folder(tmp_path)
    _tif(folder / "scene.tif", 4000, 5000)
    s = read_zy3(folder)
    assert (s.lines, s.samples) == (4000, 5000) and s.sensor == "ZY3-NAD"
    (tmp_path / "full").mkdir()
    full = read_zy3(_folder(tmp_path / "full"))  # no image: every row and detector
    assert (full.lines, full.samples) == (5378, 8192)
    assert np.array_equal(s.look_angles.psi_x, full.look_angles.psi_x[:5000])
    assert np.array_equal(s.line_time.times, full.line_time.times[:4000])
    # the real folder's own (blank) zy3.jpg: the full size
    real = read_zy3(ZY3)
    assert (real.lines, real.samples) == (5378, 8192)


@pytest.mark.parametrize("lines, samples, match", [
    (4000, 8193, r"scene\.tif: width: 8193 samples, but NAD\.cbr has 8192 detectors"),
    (5379, 100, r"scene\.tif: height: 5379 lines, but DX_ZY3_NAD_imagingTime\.txt times 5378"),
])
def test_image_larger_than_the_model_is_refused(tmp_path, lines, samples, match):
    folder = _folder(tmp_path)
    _tif(folder / "scene.tif", lines, samples)
    with pytest.raises(SceneError, match=match):
        read_zy3(folder)


def test_corrupt_image_is_named(tmp_path):
    folder = _folder(tmp_path)
    (folder / "scene.tif").write_bytes(b"II*\x00garbage")
    with pytest.raises(SceneError, match=r"scene\.tif: the product's image does not open"):
        read_zy3(folder)


def test_prefixed_names_no_count_line_no_mounting_file(tmp_path, caplog):
    """Variants seen in public copies of this product: every file name prefixed
    (``1777_DX_ZY3_NAD_att.txt``, ``1777_NAD.cbr``, ``1777_NAD.txt``), a ``.cbr`` without its count
    line; and a folder without a mounting file (zero mounting, said in the log)."""
    import logging

    from orthorect.readers._conventions import forget

    (tmp_path / "ref").mkdir()
    ref = read_zy3(_folder(tmp_path / "ref"))
    a = tmp_path / "a"
    a.mkdir()
    for name in AUX:
        text = (ZY3 / name).read_text(encoding="utf-8")
        if name == "NAD.cbr":
            text = "\n".join(text.splitlines()[1:]) + "\n"  # no count line
        (a / f"1777_{name}").write_text(text, encoding="utf-8")
    forget()
    with caplog.at_level(logging.INFO, logger="orthorect.readers"):
        s = read_zy3(a)
    assert np.array_equal(s.look_angles.psi_x, ref.look_angles.psi_x)
    assert np.array_equal(s.line_time.times, ref.line_time.times)
    assert s.mounting == ref.mounting
    assert any("no detector count line" in r.getMessage() for r in caplog.records)
    (a / "1777_NAD.txt").unlink()
    with caplog.at_level(logging.INFO, logger="orthorect.readers"):
        s = read_zy3(a)
    assert s.mounting == ref.mounting  # the real product's angles are zero
    assert any("no camera mounting file" in r.getMessage() for r in caplog.records)
    (a / "x_FWD.txt").write_text("roll = 0\npitch = 0\nyaw = 0\n")
    (a / "y_NAD.txt").write_text("roll = 0\npitch = 0\nyaw = 0\n")
    with pytest.raises(SceneError, match="several camera mounting files: x_FWD.txt, y_NAD.txt"):
        read_zy3(a)
