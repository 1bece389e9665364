"""Batch throughput: ``orthorect batch`` in-process, with 1 and 2 Dask workers, and a shell loop.

Simulated ZY-3-like nadir scenes (``--sizes``, default 8 scenes from 2k x 2k to 6k x 6k;
geometry simulated, the raw image procedural), orthorectified with the ``ortho`` defaults (grid
mode, bilinear). Every variant is timed end to end from a fresh process, as a user runs it:

- ``in-process``: ``orthorect batch MANIFEST`` (one process, one OpenCL context, PoCL on all
  cores);
- ``workers-1``, ``workers-2``: ``--workers N`` (LocalCluster, N processes, 1 thread each, PoCL's
  default thread count in each), cluster start-up included;
- ``workers-2-pocl-1``: ``--workers 2 --pocl-threads 1`` (one PoCL thread per process);
- ``workers-2-split``: ``--workers 2 --split-mpx 0``: every scene split into tile tasks spread
  over both workers, the client assembling each output (``--sizes 10000``: one large scene);
- ``shell-loop``: ``for s in ...; do orthorect ortho ...; done`` (a process, the imports and the
  OpenCL context + program build per scene).

Reports wall seconds, scenes/hour and Mpx/s (output pixels over the wall time) per variant
(median of ``--repeat``); writes ``bench/results/batch.json`` (``--out``).

Usage: python bench/batch.py [--sizes 2048,2560,...] [--repeat 1] [--variants ...]

The measured tables and what they decided are in docs/batch.md.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

VARIANTS = {
    "in-process": [],
    # one task per scene (never split)
    "workers-1": ["--workers", "1", "--split-mpx", "1e12"],
    "workers-2": ["--workers", "2", "--split-mpx", "1e12"],
    "workers-2-pocl-1": ["--workers", "2", "--pocl-threads", "1"],
    # every scene as tile tasks (~4 Mpx each) assembled by one writer in the client
    "workers-2-split": ["--workers", "2", "--split-mpx", "0"],
    # the scaling of tile tasks with one core per worker (as on a cluster of single-core
    # workers): 1 vs 2 workers of 1 PoCL thread each
    "workers-1-pocl-1-split": ["--workers", "1", "--pocl-threads", "1", "--split-mpx", "0"],
    "workers-2-pocl-1-split": ["--workers", "2", "--pocl-threads", "1", "--split-mpx", "0"],
}
DEFAULT_SIZES = "2048,2560,3072,3584,4096,4608,5120,6144"


def simulate_scenes(root: Path, sizes: list[int]) -> list[Path]:
    import warnings

    warnings.simplefilter("ignore")
    from orthorect.simulate import SimulationOptions, simulate

    dirs = []
    for i, n in enumerate(sizes):
        d = root / "scenes" / f"s{i:02d}-{n}"
        if not (d / "image.tif").exists():
            simulate(d, SimulationOptions(seed=100 + i, lines=n, samples=n, n_gcps=0,
                                          render=False))
        dirs.append(d)
    return dirs


def orthorect_cmd() -> list[str]:
    exe = Path(sys.executable).with_name("orthorect")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "orthorect.cli"]


def run_batch(manifest: Path, out: Path, extra: list[str]) -> tuple[float, dict]:
    cmd = orthorect_cmd() + ["batch", str(manifest), "--out-dir", str(out), "--quiet", *extra]
    t = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{p.stdout}\n{p.stderr}")
    return wall, json.loads((out / "batch-report.json").read_text())


def run_shell_loop(dirs: list[Path], out: Path) -> float:
    out.mkdir(parents=True, exist_ok=True)
    exe = " ".join(orthorect_cmd())
    script = "set -e\n" + "".join(
        f"{exe} ortho {d}/image.tif --model {d}/truth.json --dem {d}/dem.tif "
        f"--out {out}/{d.name}.tif --quiet\n" for d in dirs)
    t = time.perf_counter()
    subprocess.run(["bash", "-c", script], check=True)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default=DEFAULT_SIZES, help="scene sizes (px, square)")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--variants", default=",".join([*VARIANTS, "shell-loop"]))
    ap.add_argument("--work", default=None, help="folder for the scenes (default: a temp dir)")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "batch.json"))
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    variants = args.variants.split(",")
    tmp = None
    if args.work:
        root = Path(args.work)
    else:
        tmp = tempfile.TemporaryDirectory(prefix="orthorect-bench-batch-")
        root = Path(tmp.name)
    t = time.perf_counter()
    dirs = simulate_scenes(root, sizes)
    sim_s = time.perf_counter() - t
    manifest = root / "jobs.csv"
    manifest.write_text("image,model,dem,out\n" + "".join(
        f"{d}/image.tif,{d}/truth.json,{d}/dem.tif,{d.name}.tif\n" for d in dirs))

    rows, mpx, device = {}, None, None
    for v in variants:
        walls = []
        for r in range(args.repeat):
            out = root / "out" / f"{v}-{r}"
            if v == "shell-loop":
                walls.append(run_shell_loop(dirs, out))
            else:
                wall, rep = run_batch(manifest, out, VARIANTS[v])
                walls.append(wall)
                mpx = rep["totals"]["output_mpx"]
                if device is None:
                    side = json.loads((out / f"{dirs[0].name}.tif.batch.json").read_text())
                    device = side["report"]["device"]
        w = statistics.median(walls)
        rows[v] = {"wall_seconds": w, "walls": walls,
                   "scenes_per_hour": len(dirs) / w * 3600}
        print(f"{v:18s} {w:8.2f} s  {len(dirs) / w * 3600:8.0f} scenes/h", flush=True)
    for v in rows:
        rows[v]["mpx_per_s"] = mpx / rows[v]["wall_seconds"] if mpx else None
    base = rows.get("shell-loop", {}).get("wall_seconds")
    for v in rows:
        rows[v]["speedup_vs_shell_loop"] = base / rows[v]["wall_seconds"] if base else None
    result = {
        "scenes": len(dirs), "sizes": sizes, "output_mpx": mpx, "simulate_seconds": sim_s,
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                    "python": platform.python_version(), "device": device},
        "options": "ortho defaults: --mode grid --resampling bilinear --tile 512",
        "repeat": args.repeat, "variants": rows,
    }
    print("\n| variant | wall s | scenes/h | Mpx/s | vs shell loop |\n|---|---:|---:|---:|---:|")
    for v, r in rows.items():
        sp = r["speedup_vs_shell_loop"]
        print(f"| {v} | {r['wall_seconds']:.2f} | {r['scenes_per_hour']:.0f} | "
              f"{(r['mpx_per_s'] or 0):.2f} | {'' if sp is None else f'{sp:.2f}x'} |")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1) + "\n")
    print(f"\nwritten to {args.out}")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
