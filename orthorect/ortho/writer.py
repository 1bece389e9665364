"""The one writer of an output: tiles in plan order into a GeoTIFF (or COG), renamed when
complete; the run report."""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
import logging
import os
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import rasterio
import rasterio.errors
from rasterio._err import CPLE_BaseError  # GDAL's errors (rasterio.errors does not export it)
from rasterio.windows import Window

from ..io.raster import atomic_path, gdal_warnings
from .options import COG_BLOCK, OptionError, OrthoError, OrthoOptions
from .plan import OutputPlan
from .tiles import TileReport

log = logging.getLogger("orthorect.ortho")


def write_output(plan: OutputPlan, out: str | os.PathLike, opts: OrthoOptions, blocks,
                 t_start: float | None = None) -> dict:
    """Write the tiles ``blocks`` yields (``(tile, block, TileReport)``, in ``plan.tiles``
    order) into the GeoTIFF ``out`` (COG with ``opts.cog``): a temporary name renamed when
    complete, one writer per file. Returns the ``ortho`` report."""
    t_start = time.perf_counter() if t_start is None else t_start
    reports: list[TileReport] = []
    out = Path(out)
    p = plan.profile
    log.info("%s: %d x %d px at %g (%s), %d tiles of %d px, %d band(s) %s, %s mode, %s "
             "resampling, on %s", out, plan.width, plan.height, plan.res, plan.crs,
             len(plan.tiles), opts.tile, p["count"], p["dtype"], opts.mode, opts.resampling,
             plan.meta.get("device"))
    log.debug("options %s; GeoTIFF profile %s", opts, {k: v for k, v in plan.profile.items()
                                                        if k not in ("crs", "transform")})
    final = out
    # GDAL's block cache defaults to 5 % of the RAM and holds written blocks until it is full:
    # bound it so that memory follows the tile size, not the scene size
    with contextlib.ExitStack() as outer:
        # --occlusion-mask: its own temporary, renamed after the ortho's (ortho/occlusion.py)
        mtmp = (outer.enter_context(atomic_path(opts.occlusion_mask))
                if opts.occlusion_mask else None)
        summary = _write(plan, out, tmp_out=outer.enter_context(atomic_path(out)), opts=opts,
                         blocks=blocks, reports=reports, mtmp=mtmp)
    elapsed = time.perf_counter() - t_start
    npx = plan.width * plan.height
    return {
        "output": str(final), "crs": plan.crs, "res": plan.res, "res_y": plan.res_y,
        "width": plan.width,
        "height": plan.height, "bounds": list(plan.bounds),
        "tiles": len(plan.tiles), "seconds": elapsed, "mpx_per_s": npx / elapsed / 1e6,
        **summary, **({"occlusion_mask": str(opts.occlusion_mask)} if mtmp else {}),
        "tile_reports": [asdict(r) for r in reports],
    }


def _write_tile(dst, mdst, block, rep, window: Window) -> None:
    """One tile into the output (and its occlusion mask into ``mdst`` and the dataset mask);
    the masks leave the report once written (memory follows the tile, not the scene)."""
    dst.write(block, window=window)
    dm = rep.__dict__.pop("dataset_mask", None)
    if dm is not None:
        dst.write_mask(dm, window=window)
    m = rep.__dict__.pop("occlusion", None)
    if mdst is not None and m is not None:
        mdst.write(m[None], window=window)


def _write(plan: OutputPlan, out: Path, tmp_out: Path, opts: OrthoOptions, blocks,
           reports: list, mtmp: Path | None) -> dict:
    """The tiles into ``tmp_out`` (and the occlusion mask into ``mtmp``); the summary."""
    from .occlusion import mask_profile

    tmp = tmp_out
    final = out
    # (rasterio's GDAL_CACHEMAX is in bytes: 256 there was a 256-byte cache, which re-decoded
    # every source block for each tile window touching it: ~12 % more CPU on a 54 Mpx job)
    with rasterio.Env(GDAL_CACHEMAX=int(opts.gdal_cache_mb) << 20):
        with contextlib.ExitStack() as files:
            dst = files.enter_context(_create(tmp, out, plan, opts))
            mdst = (files.enter_context(rasterio.open(mtmp, "w", **mask_profile(plan)))
                    if mtmp is not None else None)
            writer = files.enter_context(cf.ThreadPoolExecutor(1))
            _describe(dst, plan)
            writes = []
            try:
                for (r0, c0, hh, ww), block, rep in blocks:
                    log.debug("tile at row %d col %d (%d x %d): grid step %s, %s height "
                              "levels, error max %s px", r0, c0, ww, hh, rep.grid_step,
                              rep.levels, rep.err_max_px)
                    reports.append(rep)
                    writes.append(writer.submit(_write_tile, dst, mdst, block, rep,
                                                Window(c0, r0, ww, hh)))
                    if len(writes) > 4:  # the writer keeps up; bound what waits for it
                        _written(writes.pop(0), out, opts)
            finally:  # a failed write: stop the producer now
                close = getattr(blocks, "close", None)
                if close is not None:
                    close()
            for w in writes:
                _written(w, out, opts)
            if len(reports) != len(plan.tiles):
                raise OrthoError(f"{out}: {len(reports)} tiles written of {len(plan.tiles)}")
            summary = _summary(reports, opts, plan.meta)
            dst.update_tags(ORTHORECT=json.dumps(summary),
                            ORTHORECT_GRID_ERROR_MAX_PX=str(summary["grid_error_max_px"]))
            if "hidden_fraction" in summary:  # true ortho: the hidden share, on both files
                tags = {"ORTHORECT_HIDDEN_FRACTION": f"{summary['hidden_fraction']:.6f}"}
                dst.update_tags(**tags)
                if mdst is not None:
                    mdst.update_tags(**tags, ORTHORECT_MASK_VALUES="0 visible, 1 hidden, "
                                     "255 outside the image or without DEM height",
                                     ORTHORECT_OUTPUT=str(final))
        # closed: what GDAL failed to write at the close (the directory, the last blocks: a
        # full disk) raises nothing in rasterio; the files are read back before any rename
        _check_readable(tmp, f"--out {out}", plan.width, plan.height, plan.profile["count"])
        if mtmp is not None:
            _check_readable(mtmp, f"--occlusion-mask {opts.occlusion_mask}", plan.width,
                            plan.height, 1)
        if opts.cog:
            _to_cog(tmp, opts)
            # (the COG driver may turn an alpha band into a mask with a lossy codec: the band
            # count is its own)
            _check_readable(tmp, f"--out {out} (COG)", plan.width, plan.height, None)
    return summary


def _check_readable(path: Path, what: str, width: int, height: int,
                    count: int | None) -> None:
    """``path`` (just closed) opens as a raster of that size and its last block reads back;
    otherwise the write failed (a full disk at the close, seen: "_tiffSeekProc: No space left
    on device", then a file without its directory renamed as complete, exit 0)."""
    try:
        with rasterio.open(path) as ds:
            ok = (ds.width, ds.height) == (width, height) and count in (None, ds.count)
            if ok:
                _, win = list(ds.block_windows(1))[-1]
                ds.read(1, window=win)
    except (rasterio.errors.RasterioError, CPLE_BaseError) as exc:
        raise OrthoError(f"{what}: the file GDAL wrote does not read back ({exc}; a full "
                         "disk?): nothing was written") from None
    if not ok:
        raise OrthoError(f"{what}: the file GDAL wrote is not the output planned "
                         f"({width} x {height} px, {count or 'its'} bands): nothing was "
                         "written")


def _co_text(opts: OrthoOptions) -> str:
    """The user's creation options as they typed them (``--co K=V ...``), for messages."""
    return " ".join(f"--co {k}={v}" for k, v in opts.creation_options.items())


def _gdal_refused(what: str, opts: OrthoOptions, exc: Exception) -> OrthoError:
    """GDAL's refusal to write, as one line, not a traceback: with the user's creation
    options named (a JPEG of 16-bit values ...: a usage error), or, with none, failed work
    (a full disk ...)."""
    co = _co_text(opts)
    cause = exc.__cause__ or exc  # rasterio's 'Write failed' hides GDAL's reason there
    kind = OptionError if co else OrthoError
    return kind(f"{what}: GDAL cannot write the output"
                f"{' with ' + co if co else ''}: {cause}")


def _written(write: cf.Future, out: Path, opts: OrthoOptions) -> None:
    """Wait for one tile's write; GDAL's refusal is an :class:`OptionError`."""
    try:
        write.result()
    except (rasterio.errors.RasterioError, CPLE_BaseError) as exc:
        raise _gdal_refused(f"--out {out}", opts, exc) from None


def _create(tmp: Path, out: Path, plan: OutputPlan, opts: OrthoOptions):
    """The output dataset opened for writing; GDAL's refusal of a creation option is an error
    naming the option and the user's path (before any tile is computed)."""
    try:
        with gdal_warnings(f"--out {out}"):
            _probe(plan, out, opts)
            return rasterio.open(tmp, "w", **plan.profile)
    except (rasterio.errors.RasterioError, CPLE_BaseError, ValueError) as exc:
        co = _co_text(opts)
        raise OptionError(f"--out {out}: GDAL cannot create it with these options"
                         f"{' (' + co + ')' if co else ''}: {exc.__cause__ or exc}") from None


def _probe(plan: OutputPlan, out: Path, opts: OrthoOptions) -> None:
    """Write one 16 x 16 block of the output's profile in memory and read it back: GDAL
    reports a codec's refusal (``--co COMPRESS=JPEG`` of 16-bit values ...) when it flushes a
    block, and when that is at the file's close rasterio raises nothing: the output was
    renamed as complete holding no pixel (tiles smaller than the GTiff blocks)."""
    from rasterio.io import MemoryFile

    prof = {**plan.profile, "width": 16, "height": 16, "blockxsize": 16, "blockysize": 16,
            "BIGTIFF": "NO"}
    block = np.full((prof["count"], 16, 16), 100, dtype=prof["dtype"])
    with MemoryFile(filename=out.name) as mem:  # GDAL names it in its messages
        with mem.open(**prof) as dst:
            dst.write(block)
        with mem.open() as src:
            back = src.read()
    if not np.any(back):
        co = _co_text(opts)
        raise OptionError(f"--out {out}: GDAL wrote no pixel with these options"
                          f"{' (' + co + ')' if co else ''}: its codec refused the "
                          f"{prof['count']} band(s) of {prof['dtype']} (JPEG and WEBP take Byte)")


def _describe(dst, plan: OutputPlan) -> None:
    """The image's colour interpretation and band descriptions on the output's bands."""
    from rasterio.enums import ColorInterp

    if plan.colorinterp:
        dst.colorinterp = [ColorInterp[c] for c in plan.colorinterp]
    for i, d in enumerate(plan.descriptions or [], start=1):
        if d:
            dst.set_band_description(i, d)
    if plan.colormap:  # a paletted image's colour table (io/image.py)
        dst.write_colormap(1, plan.colormap)


def cog_options(opts: OrthoOptions) -> dict:
    """The COG driver's creation options: ``--co`` items, ``BLOCKSIZE`` 512 (GDAL's default),
    or ``--tile`` when smaller (a multiple of 16 px: checked by the options' rules), unless
    ``--co BLOCKSIZE`` is given."""
    co = dict(opts.creation_options.items())
    co.setdefault("BLOCKSIZE", str(min(opts.tile, COG_BLOCK)))
    return co


def _summary(reports: list[TileReport], opts: OrthoOptions, meta: dict) -> dict:
    """The grid error over all tiles and the provenance: the file's ORTHORECT tag."""
    errs = [r.err_max_px for r in reports if r.err_max_px is not None]
    rms = [r.err_rms_px for r in reports if r.err_rms_px is not None]
    from .occlusion import summary as occlusion_summary

    return {
        "mode": opts.mode, "resampling": opts.resampling, "occlusion": opts.occlusion,
        **occlusion_summary(reports),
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
        with gdal_warnings("--cog"):
            rio_copy(tmp, cog_tmp, driver="COG", **cog_options(opts))
        os.replace(cog_tmp, tmp)
    except (rasterio.errors.RasterioError, CPLE_BaseError) as exc:
        raise _gdal_refused("--cog", opts, exc) from None
    finally:
        if cog_tmp.exists():
            cog_tmp.unlink()
