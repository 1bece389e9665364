"""Cost of the hidden-area pass (``--occlusion``, issue 12) against a plain ortho (not a timed
test).

A ``--size`` x ``--size`` ZY-3-like scene (default 10k x 10k) looking ``--roll`` degrees across
track (default 20) over a simulated city DSM (``--terrain city``: box buildings of 8-150 m on
gentle terrain, ``--dem-cell`` m cells, default 2, lon/lat). The raw image is procedural (the
simulator does not render it: the per-pixel ray trace of 100 Mpx would take hours on 2 cores
and the image's content does not change the work). Each run is a fresh process; ``off`` and
``mask`` runs alternate (``--repeat`` of each) and medians are reported: end-to-end seconds as
``orthorectify`` reports them (DEM read, set-up, the maximum pyramid for ``mask``, tiles,
writing), the pass's cost as the difference of the medians and the ratio to the plain ortho,
and the hidden fraction. Writes a table and ``bench/results/occlusion-<size>.json``.

Usage: python bench/occlusion.py [--size 10000] [--repeat 3] [--roll 20] [--dem-cell 2]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RUN = r"""
import json, resource, sys, warnings
warnings.simplefilter("ignore")
from orthorect.open_model import open_model
from orthorect.ortho import OrthoOptions, orthorectify
d, occ, out = sys.argv[1], sys.argv[2], sys.argv[3]
rep = orthorectify(f"{d}/image.tif", open_model(f"{d}/truth.json"), f"{d}/dem.tif", out,
                   OrthoOptions(occlusion=occ))
print(json.dumps({"occlusion": occ, "seconds": rep["seconds"], "mpx_per_s": rep["mpx_per_s"],
                  "output_px": rep["width"] * rep["height"], "tiles": rep["tiles"],
                  "hidden_fraction": rep.get("hidden_fraction"),
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "device": rep["device"]}))
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--roll", type=float, default=20.0)
    ap.add_argument("--dem-cell", type=float, default=2.0)
    ap.add_argument("--workdir", default=None, help="keep the scene here (reused when present)")
    a = ap.parse_args()
    work = Path(a.workdir or tempfile.mkdtemp(prefix="occ-bench-"))
    scene = work / f"city-{a.size}"
    t0 = time.perf_counter()
    if not (scene / "truth.json").exists():
        subprocess.run([sys.executable, "-m", "orthorect.cli", "simulate", str(scene),
                        "--terrain", "city", "--sensor", "zy3-nadir", "--roll", str(a.roll),
                        "--dem-cell", str(a.dem_cell), "--lines", str(a.size), "--samples",
                        str(a.size), "--seed", "7", "--gcps", "0", "--control", "0",
                        "--no-render"], check=True)
    sim_s = time.perf_counter() - t0
    runs: dict[str, list[dict]] = {"off": [], "mask": []}
    for i in range(a.repeat):
        for occ in ("off", "mask"):  # alternated: drifts of a shared machine hit both
            p = subprocess.run([sys.executable, "-c", RUN, str(scene), occ,
                                str(work / f"o_{occ}.tif")], check=True, capture_output=True,
                               text=True)
            r = json.loads(p.stdout.strip().splitlines()[-1])
            runs[occ].append(r)
            print(f"run {i + 1} {occ:5s} {r['seconds']:7.2f} s  {r['mpx_per_s']:6.2f} Mpx/s",
                  flush=True)
    med = {k: statistics.median(r["seconds"] for r in v) for k, v in runs.items()}
    npx = runs["off"][0]["output_px"]
    pass_s = med["mask"] - med["off"]
    doc = {
        "scene": {"size": a.size, "roll_deg": a.roll, "dem_cell_m": a.dem_cell,
                  "terrain": "city", "render": False, "simulate_seconds": sim_s},
        "machine": platform.processor() or platform.machine(), "device": runs["off"][0]["device"],
        "output_px": npx, "tiles": runs["off"][0]["tiles"],
        "median_seconds": med, "pass_seconds": pass_s, "pass_vs_plain": pass_s / med["off"],
        "total_vs_plain": med["mask"] / med["off"],
        "hidden_fraction": runs["mask"][0]["hidden_fraction"],
        "peak_rss_mb": {k: max(r["peak_rss_mb"] for r in v) for k, v in runs.items()},
        "runs": runs,
    }
    print(f"\n| {a.size}² city DSM {a.dem_cell:g} m, roll {a.roll:g}°, {npx / 1e6:.0f} Mpx out "
          f"| median s | Mpx/s |\n|---|---:|---:|")
    for k in ("off", "mask"):
        print(f"| --occlusion {k} | {med[k]:.2f} | {npx / med[k] / 1e6:.2f} |")
    print(f"| the pass alone (difference) | {pass_s:.2f} | {npx / max(pass_s, 1e-9) / 1e6:.2f} |")
    print(f"\npass / plain ortho: {doc['pass_vs_plain']:.2f}x, total {doc['total_vs_plain']:.2f}x"
          f"; hidden {100 * doc['hidden_fraction']:.2f} % of the pixels")
    out = Path(__file__).parent / "results" / f"occlusion-{a.size}.json"
    out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"-> {out}")


if __name__ == "__main__":
    main()
