"""``orthorect bench`` (orthorect/benchmark.py, cli/bench.py): its agreement rule and one small
run end to end (no timing is asserted: the numbers depend on the machine)."""

from __future__ import annotations

import json

import numpy as np
import rasterio
from click.testing import CliRunner

from orthorect.benchmark import agreement, find_peers
from orthorect.cli import main


def _raster(path, a):
    with rasterio.open(path, "w", driver="GTiff", width=a.shape[1], height=a.shape[0], count=1,
                       dtype="uint16", nodata=0) as ds:
        ds.write(a[None])


def test_agreement_rule(tmp_path):
    rng = np.random.default_rng(0)
    a = rng.integers(100, 1000, (300, 200)).astype(np.uint16)
    a[:, :20] = 0  # nodata border
    _raster(tmp_path / "a.tif", a)
    _raster(tmp_path / "same.tif", a)
    r = agreement(tmp_path / "a.tif", tmp_path / "same.tif", rows=64)
    assert r["ok"] and r["mean_abs_diff"] == 0 and r["valid_px"] == r["valid_px_orthorect"]
    assert r["valid_px"] == 300 * 180
    assert abs(r["std_orthorect"] - a[a > 0].std()) < 1e-6 * a[a > 0].std()
    # a little noise agrees; a 3 % smaller footprint or noise beyond 5 % of the std does not
    noisy = np.where(a > 0, a + rng.integers(-3, 4, a.shape), 0).astype(np.uint16)
    _raster(tmp_path / "noisy.tif", noisy)
    assert agreement(tmp_path / "a.tif", tmp_path / "noisy.tif")["ok"]
    small = a.copy()
    small[:, 20:26] = 0
    _raster(tmp_path / "small.tif", small)
    r = agreement(tmp_path / "a.tif", tmp_path / "small.tif")
    assert not r["ok"] and abs(r["valid_rel_diff"] + 6 / 180) < 1e-9
    far = np.where(a > 0, np.clip(a.astype(int) + 40, 0, 65535), 0).astype(np.uint16)
    _raster(tmp_path / "far.tif", far)  # 40 DN is ~15 % of this image's std (~260)
    r = agreement(tmp_path / "a.tif", tmp_path / "far.tif")
    assert not r["ok"] and abs(r["mean_abs_diff"] - 40) < 1e-9
    _raster(tmp_path / "other.tif", a[:100])
    assert not agreement(tmp_path / "a.tif", tmp_path / "other.tif")["ok"]


def test_bench_command_small(tmp_path):
    out = tmp_path / "bench.json"
    res = CliRunner().invoke(main, ["bench", "--size", "256", "--repeat", "1", "--work-dir",
                                    str(tmp_path / "w"), "--json", str(out), "--plot",
                                    str(tmp_path / "b.png"), "--quiet"])
    assert res.exit_code == 0, res.output
    rep = json.loads(out.read_text())
    tools = {(r["job"], r["tool"]) for r in rep["rows"]}
    assert {("rpc", "orthorect"), ("rigorous", "orthorect"), ("rpc", "I/O floor")} <= tools
    assert rep["scene"]["output_px"] == rep["scene"]["width"] * rep["scene"]["height"] > 0
    for r in rep["rows"]:
        assert r["best_seconds"] > 0 and r["rss_mb"] > 10
        assert abs(r["mpx_per_s"] - rep["scene"]["output_px"] / r["best_seconds"] / 1e6) < 1e-9
    if "gdalwarp" in find_peers():  # the peer on the same grid agrees with us
        for job in ("rpc", "rigorous"):
            (g,) = [r for r in rep["rows"] if r["job"] == job and r["tool"] == "gdalwarp"]
            assert g["agreement"]["ok"], g["agreement"]
    assert (tmp_path / "b.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "orthorect" in res.output and "I/O floor" in res.output
    # outputs are not replaced without --overwrite; bad --jobs: one line, exit 2
    again = CliRunner().invoke(main, ["bench", "--size", "256", "--json", str(out)])
    assert again.exit_code == 2 and "exists" in again.output
    bad = CliRunner().invoke(main, ["bench", "--jobs", "rpc,nope"])
    assert bad.exit_code == 2 and "--jobs" in bad.output and "Traceback" not in bad.output
