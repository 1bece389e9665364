"""Host of ``kernels/fused.cl``: grid mode's tile pass in one launch.

Per output pixel the DEM height, the source (line, sample) from the tile's 3-D inverse grid, the
resampling of the source window read in the image's own type and the conversion to the output
type, in one work-item (``fused_grid_<dtype>``). It computes what ``ortho_grid_fused``
(:meth:`TileKernels.grid_buffer`), ``resample`` (:func:`resample_coords`) and ``to_<int>`` compute
one after the other, its interpolations evaluated along rows (a + ax * b per cell, four pixels
at a time in double4 where a run lies in one cell), so the same values to rounding
(``tests/test_speed.py`` holds them to the three kernels, and to the numpy twins
:func:`orthorect.engine.reference_ortho.ortho_grid`, :func:`orthorect.engine.reference.resample`
and :func:`orthorect.engine.resample.to_dtype`).

What it saves (measured on the 54 Mpx RPC job of ``bench/vs_gdal.py``, 2 cores, PoCL): the
16 bytes of coordinates per pixel written and read back, the host's float32 copy of each
source window, two launches per tile; the row form, the double4 lanes and the early outs
(pixels and runs outside the image): 15.2 -> 5.5 CPU ms per 512 x 512 uint16 bilinear tile
with source nodata (nearest 10.5 -> 7.1, bicubic 18.5 -> 14.3; bench/README.md).
"""

from __future__ import annotations

import numpy as np

from .launch import const_buffer, launch, read_back, work_buffer
from .resample import check_nodata

# image (= output) types the fused pass reads and writes; the others take the three kernels
FUSED_TYPES = {"uint8": "fused_grid_uint8", "uint16": "fused_grid_uint16",
               "int16": "fused_grid_int16", "float32": "fused_grid_float32"}


def fused_supported(dtype: str) -> bool:
    """Whether images (and outputs) of ``dtype`` can take the fused pass."""
    return str(dtype) in FUSED_TYPES


FUSED_RUN = 16  # pixels per work-item along a row (FUSED_RUN in fused.cl)


def fused_runs(height: int, width: int) -> int:
    """Work-items of the fused pass over a ``height`` x ``width`` tile: one per run of
    :data:`FUSED_RUN` pixels of a row."""
    return height * -(-width // FUSED_RUN)


def grid_resample(kern, cg, height: int, width: int, nodes: np.ndarray, gstep: float,
                  h0: float, dh: float, src: np.ndarray, row0: int, col0: int,
                  img_lines: int, img_samples: int, method: int, src_nodata: float | None,
                  dst_nodata: float, queue=None, wait: bool = True):
    """The resampled tile, ``(bands, height * width)`` in ``src``'s dtype (one of
    :data:`FUSED_TYPES`), from the grid ``nodes`` (K, gy, gx, 2) of levels ``h0 + k dh``.

    ``kern``: the scene's :class:`~orthorect.engine.tile.TileKernels` (DEM on the device),
    ``cg``: the tile's coarse grids; ``src``: the source window ``(bands, rows, cols)`` whose
    first pixel is image pixel ``(row0, col0)``; ``method``: a code of
    :data:`~orthorect.engine.resample.METHODS`. Integer outputs follow
    :func:`~orthorect.engine.resample.to_dtype` (``dst_nodata`` an integer of the type).

    ``queue``: where to run (default the engine's); ``wait=False``: return at once an
    :class:`~orthorect.engine.launch.InFlight` whose ``result()`` waits (the host prepares the
    next tile meanwhile)."""
    dt = np.dtype(src.dtype)
    name = FUSED_TYPES.get(dt.name)
    if name is None:
        raise ValueError(f"the fused pass reads {sorted(FUSED_TYPES)}, not {dt}")
    if dt.kind in "iu":
        check_nodata(dt, dst_nodata)
    src = np.ascontiguousarray(src)
    bands, rows, cols = src.shape
    n = height * width
    eng = kern.eng
    out = work_buffer(eng, bands * n * dt.itemsize)
    has_nd = src_nodata is not None
    queue = queue or eng.queue
    launch(eng, name, fused_runs(height, width), out, np.int32(width), np.int32(height),
           *kern.ground_args(cg),
           *kern.grid_args(nodes, gstep, h0, dh), const_buffer(eng, src, dt), np.int32(bands),
           np.int32(rows), np.int32(cols), np.int32(row0), np.int32(col0),
           np.int32(img_lines), np.int32(img_samples), np.int32(method),
           np.float32(src_nodata if has_nd else 0.0), np.int32(has_nd),
           np.float32(dst_nodata), np.float64(dst_nodata), np.int32(bool(np.any(cg.geoid))),
           queue=queue)
    return read_back(eng, out, (bands, n), dt, queue=queue, wait=wait)
