"""The surface under a scene where the DEM has no height: its holes counted and said, or
filled with ``--dem-fill`` (holes and beyond the DEM's ends), as OTB's ``elev.default`` does."""

from __future__ import annotations

import logging

import numpy as np

from ..dem import Dem
from ..geomodel import GeoModel
from .plan import flat_dem

log = logging.getLogger("orthorect")


def _footprint_bounds(model: GeoModel, height: float) -> tuple[float, float, float, float]:
    """lon/lat bounds of the image's footprint at ``height`` (widened by 10 % each side)."""
    g = flat_dem(model, height).grid
    ny, nx = g.data.shape
    t = g.transform
    return t.c, t.f + t.e * ny, t.c + t.a * nx, t.f


def dem_holes(model: GeoModel, dem: Dem) -> int:
    """DEM cells without a height under the image's footprint (at the DEM's median height)."""
    z = dem.grid.data
    h = dem.median_ellipsoidal
    try:
        r0, r1, c0, c1 = dem.cell_window(_footprint_bounds(model, h))
    except Exception:  # noqa: BLE001 - no footprint at that height: the plan says why
        return 0
    w = z[max(r0, 0):max(r1, 0), max(c0, 0):max(c1, 0)]
    return int(np.count_nonzero(np.isnan(w)))


def prepare_surface(model: GeoModel, dem: Dem, fill: float | None) -> tuple[Dem, dict]:
    """The DEM to use for ``model``'s scene and what was done to it (the report's ``dem_*``
    fields). ``fill`` None: holes under the footprint are counted and said once (their output
    pixels are nodata); a number: the DEM filled with it (m, in the DEM's datum) in its holes
    and beyond its ends over the footprint."""
    if fill is None:
        holes = dem_holes(model, dem)
        if holes:
            log.warning("%s: %d DEM cells without a height under the "
                        "scene; their output pixels are nodata (--dem-fill H fills them)",
                        dem.source, holes)
        return dem, {"dem_holes": holes}
    geoid = dem.median_ellipsoidal - dem.median_height
    out = dem.filled(float(fill), _footprint_bounds(model, float(fill) + geoid))
    if out.filled_cells or out.added_cells:
        log.warning("--dem-fill %g: %d DEM holes and %d cells beyond its ends "
                    "given that height", fill, out.filled_cells, out.added_cells)
    return out, {"dem_fill": float(fill), "dem_filled_cells": out.filled_cells,
                 "dem_added_cells": out.added_cells}
