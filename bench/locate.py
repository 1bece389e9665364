"""Throughput of the host reference: image → ground at a height, and ground → image (Newton).

Usage: python bench/locate.py [--points N] [--repeat R]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from orthorect.model.locate import ground_at_height, image_from_ground
from orthorect.model.sensor import SensorModel
from orthorect.scene import load
from orthorect.simulate import SimulationOptions, simulate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    with tempfile.TemporaryDirectory() as tmp:
        simulate(tmp, SimulationOptions(sensor="zy3-nadir", seed=1, lines=64, samples=64,
                                        n_gcps=0))
        scene = load(Path(tmp) / "truth.json")
    scene.lines = scene.samples = 24000  # a ZY-3-sized image on the same orbit
    scene.line_time.reference_line = 12000.0
    scene.look_angles.psi_x = np.interp(np.arange(24000) / 24000 * 63, np.arange(64),
                                        scene.look_angles.psi_x)
    scene.look_angles.psi_y = (np.arange(24000) - 12000) * (
        scene.look_angles.psi_y[1] - scene.look_angles.psi_y[0])
    model = SensorModel(scene)
    rng = np.random.default_rng(0)
    n = args.points
    line = rng.uniform(0, 23999, n)
    sample = rng.uniform(0, 23999, n)
    h = rng.uniform(0, 3000, n)
    fwd, inv = [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        p = ground_at_height(model, line, sample, h)
        t1 = time.perf_counter()
        bl, bs = image_from_ground(model, p)
        t2 = time.perf_counter()
        fwd.append(t1 - t0)
        inv.append(t2 - t1)
    err = float(max(np.nanmax(np.abs(bl - line)), np.nanmax(np.abs(bs - sample))))
    res = {
        "machine": platform.processor() or platform.machine(),
        "points": n,
        "image_to_ground_points_per_s": n / statistics.median(fwd),
        "ground_to_image_points_per_s": n / statistics.median(inv),
        "round_trip_max_px": err,
    }
    print(f"{'job':32s} {'points/s (median)':>18s}")
    print(f"{'image -> ground at height':32s} {res['image_to_ground_points_per_s']:18,.0f}")
    print(f"{'ground -> image (Newton)':32s} {res['ground_to_image_points_per_s']:18,.0f}")
    print(f"round trip max error: {err:.2e} px")
    out = Path(__file__).parent / "results"
    out.mkdir(exist_ok=True)
    (out / "locate.json").write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
