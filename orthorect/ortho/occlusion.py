"""True ortho in the pipeline: the hidden-area pass of a tile, and what it does to the tile's
values, its dataset mask and the report (``--occlusion off|mask|nodata``, ``--occlusion-mask``).

Per tile, after its source coordinates are on the device (:mod:`.tiles`): the line of sight's
direction on coarse nodes (:func:`orthorect.engine.occlusion.los_grid`) and the march of
kernels/occlusion.cl give every output pixel 0 (visible), 1 (hidden) or 255 (outside the image
or without DEM height). ``mask`` keeps the hidden pixels' values and flags them in the dataset
mask (the alpha band when the output has one, else a GDAL per-dataset mask band that also
flags nodata pixels); ``nodata`` also writes them as nodata. The mask travels with the tile's
report (attribute ``occlusion``, not a dataclass field: it stays out of the JSON report).
"""

from __future__ import annotations

import numpy as np

from ..engine.occlusion import HIDDEN, NO_DATA, VISIBLE, OcclusionKernel, los_grid
from .options import OrthoOptions
from .tiles import dem_range


def wanted(opts: OrthoOptions) -> bool:
    """Whether the job runs the hidden-area pass (a mode other than off, or a mask file)."""
    return opts.occlusion != "off" or bool(opts.occlusion_mask)


class OcclusionPass:
    """The hidden-area pass of one prepared scene (its model, output grid and DEM on the
    device)."""

    def __init__(self, model, geo, kern, dem, opts: OrthoOptions):
        self.model, self.geo, self.kern, self.dem, self.opts = model, geo, kern, dem, opts
        self.kernel = OcclusionKernel(kern.eng, kern.dem_buf, dem.grid.data)

    def tile(self, cg, tg, tile: tuple[int, int, int, int], size: tuple[int, int]
             ) -> np.ndarray:
        """The tile's mask (uint8 0/1/255, ``(height, width)``)."""
        r0, c0, hh, ww = tile
        hr = dem_range(self.dem, cg, self.opts.dem_bicubic)
        if tg.window is None or hr is None:
            return np.full((hh, ww), 255, dtype=np.uint8)
        # the source coordinates when the tile has them already (exact mode); grid mode's fused
        # pass computes its own, so pixels without an image value are marked by apply()
        coords = tg.__dict__.get("coords_buf", tg.__dict__.get("coords"))
        h_lo = hr[0]
        h_hi = max(self.dem.max_height + 1.0, h_lo + 10.0)
        ur, uc = los_grid(self.model, self.geo, r0, c0, hh, ww, h_lo, h_hi,
                          image_points=self.kern.model.nodes)
        top = self.kernel.reach_top(self.dem.grid.data, cg, ur, uc)
        return self.kernel.tile_mask(cg, coords, hh, ww, size, ur, uc, z_top=top)


def apply(opts: OrthoOptions, block: np.ndarray, mask: np.ndarray, rep, fill: float,
          alpha: bool, nodata: float | None) -> np.ndarray:
    """Apply a tile's mask to its values ``block`` (bands, n) and attach it to ``rep``: pixels
    without an image value become 255; ``nodata`` writes ``fill`` at hidden pixels, ``mask``
    keeps them; both flag them in the alpha band or in ``rep.dataset_mask`` (0 masked, 255
    valid: hidden or without value)."""
    valid = _has_value(block, nodata, alpha)
    mask = np.where(valid.reshape(mask.shape), mask, NO_DATA).astype(np.uint8)
    flat = mask.ravel()
    hidden = flat == HIDDEN
    rep.hidden_px = int(np.count_nonzero(hidden))
    rep.visible_px = int(np.count_nonzero(flat == VISIBLE))
    rep.occlusion = mask
    if opts.occlusion == "off":
        return block
    if opts.occlusion == "nodata":
        data = block[:-1] if alpha else block
        data[:, hidden] = fill
    if alpha:
        block[-1, hidden] = 0
    elif opts.occlusion == "mask":
        rep.dataset_mask = np.where(hidden | ~valid, 0, 255).astype(np.uint8).reshape(
            mask.shape)
    return block


def _has_value(block: np.ndarray, nodata: float | None, alpha: bool = False) -> np.ndarray:
    """Pixels of ``block`` (bands, n) with a value: alpha not 0, or some band not nodata."""
    if alpha:
        return block[-1] != 0
    if nodata is None:
        return np.ones(block.shape[1], dtype=bool)
    if np.isnan(nodata):
        return ~np.all(np.isnan(block), axis=0)
    return ~np.all(block == np.asarray(nodata, dtype=block.dtype), axis=0)


def summary(reports) -> dict:
    """The hidden fraction over the tiles (of the pixels with an image value and a height)."""
    hid = [r.hidden_px for r in reports if getattr(r, "hidden_px", None) is not None]
    vis = [r.visible_px for r in reports if getattr(r, "visible_px", None) is not None]
    if not hid:
        return {}
    h, v = int(sum(hid)), int(sum(vis))
    return {"hidden_px": h, "visible_px": v,
            "hidden_fraction": h / (h + v) if h + v else 0.0}


def mask_profile(plan) -> dict:
    """The ``--occlusion-mask`` GeoTIFF: uint8 on the output grid, 255 its nodata."""
    p = plan.profile
    return {"driver": "GTiff", "width": p["width"], "height": p["height"], "count": 1,
            "dtype": "uint8", "crs": p["crs"], "transform": p["transform"], "nodata": 255,
            "tiled": True, "blockxsize": 512, "blockysize": 512, "compress": "deflate",
            "BIGTIFF": "IF_SAFER"}
