"""Throughput of `orthorect ortho` with an RPC against `gdalwarp -rpc` on the same job.

A simulated ZY-3-like 10k x 10k scene (``--size``), its RPC fitted from the rigorous model
(terrain-independent, <= 1e-3 px), a 30 m DEM over 2000 m relief; bilinear, uint16, the same
output grid; A/B alternated ``--repeat`` times in this one job; medians. gdalwarp runs as a
user would: ``-rpc -to RPC_DEM=dem -multi -wo NUM_THREADS=2`` (its default 0.125 px
approximation) and, for the record, with ``-et 0``. Writes ``bench/results/vs_gdal-<size>.json``.

Usage: python bench/vs_gdal.py [--size 10000] [--repeat 3]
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

# The I/O floor of the same job (read the source, write the output's grid, no compute): the
# same script as `orthorect bench` runs
from orthorect.benchmark import IO_FLOOR

RUN = r"""
import sys, warnings
warnings.simplefilter("ignore")
from orthorect.ortho import OrthoOptions, orthorectify
from orthorect.rpc.read import read_rpc
d, out = sys.argv[1], sys.argv[2]
rpc = read_rpc(f"{d}/image_rpc.tif")
orthorectify(f"{d}/image_rpc.tif", rpc, f"{d}/dem.tif", out, OrthoOptions())
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", default=None)
    args = ap.parse_args()
    import warnings

    warnings.simplefilter("ignore")
    from orthorect.model.sensor import SensorModel
    from orthorect.ortho import OrthoOptions, plan_output
    from orthorect.rpc.fit import fit_rpc
    from orthorect.rpc.gdal import attach_rpc, gdalwarp_rpc
    from orthorect.scene import load
    from orthorect.simulate import SimulationOptions, simulate

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(args.keep or tmp)
        if not (d / "image_rpc.tif").exists():
            simulate(d, SimulationOptions(sensor="zy3-nadir", seed=7, lines=args.size,
                                          samples=args.size, n_gcps=0, render=False,
                                          jitter=0.0, relief=2000.0, dem_cell=30.0))
            rpc, fit = fit_rpc(SensorModel(load(d / "truth.json")), -100.0, 3000.0)
            (d / "rpc_fit.json").write_text(json.dumps(fit, indent=1))
            attach_rpc(d / "image.tif", d / "image_rpc.tif", rpc)
        from orthorect.dem import Dem
        from orthorect.rpc.read import read_rpc

        rpc = read_rpc(d / "image_rpc.tif")
        grid = plan_output(rpc.for_image(args.size, args.size), Dem.open(d / "dem.tif"),
                           OrthoOptions())
        bounds = (grid.west, grid.north - grid.height * grid.res,
                  grid.west + grid.width * grid.res, grid.north)
        crs = grid.crs.to_string()
        npx = grid.width * grid.height
        times = {"orthorect": [], "I/O floor": [], "gdalwarp": [], "gdalwarp -et 0": [],
                 "otb": []}
        import os
        import shutil

        from orthorect.rpc.gdal import write_ossim_geom

        otb = shutil.which("otbcli_OrthoRectification")
        if otb:  # OTB reads OSSIM .geom RPCs, and DEMs from a folder
            write_ossim_geom(rpc, d / "image_rpc.geom", args.size, args.size)
            (d / "otbdem").mkdir(exist_ok=True)
            if not (d / "otbdem" / "dem.tif").exists():
                shutil.copy(d / "dem.tif", d / "otbdem" / "dem.tif")
        for _ in range(args.repeat):
            t = time.perf_counter()
            subprocess.run([sys.executable, "-c", RUN, str(d), str(Path(tmp) / "o.tif")],
                           check=True)
            times["orthorect"].append(time.perf_counter() - t)
            t = time.perf_counter()
            subprocess.run([sys.executable, "-c", IO_FLOOR, str(d / "image_rpc.tif"),
                            str(Path(tmp) / "o.tif"), str(Path(tmp) / "io.tif")], check=True)
            times["I/O floor"].append(time.perf_counter() - t)
            for label, exact in (("gdalwarp", False), ("gdalwarp -et 0", True)):
                t = time.perf_counter()
                gdalwarp_rpc(d / "image_rpc.tif", Path(tmp) / "g.tif", d / "dem.tif", crs,
                             bounds, grid.res, exact=exact, point_kernel=False)
                times[label].append(time.perf_counter() - t)
            if otb:  # its own defaults (4-spacing deformation grid), same CRS and spacing
                t = time.perf_counter()
                subprocess.run([otb, "-io.in", f"{d}/image_rpc.tif?&geom={d}/image_rpc.geom",
                                "-io.out", str(Path(tmp) / "otb.tif"), "uint16", "-map", "epsg",
                                "-map.epsg.code", crs.split(":")[1], "-outputs.mode",
                                "autosize", "-outputs.spacingx", str(grid.res),
                                "-outputs.spacingy", str(-grid.res), "-elev.dem",
                                str(d / "otbdem"), "-interpolator", "linear"], check=True,
                               capture_output=True,
                               env=dict(os.environ, OTB_LOGGER_LEVEL="WARNING"))
                times["otb"].append(time.perf_counter() - t)
        times = {k: v for k, v in times.items() if v}
    med = {k: statistics.median(v) for k, v in times.items()}
    res = {"machine": platform.processor() or platform.machine(), "size": args.size,
           "output_px": npx, "seconds_median": med,
           "mpx_per_s": {k: npx / v / 1e6 for k, v in med.items()},
           "ratio_vs_gdalwarp": med["gdalwarp"] / med["orthorect"],
           "ratio_vs_gdalwarp_et0": med["gdalwarp -et 0"] / med["orthorect"],
           "share_of_io_floor": min(times["I/O floor"]) / min(times["orthorect"]),
           "runs": times}
    print(f"{'job':16s} {'s (median)':>11s} {'Mpx/s':>8s}   ({npx / 1e6:.0f} Mpx output)")
    for k in times:
        print(f"{k:16s} {med[k]:11.2f} {res['mpx_per_s'][k]:8.2f}")
    print(f"ratio orthorect / gdalwarp: {res['ratio_vs_gdalwarp']:.2f}x "
          f"(vs -et 0: {res['ratio_vs_gdalwarp_et0']:.2f}x); orthorect at "
          f"{100 * res['share_of_io_floor']:.0f} % of the I/O floor's throughput (best runs; "
          "the process start-up counts on both sides)")
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / f"vs_gdal-{args.size}.json").write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
