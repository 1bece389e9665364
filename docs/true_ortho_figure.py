"""The README's true-ortho picture (docs/true-ortho.png): a simulated city seen 30 deg off
nadir, its ortho with the ghosts, the hidden-area mask, and the true ortho.

A rendered ``--terrain city`` scene (roofs painted bright on the texture so that their ghosts
show), orthorectified three times: ``--occlusion off`` (an ordinary ortho: the ground hidden
behind each building is filled with a second copy of its roof, the ghost), the mask of
``--occlusion-mask`` (hidden in red), and ``--occlusion nodata`` (the hidden ground left
empty). The texture, the ground truth, is shown first. About a minute on 2 cores.

Usage: python docs/true_ortho_figure.py [--out docs/true-ortho.png] [--size 320]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import rasterio
    from rasterio.warp import Resampling, reproject

    from orthorect.open_model import open_model
    from orthorect.ortho import OrthoOptions, orthorectify
    from orthorect.simulate import SimulationOptions, simulate

    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(Path(__file__).parent / "true-ortho.png"))
    ap.add_argument("--size", type=int, default=320)
    a = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="true-ortho-"))
    scene = work / "scene"
    simulate(scene, SimulationOptions(sensor="zy3-nadir", terrain="city", roll=30.0, seed=21,
                                      lines=a.size, samples=a.size, n_gcps=0, n_control=0,
                                      jitter=0.0))
    model = open_model(model=str(scene / "truth.json"))
    out = {}
    for occ in ("off", "nodata"):
        path = work / f"{occ}.tif"
        orthorectify(scene / "image.tif", model, scene / "dem.tif", path,
                     OrthoOptions(occlusion=occ, occlusion_mask=str(work / "mask.tif"),
                                  resampling="bicubic"))
        with rasterio.open(path) as ds:
            out[occ] = ds.read(1).astype(float)
            out[occ][ds.read_masks(1) == 0] = np.nan
            grid = (ds.transform, ds.crs, ds.shape)
    with rasterio.open(work / "mask.tif") as ds:
        mask = ds.read(1)
    tex = np.full(grid[2], np.nan)
    with rasterio.open(scene / "texture.tif") as ds:
        reproject(ds.read(1), tex, src_transform=ds.transform, src_crs=ds.crs,
                  dst_transform=grid[0], dst_crs=grid[1], resampling=Resampling.bilinear)
    tex[mask == 255] = np.nan
    r0, c0 = (np.array(grid[2]) - 220) // 2  # a 220 px crop at the centre
    crop = (slice(r0, r0 + 220), slice(c0, c0 + 220))
    lo, hi = np.nanpercentile(out["off"][crop], [1, 99])
    over = np.dstack([np.clip((out["off"][crop] - lo) / (hi - lo), 0, 1)] * 3)
    over[mask[crop] == 1] = 0.35 * over[mask[crop] == 1] + 0.65 * np.array([1.0, 0.1, 0.1])
    fig, axes = plt.subplots(1, 4, figsize=(13, 3.6))
    panels = [(tex[crop], "ground truth (the texture)"),
              (out["off"][crop], "ortho (--occlusion off): ghosts"),
              (over, "hidden-area mask (red)"),
              (out["nodata"][crop], "true ortho (--occlusion nodata)")]
    for ax, (img, title) in zip(axes, panels, strict=True):
        cmap = plt.get_cmap("gray").copy()
        cmap.set_bad("#4060a0")
        ax.imshow(img, cmap=cmap, vmin=lo, vmax=hi, interpolation="nearest")
        ax.set_title(title, fontsize=10)
        ax.set_axis_off()
    fig.suptitle("simulated city (8-150 m box buildings, 2 m DSM), ZY-3 nadir camera rolled "
                 "30 deg; hidden share of the ortho "
                 f"{100 * np.mean(mask[mask != 255] == 1):.1f} %", fontsize=10)
    fig.tight_layout()
    fig.savefig(a.out, dpi=90)
    print(f"-> {a.out}")


if __name__ == "__main__":
    main()
