"""The one writer of an output: tiles in plan order into a GeoTIFF (or COG), renamed when
complete; the run report."""

from __future__ import annotations

import concurrent.futures as cf
import json
import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import rasterio
import rasterio.errors
from rasterio.windows import Window

from ..io.raster import atomic_path
from .options import OptionError, OrthoError, OrthoOptions
from .plan import OutputPlan
from .tiles import TileReport


def write_output(plan: OutputPlan, out: str | os.PathLike, opts: OrthoOptions, blocks,
                 t_start: float | None = None) -> dict:
    """Write the tiles ``blocks`` yields (``(tile, block, TileReport)``, in ``plan.tiles``
    order) into the GeoTIFF ``out`` (COG with ``opts.cog``): a temporary name renamed when
    complete, one writer per file. Returns the ``ortho`` report."""
    t_start = time.perf_counter() if t_start is None else t_start
    reports: list[TileReport] = []
    out = Path(out)
    final = out
    # GDAL's block cache defaults to 5 % of the RAM and holds written blocks until it is full:
    # bound it so that memory follows the tile size, not the scene size
    # (rasterio's GDAL_CACHEMAX is in bytes: 256 there was a 256-byte cache, which re-decoded
    # every source block for each tile window touching it: ~12 % more CPU on a 54 Mpx job)
    with atomic_path(out) as tmp, rasterio.Env(GDAL_CACHEMAX=int(opts.gdal_cache_mb) << 20):
        with _create(tmp, out, plan, opts) as dst, cf.ThreadPoolExecutor(1) as writer:
            writes = []
            try:
                for (r0, c0, hh, ww), block, rep in blocks:
                    reports.append(rep)
                    writes.append(writer.submit(dst.write, block,
                                                window=Window(c0, r0, ww, hh)))
                    if len(writes) > 4:  # the writer keeps up; bound what waits for it
                        writes.pop(0).result()
            finally:  # a failed write: stop the producer now
                close = getattr(blocks, "close", None)
                if close is not None:
                    close()
            for w in writes:
                w.result()
            if len(reports) != len(plan.tiles):
                raise OrthoError(f"{out}: {len(reports)} tiles written of {len(plan.tiles)}")
            summary = _summary(reports, opts, plan.meta)
            dst.update_tags(ORTHORECT=json.dumps(summary),
                            ORTHORECT_GRID_ERROR_MAX_PX=str(summary["grid_error_max_px"]))
        if opts.cog:
            _to_cog(tmp, opts)
    elapsed = time.perf_counter() - t_start
    npx = plan.width * plan.height
    return {
        "output": str(final), "crs": plan.crs, "res": plan.res, "width": plan.width,
        "height": plan.height, "bounds": list(plan.bounds),
        "tiles": len(plan.tiles), "seconds": elapsed, "mpx_per_s": npx / elapsed / 1e6,
        **summary,
        "tile_reports": [asdict(r) for r in reports],
    }


def _create(tmp: Path, out: Path, plan: OutputPlan, opts: OrthoOptions):
    """The output dataset opened for writing; GDAL's refusal of a creation option is an error
    naming the option and the user's path (before any tile is computed)."""
    try:
        return rasterio.open(tmp, "w", **plan.profile)
    except (rasterio.errors.RasterioError, ValueError) as exc:
        co = " ".join(f"--co {k}={v}" for k, v in opts.creation_options.items())
        raise OptionError(f"--out {out}: GDAL cannot create it with these options"
                         f"{' (' + co + ')' if co else ''}: {exc}") from None


def _summary(reports: list[TileReport], opts: OrthoOptions, meta: dict) -> dict:
    """The grid error over all tiles and the provenance: the file's ORTHORECT tag."""
    errs = [r.err_max_px for r in reports if r.err_max_px is not None]
    rms = [r.err_rms_px for r in reports if r.err_rms_px is not None]
    return {
        "mode": opts.mode, "resampling": opts.resampling,
        "tolerance_px": opts.tolerance if opts.mode == "grid" else None,
        "grid_error_max_px": max(errs) if errs else None,
        "grid_error_rms_px": float(np.sqrt(np.mean(np.square(rms)))) if rms else None,
        **meta,
    }


def _to_cog(tmp: Path, opts: OrthoOptions) -> None:
    """Rewrite the temporary GeoTIFF as a COG in place (GDAL's COG driver)."""
    from rasterio.shutil import copy as rio_copy

    cog_tmp = tmp.with_name(tmp.name + ".cog")
    try:
        rio_copy(tmp, cog_tmp, driver="COG", **dict(opts.creation_options.items()))
        os.replace(cog_tmp, tmp)
    finally:
        if cog_tmp.exists():
            cog_tmp.unlink()
