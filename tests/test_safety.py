"""A user's mistakes get one clear line and never cost a file: outputs that are inputs, existing
outputs, missing folders, bad option values, signals, leftovers of killed runs."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from orthorect.cli import main
from orthorect.io.outputs import OutputError, check_outputs, part_name, remove_stale_parts
from orthorect.open_model import open_model
from orthorect.ortho import orthorectify


def _sha(p: Path) -> str:
    return hashlib.sha256(Path(p).read_bytes()).hexdigest()


def _run(*args: str):
    res = CliRunner().invoke(main, [str(a) for a in args])
    return res.exit_code, res.output


def _one_line_error(code: int, out: str, expect_code: int, *words: str) -> None:
    assert code == expect_code, out
    assert "Traceback" not in out
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error: "), out
    for w in words:
        assert w in lines[0], out


@pytest.fixture()
def scene(simulated, tmp_path):
    out = simulated("zy3-nadir", seed=2)
    return out, ["ortho", out / "image.tif", "--model", out / "truth.json", "--dem",
                 out / "dem.tif", "--quiet"]


@pytest.mark.parametrize("which", ["image.tif", "dem.tif", "truth.json"])
def test_an_input_is_never_an_output(scene, tmp_path, which):
    out, cmd = scene
    before = _sha(out / which)
    code, text = _run(*cmd, "--out", out / which)
    _one_line_error(code, text, 2, f"--out {out / which}", "that is the input")
    # through a symbolic link, and with --overwrite: still refused
    link = tmp_path / "link.tif"
    link.symlink_to(out / which)
    code, text = _run(*cmd, "--out", link, "--overwrite")
    _one_line_error(code, text, 2, "that is the input")
    assert _sha(out / which) == before


def test_the_library_refuses_too(scene, tmp_path):
    out, _ = scene
    before = _sha(out / "dem.tif")
    with pytest.raises(OutputError, match="that is the input DEM"):
        orthorectify(out / "image.tif", open_model(model=out / "truth.json"), out / "dem.tif",
                     out / "dem.tif")
    assert _sha(out / "dem.tif") == before


def test_an_existing_output_needs_overwrite(scene, tmp_path):
    _, cmd = scene
    o = tmp_path / "o.tif"
    o.write_bytes(b"precious")
    code, text = _run(*cmd, "--out", o)
    _one_line_error(code, text, 2, f"--out {o}: exists; give --overwrite")
    assert o.read_bytes() == b"precious"
    code, text = _run(*cmd, "--out", o, "--overwrite")
    assert code == 0, text
    assert o.read_bytes()[:2] in (b"II", b"MM")  # a TIFF now


def test_missing_or_unwritable_folders_are_refused_before_work(scene, tmp_path):
    _, cmd = scene
    code, text = _run(*cmd, "--out", tmp_path / "nowhere" / "o.tif")
    _one_line_error(code, text, 2, str(tmp_path / "nowhere" / "o.tif"), "does not exist")
    code, text = _run(*cmd, "--out", tmp_path / "o.tif", "--report",
                      tmp_path / "nowhere" / "r.json")
    _one_line_error(code, text, 2, "--report", "does not exist")
    assert not (tmp_path / "o.tif").exists()  # the report's folder was checked first
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        code, text = _run(*cmd, "--out", ro / "o.tif")
        _one_line_error(code, text, 2, "not writable")


def test_two_outputs_on_one_path(tmp_path):
    with pytest.raises(OutputError, match="the same file as --out"):
        check_outputs({"--out": tmp_path / "a.tif", "--report": tmp_path / "a.tif"}, {})


@pytest.mark.parametrize("args, words", [
    (["--nodata", "70000"], ["--nodata 70000", "uint16"]),
    (["--co", "BLOCKXSIZE=100"], ["--co BLOCKXSIZE=100", "multiples of 16"]),
    (["--bounds", "0", "0", "10", "10"], ["--bounds 0 0 10 10", "outside the scene"]),
    (["--crs", "EPSG:4978"], ["--crs EPSG:4978", "geocentric"]),
    (["--crs", "EPSG:99999999"], ["--crs", "pyproj cannot parse"]),
])
def test_bad_option_values_are_one_line(scene, tmp_path, args, words):
    _, cmd = scene
    code, text = _run(*cmd, "--out", tmp_path / "o.tif", *args)
    _one_line_error(code, text, 2, *words)
    assert list(tmp_path.iterdir()) == []


def test_swapped_arguments_are_one_line(scene, tmp_path):
    out, _ = scene
    code, text = _run("ortho", out / "truth.json", "--model", out / "image.tif", "--dem",
                      out / "dem.tif", "--out", tmp_path / "o.tif")
    _one_line_error(code, text, 1, str(out / "image.tif"))
    code, text = _run("ortho", out / "truth.json", "--rpc", out / "image.tif", "--dem",
                      out / "dem.tif", "--out", tmp_path / "o.tif")
    assert code in (1, 2) and "Traceback" not in text and len(text.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_compare_of_rasters_without_georeferencing(scene):
    out, _ = scene
    code, text = _run("compare", out / "image.tif", out / "texture.tif")
    _one_line_error(code, text, 1, "not georeferenced")


def test_stale_temporaries_of_dead_runs_are_removed(tmp_path):
    out = tmp_path / "o.tif"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    stale = part_name(out, int(dead.stdout))
    stale.write_bytes(b"half")
    (stale.parent / (stale.name + ".cog")).write_bytes(b"half")
    live = part_name(out, os.getppid())  # a live process's temporary is left alone
    live.write_bytes(b"busy")
    gone = remove_stale_parts(out)
    assert sorted(p.name for p in gone) == sorted([stale.name, stale.name + ".cog"])
    assert live.exists() and not stale.exists()


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 128 + signal.SIGTERM),
                                       (signal.SIGINT, 130)])
def test_a_signal_stops_the_run_cleanly(simulated, tmp_path, sig, code):
    out = simulated("zy3-nadir", seed=5, lines=900, samples=900)
    o = tmp_path / "o.tif"
    p = subprocess.Popen([sys.executable, "-m", "orthorect.cli", "ortho", str(out / "image.tif"),
                          "--model", str(out / "truth.json"), "--dem", str(out / "dem.tif"),
                          "--out", str(o), "--tile", "32", "--mode", "exact", "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not list(tmp_path.glob(".o.tif.part-*")):  # it is writing
        assert p.poll() is None, p.communicate()
        assert time.monotonic() - t0 < 120
        time.sleep(0.05)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == code, err
    assert "Traceback" not in err and "interrupted" in err
    assert list(tmp_path.iterdir()) == []
