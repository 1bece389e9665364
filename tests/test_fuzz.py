"""Fuzzing in the suite (issue 14): every reader, a bounded seeded campaign of mutated inputs.

Each input (``bench/fuzz.py``'s mutators; reader and seed fix it) must end in a model that keeps
its format's promises (finite values, positive sizes, increasing times, unit quaternions, the
bounds of :mod:`orthorect.scene.limits`) or in an :class:`~orthorect.errors.OrthorectError`.
Any other exception (a crash), a hang (over ``TIMEOUT`` s: the worker's alarm, or the parent
kills the worker) or a model that breaks those promises (garbage accepted) fails the test with
the seed and the mutation; ``python bench/fuzz.py --reader R --seed S --show`` reruns one here.
The inputs run in a worker process with a memory limit, so that a huge allocation is a
MemoryError (a crash) and not the machine's end. Seeds are simulated, so every reader but the
vendor ones (which need ``../shared/data``, skipped without it) runs in CI.

Below the campaign: the sites it found, one regression test each.
"""

from __future__ import annotations

import json
import os
import re
import signal
import sys
import time
from contextlib import nullcontext
from pathlib import Path

import numpy as np
import pytest

from orthorect.errors import OrthorectError, SceneError
from orthorect.scene.limits import MAX_ARRAY_VALUES, MAX_TIME_SPAN_S

sys.path.append(str(Path(__file__).resolve().parents[1] / "bench"))
import fuzz  # noqa: E402  (bench/fuzz.py: the mutators, the targets, the worker)
from conftest import data_required, no_data, shared_data  # noqa: E402

#: inputs per reader: a few hundred each, ~25 s in all on 2 cores (the vendor products are
#: large files: fewer)
N = {"scene": 300, "zy3": 250, "rpc-text": 300, "rpc-xml": 300, "rpc-gdal": 250,
     "gcp-csv": 300, "manifest": 300, "pleiades": 80, "spot5-geom": 150, "spot5-dimap": 80}
TIMEOUT = 5.0  # s per input; each takes milliseconds


@pytest.fixture(scope="module")
def fuzzer(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("fuzz")
    data = shared_data()
    names = fuzz.prepare(workdir, data if data.is_dir() else None)
    runner = fuzz.Runner(workdir)
    yield runner, names
    runner.close()


@pytest.mark.parametrize("reader", list(N))
def test_a_reader_survives_its_campaign(fuzzer, reader):
    runner, names = fuzzer
    if reader not in names:
        no_data(f"the sample products {reader} is fuzzed from")
    t0 = time.perf_counter()
    results = fuzz.campaign(runner, reader, range(N[reader]), TIMEOUT)
    bad = fuzz.failures(results)
    assert not bad, (f"{reader}: inputs that crashed, hung or were accepted as garbage "
                     f"(rerun one: python bench/fuzz.py --reader {reader} --seed S --show):"
                     f"\n{bad}")
    s = fuzz.summary(reader, results)
    # the seeds are valid and the mutations reach both ends
    assert s["valid"] > 0 and s["error"] > 0, s
    assert time.perf_counter() - t0 < 60


def test_the_inputs_are_reproducible(fuzzer):
    runner, _ = fuzzer
    t = fuzz.make_targets(runner.workdir)["scene"]
    assert [fuzz.mutate(t, s) for s in range(20)] == [fuzz.mutate(t, s) for s in range(20)]


def test_a_hang_fails_and_names_its_input(fuzzer, monkeypatch):
    """The worker's alarm reports a Python-level hang with its site; the parent's deadline
    kills a worker that does not answer, reports the input and starts a new one."""
    runner, _ = fuzzer
    assert runner.run("gcp-csv", 0, TIMEOUT)["outcome"] in ("valid", "error")  # started
    target = fuzz.make_targets(runner.workdir)["gcp-csv"]
    target.load = lambda entry, scratch: time.sleep(10)
    scratch = runner.workdir / "scratch" / "gcp-csv"
    r = fuzz.run_input(target, scratch, 0, 0.2)
    assert r["outcome"] == "hang" and "test_fuzz.py" in r["site"], r
    monkeypatch.setattr(runner, "grace", 0.5)
    pid = runner.proc.pid
    os.kill(pid, signal.SIGSTOP)  # a worker that stops answering (a hang in C)
    r = runner.run("gcp-csv", 1, 0.1)
    assert r["outcome"] == "hang" and "killed" in r["site"], r
    assert runner.run("gcp-csv", 1, TIMEOUT)["outcome"] in ("valid", "error")
    assert runner.proc.pid != pid


# ------------------------------------------------------------------------------------------------
# the sites the campaign found (each crashed, hung or accepted garbage before its fix)
# ------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sim(simulated):
    return simulated("zy3-nadir", 0, lines=64, samples=48, render=False, n_gcps=12,
                     n_control=6)


def _scene_with(tmp: Path, sim: Path, edit) -> Path:
    doc = json.loads((sim / "truth.json").read_text())
    edit(doc)
    path = tmp / "scene.json"
    path.write_text(json.dumps(doc))
    return path


def _error(exc_type, fn, *args) -> str:
    with pytest.raises(exc_type) as e:
        fn(*args)
    assert isinstance(e.value, OrthorectError)
    return str(e.value)


def _npy_header(path: Path, shape: str) -> None:
    header = f"{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}"
    header += " " * (-(len(header) + 11) % 64) + "\n"
    path.write_bytes(b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little")
                     + header.encode() + bytes(64))


@pytest.mark.parametrize(("shape", "words"), [
    ("(10000000000,)", f"at most {MAX_ARRAY_VALUES}"),  # was a MemoryError
    ("(48,)", "holds 64 bytes"),  # more values declared than the file holds (was EOFError)
    ("(48", "not an .npy array"),  # a header numpy cannot parse (was tokenize's TokenError)
])
def test_an_npy_header_is_checked_before_anything_is_allocated(sim, tmp_path, shape, words):
    from orthorect.scene import load

    _npy_header(tmp_path / "psi.npy", shape)
    path = _scene_with(tmp_path, sim, lambda d: d["look_angles"].update(psi_x="@psi.npy"))
    msg = _error(SceneError, load, path)
    assert str(path) in msg and "look_angles.psi_x" in msg and "psi.npy" in msg and words in msg


def test_an_array_reference_to_a_fifo_or_a_device_does_not_block(sim, tmp_path):
    from orthorect.scene import load

    os.mkfifo(tmp_path / "fifo.npy")
    for ref in ("@fifo.npy", "@/dev/zero"):
        path = _scene_with(tmp_path, sim, lambda d, r=ref: d["attitude"].update(quaternions=r))
        assert "not a regular file" in _error(SceneError, load, path)


def test_a_time_sample_far_from_the_others_is_refused_before_info_hangs(sim, tmp_path):
    """An attitude time of 1e9 s had ``info`` tabulate Earth rotation every 60 s over 30
    years (a hang, or a MemoryError)."""
    from orthorect.scene import load

    def late(d):
        d["attitude"]["times"][-1] = 1e9

    msg = _error(SceneError, load, _scene_with(tmp_path, sim, late))
    assert "attitude.times[" in msg and "1000000000.0" in msg and f"{MAX_TIME_SPAN_S:g}" in msg


def test_a_scene_built_in_memory_is_held_to_the_same_limits(sim):
    from orthorect.model.sensor import SensorModel
    from orthorect.scene import load

    scene = load(sim / "truth.json")
    n = scene.ephemeris.times.size
    scene.ephemeris.times = scene.ephemeris.times + np.linspace(-5e4, 5e4, n)
    assert "the times span" in _error(SceneError, SensorModel, scene)
    scene = load(sim / "truth.json")
    scene.ephemeris.positions = scene.ephemeris.positions / 1000.0  # km, not m
    assert "is no orbit" in _error(SceneError, SensorModel, scene)


@pytest.mark.parametrize(("edit", "words"), [
    (lambda d: d["image"].update(lines=10 ** 12), "image.lines"),
    (lambda d: d["ephemeris"]["positions"][3].__setitem__(0, 1e12), "ephemeris.positions[3]"),
    (lambda d: d["line_time"].update(reference_line=1e12), "line_time"),
    (lambda d: d.update(correction={"psi_x": [0, 0, 1.0], "psi_y": [0, 0, 0]}),
     "correction.psi_x"),
])
def test_absurd_scene_values_are_refused_by_name(sim, tmp_path, edit, words):
    from orthorect.scene import load

    msg = _error(SceneError, load, _scene_with(tmp_path, sim, edit))
    assert words in msg


def test_json_nested_too_deeply_is_an_error(sim, tmp_path):
    from orthorect.batch import read_manifest
    from orthorect.rpc.read import read_rpc_json
    from orthorect.scene import load

    deep = "[" * 100000 + "]" * 100000
    for name, reader in (("s.json", load), ("jobs.json", lambda p: read_manifest(p, tmp_path)),
                         ("r.json", read_rpc_json)):
        (tmp_path / name).write_text(deep)
        assert "nested too deeply" in _error(OrthorectError, reader, tmp_path / name)


def test_a_zy3_timecode_beyond_any_date_is_named(sim, tmp_path):
    from orthorect.readers import read_zy3
    from orthorect.scene import load
    from orthorect.simulate.zy3_aux import write_zy3_aux

    paths = write_zy3_aux(load(sim / "truth.json"), tmp_path / "aux")
    gps = paths["gps"]
    text = gps.read_text()
    first = text.index("timeCode = ") + len("timeCode = ")
    gps.write_text(text[:first] + "4.17e20" + text[text.index(";", first):])
    msg = _error(SceneError, read_zy3, tmp_path / "aux")  # was an OverflowError in datetime
    assert gps.name in msg and "timeCode" in msg and "4.17e20" in msg


def test_a_zy3_orbit_in_the_wrong_unit_is_refused(sim, tmp_path):
    from orthorect.readers import read_zy3
    from orthorect.scene import load
    from orthorect.simulate.zy3_aux import write_zy3_aux

    paths = write_zy3_aux(load(sim / "truth.json"), tmp_path / "aux")
    km = re.sub(r"(P[XYZ]) = (-?[0-9.]+)", lambda m: f"{m[1]} = {float(m[2]) / 1000:.6f}",
                paths["gps"].read_text())
    paths["gps"].write_text(km)
    msg = _error(SceneError, read_zy3, tmp_path / "aux")  # was accepted
    assert paths["gps"].name in msg and "ephemeris.positions[0]" in msg and "is no orbit" in msg


def _rpb_with(tmp: Path, key: str, value: str) -> Path:
    from test_rpc_read import synthetic_rpc

    from orthorect.rpc.write import write_rpb

    path = write_rpb(synthetic_rpc(3), tmp / "x.RPB")
    text = re.sub(rf"{key} = (\([^)]*\)|[^;]*);", f"{key} = {value};", path.read_text())
    path.write_text(text)
    return path


@pytest.mark.parametrize(("key", "value", "words"), [
    ("latScale", "1e10", "LAT_SCALE = 10000000000.0 is no RPC's"),
    ("longOffset", "-1e15", "LONG_OFF"),
    ("sampScale", "0", "samp_scale must be a non-zero number"),
    ("lineDenCoef", "(" + ", ".join(["0"] * 20) + ")", "own centre (LAT_OFF, LONG_OFF"),
])
def test_absurd_rpc_values_are_refused(tmp_path, key, value, words):
    from orthorect.rpc.model import RpcError
    from orthorect.rpc.read import read_rpc

    path = _rpb_with(tmp_path, key, value)
    assert words in _error(RpcError, read_rpc, path)


@pytest.mark.parametrize(("mdi", "words"), [
    ('<MDI key="LINE_OFF">abc</MDI>', "LINE_OFF = 'abc' is not a number"),  # was ValueError
    ('<MDI key="LINE_SCALE">1</MDI>', "RPC metadata lacks LINE_OFF"),  # was KeyError
])
def test_a_malformed_gdal_rpc_value_is_named(sim, tmp_path, mdi, words):
    from orthorect.rpc.model import RpcError
    from orthorect.rpc.read import read_rpc

    (tmp_path / "img.vrt").write_text(
        f'<VRTDataset rasterXSize="48" rasterYSize="64"><Metadata domain="RPC">{mdi}'
        '</Metadata><VRTRasterBand dataType="UInt16" band="1"><SimpleSource>'
        f'<SourceFilename>{sim / "image.tif"}</SourceFilename><SourceBand>1</SourceBand>'
        '</SimpleSource></VRTRasterBand></VRTDataset>')
    msg = _error(RpcError, read_rpc, tmp_path / "img.vrt")
    assert "img.vrt" in msg and words in msg


def test_an_xml_declaring_an_unknown_encoding_is_an_error(tmp_path):
    from orthorect.readers.pleiades import read_dimap_physical
    from orthorect.rpc.read import read_rpc

    path = tmp_path / "RPC_x.XML"
    path.write_text('<?xml version="1.0" encoding="UTF-8e-12"?>\n<Dimap_Document/>\n')
    for reader in (read_rpc, read_dimap_physical):
        assert "encoding" in _error(OrthorectError, reader, path).lower()


def test_gcp_rows_with_more_cells_than_the_header_are_named(tmp_path):
    from orthorect.gcps import GcpError, read_gcps

    path = tmp_path / "g.csv"
    path.write_text("id,line,sample,lon,lat,height\np1,1,2,3,4,5,6,7\np2,1,2,3,4,5\n")
    assert "p1: 2 cell(s) beyond" in _error(GcpError, read_gcps, path)
    path.write_text("id,line,sample,lon,lat,height\np1,1,2," + "3" * 200000 + ",4,5\n")
    assert "not a CSV file" in _error(GcpError, read_gcps, path)  # beyond csv's field limit


@pytest.mark.parametrize(("cells", "words"), [
    ("tile=inf", "key 'tile': expected an integer 16..4096, got 'inf'"),
    ("res=nan", "key 'res': expected a finite number > 0"),
    ("res=inf", "key 'res': expected a finite number > 0"),
    ("bounds=-inf 0 inf 1", "key 'bounds'"),
    ("image=a\x00b", "key 'image': expected a path"),
])
def test_a_manifest_cell_out_of_range_is_named(sim, tmp_path, cells, words):
    from orthorect.batch import ManifestError, read_manifest

    key, value = cells.split("=", 1)
    row = {"image": str(sim / "image.tif"), "model": str(sim / "truth.json"),
           "dem": str(sim / "dem.tif"), "out": "o.tif", key: value}
    path = tmp_path / "jobs.json"
    path.write_text(json.dumps([row]))
    msg = _error(ManifestError, read_manifest, path, tmp_path / "out")
    assert words in msg
    assert not (tmp_path / "out").exists()


def test_a_manifest_that_is_not_utf8_or_not_csv_is_an_error(tmp_path):
    from orthorect.batch import ManifestError, read_manifest

    path = tmp_path / "jobs.csv"
    path.write_bytes(b"image,model,dem,out\n\xff\xfe,a,b,c\n")
    assert "not a UTF-8 text file" in _error(ManifestError, read_manifest, path, tmp_path)
    path.write_bytes(b"image,model,dem,out\na\x00,b,c,d\n")
    assert "expected a path, got 'a\\x00'" in _error(ManifestError, read_manifest, path,
                                                       tmp_path)  # was a ValueError
    path.write_bytes(b"image,model,dem,out\n" + b"a" * 200000 + b",b,c,d\n")
    assert "not a CSV file" in _error(ManifestError, read_manifest, path, tmp_path)


@data_required("pleiades/PHRDIMAP_P1BP--2018122638935449CP.XML")
def test_a_pleiades_size_beyond_any_image_is_refused_before_allocating(tmp_path):
    from orthorect.readers.pleiades import read_dimap_physical

    src = shared_data() / "pleiades" / "PHRDIMAP_P1BP--2018122638935449CP.XML"
    text = src.read_text(encoding="utf-8")
    path = tmp_path / "PHRDIMAP_big.XML"
    path.write_text(text.replace("<NCOLS>40000</NCOLS>", "<NCOLS>10000000000</NCOLS>", 1),
                    encoding="utf-8")
    msg = _error(SceneError, read_dimap_physical, path)  # was a MemoryError
    assert "Raster_Dimensions/NCOLS" in msg and "10000000000" in msg


def test_a_long_run_of_one_character_is_read_in_linear_time(sim, tmp_path):
    """Regular expressions that backtracked (ZY-3 ``key = value``, cubic in a run of blanks;
    ``.RPB`` keys, quadratic in a long word; the RPC format sniffing, quadratic in empty
    lines) and a growing string (OSSIM triple-quoted values): minutes on a few thousand."""
    from test_rpc_read import synthetic_rpc

    from orthorect.readers.spot5 import read_spot5_geom
    from orthorect.readers.zy3_files import read_mounting
    from orthorect.rpc.read import read_rpc
    from orthorect.rpc.write import write_rpb, write_rpc_txt

    nad = tmp_path / "NAD.txt"
    nad.write_text("pitch = 0\nyaw = 0\nroll = " + " " * 20000 + "0" + " " * 20000 + "x\n")
    rpb = write_rpb(synthetic_rpc(1), tmp_path / "a.RPB")
    rpb.write_text(rpb.read_text() + "a" * 200_000)
    txt = write_rpc_txt(synthetic_rpc(1), tmp_path / "a_RPC.TXT")
    txt.write_text("\n" * 200_000 + txt.read_text())
    geom = tmp_path / "a.geom"
    geom.write_text('type: ossimSpot5Model\nsupport_data.pixel_lookat_angle_x: """'
                    + " 0.1\n" * 200_000 + '"""\n')
    for reader, path in ((read_mounting, nad), (read_rpc, rpb), (read_rpc, txt),
                         (read_spot5_geom, geom)):
        t0 = time.perf_counter()
        with pytest.raises(OrthorectError) if path in (nad, geom) else nullcontext():
            reader(path)
        assert time.perf_counter() - t0 < 2.0, path


def test_a_manifest_of_many_jobs_is_validated_in_linear_time(sim, tmp_path):
    """Every output was compared with every input (a stat each): 10 000 jobs took hours."""
    from orthorect.batch import read_manifest

    rows = "".join(f"{sim / 'image.tif'},{sim / 'truth.json'},{sim / 'dem.tif'},o{i}.tif\n"
                   for i in range(3000))
    (tmp_path / "jobs.csv").write_text("image,model,dem,out\n" + rows)
    t0 = time.perf_counter()
    assert len(read_manifest(tmp_path / "jobs.csv", tmp_path / "out")) == 3000
    assert time.perf_counter() - t0 < 10
