"""Ortho throughput on a simulated ZY-3-like nadir scene (not a timed test).

A 10k x 10k scene (``--size``) with a 30 m DEM over 2000 m mountains, geometry simulated and
the raw image procedural (its content does not change the work), orthorectified with
``--mode grid`` and ``--mode exact``, bilinear, uint16. Each run is a fresh process so that its
peak RSS is its own. Reports end-to-end Mpx/s (output pixels), kernel-only Mpx/s (the sum of the
kernels' own times, each timed alone), peak RSS and the measured grid error; writes a table and
``bench/results/ortho.json``.

Usage: python bench/ortho.py [--size 10000] [--repeat 3] [--modes grid,exact]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

RUN = r"""
import json, resource, sys, time, warnings
warnings.simplefilter("ignore")
from orthorect.engine.device import get_engine
from orthorect.open_model import open_model
from orthorect.ortho import OrthoOptions, orthorectify
d, mode, out = sys.argv[1], sys.argv[2], sys.argv[3]
def hwm_mb():
    # this process's own peak (VmHWM); ru_maxrss would also count the parent's pages the
    # child had before its exec (this benchmark's parent holds the simulated scene)
    try:
        with open("/proc/self/status") as fh:
            return next(int(x.split()[1]) / 1024 for x in fh if x.startswith("VmHWM:"))
    except (OSError, StopIteration):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
eng = get_engine()
eng.timings = {}
rep = orthorectify(f"{d}/image.tif", open_model(f"{d}/truth.json"), f"{d}/dem.tif", out,
                   OrthoOptions(mode=mode, resampling="bilinear"))
npx = rep["width"] * rep["height"]
ks = sum(eng.timings.values())
print(json.dumps({"mode": mode, "seconds": rep["seconds"], "mpx_per_s": rep["mpx_per_s"],
                  "kernel_seconds": ks, "kernel_mpx_per_s": npx / ks / 1e6,
                  "kernels": eng.timings, "output_px": npx, "tiles": rep["tiles"],
                  "grid_error_max_px": rep["grid_error_max_px"],
                  "grid_error_rms_px": rep["grid_error_rms_px"],
                  "peak_rss_mb": hwm_mb(),
                  "device": rep["device"]}))
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--modes", default="grid,exact")
    ap.add_argument("--keep", default=None, help="Folder to keep (and reuse) the scene in.")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(args.keep or tmp)
        if not (d / "truth.json").exists():
            subprocess.run([sys.executable, "-m", "orthorect.cli", "simulate", str(d),
                            "--sensor", "zy3-nadir", "--seed", "7", "--lines", str(args.size),
                            "--samples", str(args.size), "--no-render", "--dem-cell", "30",
                            "--relief", "2000", "--gcps", "0", "--control", "0"], check=True)
        results = {}
        for mode in args.modes.split(","):
            runs = []
            for _ in range(args.repeat):
                p = subprocess.run([sys.executable, "-c", RUN, str(d), mode,
                                    str(Path(tmp) / f"{mode}.tif")],
                                   check=True, capture_output=True, text=True)
                runs.append(json.loads(p.stdout.strip().splitlines()[-1]))
            med = {k: statistics.median(r[k] for r in runs)
                   for k in ("seconds", "mpx_per_s", "kernel_mpx_per_s", "peak_rss_mb")}
            results[mode] = {**runs[0], **med, "runs": runs}
    res = {"machine": platform.processor() or platform.machine(), "size": args.size,
           "results": results}
    print(f"{'mode':6s} {'Mpx/s e2e':>10s} {'Mpx/s kern':>11s} {'peak RSS MB':>12s} "
          f"{'grid err max px':>16s}   ({args.size} x {args.size} scene, medians of "
          f"{args.repeat})")
    for mode, r in results.items():
        err = r["grid_error_max_px"]
        err_txt = f"{err:.4f}" if err is not None else "-"
        print(f"{mode:6s} {r['mpx_per_s']:10.2f} {r['kernel_mpx_per_s']:11.2f} "
              f"{r['peak_rss_mb']:12.0f} {err_txt:>16s}")
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / f"ortho-{args.size}.json").write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
