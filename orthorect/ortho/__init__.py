"""The ortho pipeline: plan the output, then per tile ground → inverse location → resample →
write, one writer per file.

Per tile (``--tile`` px square):

1. coarse pyproj grids of lon/lat and DEM cell coordinates (:mod:`orthorect.engine.grids`);
2. lon, lat, DEM height of every output pixel on the device (ground.cl);
3. ``--mode exact``: the model's exact inverse per pixel; ``--mode grid``: the exact inverse
   on a 3-D grid of nodes (x, y, K heights spanning the tile's DEM range) interpolated per
   pixel with its own height, the achieved error measured at sampled pixels of every tile and
   the grid refined until within ``--tolerance`` (:mod:`.tiles`);
4. the source window read in a reader thread while the next tile computes (:mod:`.source`),
   resampled on the device (resample.cl) and written by one writer thread (:mod:`.writer`).
   Memory is bounded by the tile size.

The output is written to a temporary name and renamed at the end: an interrupted run leaves no
output file. The heavy parts (numpy, GDAL, OpenCL) load when first used, so that the command
line starts fast.
"""

from __future__ import annotations

import importlib
import os
import time

from .options import OptionError, OrthoError, OrthoOptions, parse_creation_options

_LAZY = {"OutputPlan": "plan", "plan_output": "plan", "DEVICE_LOCK": "prepared_scene",
         "PreparedScene": "prepared_scene", "forget_prepared": "prepared_scene",
         "prepared": "prepared_scene", "TileReport": "tiles", "write_output": "writer"}

__all__ = ["OptionError", "OrthoError", "OrthoOptions", "orthorectify",
           "parse_creation_options", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def orthorectify(image: str | os.PathLike, model, dem, out: str | os.PathLike,
                 opts: OrthoOptions | None = None, geoid: str | None = None,
                 progress=None, info=None) -> dict:
    """Orthorectify ``image`` through ``model`` (a :class:`~orthorect.geomodel.GeoModel`) onto
    ``dem`` (a path or a :class:`~orthorect.dem.Dem`) into the GeoTIFF ``out``. ``info``: the
    image's :class:`~orthorect.io.image.ImageInfo` if the caller has read it (read once).

    Returns a report: output grid, timings, throughput, grid error per tile and overall.
    """
    from ..dem import Dem
    from ..engine.blas import one_blas_thread
    from ..geomodel import GeoModel
    from ..io.outputs import check_outputs
    from .prepared_scene import DEVICE_LOCK, PreparedScene
    from .writer import write_output

    if not isinstance(model, GeoModel):
        raise TypeError(f"orthorectify takes a model, not {type(model).__name__} {model!r}: "
                        "open a file with orthorect.open_model.open_model")
    opts = opts or OrthoOptions()
    t_start = time.perf_counter()
    # no input is ever overwritten, whoever calls (an existing output is replaced: the command
    # line asks --overwrite for that)
    check_outputs({"output": out, "occlusion mask": opts.occlusion_mask},
                  {"image": image, "model": model.name, "geoid": geoid,
                   "DEM": dem.source if isinstance(dem, Dem) else dem},
                  overwrite=True)
    # (numpy's BLAS on one thread for the whole job: engine/blas.py)
    with DEVICE_LOCK, one_blas_thread():
        ps = PreparedScene(image, model, dem, opts, geoid, info=info)
        try:
            return write_output(ps.plan, out, opts, ps.compute(ps.plan.tiles, progress), t_start)
        finally:  # after the writer is done: the reader's dataset closes in its own thread
            ps.close()
