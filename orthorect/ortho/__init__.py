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
output file.
"""

from __future__ import annotations

import os
import time

from ..dem import Dem
from ..geomodel import GeoModel
from ..io.outputs import check_outputs
from .options import OrthoError, OrthoOptions, parse_creation_options
from .plan import OutputPlan, plan_output
from .prepared_scene import DEVICE_LOCK, PreparedScene, forget_prepared, prepared
from .tiles import TileReport
from .writer import write_output

__all__ = ["DEVICE_LOCK", "OrthoError", "OrthoOptions", "OutputPlan", "PreparedScene",
           "TileReport", "forget_prepared", "orthorectify", "parse_creation_options",
           "plan_output", "prepared", "write_output"]


def orthorectify(image: str | os.PathLike, model: GeoModel, dem: str | os.PathLike | Dem,
                 out: str | os.PathLike, opts: OrthoOptions | None = None,
                 geoid: str | None = None, progress=None) -> dict:
    """Orthorectify ``image`` through ``model`` onto ``dem`` into the GeoTIFF ``out``.

    Returns a report: output grid, timings, throughput, grid error per tile and overall.
    """
    opts = opts or OrthoOptions()
    t_start = time.perf_counter()
    # no input is ever overwritten, whoever calls (an existing output is replaced: the command
    # line asks --overwrite for that)
    check_outputs({"output": out}, {"image": image, "model": model.name, "geoid": geoid,
                                    "DEM": dem.source if isinstance(dem, Dem) else dem},
                  overwrite=True)
    with DEVICE_LOCK:
        ps = PreparedScene(image, model, dem, opts, geoid)
        try:
            return write_output(ps.plan, out, opts, ps.compute(ps.plan.tiles, progress), t_start)
        finally:  # after the writer is done: the reader's dataset closes in its own thread
            ps.close()
