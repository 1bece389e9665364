"""Cost against scene size: seconds and peak RSS of ``orthorect ortho`` from 2k to 24k (issue 11).

For each ``--sizes`` N: a simulated ZY-3-like N x N scene (geometry simulated, procedural raw
image, 30 m DEM over 2000 m of relief), orthorectified through its RPC (the ``rpc`` job of
``orthorect bench``) and through the rigorous model, grid mode, bilinear, uint16, each run a
fresh process (its peak RSS its own VmHWM), best of ``--repeat``, alternated with the I/O
floor (``orthorect.benchmark.IO_FLOOR``: the source read, an output of the same profile
written, no compute; its best over all the size's runs). Writes
``bench/results/scaling.json`` and ``bench/results/scaling.png`` (seconds and RSS against output
pixels; a line through the origin is what "linear in output pixels" looks like).

Usage: python bench/scaling.py [--sizes 2000,4000,8000,10000,16000,24000] [--repeat 1]
       [--work DIR] (scenes are kept there and reused)
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="2000,4000,8000,10000,16000,24000")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--jobs", default="rpc,rigorous")
    ap.add_argument("--work", default="/tmp/orthorect-scaling")
    args = ap.parse_args()
    import warnings

    warnings.simplefilter("ignore")
    from orthorect.benchmark import IO_FLOOR, commands, make_scene, timed
    from orthorect.engine.device import get_engine

    rows = []
    for size in (int(s) for s in args.sizes.split(",")):
        scene = make_scene(Path(args.work) / f"s{size}", size,
                           progress=lambda t: print(f"  {t}", file=sys.stderr))
        floor = []  # the I/O floor: read the source, write an output of the same profile
        for job in args.jobs.split(","):
            out = scene.folder / f"{job}.tif"
            runs = []
            for _ in range(args.repeat):  # alternated with the floor's runs
                runs.append(timed(commands(scene, job, "orthorect", out, {})))
                floor.append(timed([sys.executable, "-c", IO_FLOOR,
                                    str(scene.folder / "image_rpc.tif"), str(out),
                                    str(scene.folder / "io-floor.tif")])[0])
            best = min(r[0] for r in runs)
            rss = max(r[1] for r in runs)
            rows.append({"size": size, "job": job, "output_px": scene.output_px,
                         "seconds": best, "mpx_per_s": scene.output_px / best / 1e6,
                         "peak_rss_mb": rss})
            print(f"{size:6d} {job:9s} {scene.output_px / 1e6:8.1f} Mpx {best:8.2f} s "
                  f"{scene.output_px / best / 1e6:7.1f} Mpx/s {rss:7.0f} MB", flush=True)
        for r in rows:
            if r["size"] == size:  # best of the floor's runs on both sides
                r["io_floor_s"] = min(floor)
                r["share_of_io_floor"] = min(floor) / r["seconds"]
        print(f"{size:6d} I/O floor {min(floor):8.2f} s (orthorect at "
              + ", ".join(f"{r['job']} {100 * r['share_of_io_floor']:.0f} %" for r in rows
                          if r["size"] == size) + " of its throughput)", flush=True)
        (scene.folder / "io-floor.tif").unlink(missing_ok=True)
    res = {"machine": platform.processor() or platform.machine(), "device": get_engine().name,
           "rows": rows}
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / "scaling.json").write_text(json.dumps(res, indent=1) + "\n")
    plot(rows, out / "scaling.png")


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.6))
    for job in sorted({r["job"] for r in rows}):
        rr = [r for r in rows if r["job"] == job]
        x = [r["output_px"] / 1e6 for r in rr]
        a.plot(x, [r["seconds"] for r in rr], "o-", label=job)
        b.plot(x, [r["peak_rss_mb"] for r in rr], "o-", label=job)
    first = [r for r in rows if r["job"] == rows[0]["job"] and "io_floor_s" in r]
    if first:
        a.plot([r["output_px"] / 1e6 for r in first], [r["io_floor_s"] for r in first], "k:",
               lw=1, label="I/O floor")
    a.set_xlabel("output Mpx")
    a.set_ylabel("seconds (end to end, a fresh process)")
    b.set_xlabel("output Mpx")
    b.set_ylabel("peak RSS (MB)")
    b.axhline(1500, color="grey", ls=":", lw=1)
    for ax in (a, b):
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
