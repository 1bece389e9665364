"""Simulated ZY-3 scenes written as ZY-3 auxiliary files and read back by ``read_zy3``.

The truth scenes of the simulator carry a non-zero mounting (the injected errors, plus the half
turn between the simulator's zenith-pointing body z and ZY-3's camera +z), so these tests pin
that the NAD.txt angles and the sign of both look angles go through the reader.

What the round trip reaches (measured, 64 x 48 px scenes, 5 x 5 pixels at -100/1500/3000 m):

* on line times that the reader's float64 ``timeCode`` can hold (the scene snapped to the
  float64 grid of its timeCodes, 2**-24 s for 2021-2024): times, positions, velocities, look
  angles bit-exact, quaternions to 1.1e-16, mounting angles to 3.3e-16 rad; image -> ground to
  3.4e-9 m, ground -> image to 8.3e-10 px;
* on the simulator's own line times: a timeCode (~4e8 s) as one float64 would round them to
  that grid (up to 3.0e-8 s, 1.7e-4 m on the ground); ``read_zy3`` keeps the decimals written
  and subtracts the epoch exactly, so they come back to < 1e-9 s and the geometry to < 1e-6 m.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import data_required, shared_data

from orthorect.cli import main
from orthorect.errors import SceneError
from orthorect.model.locate import ground_at_height, image_from_ground
from orthorect.model.los import line_time, mounting_matrix
from orthorect.model.sensor import SensorModel
from orthorect.readers import _conventions, read_zy3
from orthorect.readers import zy3 as zy3_reader
from orthorect.scene import (
    Correction,
    EarthOrientation,
    Interpolation,
    LineTime,
    LookAngles,
    Mounting,
    from_dict,
    load,
)
from orthorect.simulate.zy3_aux import epoch_timecode, nad_angles, write_zy3_aux

ZY3 = shared_data() / "zy3"
needs_real = data_required("zy3/NAD.cbr")
SENSORS = ["zy3-nadir", "zy3-fore", "zy3-aft"]
HEIGHTS = (-100.0, 1500.0, 3000.0)


@pytest.fixture(scope="module")
def truths(simulated) -> dict[str, object]:
    """The simulator's truth scenes (non-zero mounting), geometry only."""
    return {s: load(simulated(s, seed=11, lines=64, samples=48, render=False, n_gcps=4,
                              n_control=3) / "truth.json") for s in SENSORS}


def roundtrip(scene, folder: Path):
    write_zy3_aux(scene, folder)
    return read_zy3(folder)


def epoch_shift(orig, back) -> float:
    """Seconds from the original epoch to the read-back one (read_zy3 picks a whole second)."""
    return float(epoch_timecode(back.epoch) - epoch_timecode(orig.epoch))


def on_timecode_grid(scene):
    """A copy whose line times (epoch + t) are float64 numbers at timeCode magnitude.

    The reader holds each timeCode in a float64; on that grid nothing is lost, so what is left
    to compare is every other conversion.
    """
    base = epoch_timecode(scene.epoch)
    assert base == int(base)  # the simulator's epochs are whole seconds
    t = line_time(scene.line_time, np.array([0.0, scene.lines - 1.0]))
    g = float(np.spacing(float(base) + float(t[1])))
    assert float(np.spacing(float(base) + float(t[0]))) == g
    out = scene.copy()
    out.line_time = LineTime(reference_line=0.0, reference_time=round(float(t[0]) / g) * g,
                             line_period=round(scene.line_time.line_period / g) * g)
    return out


def quat_diff(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.minimum(np.abs(a - b).max(axis=1), np.abs(a + b).max(axis=1)).max())


def angle_diff(a: Mounting, b: Mounting) -> float:
    return max(abs(math.remainder(x - y, 2 * math.pi))
               for x, y in ((a.roll, b.roll), (a.pitch, b.pitch), (a.yaw, b.yaw)))


def geometry_diff(orig, back, n: int = 5, integer: bool = False) -> tuple[float, float, float]:
    """Worst image -> ground distance (m) and ground -> image line / sample error (px).

    Non-finite results count as infinitely wrong.
    """
    m0, m1 = SensorModel(orig), SensorModel(back)
    if integer:
        ll, ss = np.meshgrid(np.round(np.linspace(0, orig.lines - 1, n)),
                             np.round(np.linspace(0, orig.samples - 1, n)), indexing="ij")
    else:
        ll, ss = np.meshgrid(np.linspace(0.3, orig.lines - 1.4, n),
                             np.linspace(0.2, orig.samples - 1.3, n), indexing="ij")
    dg, dl, ds = [], [], []
    for h in HEIGHTS:
        hh = np.full(ll.shape, h)
        p0 = ground_at_height(m0, ll, ss, hh)
        p1 = ground_at_height(m1, ll, ss, hh, extrapolate=True)
        dg.append(np.linalg.norm(p1 - p0, axis=-1))
        li, si = image_from_ground(m1, p0)
        dl.append(np.abs(li - ll))
        ds.append(np.abs(si - ss))

    def worst(x: list) -> float:
        x = np.asarray(x)
        return float(x.max()) if np.all(np.isfinite(x)) else math.inf

    return worst(dg), worst(dl), worst(ds)


# ----------------------------------------------------------------------------------------------
# (a) the arrays, (b) the geometry
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("sensor", SENSORS)
def test_arrays_come_back_exactly(truths, sensor, tmp_path):
    orig = on_timecode_grid(truths[sensor])
    back = roundtrip(orig, tmp_path)
    shift = epoch_shift(orig, back)
    assert shift == int(shift) and shift > 0
    assert (back.lines, back.samples) == (orig.lines, orig.samples)
    t_lines = line_time(orig.line_time, np.arange(orig.lines, dtype=float))
    assert np.abs(back.line_time.times + shift - t_lines).max() <= 1e-12
    assert np.array_equal(back.attitude.times + shift, orig.attitude.times)
    assert np.array_equal(back.ephemeris.times + shift, orig.ephemeris.times)
    assert quat_diff(back.attitude.quaternions, orig.attitude.quaternions) <= 1e-15
    assert np.array_equal(back.ephemeris.positions, orig.ephemeris.positions)
    assert np.array_equal(back.ephemeris.velocities, orig.ephemeris.velocities)
    assert np.array_equal(back.look_angles.psi_x, orig.look_angles.psi_x)  # Fx = psi_x
    assert np.array_equal(back.look_angles.psi_y, orig.look_angles.psi_y)  # Fy = psi_y
    assert angle_diff(back.mounting, orig.mounting) <= 1e-12
    # the mounting is non-zero: the injected errors, and the written NAD.txt angles too
    assert max(abs(orig.mounting.roll), abs(orig.mounting.pitch)) > 1e-6
    nad = back.extra["nad_mounting"]
    assert abs(math.remainder(nad[1] - math.pi, 2 * math.pi)) < 1e-3  # the half turn
    assert min(abs(nad[0]), abs(nad[2])) > 1e-7


@pytest.mark.parametrize("sensor", SENSORS)
def test_geometry_comes_back(truths, sensor, tmp_path):
    orig = on_timecode_grid(truths[sensor])
    dg, dl, ds = geometry_diff(orig, roundtrip(orig, tmp_path))
    assert dg < 1e-6 and dl < 1e-6 and ds < 1e-6, (dg, dl, ds)


@pytest.mark.parametrize("sensor", SENSORS)
def test_simulator_line_times_come_back(truths, sensor, tmp_path):
    """The scene as simulated: the reader keeps the timeCodes' decimals, so the line times come
    back far below the float64 step of a timeCode itself (2**-24 s)."""
    orig = truths[sensor]
    back = roundtrip(orig, tmp_path)
    shift = epoch_shift(orig, back)
    t_lines = line_time(orig.line_time, np.arange(orig.lines, dtype=float))
    half_ulp = float(np.spacing(float(epoch_timecode(orig.epoch)) + t_lines.max())) / 2
    err = np.abs(back.line_time.times + shift - t_lines).max()
    assert err < 1e-9 and err < half_ulp / 10, (err, half_ulp)
    assert np.array_equal(back.attitude.times + shift, orig.attitude.times)
    dg, dl, ds = geometry_diff(orig, back)
    assert dg < 1e-6 and dl < 1e-6 and ds < 1e-6, (dg, dl, ds)


def test_simulator_line_times_to_a_nanosecond(truths, tmp_path):
    orig = truths["zy3-nadir"]
    back = roundtrip(orig, tmp_path)
    t_lines = line_time(orig.line_time, np.arange(orig.lines, dtype=float))
    assert np.abs(back.line_time.times + epoch_shift(orig, back) - t_lines).max() < 1e-9


def test_fractional_epoch_and_large_mounting(tmp_path):
    """A scene whose epoch has a fraction of a second (12:34:56.789012), mounting of degrees."""
    from foreign_scenes import make_scene

    orig = from_dict(make_scene("j2000_table", 3))
    assert not orig.epoch.endswith(":00.000000Z")
    orig.earth_orientation = EarthOrientation("iers")
    orig.mounting = Mounting(0.02, -0.015, 0.03)
    back = roundtrip(orig, tmp_path)
    frac = epoch_timecode(orig.epoch) % 1
    assert frac != 0 and epoch_timecode(back.epoch) % 1 == 0
    assert angle_diff(back.mounting, orig.mounting) <= 1e-12
    assert np.allclose(mounting_matrix(back.mounting), mounting_matrix(orig.mounting),
                       atol=1e-15, rtol=0)
    dg, dl, ds = geometry_diff(orig, back)
    assert dg < 1e-6 and dl < 1e-6 and ds < 1e-6, (dg, dl, ds)


# ----------------------------------------------------------------------------------------------
# (c) the non-zero mounting and the look-angle signs go through the reader
# ----------------------------------------------------------------------------------------------


def _rewrite(folder: Path, name: str, edit) -> None:
    path = folder / name
    path.write_bytes(edit(path.read_bytes().decode("ascii")).encode("ascii"))


def _nad_text(nad: Mounting) -> str:
    from orthorect.simulate.zy3_aux import _nad_text

    return _nad_text(nad)


@pytest.mark.parametrize("angle", ["roll", "pitch", "yaw"])
def test_each_nad_angle_moves_the_geometry(truths, angle, tmp_path):
    orig = on_timecode_grid(truths["zy3-nadir"])
    write_zy3_aux(orig, tmp_path)
    assert geometry_diff(orig, read_zy3(tmp_path))[0] < 1e-6
    nad = nad_angles(orig.mounting)
    setattr(nad, angle, getattr(nad, angle) + 1e-5)
    (tmp_path / "NAD.txt").write_bytes(_nad_text(nad).encode("ascii"))
    # 1e-5 rad: ~5 m from 505 km for roll / pitch, ~0.2 mm at the swath edge for yaw
    assert geometry_diff(orig, read_zy3(tmp_path))[0] > 1e-4


def test_injected_mounting_goes_through(simulated, truths, tmp_path):
    """NAD.txt written with the nominal (error-free) mounting puts the scene metres away."""
    orig = on_timecode_grid(truths["zy3-nadir"])
    nominal = load(simulated("zy3-nadir", seed=11, lines=64, samples=48, render=False,
                             n_gcps=4, n_control=3) / "scene.json")
    write_zy3_aux(orig, tmp_path)
    (tmp_path / "NAD.txt").write_bytes(_nad_text(nad_angles(nominal.mounting)).encode("ascii"))
    assert geometry_diff(orig, read_zy3(tmp_path))[0] > 1.0


def test_reader_that_dropped_the_mounting_fails(truths, tmp_path, monkeypatch):
    orig = on_timecode_grid(truths["zy3-nadir"])
    write_zy3_aux(orig, tmp_path)
    monkeypatch.setattr(zy3_reader, "read_mounting", lambda path: Mounting())
    # the half turn lost: the camera looks up, the ray meets the far side of the Earth
    assert not geometry_diff(orig, read_zy3(tmp_path))[0] < 1e6
    monkeypatch.setattr(zy3_reader, "camera_mounting", lambda nad: nad)  # no Ry(pi) either
    assert geometry_diff(orig, read_zy3(tmp_path))[0] > 1.0  # the injected errors: ~11 m


def test_reader_with_another_rotation_order_fails(tmp_path, monkeypatch):
    """NAD.txt's order (Rx Ry Rz, eq. 4) is pinned only by this round trip, not by real data:
    the real product's angles are all zero. A Rz Ry Rx reader would be millimetres off here."""
    from foreign_scenes import make_scene

    orig = from_dict(make_scene("j2000_table", 3))
    orig.earth_orientation = EarthOrientation("iers")
    orig.mounting = Mounting(0.02, -0.015, 0.03)
    write_zy3_aux(orig, tmp_path)
    assert geometry_diff(orig, read_zy3(tmp_path))[0] < 5e-4
    flip = np.diag([-1.0, 1.0, -1.0])

    def zyx(nad: Mounting) -> Mounting:
        r = (mounting_matrix(Mounting(yaw=nad.yaw)) @ mounting_matrix(Mounting(pitch=nad.pitch))
             @ mounting_matrix(Mounting(roll=nad.roll)))
        return zy3_reader._euler_xyz(r @ flip, Mounting())

    monkeypatch.setattr(zy3_reader, "camera_mounting", zyx)
    assert geometry_diff(orig, read_zy3(tmp_path))[0] > 1e-3


def _negate_column(text: str, col: int) -> str:
    lines = text.split("\r\n")
    for i in range(1, len(lines)):
        parts = lines[i].split("\t")
        if len(parts) == 3:
            v = parts[col].strip()
            parts[col] = v[1:] if v.startswith("-") else "-" + v
            lines[i] = "\t".join(parts)
    return "\r\n".join(lines)


@pytest.mark.parametrize("sensor, col, metres", [
    ("zy3-nadir", 2, 10.0),   # Fy: the simulator's across-track angle, mirrored: ~110 m
    ("zy3-fore", 1, 1e5),     # Fx: +22 deg forward becomes 22 deg aft: ~420 km
    ("zy3-nadir", 1, 1.0),    # Fx: the along-track curvature (~1e-5 rad) only: ~3 m
])
def test_look_angle_signs_go_through(truths, tmp_path, sensor, col, metres):
    orig = on_timecode_grid(truths[sensor])
    write_zy3_aux(orig, tmp_path)
    assert geometry_diff(orig, read_zy3(tmp_path))[0] < 1e-6
    _rewrite(tmp_path, "NAD.cbr", lambda t: _negate_column(t, col))
    assert geometry_diff(orig, read_zy3(tmp_path))[0] > metres


# ----------------------------------------------------------------------------------------------
# other look-angle forms, refusals
# ----------------------------------------------------------------------------------------------


def test_look_vectors_focal_plane_and_correction_are_converted(truths, tmp_path):
    orig = on_timecode_grid(truths["zy3-nadir"])
    la = orig.look_angles
    vec = np.stack([-np.tan(la.psi_y), np.tan(la.psi_x), -np.ones(la.psi_x.size)], axis=1)
    lv = dataclasses.replace(orig, look_angles=LookAngles("look_vectors", vectors=vec * 3.0))
    back = roundtrip(lv, tmp_path / "lv")
    assert np.abs(back.look_angles.psi_x - la.psi_x).max() < 1e-16
    assert np.abs(back.look_angles.psi_y - la.psi_y).max() < 1e-16
    fp = dataclasses.replace(orig, look_angles=LookAngles(
        "focal_plane", focal_length=1.7, pixel_size=7e-6, center_sample=23.5))
    assert geometry_diff(fp, roundtrip(fp, tmp_path / "fp"), integer=True)[0] < 1e-6
    corr = dataclasses.replace(orig, correction=Correction(np.array([2e-5, 0.0, 3e-8]),
                                                           np.array([-1e-5, 0.0, -2e-8])))
    assert geometry_diff(corr, roundtrip(corr, tmp_path / "c"))[0] < 1e-6
    corr.correction.psi_y[1] = 1e-9
    with pytest.raises(SceneError, match=r"correction: a line term"):
        write_zy3_aux(corr, tmp_path / "c2")


def test_refuses_what_zy3_files_cannot_hold(simulated, truths, tmp_path):
    spot = load(simulated("spot5-hrs-fore", seed=11, lines=64, samples=48, render=False,
                          n_gcps=4, n_control=3) / "truth.json")
    with pytest.raises(SceneError, match=r"attitude\.frame: .* ITRF"):
        write_zy3_aux(spot, tmp_path / "a")
    sc = truths["zy3-nadir"]
    lin = dataclasses.replace(sc, attitude=dataclasses.replace(
        sc.attitude, interpolation=Interpolation("linear")))
    with pytest.raises(SceneError, match=r"attitude\.interpolation: .* linear"):
        write_zy3_aux(lin, tmp_path / "b")
    fixed = dataclasses.replace(sc, earth_orientation=EarthOrientation("fixed", 0.1, 0, 0))
    with pytest.raises(SceneError, match=r"earth_orientation"):
        write_zy3_aux(fixed, tmp_path / "c")
    write_zy3_aux(sc, tmp_path / "d", prefix="DX_ZY3_FWD")
    with pytest.raises(SceneError, match=r"already holds DX_ZY3_FWD_att\.txt"):
        write_zy3_aux(sc, tmp_path / "d")
    assert not list((tmp_path / "d").glob(".*"))  # no temporary files left behind


# ----------------------------------------------------------------------------------------------
# the layout of the real files
# ----------------------------------------------------------------------------------------------


def _skeleton(line: str) -> str:
    """A line with its numbers replaced by '#' (and the seconds' space padding removed)."""
    return re.sub(r":\s+#", ":#", re.sub(r"-?\d+(?:\.\d+)?", "#", line))


@needs_real
def test_layout_is_the_real_files(truths, tmp_path):
    paths = write_zy3_aux(truths["zy3-nadir"], tmp_path)
    assert sorted(p.name for p in paths.values()) == sorted(
        ["DX_ZY3_NAD_att.txt", "DX_ZY3_NAD_gps.txt", "DX_ZY3_NAD_imagingTime.txt", "NAD.cbr",
         "NAD.txt"])
    for key, path in paths.items():
        ours, real = path.read_bytes(), (ZY3 / path.name).read_bytes()
        assert ours.count(b"\n") == ours.count(b"\r\n") > 0  # CRLF only
        assert ours.endswith(b"\r\n") == real.endswith(b"\r\n")
        a, b = ours.decode("ascii").split("\r\n"), real.decode("ascii").split("\r\n")
        if key in ("att", "gps"):
            size = b.index("}") + 1  # the header and the first record
            assert [_skeleton(x) for x in a[:size]] == [_skeleton(x) for x in b[:size]]
            assert a[-2:] == ["}", ""]
        elif key == "imaging_time":
            assert a[0] == b[0] == "RelLine\t\t\t\tTime\t\t\t\tdeltaTime"
            row = re.compile(r"\d+\t {9}\d{9}\.\d{20}\t {8,}\d+\.\d{20}")
            for x in a[1:4] + a[-2:-1] + b[1:4] + b[-2:-1]:
                assert row.fullmatch(x), x
                assert [len(f) for f in x.split("\t")[1:]] == [39, 39]
        elif key == "cbr":
            assert a[0] == "48" and b[0] == "8192"
            row = re.compile(r"\d{8}\t *-?\d\.\d{16,}\t *-?\d\.\d{16,}")
            assert all(row.fullmatch(x) for x in a[1:-1] + b[1:4])
        else:
            assert [x.split(" = ")[0] for x in a] == [x.split(" = ")[0] for x in b]
            assert all(re.fullmatch(r"\w+ = -?\d\.\d{15,}", x) for x in a + b)
    text = paths["att"].read_text()
    # the first record: timeCode 10 decimals, its dateTime to the microsecond
    tc = re.search(r"timeCode = (\S+) ;", text).group(1)
    assert re.fullmatch(r"\d+\.\d{10}", tc)
    dt = re.search(r'dateTime = "(.*)" ;', text).group(1)
    assert zy3_reader.timecode_to_utc(float(tc)).strftime("%Y %m %d %H:%M:%S.%f") == \
        re.sub(r": (\d)\.", r":0\1.", dt)


@needs_real
def test_real_files_rewritten_read_back_the_same(tmp_path):
    """The real product itself: read, written, read again -- the same model, to the bit."""
    real = read_zy3(ZY3)
    back = roundtrip(real, tmp_path)
    assert back.epoch == real.epoch
    assert np.array_equal(back.line_time.times, real.line_time.times)
    assert np.array_equal(back.attitude.times, real.attitude.times)
    assert quat_diff(back.attitude.quaternions, real.attitude.quaternions) <= 1e-15
    assert np.array_equal(back.ephemeris.positions, real.ephemeris.positions)
    assert np.array_equal(back.look_angles.psi_x, real.look_angles.psi_x)
    assert back.extra["nad_mounting"] == [0.0, 0.0, 0.0]
    assert angle_diff(back.mounting, real.mounting) == 0.0


# ----------------------------------------------------------------------------------------------
# (d) the command line, the conventions the reader logs
# ----------------------------------------------------------------------------------------------


def test_cli_simulate_zy3_aux_then_import(tmp_path):
    sim, aux, out = tmp_path / "sim", tmp_path / "aux", tmp_path / "back.json"
    run = CliRunner()
    res = run.invoke(main, ["simulate", str(sim), "--sensor", "zy3-aft", "--seed", "4",
                            "--lines", "40", "--samples", "32", "--gcps", "4", "--control", "3",
                            "--no-render", "--zy3-aux", str(aux)])
    assert res.exit_code == 0, res.output
    assert "ZY-3 auxiliary files of truth.json" in res.output
    res = run.invoke(main, ["import", str(aux), "-o", str(out)])
    assert res.exit_code == 0, res.output
    truth, back = load(sim / "truth.json"), load(out)
    assert (back.lines, back.samples) == (40, 32)
    assert np.array_equal(back.look_angles.psi_y, truth.look_angles.psi_y)
    assert angle_diff(back.mounting, truth.mounting) <= 1e-12
    dg, dl, ds = geometry_diff(truth, back, n=3)
    assert dg < 1e-6 and dl < 1e-6 and ds < 1e-6, (dg, dl, ds)
    res = run.invoke(main, ["simulate", str(tmp_path / "s2"), "--sensor", "spot5-hrs-fore",
                            "--zy3-aux", str(tmp_path / "aux2")])
    assert res.exit_code == 2 and "--zy3-aux" in res.output and "zy3-*" in res.output
    assert not (tmp_path / "s2").exists()  # refused before simulating


@needs_real
def test_info_on_the_imported_real_scene(tmp_path):
    out = tmp_path / "zy3.json"
    run = CliRunner()
    res = run.invoke(main, ["import", str(ZY3), "-o", str(out)])
    assert res.exit_code == 0, res.output
    res = run.invoke(main, ["info", str(out), "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert (d["samples"], d["lines"]) == (8192, 5378)  # 8192 x 5378 px
    # not ZY-3's nominal 2.1 m: the course data fly 627 km high (ZY-3: 505 km), and the .cbr's
    # 4.12 urad per detector (ZY-3's 7 um / 1.7 m) gives 2.58 m from there; measured 2.581 m
    # across, 2.584 m along (0.372 ms lines)
    assert 2.55 < d["gsd_across_m"] < 2.62 and 2.55 < d["gsd_along_m"] < 2.62
    assert d["satellite_height_km"] == pytest.approx(627, abs=3)
    assert set(d["footprint"]) == {"first-line-first-sample", "first-line-last-sample",
                                   "last-line-last-sample", "last-line-first-sample", "centre"}
    lon = np.array([v[0] for v in d["footprint"].values()])
    lat = np.array([v[1] for v in d["footprint"].values()])
    # the provider RPC's box (LONG_OFF 114.749 +- 0.118, LAT_OFF 35.879 +- 0.074 deg) holds the
    # centre; the corners lie within 1.25 times it (the RPC was fitted on a crop, SAMP_OFF 3690)
    dlon, dlat = np.abs(lon - 114.74877615) / 0.11823258, np.abs(lat - 35.87926646) / 0.0741362
    assert dlon[-1] < 1 and dlat[-1] < 1 and np.all(dlon < 1.25) and np.all(dlat < 1.25)
    assert np.ptp(lon) > 0.2 and np.ptp(lat) > 0.1  # ~21 km x 14 km, not a point
    res = run.invoke(main, ["info", str(out)])
    assert "5378 lines x 8192 samples" in res.output


def test_reader_logs_each_convention_once(truths, tmp_path, caplog):
    write_zy3_aux(truths["zy3-nadir"], tmp_path)
    _conventions.forget()
    caplog.set_level(logging.INFO, logger="orthorect.readers")
    read_zy3(tmp_path)
    read_zy3(tmp_path)
    said = [r.getMessage() for r in caplog.records if r.name == "orthorect.readers"]
    # the fixed ones, and how the image size was found (no image in the folder here)
    assert len(said) == len(zy3_reader.CONVENTIONS) + 1 and len(said) >= 6
    assert len(set(said)) == len(said)
    assert any("no single image" in s for s in said)
    for text in zy3_reader.CONVENTIONS:
        assert said.count(f"zy3 convention: {text}") == 1
    assert any("unverified by data" in s and "NAD.txt" in s for s in said)
    assert any("q4 = scalar" in s for s in said) and any("Ry(pi)" in s for s in said)
