"""A scene ready to compute tiles in this process, and the per-process cache of them.

Building a :class:`PreparedScene` costs the set-up of a whole ``ortho`` (the model's device
twin, the DEM on the device, the output plan); a cluster worker keeps it for the scene's next
tile tasks (:func:`prepared`).
"""

from __future__ import annotations

import os
import threading

import numpy as np

from ..dem import Dem
from ..engine.blas import one_blas_thread
from ..engine.device import get_engine, prefetch_engine
from ..engine.fused import fused_supported
from ..engine.grids import Geodesy, coarse_grids
from ..engine.models import device_model
from ..engine.resample import (
    DEVICE_INT_TYPES,
    METHODS,
    check_nodata,
    resample_coords,
    support_margin,
    to_dtype,
)
from ..engine.tile import TileKernels
from ..geomodel import GeoModel
from ..io.image import ImageInfo, read_image_info
from .bands import alpha_is_mask, band_layout
from .occlusion import OcclusionPass, wanted
from .occlusion import apply as apply_occlusion
from .options import OptionError, OrthoOptions
from .options import check_nodata as check_nodata_option
from .plan import OutputPlan, abs_path, plan_output
from .source import Source
from .surface import prepare_surface
from .tiles import tile_geometry, tile_rng


class PreparedScene:
    """One scene ready to compute tiles in this process: the model's device twin and the DEM
    on the device, the output grid and the source reader."""

    def __init__(self, image: str | os.PathLike, model: GeoModel, dem: str | os.PathLike | Dem,
                 opts: OrthoOptions, geoid: str | None = None, info: ImageInfo | None = None):
        """``info``: the image's :class:`~orthorect.io.image.ImageInfo` when the caller has
        read it (the command line, a batch job); read here otherwise."""
        opts.validate()  # every option's rule (ortho/options.py), before any work
        prefetch_engine(opts.device)  # built while the DEM and the image are read
        self.opts = opts
        d = self.dem = dem if isinstance(dem, Dem) else Dem.open(dem, geoid)
        src = self.info = info if info is not None else read_image_info(image)
        # the output's bands, type, colours and alpha from the image's (bands.py)
        lay = self.layout = band_layout(src, opts)
        self.bands, self.dtype, self.src_nodata = lay.count, lay.dtype, src.nodata
        size = self.size = src.size
        check_nodata_option(opts.nodata, self.dtype)  # the output type now known: the image's
        model = self.model = model.for_image(*size)
        if size != (model.lines, model.samples):
            raise OptionError(f"{image}: image is {size[0]} lines x {size[1]} samples but "
                             f"the model {model.name} says {model.lines} x {model.samples} "
                             "(a crop of that image? give its offset with --image-offset "
                             "LINE SAMPLE)")
        d, dem_meta = prepare_surface(model, d, opts.dem_fill)
        self.dem = d
        grid = self.grid = plan_output(model, d, opts)
        eng = self.eng = get_engine(opts.device)
        self.kern = TileKernels(device_model(model, eng), d.grid.data,
                                bicubic=opts.dem_bicubic, engine=eng)
        nodata = opts.nodata
        if nodata is None and not lay.alpha:  # with an alpha band: no nodata unless given
            nodata = float("nan") if np.issubdtype(np.dtype(self.dtype), np.floating) else 0.0
        self.nodata = nodata
        self.fill = 0.0 if nodata is None else nodata  # where no value, in the data bands
        self.geo = Geodesy(grid, d)
        # true ortho: the hidden-area pass (ortho/occlusion.py), None when not asked for
        self.occ = OcclusionPass(model, self.geo, self.kern, d, opts) if wanted(opts) else None
        self.code = METHODS[opts.resampling]
        self.margin = support_margin(opts.resampling) + 1
        self.source = Source(str(image), with_mask=lay.src_mask)
        self.plan = OutputPlan.build(grid, opts, self.bands, self.dtype, nodata, meta={
            "model": abs_path(model.name), "dem": abs_path(d.source), "device": eng.name,
            **dem_meta},
            colorinterp=lay.colorinterp, descriptions=lay.descriptions)
        self.plan.colormap = lay.colormap  # a paletted image's colour table (writer.py)

    def compute(self, tiles, progress=None):
        """``(tile, block, TileReport)`` for each of ``tiles`` in order; the source window of a
        tile is read in a thread while the tile before it is resampled.

        (Tried and not kept: resampling tile k in a second thread on a second queue while the
        geometry of tile k + 1 runs; on 2 cores with PoCL no gain could be measured, min of 4
        alternated runs 3.17 s against 2.99 s on a 54 Mpx RPC job.)
        """
        kern, opts = self.kern, self.opts
        bands, nodata, size = self.bands, self.nodata, self.size
        # integer outputs are converted on the device (same rule as to_dtype, tested equal)
        lay, fill = self.layout, self.fill
        on_device = self.dtype in DEVICE_INT_TYPES and not (lay.alpha or lay.masked)
        if on_device:
            check_nodata(np.dtype(self.dtype), nodata)
        # the image's type is the output's: coordinates, resampling and conversion in one pass,
        # launched on a side queue as soon as the tile's source is read, so that it runs while
        # the host prepares the next tile (coarse grids, grid nodes, error check on the queue)
        fused = (fused_supported(self.dtype) and not (lay.alpha or lay.masked)
                 and nodata is not None)
        side = self.side_queue() if fused else None

        def start(job):
            """The tile's block in flight, or None (finish computes it): grid mode's fused pass
            (engine/fused.py), or exact mode's resampling of the coordinates the exact kernel
            leaves on the device, queued behind it without waiting (the host prepares the
            next tile, whose exact kernel then queues behind this resampling: no idle device
            between tiles)."""
            (_, _, hh, ww), tg, fut = job
            if fut is None:
                return None
            if tg.grid is None and tg.coords is not None and on_device:  # exact mode
                data = fut.result()
                if data is None:
                    return None
                return resample_coords(kern.eng, tg.coords, hh * ww, data, tg.window[0],
                                       tg.window[2], size[0], size[1], self.code,
                                       self.src_nodata, nodata, out_dtype=self.dtype,
                                       wait=False)
            if not (fused and tg.grid is not None):
                return None
            data = fut.result()
            if data is None or data.dtype != self.dtype:
                return None
            return tg.grid.resample(data, tg.window, size, self.code, self.src_nodata, nodata,
                                    queue=side)

        def finish(job, run=None):
            (r0, c0, hh, ww), tg, fut = job
            data = fut.result() if fut is not None else None
            if run is not None:  # in flight since start(): fused.cl, or exact mode's
                block = run.result()
            elif data is None:
                block = np.full((bands, hh * ww), fill, dtype=self.dtype)
                if lay.alpha:
                    block[-1] = 0
            elif lay.masked or lay.alpha:  # an alpha or mask band: a mask, not data
                vals = resample_coords(kern.eng, tg.coords, hh * ww,
                                       lay.masked_source(data, self.src_nodata), tg.window[0],
                                       tg.window[2], size[0], size[1], self.code,
                                       float("nan"), float("nan"))
                if lay.alpha:
                    block = lay.with_alpha(vals, fill)
                else:  # an image's mask band, no alpha out: nodata where no value
                    block = to_dtype(np.where(np.isnan(vals), np.float32(fill), vals),
                                     self.dtype, nodata)
            else:
                vals = resample_coords(kern.eng, tg.coords, hh * ww, data, tg.window[0],
                                       tg.window[2], size[0], size[1], self.code,
                                       self.src_nodata, nodata,
                                       out_dtype=self.dtype if on_device else None)
                block = vals if on_device else to_dtype(vals, self.dtype, nodata)
            if self.occ is not None:  # the tile's hidden pixels (computed with its geometry)
                block = apply_occlusion(opts, block, tg.report.occlusion, tg.report, fill,
                                        lay.alpha, nodata)
            # GDAL ignores this alpha as the mask (its type or band count, or a nodata set
            # beside it, which GDAL's mask then follows: every alpha-0 pixel read as valid)
            if lay.alpha and (nodata is not None or not alpha_is_mask(self.dtype, bands)):
                tg.report.dataset_mask = np.where(block[-1] > 0, 255, 0).astype(
                    np.uint8).reshape(hh, ww)
            return (r0, c0, hh, ww), block.reshape(bands, hh, ww), tg.report

        # (engine/blas.py: its spinning threads take the kernels' cores; here too for batch's
        # tile tasks, which call compute without orthorectify)
        with one_blas_thread():
            yield from self._tiles(tiles, progress, start, finish)

    def _tiles(self, tiles, progress, start, finish):
        """compute's loop, one tile ahead: the next tile's geometry made and its source read
        submitted (the reader thread reads it meanwhile), then this tile's pass launched (queued
        behind the one before: the device goes from one to the next without waiting for the
        host), then the tile before it finished (its block yielded)."""
        kern, opts, size = self.kern, self.opts, self.size

        def made(tile):
            r0, c0, hh, ww = tile
            cg = coarse_grids(self.geo, r0, c0, hh, ww)
            tg = tile_geometry(kern, self.geo, cg, tile, opts, tile_rng(tile), self.margin,
                               size)
            if self.occ is not None:
                tg.report.occlusion = self.occ.tile(cg, tg, tile, size)
            fut = None
            if tg.window is not None:
                a0, a1, b0, b1 = tg.window
                fut = self.source.submit(a0, b0, a1 - a0, b1 - b0)
            return tile, tg, fut

        ahead, pending, done = [], None, 0
        for tile in [*tiles, None]:  # (None: the end, the last tile made is started)
            if tile is not None:
                ahead.append(made(tile))
                if len(ahead) < 2:  # the first tile: made, the next one to be made first
                    continue
            if not ahead:
                break
            job = ahead.pop(0)
            run = start(job)
            if pending is not None:
                yield finish(*pending)
                done += 1
                if progress is not None:
                    progress(done, len(tiles))
            pending = (job, run)
        if pending is not None:
            yield finish(*pending)
            if progress is not None:
                progress(len(tiles), len(tiles))

    def side_queue(self):
        """A second queue on the scene's device (the fused passes; made once)."""
        q = getattr(self, "_side", None)
        if q is None:
            import pyopencl as cl

            q = self._side = cl.CommandQueue(self.eng.context, self.eng.device)
        return q

    def close(self) -> None:
        """End the source reader (its thread and dataset); the scene can compute again after."""
        self.source.close()


_PREPARED: dict[str, PreparedScene] = {}
PREPARED_MAX = 4  # scenes kept per process (batch writes up to 4 split scenes at once)
# one scene computes at a time per process: the OpenCL kernels of an Engine hold their
# arguments, so two threads (a Dask worker with several threads) must not interleave them
DEVICE_LOCK = threading.RLock()


def prepared(key: str, build) -> PreparedScene:
    """This process's :class:`PreparedScene` for ``key`` (``build()`` makes it the first time);
    the last :data:`PREPARED_MAX` are kept. Call with :data:`DEVICE_LOCK` held."""
    ps = _PREPARED.pop(key, None)
    if ps is None:
        ps = build()
    _PREPARED[key] = ps
    while len(_PREPARED) > PREPARED_MAX:
        _PREPARED.pop(next(iter(_PREPARED))).close()
    return ps


def forget_prepared(key: str) -> bool:
    """Drop this process's prepared scene ``key`` (its DEM and device buffers); True if held."""
    with DEVICE_LOCK:
        ps = _PREPARED.pop(key, None)
        if ps is not None:
            ps.close()
        return ps is not None
