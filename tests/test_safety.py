"""A user's mistakes get one clear line and never cost a file: outputs that are inputs, existing
outputs, missing folders, bad option values, signals, leftovers of killed runs."""

from __future__ import annotations

import hashlib
import json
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
    # the process ends with os._exit once cleaned up (cli.entry): no interpreter teardown, where
    # GDAL's global mutexes once crashed it (SIGSEGV) and pyopencl's finalisers printed noise
    assert p.returncode == code, err
    assert "Traceback" not in err and "Exception ignored" not in err and "interrupted" in err
    assert list(tmp_path.iterdir()) == []


def test_an_interrupted_batch_reports_what_finished(simulated, tmp_path):
    """SIGINT once the first job's output is complete (its sidecar written: an event, not a
    delay): exit 130, the report lists it ok and the others interrupted, without outputs."""
    import json

    from orthorect.batch.sidecar import sidecar_path

    sim = simulated("zy3-nadir", seed=5, lines=900, samples=900)
    man = tmp_path / "jobs.csv"
    man.write_text("image,model,dem,out\n" + "".join(
        f"{sim / 'image.tif'},{sim / 'truth.json'},{sim / 'dem.tif'},j{i}.tif\n"
        for i in range(4)))
    out = tmp_path / "o"
    p = subprocess.Popen([sys.executable, "-m", "orthorect.cli", "batch", str(man),
                          "--out-dir", str(out), "--tile", "32", "--mode", "exact", "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not sidecar_path(out / "j0.tif").exists():
        assert p.poll() is None, p.communicate()
        assert time.monotonic() - t0 < 180
        time.sleep(0.02)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    rep = json.loads((out / "batch-report.json").read_text())
    status = [j["status"] for j in rep["jobs"]]
    assert status[0] == "ok" and "interrupted" in status, status
    assert rep["totals"]["interrupted"] == status.count("interrupted")
    for j, st in zip(rep["jobs"], status, strict=True):
        assert (out / Path(j["out"]).name).exists() == (st == "ok"), j
    assert not list(out.glob(".*.part-*"))
    assert "interrupted" in (out / "batch-report.md").read_text()


@pytest.mark.parametrize("out, words", [
    ("{image}", ["is the input of", "never overwritten"]),
    ("../../escaped.tif", ["is outside --out-dir"]),
])
def test_batch_outputs_stay_in_out_dir_and_never_replace_an_input(scene, tmp_path, out, words):
    sim, _ = scene
    before = _sha(sim / "image.tif")
    man = tmp_path / "jobs.csv"
    man.write_text("image,model,dem,out\n"
                   f"{sim / 'image.tif'},{sim / 'truth.json'},{sim / 'dem.tif'},"
                   f"{out.format(image=sim / 'image.tif')}\n")
    code, text = _run("batch", man, "--out-dir", tmp_path / "o" / "p", "--quiet")
    assert code == 2 and "Traceback" not in text, text
    for w in words:
        assert w in text, text
    assert _sha(sim / "image.tif") == before
    assert not (tmp_path / "escaped.tif").exists()


def test_an_absurd_gcp_is_refused_by_its_id(simulated, tmp_path):
    sim = simulated("zy3-nadir", seed=2)
    rows = (sim / "gcps.csv").read_text().splitlines()
    head, first = rows[0], rows[1].split(",")
    cols = head.split(",")
    first[cols.index("height")] = "1e308"
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([head, ",".join(first), *rows[2:]]) + "\n")
    t0 = time.monotonic()
    code, text = _run("refine", sim / "scene.json", "--gcps", bad, "--out", tmp_path / "r.json")
    assert time.monotonic() - t0 < 10
    assert code != 0 and "Traceback" not in text, text
    assert f"{first[cols.index('id')]}: height 1e+308 m outside" in text
    assert not (tmp_path / "r.json").exists()


def test_an_output_beyond_the_size_limit_is_refused_at_once(scene, tmp_path):
    _, cmd = scene
    for res in ("1e-300", "0.001"):
        t0 = time.monotonic()
        code, text = _run(*cmd, "--out", tmp_path / "o.tif", "--res", res)
        _one_line_error(code, text, 2, f"--res {float(res):g}", "Mpx", "--max-output-mpx")
        assert time.monotonic() - t0 < 10
    code, text = _run(*cmd, "--out", tmp_path / "o.tif", "--res", "inf")
    _one_line_error(code, text, 2, "--res")
    assert list(tmp_path.iterdir()) == []


def test_rpc_fit_refuses_a_fit_that_misses_the_model(simulated, tmp_path):
    sim = simulated("zy3-nadir", seed=2)
    out = tmp_path / "f.RPB"
    code, text = _run("rpc-fit", sim / "truth.json", "--out", out, "--max-error", "1e-9")
    _one_line_error(code, text, 1, "misses the rigorous model", "--max-error 1e-09")
    assert not out.exists()
    code, text = _run("rpc-fit", sim / "truth.json", "--out", out, "--heights", "5", "5")
    _one_line_error(code, text, 1, "--heights 5 5")
    code, text = _run("rpc-fit", sim / "truth.json", "--out", out)
    assert code == 0 and out.exists(), text


def test_a_dem_with_orthometric_heights_needs_its_geoid(scene, tmp_path):
    import numpy as np
    import rasterio

    sim, cmd = scene
    with rasterio.open(sim / "dem.tif") as ds:
        z, prof = ds.read(), ds.profile
    prof.update(crs="EPSG:4326+5773")  # EGM96 heights
    with rasterio.open(tmp_path / "egm.tif", "w", **prof) as ds:
        ds.write(z)
    prof.update(crs="EPSG:4326", dtype="float32")
    with rasterio.open(tmp_path / "n0.tif", "w", **prof) as ds:  # a geoid with N = 0 here
        ds.write(np.zeros_like(z, dtype=np.float32))
    base = [c for c in cmd if c not in (sim / "dem.tif", "--dem")]
    code, text = _run(*base, "--dem", tmp_path / "egm.tif", "--out", tmp_path / "o.tif")
    _one_line_error(code, text, 1, "EGM96 height", "--geoid")
    assert not (tmp_path / "o.tif").exists()
    code, text = _run(*base, "--dem", tmp_path / "egm.tif", "--geoid", tmp_path / "n0.tif",
                      "--out", tmp_path / "o.tif")
    assert code == 0, text
    code, text = _run(*cmd, "--out", tmp_path / "ref.tif")
    assert code == 0, text
    with rasterio.open(tmp_path / "o.tif") as a, rasterio.open(tmp_path / "ref.tif") as b:
        assert np.array_equal(a.read(), b.read())


def test_a_constant_height_instead_of_a_dem(scene, tmp_path):
    import numpy as np
    import rasterio

    sim, cmd = scene
    with rasterio.open(sim / "dem.tif") as ds:
        prof = ds.profile
        prof.update(dtype="float32")
        with rasterio.open(tmp_path / "flat.tif", "w", **prof) as out:
            out.write(np.full((1, ds.height, ds.width), 700.0, np.float32))
    base = [c for c in cmd if c not in (sim / "dem.tif", "--dem")]
    code, text = _run(*base, "--height", "700", "--out", tmp_path / "h.tif", "--mode", "exact")
    assert code == 0, text
    code, text = _run(*base, "--dem", tmp_path / "flat.tif", "--out", tmp_path / "d.tif",
                      "--mode", "exact", "--bounds",
                      *[str(v) for v in rasterio.open(tmp_path / "h.tif").bounds])
    assert code == 0, text
    with rasterio.open(tmp_path / "h.tif") as a, rasterio.open(tmp_path / "d.tif") as b:
        x, y = a.read(1).astype(float), b.read(1).astype(float)
    both = (x > 0) & (y > 0)
    assert both.mean() > 0.5 and np.max(np.abs(x - y)[both]) <= 1  # uint8 rounding at most
    code, text = _run(*base, "--height", "700", "--dem", sim / "dem.tif", "--out",
                      tmp_path / "x.tif")
    assert code == 2 and "exactly one of --dem" in text


def test_an_rpc_file_alone_invents_no_image_size(simulated, tmp_path):
    sim = simulated("zy3-nadir", seed=2)
    rpb = tmp_path / "s.RPB"
    assert _run("rpc-fit", sim / "truth.json", "--out", rpb)[0] == 0
    code, text = _run("locate", rpb, "--rpc", "--to", "ground", "--corners", "--height", "0")
    _one_line_error(code, text, 1, "states no image size")
    pts = tmp_path / "p.csv"
    pts.write_text("line,sample\n10,10\n500,20\n")  # 500 is beyond 2 x LINE_OFF + 1
    code, text = _run("locate", rpb, "--rpc", "--to", "ground", "--in", pts, "--height", "100")
    assert code == 0 and "warning" not in text, text
    assert all(r.split(",")[2] for r in text.strip().splitlines()[1:])  # both located


@pytest.mark.parametrize("kind", ["rpc", "rigorous"])
def test_a_sensor_crop_is_placed_by_its_offset(simulated, tmp_path, kind):
    """A crop whose geotransform is a pure translation (its offset in the full sensor image,
    no CRS), with the full image's RPC or scene model: placed where the full image's ortho
    has it."""
    import numpy as np
    import rasterio
    from affine import Affine

    sim = simulated("zy3-nadir", seed=2, lines=240, samples=200)
    rpb = tmp_path / "full.RPB"
    if kind == "rpc":
        assert _run("rpc-fit", sim / "truth.json", "--out", rpb)[0] == 0
        model = ["--rpc", str(rpb)]
    else:
        model = ["--model", str(sim / "truth.json")]
    l0, s0, h, w = 60, 50, 120, 110
    with rasterio.open(sim / "image.tif") as ds:
        win = ds.read(window=((l0, l0 + h), (s0, s0 + w)))
        prof = ds.profile
    prof.update(height=h, width=w, transform=Affine(1, 0, s0, 0, 1, l0), crs=None)
    with rasterio.open(tmp_path / "crop.tif", "w", **prof) as ds:
        ds.write(win)
    res = CliRunner().invoke(main, ["ortho", str(tmp_path / "crop.tif"), *model,
                                    "--dem", str(sim / "dem.tif"), "--out",
                                    str(tmp_path / "c.tif")])  # (-q: errors only)
    assert res.exit_code == 0, res.output
    assert f"line {l0}, sample {s0}" in res.output  # said once
    with rasterio.open(tmp_path / "c.tif") as c:
        bounds = [str(v) for v in c.bounds]
        crop = c.read(1).astype(float)
    code, text = _run("ortho", sim / "image.tif", *model, "--dem", sim / "dem.tif",
                      "--out", tmp_path / "f.tif", "--bounds", *bounds, "--quiet")
    assert code == 0, text
    with rasterio.open(tmp_path / "f.tif") as f:
        full = f.read(1).astype(float)
    assert crop.shape == full.shape
    # away from the crop's edges (the resampling support) the two are the same pixels
    inner = np.zeros_like(crop, dtype=bool)
    inner[4:-4, 4:-4] = True
    both = inner & (crop > 0) & (full > 0)
    assert both.sum() > 0.5 * (crop > 0).sum()
    assert np.median(np.abs(crop - full)[both]) == 0 and np.mean(np.abs(crop - full)[both]) < 0.5
    # --image-offset 0 0: the old behaviour, the crop put where the full image's corner is
    code, text = _run("ortho", tmp_path / "crop.tif", *model, "--dem", sim / "dem.tif",
                      "--out", tmp_path / "z.tif", "--image-offset", "0", "0", "--quiet")
    if kind == "rigorous":  # a scene file states its image's size: this is not that image
        _one_line_error(code, text, 2, "120 lines x 110 samples", "--image-offset")
        return
    assert code == 0, text
    with rasterio.open(tmp_path / "z.tif") as z:
        assert z.bounds != c.bounds


def _dem_variants(sim: Path, tmp: Path) -> dict[str, Path]:
    """The scene's DEM with a 10 x 10 hole, cut to its west 2/3, and each with 300 m written
    by hand where the other has no value (the truth of --dem-fill 300)."""
    import rasterio

    with rasterio.open(sim / "dem.tif") as s:
        prof, z = s.profile, s.read(1)
    ny, nx = z.shape
    cut = nx * 2 // 3
    holes, by_hand = z.copy(), z.copy()
    holes[20:30, 20:30] = prof["nodata"]
    by_hand[20:30, 20:30] = 300.0
    ends = by_hand.copy()
    ends[:, cut:] = 300.0
    half = holes[:, :cut]
    out = {}
    for name, arr in [("holes", holes), ("holes_by_hand", by_hand), ("ends_by_hand", ends),
                      ("half", half)]:
        p = dict(prof, width=arr.shape[1])
        out[name] = tmp / f"dem_{name}.tif"
        with rasterio.open(out[name], "w", **p) as d:
            d.write(arr, 1)
    return out


def test_dem_holes_are_counted_and_dem_fill_fills_holes_and_ends(simulated, tmp_path):
    import numpy as np
    import rasterio

    sim = simulated("zy3-nadir", seed=3, lines=300, samples=300)
    dems = _dem_variants(sim, tmp_path)
    # (not --quiet: that is errors only, and these are warnings)
    base = ["ortho", sim / "image.tif", "--model", sim / "truth.json"]
    code, text = _run(*base, "--dem", dems["holes_by_hand"], "--out", tmp_path / "ref.tif")
    assert code == 0 and "without a height" not in text, text
    code, text = _run(*base, "--dem", dems["holes"], "--out", tmp_path / "f.tif",
                      "--dem-fill", "300", "--report", tmp_path / "f.json")
    assert code == 0 and "100 DEM holes" in text, text
    with rasterio.open(tmp_path / "ref.tif") as a, rasterio.open(tmp_path / "f.tif") as b:
        assert np.array_equal(a.read(), b.read())
        assert json.loads(b.tags()["ORTHORECT"])["dem_filled_cells"] == 100
    # the DEM's east third missing: refused, the message says what to do ...
    code, text = _run(*base, "--dem", dems["half"], "--out", tmp_path / "h.tif")
    assert code == 1 and "100 DEM cells without a height" in text and "--dem-fill" in text
    assert not (tmp_path / "h.tif").exists()
    # ... and --dem-fill gives the same ortho as the DEM with 300 m written there by hand
    code, text = _run(*base, "--dem", dems["ends_by_hand"], "--out", tmp_path / "e_ref.tif")
    assert code == 0, text
    code, text = _run(*base, "--dem", dems["half"], "--out", tmp_path / "e.tif",
                      "--dem-fill", "300")
    assert code == 0 and "cells beyond its ends" in text, text
    with rasterio.open(tmp_path / "e_ref.tif") as a, rasterio.open(tmp_path / "e.tif") as b:
        assert a.transform == b.transform and a.shape == b.shape
        assert np.array_equal(a.read(), b.read())


def test_gdal_warnings_on_creation_options_are_said_once(scene, tmp_path):
    from orthorect.io import raster

    raster._SAID.clear()
    _, cmd = scene
    cmd = [c for c in cmd if c != "--quiet"]  # errors only: no warnings
    code, text = _run(*cmd, "--out", tmp_path / "o.tif", "--co", "COMPRESS=FOO", "--cog")
    assert code == 0, text
    assert text.count("COMPRESS=FOO value not recognised") == 1, text
    assert "Traceback" not in text


@pytest.mark.needs_data("ventoux/left_image.geom", "ventoux/left_image.tif")
def test_a_geom_states_its_image_size_and_a_wrong_image_is_refused(tmp_path):
    """An OSSIM .geom states the image it describes (number_lines / number_samples): the
    Ventoux crop given with it but its offset disabled is not that image (one line, the way
    out named); with its offset it lies inside and runs."""
    from conftest import shared_data

    from orthorect.rpc.read import read_rpc

    data = shared_data() / "ventoux"
    assert read_rpc(data / "left_image.geom").size == (41801, 39182)
    cmd = ["ortho", data / "left_image.tif", "--rpc", data / "left_image.geom", "--height",
           "500", "--out", tmp_path / "o.tif", "--quiet"]
    code, text = _run(*cmd, "--image-offset", "0", "0")
    _one_line_error(code, text, 2, "500 lines x 500 samples", "41801 x 39182",
                    "--image-offset")
    assert not (tmp_path / "o.tif").exists()
    code, text = _run(*cmd)
    assert code == 0, text


def test_a_fifo_is_refused_as_an_input_not_read_for_ever(scene, tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    out, _ = scene
    for args in (["info", fifo], ["ortho", fifo, "--model", out / "truth.json", "--dem",
                                  out / "dem.tif", "--out", tmp_path / "o.tif"],
                 ["ortho", out / "image.tif", "--model", fifo, "--dem", out / "dem.tif",
                  "--out", tmp_path / "o.tif"]):
        code, text = _run(*args)
        assert code == 2 and "is not a regular file" in text and "Traceback" not in text, text
    assert not (tmp_path / "o.tif").exists()


def test_refine_rpc_writes_its_report_twin_and_plot_and_refuses_robust(simulated, tmp_path):
    sim = simulated("zy3-nadir", seed=4, lines=600, samples=500)
    rpc = tmp_path / "m_RPC.TXT"
    code, text = _run("rpc-fit", sim / "truth.json", "--dem", sim / "dem.tif", "--out", rpc)
    assert code == 0, text
    base = ["refine", rpc, "--rpc", "--gcps", sim / "gcps.csv", "--method", "affine"]
    code, text = _run(*base, "--out", tmp_path / "r.json", "--report", tmp_path / "rep.json",
                      "--plot", tmp_path / "p.png")
    assert code == 0 and "nan" not in text, text
    rep = json.loads((tmp_path / "rep.json").read_text())
    after = rep["after"]["check"]
    assert after["n"] == rep["check"]["n"] > 0
    assert after["image_rmse_px"] == pytest.approx(rep["check_after_px"], rel=1e-9)
    assert "check points, after" in (tmp_path / "rep.md").read_text()
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, text = _run(*base, "--out", tmp_path / "r2.json", "--robust")
    _one_line_error(code, text, 2, "--robust", "not affine")
    assert not (tmp_path / "r2.json").exists()


def test_an_output_that_does_not_read_back_is_never_renamed(tmp_path):
    """A write that fails at the close (a full disk: the directory or the last blocks not
    written, and rasterio raises nothing; seen on a 450 kB tmpfs) is caught by reading the file
    back before the rename: one line, exit 1, nothing left (ortho/writer._check_readable)."""
    import numpy as np
    import rasterio

    from orthorect.errors import OrthoError
    from orthorect.ortho.writer import _check_readable

    good = tmp_path / "g.tif"
    with rasterio.open(good, "w", driver="GTiff", width=600, height=500, count=2,
                       dtype="uint16", tiled=True, blockxsize=256, blockysize=256) as ds:
        ds.write(np.arange(600 * 500 * 2, dtype=np.uint16).reshape(2, 500, 600))
    _check_readable(good, "--out g.tif", 600, 500, 2)
    with pytest.raises(OrthoError, match="not the output planned"):
        _check_readable(good, "--out g.tif", 600, 501, 2)
    cut = tmp_path / "cut.tif"
    data = good.read_bytes()
    for keep in (len(data) // 2, len(data) - 200, 8):  # the tail or the directory lost
        cut.write_bytes(data[:keep])
        with pytest.raises(OrthoError, match="does not read back"):
            _check_readable(cut, "--out cut.tif", 600, 500, 2)
