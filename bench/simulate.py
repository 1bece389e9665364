"""`orthorect simulate` speed (issue 11): Mpx/s and peak RSS against scene size, stage shares.

Each row runs ``orthorect simulate`` as its own process (rendered scenes: texture, DEM ray
casting through the max-height pyramid kernel, GCPs, the files written), best of ``--repeat``;
the peak RSS is the child's own VmHWM (``orthorect.benchmark.timed``), ``cpu_s`` the child's
user + system seconds of that best run (on a shared machine the wall time follows the load,
the CPU time much less). ``--stages`` adds one in-process run per size timed by the
simulator's progress stages (terrain + dem.tif; rendering: the rays, the texture tiles they
fall on made and written, image.tif; texture: the tiles no ray fell on; GCPs + the JSON
files).

    python bench/simulate.py --sizes 1000 2000 4000 --repeat 2 --out bench/results/simulate.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path


def stages(n: int, terrain: str, out: Path) -> dict:
    """Seconds per simulator stage of one in-process run (the first stage includes imports)."""
    from orthorect.simulate import SimulationOptions, simulate

    times: dict = {}
    last = [time.perf_counter(), None]

    def progress(stage: str, done: int = 0, total: int = 0) -> None:
        now = time.perf_counter()
        if stage != last[1]:
            if last[1] is not None:
                times[last[1]] = times.get(last[1], 0.0) + now - last[0]
            last[0], last[1] = now, stage

    t0 = time.perf_counter()
    simulate(out, SimulationOptions(lines=n, samples=n, seed=1, terrain=terrain),
             progress=progress)
    now = time.perf_counter()
    times[last[1]] = times.get(last[1], 0.0) + now - last[0]
    times["total"] = now - t0
    return {k: round(v, 3) for k, v in times.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 4000])
    ap.add_argument("--terrain", nargs="+", default=["natural"], choices=["natural", "city"])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--stages", action="store_true", help="also time the stages in-process")
    ap.add_argument("--out", type=Path, default=None, help="JSON of the rows")
    args = ap.parse_args()

    from orthorect.benchmark import timed

    exe = shutil.which("orthorect") or str(Path(sys.executable).with_name("orthorect"))
    rows = []
    work = Path(tempfile.mkdtemp(prefix="bench-simulate-"))
    try:
        for terrain in args.terrain:
            for n in args.sizes:
                best, peak, cpu = float("inf"), 0.0, 0.0
                for _ in range(args.repeat):
                    out = work / f"{terrain}-{n}"
                    shutil.rmtree(out, ignore_errors=True)
                    before = resource.getrusage(resource.RUSAGE_CHILDREN)
                    sec, rss = timed([exe, "simulate", str(out), "--lines", str(n),
                                      "--samples", str(n), "--seed", "1",
                                      "--terrain", terrain])
                    after = resource.getrusage(resource.RUSAGE_CHILDREN)
                    if sec < best:
                        cpu = (after.ru_utime - before.ru_utime
                               + after.ru_stime - before.ru_stime)
                    best, peak = min(best, sec), max(peak, rss)
                row = {"size": n, "terrain": terrain, "seconds": round(best, 2),
                       "mpx_per_s": round(n * n / best / 1e6, 3), "cpu_s": round(cpu, 2),
                       "peak_rss_mb": round(peak), "load": round(os.getloadavg()[0], 2)}
                if args.stages:
                    out = work / f"stages-{terrain}-{n}"
                    row["stages_s"] = stages(n, terrain, out)
                    shutil.rmtree(out, ignore_errors=True)
                rows.append(row)
                print(json.dumps(row), flush=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print("\n| scene | terrain | seconds | Mpx/s | CPU s | peak RSS MB |\n"
          "|---|---|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['size']}² | {r['terrain']} | {r['seconds']} | {r['mpx_per_s']} | "
              f"{r['cpu_s']} | {r['peak_rss_mb']} |")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"machine": platform.processor() or platform.machine(),
                                        "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
