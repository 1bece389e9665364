"""orthorect batch: manifests, a LocalCluster with a corrupt scene and a killed worker, --resume.

A worker is killed mid-scene by the test hook ``batch_kill.py`` (beside this file), preloaded
into the Dask workers or running an in-process batch itself: the package has no test hook."""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import dask
import numpy as np
import pytest
import rasterio
from click.testing import CliRunner

from orthorect.batch import check_complete, glob_jobs, read_manifest, sidecar_path
from orthorect.cli import main

N_SCENES = 5
BAD = "s2"  # its image.tif is truncated
KILL_HOOK = Path(__file__).with_name("batch_kill.py")
KILL_ONCE_ENV = "ORTHORECT_TEST_KILL_ONCE"  # read by the hook: MARKER:OUTNAME
BARRIER_ENV = "ORTHORECT_TEST_BARRIER"  # DIR:N, jobs wait until they run in N processes
PAUSE_ENV = "ORTHORECT_TEST_PAUSE"  # FILE, a split scene's 2nd tile task waits for FILE.go


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """5 small simulated scenes (s2 corrupt) and single-scene ortho references of the others."""
    from orthorect.open_model import open_model
    from orthorect.ortho import OrthoOptions, orthorectify
    from orthorect.simulate import SimulationOptions, simulate

    root = tmp_path_factory.mktemp("batch")
    refs = {}
    for i in range(N_SCENES):
        d = root / "scenes" / f"s{i}"
        simulate(d, SimulationOptions(seed=10 + i, lines=256, samples=256, n_gcps=0,
                                      render=False))
        if d.name == BAD:
            with open(d / "image.tif", "r+b") as fh:
                fh.truncate(os.path.getsize(d / "image.tif") // 5)
            continue
        ref = root / "ref" / f"{d.name}.tif"
        ref.parent.mkdir(exist_ok=True)
        orthorectify(d / "image.tif", open_model(d / "truth.json"),
                     d / "dem.tif", ref, OrthoOptions())
        with rasterio.open(ref) as ds:
            refs[d.name] = (ds.read(), ds.transform, ds.crs)
    return root, refs


def _manifest(root: Path, name: str = "jobs.csv", **extra) -> Path:
    """A CSV manifest with paths relative to its folder, outputs relative to --out-dir."""
    path = root / name
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["image", "model", "dem", "out", *extra])
        for i in range(N_SCENES):
            s = f"scenes/s{i}"
            w.writerow([f"{s}/image.tif", f"{s}/truth.json", f"{s}/dem.tif", f"s{i}.tif",
                        *extra.values()])
    return path


def _check_outputs(out: Path, refs: dict) -> None:
    for name, (data, transform, crs) in refs.items():
        with rasterio.open(out / f"{name}.tif") as ds:
            np.testing.assert_array_equal(ds.read(), data)
            assert ds.transform == transform and ds.crs == crs
        assert sidecar_path(out / f"{name}.tif").exists()
    assert not (out / f"{BAD}.tif").exists()
    assert not list(out.glob(".*.part-*")), "a temporary output was left behind"


def _report(out: Path) -> dict:
    rep = json.loads((out / "batch-report.json").read_text())
    assert (out / "batch-report.md").exists()
    return rep


def _by_id(rep: dict) -> dict:
    return {Path(r["out"]).stem: r for r in rep["jobs"]}


def _hooked():
    """Dask's config with the test hook preloaded into the workers. distributed is imported
    first: leaving ``dask.config.set`` removes the keys that did not exist before it, and the
    import adds distributed's defaults under the same "distributed" key (a KeyError: 'comm'
    in the next LocalCluster otherwise)."""
    import distributed  # noqa: F401

    return dask.config.set({"distributed.worker.preload": [str(KILL_HOOK)]})


def _invoke_killing_workers(monkeypatch, marker: Path, out_name: str, args: list[str]):
    """``orthorect batch ARGS`` (a LocalCluster), the job writing ``out_name`` killing its
    worker process (SIGKILL) in the middle of its scene, once (``marker`` says it happened)."""
    monkeypatch.setenv(KILL_ONCE_ENV, f"{marker}:{out_name}")
    with _hooked():
        return CliRunner().invoke(main, ["batch", *args])


def test_cluster_two_workers_corrupt_scene_fails_alone(scenes, tmp_path, monkeypatch):
    """Two workers, 5 jobs, one corrupt: it fails alone. Both workers take jobs for certain:
    each job waits at its start until jobs run in two processes (the hook's barrier)."""
    import time

    root, refs = scenes
    out = tmp_path / "out"
    (tmp_path / "barrier").mkdir()
    monkeypatch.setenv(BARRIER_ENV, f"{tmp_path / 'barrier'}:2")
    t0 = time.perf_counter()
    with _hooked():
        r = CliRunner().invoke(main, ["batch", str(_manifest(root)), "--out-dir", str(out),
                                      "--workers", "2", "--quiet"])
    wall = time.perf_counter() - t0
    assert r.exit_code == 1, r.output
    assert BAD in r.output and "1 of 5 jobs failed" in r.output
    _check_outputs(out, refs)
    rep = _report(out)
    jobs = _by_id(rep)
    assert rep["totals"]["ok"] == 4 and rep["totals"]["failed"] == 1
    bad = jobs[BAD]
    assert bad["status"] == "failed" and "RasterioIOError" in bad["error"]
    for name in refs:
        j = jobs[name]
        assert j["status"] == "ok" and j["error"] is None
        assert 0 < j["seconds"] < wall and j["grid_error_max_px"] <= 0.01
        assert j["mpx_per_s"] == pytest.approx(j["width"] * j["height"] / j["seconds"] / 1e6,
                                               rel=1e-9)
        assert (j["width"], j["height"]) == refs[name][0].shape[1:][::-1]
    pids = {j["pid"] for j in jobs.values() if j["status"] == "ok"}
    assert len(pids) == 2 and {int(f.name) for f in (tmp_path / "barrier").iterdir()} == pids
    md = (out / "batch-report.md").read_text()
    assert "| s2.tif | failed |" in md and "RasterioIOError" in md


def test_cluster_worker_killed_mid_run_is_retried(scenes, tmp_path, monkeypatch):
    root, refs = scenes
    out = tmp_path / "out"
    marker = tmp_path / "killed.txt"
    # the job writing s3.tif SIGKILLs its own worker process at its first tile, once
    r = _invoke_killing_workers(monkeypatch, marker, "s3.tif", [
        str(_manifest(root)), "--out-dir", str(out), "--workers", "2", "--retries", "2",
        "--quiet"])
    assert marker.exists(), "the kill hook did not fire"
    killed_pid = int(marker.read_text().split()[2])
    assert r.exit_code == 1, r.output  # s2 is still corrupt
    _check_outputs(out, refs)
    jobs = _by_id(_report(out))
    assert jobs["s3"]["status"] == "ok" and jobs["s3"]["pid"] != killed_pid
    assert [n for n, j in jobs.items() if j["status"] == "failed"] == [BAD]


def test_resume_after_interrupted_run_redoes_only_what_is_missing(scenes, tmp_path):
    root, refs = scenes
    out = tmp_path / "out"
    man = _manifest(root, "jobs-resume.csv")
    marker = tmp_path / "killed.txt"
    # an in-process run killed (SIGKILL) in the middle of its 4th job, s3 (the hook runs the
    # command in its own process)
    env = dict(os.environ, **{KILL_ONCE_ENV: f"{marker}:s3.tif"})
    p = subprocess.run([sys.executable, str(KILL_HOOK), "batch", str(man), "--out-dir",
                        str(out), "--quiet"], env=env, capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == -9, p.stderr
    assert marker.exists(), "the kill hook did not fire"
    assert (out / "s0.tif").exists() and (out / "s1.tif").exists()
    assert not (out / "s3.tif").exists() and not (out / "s4.tif").exists()
    assert list(out.glob(".s3.tif.part-*")), "the killed job left its temporary output"
    assert not (out / "batch-report.json").exists()
    mtimes = {n: (out / f"{n}.tif").stat().st_mtime_ns for n in ("s0", "s1")}

    r = CliRunner().invoke(main, ["batch", str(man), "--out-dir", str(out), "--resume",
                                  "--quiet"])
    assert r.exit_code == 1, r.output
    jobs = _by_id(_report(out))
    status = {n: j["status"] for n, j in jobs.items()}
    assert status == {"s0": "skipped", "s1": "skipped", "s2": "failed", "s3": "ok",
                      "s4": "ok"}
    assert {n: (out / f"{n}.tif").stat().st_mtime_ns for n in ("s0", "s1")} == mtimes
    _check_outputs(out, refs)

    # complete means verified: a truncated output and a changed input are redone, a present
    # output without its sidecar (killed between the rename and the sidecar) too
    with open(out / "s0.tif", "r+b") as fh:
        fh.truncate(os.path.getsize(out / "s0.tif") - 1000)
    sidecar_path(out / "s4.tif").unlink()
    dem = root / "scenes" / "s1" / "dem.tif"
    st = dem.stat()
    os.utime(dem, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    r = CliRunner().invoke(main, ["batch", str(man), "--out-dir", str(out), "--resume",
                                  "--quiet"])
    status = {n: j["status"] for n, j in _by_id(_report(out)).items()}
    assert status == {"s0": "ok", "s1": "ok", "s2": "failed", "s3": "skipped", "s4": "ok"}
    _check_outputs(out, refs)

    # and its content: one pixel changed in place, size and mtime put back, is redone
    s3 = out / "s3.tif"
    st = s3.stat()
    with rasterio.open(s3) as ds:
        offset = int(ds.get_tag_item("BLOCK_OFFSET_0_0", "TIFF", bidx=1))
    with open(s3, "r+b") as fh:
        fh.seek(offset + 1000)
        b = fh.read(1)
        fh.seek(offset + 1000)
        fh.write(bytes([b[0] ^ 0xFF]))
    os.utime(s3, ns=(st.st_atime_ns, st.st_mtime_ns))
    job3 = read_manifest(man, out)[3]
    assert Path(job3.out) == s3
    ok, why, _ = check_complete(job3)
    assert not ok and "SHA-256" in why
    r = CliRunner().invoke(main, ["batch", str(man), "--out-dir", str(out), "--resume",
                                  "--quiet"])
    status = {n: j["status"] for n, j in _by_id(_report(out)).items()}
    assert status == {"s0": "skipped", "s1": "skipped", "s2": "failed", "s3": "ok",
                      "s4": "skipped"}
    _check_outputs(out, refs)


def test_manifest_errors_name_row_and_key(scenes, tmp_path):
    root, _ = scenes
    s = "scenes/s0"
    man = root / "bad.csv"
    man.write_text(
        "image,model,dem,out,res,resampling\n"
        f"{s}/image.tif,{s}/truth.json,{s}/dem.tif,a.tif,,\n"  # row 1 fine
        f"{s}/image.tif,{s}/truth.json,,b.tif,,\n"  # row 2: no dem
        f"{s}/image.tif,{s}/truth.json,{s}/dem.tif,c.tif,abc,\n"  # row 3: res
        f"{s}/image.tif,{s}/nope.json,{s}/dem.tif,d.tif,,sinc\n"  # row 4: model, resampling
        f"{s}/image.tif,{s}/truth.json,{s}/dem.tif,a.tif,2,\n")  # row 5: duplicate out
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["batch", str(man), "--out-dir", str(out)])
    assert r.exit_code == 2
    msg = r.output
    assert "nothing was run" in msg
    assert "bad.csv row 2 (line 3), key 'dem': missing" in msg
    assert "bad.csv row 3 (line 4), key 'res': expected a number > 0, got 'abc'" in msg
    assert "bad.csv row 4 (line 5), key 'model': no such file" in msg
    assert "bad.csv row 4 (line 5), key 'resampling'" in msg
    assert "bad.csv row 5 (line 6), key 'out'" in msg and "also the output of bad.csv row 1" in msg
    assert not out.exists()

    (root / "bad-col.csv").write_text("image,model,dem,out,resolution\n")
    r = CliRunner().invoke(main, ["batch", str(root / "bad-col.csv"), "--out-dir", str(out)])
    assert r.exit_code == 2 and "header, key 'resolution': unknown column" in r.output

    (root / "bad.json").write_text(json.dumps([
        {"image": f"{s}/image.tif", "model": f"{s}/truth.json", "dem": f"{s}/dem.tif",
         "out": "x.tif", "tile": 8},
        {"image": f"{s}/image.tif", "model": f"{s}/truth.json", "rpc": "@image",
         "dem": f"{s}/dem.tif", "out": "y.tif", "bounds": [1, 2, 3]}]))
    with pytest.raises(Exception) as ei:
        read_manifest(root / "bad.json", out)
    msg = str(ei.value.message)
    assert "bad.json row 1, key 'tile': expected an integer 16..4096, got 8" in msg
    assert "bad.json row 2, key 'rpc': give exactly one of 'model' and 'rpc'" in msg
    assert "bad.json row 2, key 'bounds': expected 4 numbers W S E N" in msg


def test_json_manifest_and_glob_form_make_the_same_jobs(scenes, tmp_path, monkeypatch):
    root, _ = scenes
    monkeypatch.chdir(root)
    out = tmp_path / "out"
    g = glob_jobs("scenes/*/image.tif", out, "{dir}/truth.json", None, "{dir}/dem.tif", None,
                  "{parent}.tif", {"resampling": "bicubic"})
    items = [{"image": f"scenes/s{i}/image.tif", "model": f"scenes/s{i}/truth.json",
              "dem": f"scenes/s{i}/dem.tif", "out": f"s{i}.tif", "resampling": "bicubic"}
             for i in range(N_SCENES)]
    (root / "jobs.json").write_text(json.dumps(items))
    m = read_manifest(root / "jobs.json", out)
    assert [j.as_dict() | {"where": ""} for j in g] == [j.as_dict() | {"where": ""} for j in m]
    assert g[0].options["resampling"] == "bicubic" and g[0].options["tile"] == 1024
    assert g[3].out == str(out.resolve() / "s3.tif")
    # the default output pattern keeps the layout under --out-dir; a field typo is named
    g = glob_jobs("scenes/*/image.tif", out, "{dir}/truth.json", None, "{dir}/dem.tif", None,
                  "{reldir}/{stem}_ortho.tif")
    assert g[1].out == str(out.resolve() / "s1" / "image_ortho.tif")
    r = CliRunner().invoke(main, ["batch", "scenes/*/image.tif", "--model-pattern",
                                  "{folder}/truth.json", "--dem", "{dir}/dem.tif", "--out-dir",
                                  str(out)])
    assert r.exit_code == 2 and "unknown field {folder}" in r.output


def test_in_process_glob_run(scenes, tmp_path, monkeypatch):
    root, refs = scenes
    work = tmp_path / "w"
    shutil.copytree(root / "scenes", work / "scenes")
    monkeypatch.chdir(work)
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["batch", "scenes/*/image.tif", "--model-pattern",
                                  "{dir}/truth.json", "--dem", "{dir}/dem.tif",
                                  "--out-pattern", "{parent}.tif", "--out-dir", str(out)])
    assert r.exit_code == 1 and "4 ok, 1 failed" in r.output
    _check_outputs(out, refs)


def _sha(path: Path) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _tile64_refs(root: Path, refs: dict, tmp_path: Path) -> dict:
    """SHA-256 of single-scene ``orthorectify`` outputs of the good scenes with 64 px tiles."""
    from orthorect.open_model import open_model
    from orthorect.ortho import OrthoOptions, orthorectify

    ref = {}
    for name in refs:
        d = root / "scenes" / name
        p = tmp_path / "ref" / f"{name}.tif"
        p.parent.mkdir(exist_ok=True)
        orthorectify(d / "image.tif", open_model(d / "truth.json"),
                     d / "dem.tif", p, OrthoOptions(tile=64))
        ref[name] = _sha(p)
    return ref


def test_split_scenes_as_tile_tasks_give_the_bytes_of_ortho(scenes, tmp_path, monkeypatch):
    """Every scene split into tile tasks (64 px tiles, ~3 tiles per task) over 2 workers, one
    worker killed in the middle of s3's tiles: each output is the very file one ``ortho`` with
    the same options writes (SHA-256), written by the one assembling process."""
    root, refs = scenes
    ref = _tile64_refs(root, refs, tmp_path)
    out = tmp_path / "out"
    marker = tmp_path / "killed.txt"
    r = _invoke_killing_workers(monkeypatch, marker, "s3.tif", [
        str(_manifest(root, "jobs-split.csv")), "--out-dir", str(out), "--workers", "2",
        "--tile", "64", "--split-mpx", "0", "--chunk-mpx", "0.012", "--quiet"])
    assert marker.exists(), "the kill hook did not fire"
    assert r.exit_code == 1, r.output
    jobs = _by_id(_report(out))
    assert jobs[BAD]["status"] == "failed" and "RasterioIOError" in jobs[BAD]["error"]
    for name, sha in ref.items():
        assert jobs[name]["status"] == "ok", jobs[name]["error"]
        assert jobs[name]["tile_tasks"] >= 3
        assert jobs[name]["pid"] == os.getpid(), "the assembling writer is this process"
        assert _sha(out / f"{name}.tif") == sha, name
    assert not list(out.glob(".*.part-*")), "a temporary output was left behind"


def test_rpc_jobs_whole_and_split_give_the_bytes_of_ortho(scenes, tmp_path):
    """An RPC scene (fitted to s0's rigorous model) in a manifest: in-process and as tile tasks
    on one worker, both the file ``ortho --rpc`` writes."""
    from orthorect.model.sensor import SensorModel
    from orthorect.ortho import OrthoOptions, orthorectify
    from orthorect.rpc.fit import fit_rpc
    from orthorect.rpc.read import read_rpc, write_rpb
    from orthorect.scene import load

    root, _ = scenes
    d = root / "scenes" / "s0"
    rpc, _rep = fit_rpc(SensorModel(load(d / "truth.json")), -100.0, 3000.0)
    rpb = write_rpb(rpc, tmp_path / "s0.RPB")
    ref = tmp_path / "ref.tif"
    orthorectify(d / "image.tif", read_rpc(rpb), d / "dem.tif", ref, OrthoOptions(tile=64))
    man = tmp_path / "rpc.csv"
    man.write_text("image,rpc,dem,out,tile\n"
                   f"{d / 'image.tif'},{rpb},{d / 'dem.tif'},rpc.tif,64\n")
    for extra in ([], ["--workers", "1", "--split-mpx", "0", "--chunk-mpx", "0.02"]):
        out = tmp_path / f"out{len(extra)}"
        r = CliRunner().invoke(main, ["batch", str(man), "--out-dir", str(out), "--quiet",
                                      *extra])
        assert r.exit_code == 0, r.output
        job = _report(out)["jobs"][0]
        assert job["status"] == "ok" and (job["tile_tasks"] or 0) >= (3 if extra else 0)
        assert _sha(out / "rpc.tif") == _sha(ref), extra


def test_batch_output_is_the_file_of_the_ortho_command(scenes, tmp_path, monkeypatch):
    """``orthorect ortho`` run with relative paths from the scene's folder and a batch job of
    the same scene write the same bytes (the tag records absolute input paths)."""
    root, _ = scenes
    d = root / "scenes" / "s1"
    man = tmp_path / "one.csv"
    man.write_text("image,model,dem,out\n"
                   f"{d / 'image.tif'},{d / 'truth.json'},{d / 'dem.tif'},s1.tif\n")
    r = CliRunner().invoke(main, ["batch", str(man), "--out-dir", str(tmp_path / "b"),
                                  "--quiet"])
    assert r.exit_code == 0, r.output
    monkeypatch.chdir(d)
    r = CliRunner().invoke(main, ["ortho", "image.tif", "--model", "truth.json", "--dem",
                                  "dem.tif", "--out", str(tmp_path / "single.tif"), "--quiet"])
    assert r.exit_code == 0, r.output
    assert _sha(tmp_path / "single.tif") == _sha(tmp_path / "b" / "s1.tif")


def test_external_scheduler_with_a_two_thread_worker(scenes, tmp_path):
    """``--scheduler ADDRESS`` of a running cluster whose one worker has 2 threads: its tile
    tasks (all scenes split) and whole jobs run one at a time on the device, the outputs are
    still the bytes of ``ortho``; the thread count is pointed out."""
    import logging

    from distributed import LocalCluster

    root, refs = scenes
    ref = _tile64_refs(root, refs, tmp_path)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=True,
                      silence_logs=logging.ERROR, dashboard_address=None) as cluster:
        for extra in (["--split-mpx", "0", "--chunk-mpx", "0.012"], []):
            out = tmp_path / f"out{len(extra)}"
            r = CliRunner().invoke(main, ["batch", str(_manifest(root, "jobs-ext.csv")),
                                          "--out-dir", str(out), "--tile", "64",
                                          "--scheduler", cluster.scheduler_address, *extra])
            assert r.exit_code == 1, r.output  # s2 is corrupt
            assert "threads" in r.output and "--nthreads 1" in r.output
            jobs = _by_id(_report(out))
            assert "scheduler tcp://" in _report(out)["totals"]["execution"]
            for name, sha in ref.items():
                assert jobs[name]["status"] == "ok", jobs[name]["error"]
                assert _sha(out / f"{name}.tif") == sha, (name, extra)
            assert jobs[BAD]["status"] == "failed"


def test_progress_shows_tiles_of_jobs_running_on_workers(scenes, tmp_path):
    """Whole jobs on cluster workers report their tiles through Dask's event log; the batch
    process draws them on its one progress line (split jobs report from the writer)."""
    import io

    from orthorect.batch import Progress, run_jobs
    from orthorect.cli.options import ProgressLine

    root, _ = scenes
    jobs = [j for j in read_manifest(_manifest(root, "jobs-progress.csv"), tmp_path / "out",
                                     {"tile": 64}) if Path(j.out).stem in ("s0", "s1")]
    stream = io.StringIO()
    bar = Progress(len(jobs), ProgressLine("batch", "jobs", enabled=True, stream=stream))
    res = run_jobs(jobs, workers=1, progress=bar, split_mpx=1e12)
    assert [r["status"] for r in res] == ["ok", "ok"]
    text = stream.getvalue()
    assert "2/2 jobs" in text
    assert re.search(r"s[01]\.tif: tile \d+/\d+", text), text[-500:]


def test_unreachable_scheduler_is_a_clear_error(scenes, tmp_path):
    root, _ = scenes
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        r = CliRunner().invoke(main, ["batch", str(_manifest(root, "jobs-unreach.csv")),
                                      "--out-dir", str(tmp_path / "o"), "--scheduler",
                                      "tcp://127.0.0.1:1", "--quiet"])
    assert r.exit_code == 2, r.output
    assert "--scheduler tcp://127.0.0.1:1: cannot connect" in r.output
    assert "Traceback" not in r.output and not (tmp_path / "o" / "s0.tif").exists()


def test_ctrl_c_stops_split_scenes_and_leaves_no_partial_output(scenes, tmp_path):
    """SIGINT while a split scene is being written (1-tile tasks; the hook holds the first
    scene's second tile task until told, so the interrupt comes at a known point, not after
    a guessed delay): the batch ends within seconds, no temporary output stays behind, the
    interrupted scene has no output, every output present is complete (it has its sidecar)."""
    import signal
    import time

    root, _ = scenes
    out = tmp_path / "out"
    flag = tmp_path / "paused.txt"
    env = dict(os.environ, **{PAUSE_ENV: str(flag),
                              "DASK_DISTRIBUTED__WORKER__PRELOAD": json.dumps([str(KILL_HOOK)])})
    p = subprocess.Popen([sys.executable, "-m", "orthorect.cli", "batch",
                          str(_manifest(root, "jobs-int.csv")), "--out-dir", str(out),
                          "--workers", "1", "--split-mpx", "0", "--chunk-mpx", "0.0005",
                          "--tile", "16", "--quiet"],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    t0 = time.monotonic()
    while not flag.exists() and time.monotonic() - t0 < 60 and p.poll() is None:
        time.sleep(0.05)
    assert p.poll() is None and flag.exists(), "the batch never reached its second tile task"
    paused = Path(flag.read_text().strip())
    p.send_signal(signal.SIGINT)
    t1 = time.monotonic()
    try:
        output, _ = p.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        p.kill()
        raise AssertionError("the batch did not stop within 60 s of SIGINT") from None
    finally:
        Path(str(flag) + ".go").write_text("")  # release the held task if the worker lives
    assert p.returncode != 0, output
    assert time.monotonic() - t1 < 30, "stopping took too long"
    assert not list(out.glob(".*.part-*")), "a temporary output was left behind"
    assert not paused.exists(), f"{paused.name} was interrupted, yet it is there"
    for f in sorted(out.glob("s*.tif")):
        assert sidecar_path(f).exists(), f"{f.name} is there without its sidecar"
