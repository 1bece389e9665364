"""``orthorect bench``: orthorect beside the peers found on this machine, on the same jobs.

What a user runs on their own hardware before choosing a tool (issue 11). Two synthetic jobs of
one simulated ZY-3-like scene (``--size`` lines x samples, a 30 m DEM over 2000 m of relief,
uint16, bilinear, the output grid orthorect plans from the scene's footprint and GSD):

- ``rpc``: orthorect with the RPC00B carried by the image (fitted to the rigorous model,
  <= 1e-3 px);
- ``rigorous``: orthorect with the rigorous model (``truth.json``).

Each peer found on the PATH runs with the same RPC (they have no rigorous model of this scene)
on the same output grid: ``gdalwarp -rpc -to RPC_DEM=... -multi -wo NUM_THREADS=<cores>`` (its
default 0.125 px approximation, as a user runs it) and OTB's ``otbcli_OrthoRectification``
(its own defaults). Every tool runs as a separate process, as a user starts it (start-up
included), ``--repeat`` times alternated; the table gives the best time, output Mpx/s, the ratio
of each peer's time to orthorect's on that job, the process's peak RSS (its VmHWM), and the
agreement of the peer's output with orthorect's: valid pixels within 2 % and mean |difference|
<= 5 % of the image's standard deviation (the criteria of issue 11). An ``I/O floor`` row reads
the source and writes an output of the same grid and creation options with no computation.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import subprocess
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

JOBS = ("rpc", "rigorous")
PEERS = ("gdalwarp", "otb")
VALID_TOLERANCE = 0.02  # peer's valid pixels within 2 % of orthorect's
MEAN_DIFF_TOLERANCE = 0.05  # mean |difference| <= 5 % of the image's standard deviation

# reads the whole source by windows and writes an output of the reference's grid, type, tiling
# and creation options, no computation (the floor any tool pays for this job's I/O)
IO_FLOOR = r"""
import sys, warnings
warnings.simplefilter("ignore")
import numpy as np, rasterio
from rasterio.windows import Window
src, ref, out = sys.argv[1], sys.argv[2], sys.argv[3]
with rasterio.open(ref) as r:
    prof = r.profile
with rasterio.open(src) as s, rasterio.open(out, "w", **prof) as o:
    total = 0
    for row in range(0, s.height, 512):
        total += int(s.read(window=Window(0, row, s.width, min(512, s.height - row)))[0, 0, 0])
    for _, w in o.block_windows(1):
        o.write(np.full((o.count, int(w.height), int(w.width)), total % 7, o.dtypes[0]), window=w)
"""


@dataclass
class Scene:
    """The simulated scene and the output grid every tool is given."""

    folder: Path
    size: int
    crs: str
    res: float
    bounds: tuple[float, float, float, float]  # west, south, east, north
    width: int
    height: int

    @property
    def output_px(self) -> int:
        return self.width * self.height


@dataclass
class Row:
    """One tool on one job: best seconds of the runs, peak RSS of the process, agreement."""

    job: str
    tool: str
    seconds: list[float] = field(default_factory=list)
    rss_mb: float = 0.0
    output: str | None = None

    @property
    def best(self) -> float:
        return min(self.seconds)


def find_peers() -> dict[str, str]:
    """The peers on the PATH: name -> executable."""
    exe = {"gdalwarp": "gdalwarp", "otb": "otbcli_OrthoRectification"}
    found = {k: shutil.which(v) for k, v in exe.items()}
    return {k: v for k, v in found.items() if v}


def make_scene(folder: Path, size: int, seed: int = 7, progress=None) -> Scene:
    """Simulate the scene (geometry only: a procedural image), fit its RPC, attach it to a copy
    of the image, and plan the output grid (made once per folder and size)."""
    from .dem import Dem
    from .model.sensor import SensorModel
    from .ortho import OrthoOptions, plan_output
    from .rpc.fit import fit_rpc
    from .rpc.gdal import attach_rpc
    from .rpc.read import read_rpc
    from .scene import load
    from .simulate import SimulationOptions, simulate

    folder.mkdir(parents=True, exist_ok=True)
    stamp = folder / "bench-scene.json"
    if not (stamp.exists() and json.loads(stamp.read_text()).get("size") == size):
        if progress:
            progress(f"simulating a {size} x {size} scene")
        simulate(folder, SimulationOptions(sensor="zy3-nadir", seed=seed, lines=size,
                                           samples=size, n_gcps=0, render=False, jitter=0.0,
                                           relief=2000.0, dem_cell=30.0))
        if progress:
            progress("fitting its RPC")
        rpc, fit = fit_rpc(SensorModel(load(folder / "truth.json")), -100.0, 3000.0)
        attach_rpc(folder / "image.tif", folder / "image_rpc.tif", rpc)
        stamp.write_text(json.dumps({"size": size, "seed": seed, "rpc_fit": fit}, default=float))
    rpc = read_rpc(folder / "image_rpc.tif")
    grid = plan_output(rpc.for_image(size, size), Dem.open(folder / "dem.tif"), OrthoOptions())
    bounds = (grid.west, grid.north - grid.height * grid.res,
              grid.west + grid.width * grid.res, grid.north)
    return Scene(folder, size, grid.crs.to_string(), float(grid.res), bounds, grid.width,
                 grid.height)


def commands(scene: Scene, job: str, tool: str, out: Path, peers: dict[str, str],
             device: str | None = None) -> list[str]:
    """The command line of ``tool`` on ``job`` writing ``out``."""
    d = scene.folder
    if tool == "orthorect":
        model = ["--rpc"] if job == "rpc" else ["--model", str(d / "truth.json")]
        image = d / ("image_rpc.tif" if job == "rpc" else "image.tif")
        cmd = [sys.executable, "-m", "orthorect.cli", "ortho", str(image), *model,
               "--dem", str(d / "dem.tif"), "--out", str(out), "--quiet", "--overwrite"]
        return cmd + (["--device", device] if device else [])
    if tool == "gdalwarp":
        return [peers["gdalwarp"], "-q", "-overwrite", "-rpc", "-to", f"RPC_DEM={d / 'dem.tif'}",
                "-t_srs", scene.crs, "-te", *(f"{v:.10f}" for v in scene.bounds), "-tr",
                f"{scene.res}", f"{scene.res}", "-r", "bilinear", "-multi", "-wo",
                f"NUM_THREADS={os.cpu_count() or 1}", "-co", "TILED=YES", "-co",
                "COMPRESS=DEFLATE", str(d / "image_rpc.tif"), str(out)]
    if tool == "otb":
        return [peers["otb"], "-io.in", f"{d / 'image_rpc.tif'}?&geom={d / 'image_rpc.geom'}",
                "-io.out", str(out), "uint16", "-map", "epsg", "-map.epsg.code",
                scene.crs.split(":")[1], "-outputs.mode", "autosize", "-outputs.spacingx",
                str(scene.res), "-outputs.spacingy", str(-scene.res), "-elev.dem",
                str(d / "otbdem"), "-interpolator", "linear"]
    if tool == "I/O floor":
        return [sys.executable, "-c", IO_FLOOR, str(d / "image_rpc.tif"), str(out.parent /
                f"{job}-orthorect.tif"), str(out)]
    raise ValueError(f"unknown tool {tool!r}")


def _hwm_mb(pid: int) -> float | None:
    """Peak RSS so far (VmHWM, MB) of a live process, Linux; None elsewhere or once gone."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def timed(cmd: list[str]) -> tuple[float, float]:
    """Run ``cmd``; (wall seconds, peak RSS in MB of that process).

    The peak is the child's own VmHWM, polled every 20 ms (Linux): ``wait4``'s ``ru_maxrss``
    also counts the pages of this (parent) process the child had before its ``exec``, which
    made the peak follow the benchmark's own size, not the tool's (seen: 1104 MB reported for
    a 170 MB run). Elsewhere ``ru_maxrss`` it is."""
    env = dict(os.environ, OTB_LOGGER_LEVEL="WARNING")
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    # stderr is drained by a thread: a chatty tool must not block on a full pipe
    import threading

    err_parts: list[bytes] = []
    drain = threading.Thread(target=lambda: err_parts.append(p.stderr.read()), daemon=True)
    drain.start()
    peak = 0.0
    while True:
        pid, status, usage = os.wait4(p.pid, os.WNOHANG)
        if pid:
            break
        hwm = _hwm_mb(p.pid)
        peak = max(peak, hwm or 0.0)
        time.sleep(0.02)
    seconds = time.perf_counter() - t0
    drain.join()
    p.stderr.close()
    p.returncode = os.waitstatus_to_exitcode(status)
    if not peak:
        peak = usage.ru_maxrss / 1024.0
    if p.returncode != 0:
        err = b"".join(err_parts).decode(errors="replace")
        raise RuntimeError(f"{Path(cmd[0]).name} failed ({p.returncode}): {err.strip()[-400:]}")
    return seconds, peak


def agreement(ours: Path, theirs: Path, rows: int = 1024) -> dict:
    """Valid pixels and mean |difference| of ``theirs`` against ``ours`` (same grid), read by
    blocks of rows; nodata is 0 (uint16 outputs of both)."""
    import numpy as np
    import rasterio
    from rasterio.windows import Window

    with rasterio.open(ours) as a, rasterio.open(theirs) as b:
        if (a.width, a.height) != (b.width, b.height):
            return {"ok": False, "why": f"grid {b.width} x {b.height}, not {a.width} x "
                                        f"{a.height}"}
        na = nb = nboth = 0
        s = s2 = sd = 0.0
        for r0 in range(0, a.height, rows):
            w = Window(0, r0, a.width, min(rows, a.height - r0))
            x, y = a.read(1, window=w).astype(np.float64), b.read(1, window=w).astype(np.float64)
            va, vb = x != 0, y != 0
            both = va & vb
            na, nb, nboth = na + int(va.sum()), nb + int(vb.sum()), nboth + int(both.sum())
            s, s2 = s + float(x[va].sum()), s2 + float((x[va] ** 2).sum())
            sd += float(np.abs(x[both] - y[both]).sum())
    if na == 0:
        return {"ok": False, "why": "orthorect's output has no valid pixel"}
    std = float(np.sqrt(max(s2 / na - (s / na) ** 2, 0.0)))
    valid_rel = (nb - na) / na
    mean_diff = sd / max(nboth, 1)
    ok = abs(valid_rel) <= VALID_TOLERANCE and mean_diff <= MEAN_DIFF_TOLERANCE * std
    return {"ok": bool(ok), "valid_px": nb, "valid_px_orthorect": na,
            "valid_rel_diff": valid_rel, "mean_abs_diff": mean_diff, "std_orthorect": std}


def run_bench(folder: Path, size: int, repeat: int = 3, jobs: tuple[str, ...] = JOBS,
              device: str | None = None, peers: dict[str, str] | None = None,
              progress=None) -> dict:
    """Build the scene, run every tool ``repeat`` times alternated, compare; the report."""
    peers = find_peers() if peers is None else peers
    scene = make_scene(folder, size, progress=progress)
    if "otb" in peers:  # OTB reads OSSIM .geom RPCs and DEMs from a folder
        from .rpc.gdal import write_ossim_geom
        from .rpc.read import read_rpc

        write_ossim_geom(read_rpc(folder / "image_rpc.tif"), folder / "image_rpc.geom", size,
                         size)
        (folder / "otbdem").mkdir(exist_ok=True)
        shutil.copy(folder / "dem.tif", folder / "otbdem" / "dem.tif")
    outdir = folder / "outputs"
    outdir.mkdir(exist_ok=True)
    rows: dict[tuple[str, str], Row] = {}
    plan = [(job, "orthorect") for job in jobs] + [(jobs[0], "I/O floor")]
    plan += [(jobs[0], p) for p in PEERS if p in peers]  # peers: the same RPC in both jobs
    for rep in range(repeat):
        for job, tool in plan:
            if progress:
                progress(f"run {rep + 1}/{repeat}: {tool} ({job})")
            out = outdir / f"{job}-{tool.replace('/', '').replace(' ', '-')}.tif"
            seconds, rss = timed(commands(scene, job, tool, out, peers, device))
            row = rows.setdefault((job, tool), Row(job, tool, output=str(out)))
            row.seconds.append(seconds)
            row.rss_mb = max(row.rss_mb, rss)
    agree = {}
    for job in jobs:
        ours = Path(rows[(job, "orthorect")].output)
        for tool in PEERS:
            if (jobs[0], tool) in rows:
                agree[(job, tool)] = agreement(ours, Path(rows[(jobs[0], tool)].output))
    return report(scene, rows, agree, jobs, device)


def report(scene: Scene, rows: dict, agree: dict, jobs: tuple[str, ...],
           device: str | None) -> dict:
    """The JSON report: machine, scene, per job orthorect then the floor and the peers (run
    once, the same inputs for both jobs) with their time relative to orthorect's on the job."""
    from .engine.device import get_engine

    npx = scene.output_px
    out = []
    for job in jobs:
        ref = rows[(job, "orthorect")].best
        mine = [rows[(job, "orthorect")]] + [r for (j, t), r in rows.items()
                                             if j == jobs[0] and t != "orthorect"]
        for row in mine:
            d = asdict(row) | {"job": job, "best_seconds": row.best,
                               "mpx_per_s": npx / row.best / 1e6,
                               # > 1: orthorect is that many times faster; the floor: < 1
                               "ratio_to_orthorect": row.best / ref,
                               "agreement": agree.get((job, row.tool))}
            out.append(d)
    return {"machine": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "device": get_engine(device).name,
            "python": sys.version.split()[0],
            "scene": {"size": scene.size, "output_px": npx, "width": scene.width,
                      "height": scene.height, "crs": scene.crs, "res": scene.res},
            "criteria": {"valid_rel_diff_max": VALID_TOLERANCE,
                         "mean_abs_diff_max_of_std": MEAN_DIFF_TOLERANCE},
            "rows": out}


def _agree_text(a: dict | None) -> str:
    if a is None:
        return ""
    if "valid_rel_diff" not in a:
        return f"DIFFERS: {a['why']}"
    share = 100 * a["mean_abs_diff"] / max(a["std_orthorect"], 1e-9)
    return (("ok" if a["ok"] else "DIFFERS") + f" (valid {100 * a['valid_rel_diff']:+.2f} %, "
            f"mean |d| {a['mean_abs_diff']:.2f} = {share:.1f} % of std)")


def table(rep: dict) -> str:
    """The report as a text table."""
    sc = rep["scene"]
    lines = [f"{sc['size']} x {sc['size']} scene, {sc['output_px'] / 1e6:.1f} Mpx output; "
             f"device: {rep['device']}; {rep['cpus']} CPUs",
             f"{'job':9s} {'tool':10s} {'best s':>8s} {'Mpx/s':>7s} {'vs ours':>8s} "
             f"{'RSS MB':>7s}  agreement with orthorect"]
    for r in rep["rows"]:
        ratio = "" if r["tool"] == "orthorect" else f"{r['ratio_to_orthorect']:7.2f}x"
        lines.append(f"{r['job']:9s} {r['tool']:10s} {r['best_seconds']:8.2f} "
                     f"{r['mpx_per_s']:7.1f} {ratio:>8s} {r['rss_mb']:7.0f}  "
                     f"{_agree_text(r['agreement'])}")
    return "\n".join(lines)


def bar_chart(rep: dict, path: str | Path) -> None:
    """Output Mpx/s of every tool on every job, a PNG bar chart."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .io.raster import atomic_path

    rows = rep["rows"]
    labels = [f"{r['tool']}\n({r['job']})" for r in rows]
    vals = [r["mpx_per_s"] for r in rows]
    colours = ["tab:blue" if r["tool"] == "orthorect" else "tab:grey" if r["tool"] == "I/O floor"
               else "tab:orange" for r in rows]
    fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(rows), 3.6))
    ax.bar(range(len(rows)), vals, color=colours)
    for i, v in enumerate(vals):
        ax.text(i, v, f"{v:.1f}", ha="center", va="bottom", fontsize=8)
    ax.set_xticks(range(len(rows)), labels, fontsize=8)
    ax.set_ylabel("output Mpx/s (end to end, best run)")
    ax.set_title(f"{rep['scene']['size']}$^2$ scene, {rep['scene']['output_px'] / 1e6:.1f} Mpx "
                 f"out; {rep['device']}", fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def save_json(rep: dict, path: str | Path) -> None:
    from .io.outputs import write_json

    write_json(str(path), rep)
