"""Planning an output: its grid (CRS, resolution, bounds from the model's footprint) and what
the one writer of the file needs (:class:`OutputPlan`)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pyproj import Transformer

from ..dem import Dem
from ..engine.grids import LONLAT, OutputGrid, default_resolution, parse_crs
from ..geomodel import GeoModel, border_points
from .options import OptionError, OrthoOptions


def flat_dem(model: GeoModel, height: float, geoid: str | None = None, margin: float = 0.1
             ) -> Dem:
    """A constant-height surface under the whole image (its footprint at that height, widened
    by ``margin`` of its size on each side). With a ``geoid`` grid the height is orthometric:
    the undulation at the image centre is added (it varies by centimetres across a scene)."""
    if geoid is not None:
        from ..dem import Grid

        c = np.array([(model.lines - 1) / 2]), np.array([(model.samples - 1) / 2])
        lon, lat, _ = model.to_ground(*c, np.array([float(height)]))
        height = float(height) + float(Grid.open(geoid).sample(lon, lat)[0])
    ll, ss = border_points(model.lines, model.samples)
    lon, lat, _ = model.to_ground(ll, ss, np.full(ll.size, float(height)))
    if not np.all(np.isfinite(lon) & np.isfinite(lat)):
        raise OptionError(f"--height {height:g}: the image's border does not reach that "
                          "height (lines of sight that miss the Earth)")
    w, e, s_, n = lon.min(), lon.max(), lat.min(), lat.max()
    pw, ph = (e - w) * margin + 1e-4, (n - s_) * margin + 1e-4
    return Dem.flat(float(height), (w - pw, s_ - ph, e + pw, n + ph))


def plan_output(model: GeoModel, dem: Dem, opts: OrthoOptions) -> OutputGrid:
    """Output grid: CRS (utm by default), resolution (the GSD rounded), bounds (the image
    footprint on the DEM). The options are held to their rules first
    (:meth:`OrthoOptions.validate`); the rules that need the scene are here."""
    opts.validate()
    lon, lat = model.footprint(dem)
    crs = parse_crs(opts.crs, float(np.mean(lon)), float(np.mean(lat)))
    res_y = None if opts.res_y is None else float(opts.res_y)
    if res_y is not None and opts.res is None:
        raise OptionError(f"res-y {res_y:g}: give the pixels' width too (--tr XRES YRES, or "
                          "res with res-y)")
    if opts.res is not None:
        res = float(opts.res)
    else:
        gx, gy = model.gsd(dem.median_height)
        res = default_resolution(gx, gy)
        if crs.is_geographic:
            res = res / 111320.0
    if crs.is_geocentric:
        raise OptionError(f"--crs {opts.crs}: a geocentric CRS ({crs.name}) has no map plane; "
                         "give a projected or geographic CRS")
    x, y = Transformer.from_crs(LONLAT, crs, always_xy=True).transform(lon, lat)
    scene = (float(np.min(x)), float(np.min(y)), float(np.max(x)), float(np.max(y)))
    if not np.all(np.isfinite(scene)):
        raise OptionError(f"--crs {opts.crs}: the scene's footprint has no coordinates in it")
    bounds = scene
    if opts.bounds is not None:
        bounds = opts.bounds
        w, s, e, n = bounds
        if w >= scene[2] or e <= scene[0] or s >= scene[3] or n <= scene[1]:
            name = "--bounds" if opts.tap else "--te"  # as the user gave them (tap: snapped)
            raise OptionError(f"{name} {w:g} {s:g} {e:g} {n:g}: outside the scene, whose "
                             f"footprint spans x {scene[0]:.1f}..{scene[2]:.1f}, y "
                             f"{scene[1]:.1f}..{scene[3]:.1f} in {crs.to_string()}")
    check_output_size(bounds, res, opts, res_y)
    if opts.bounds is not None and not opts.tap:
        return exact_grid(crs, bounds, res, res_y)
    return OutputGrid.from_bounds(crs, bounds, res, res_y)


def exact_grid(crs, bounds, res: float, res_y: float | None = None) -> OutputGrid:
    """The grid whose first pixel's corner is exactly ``(west, north)``, ``round(size / res)``
    pixels across and ``round(size / res_y)`` down (``res_y`` None: ``res``): ``gdalwarp -te W
    S E N -tr XRES YRES`` without ``-tap`` (its ``(int)((E - W) / RES + 0.5)``); bounds a
    multiple of the resolution apart are met exactly."""
    w, s, e, n = bounds
    ry = res if res_y is None else res_y
    width = max(1, int((e - w) / res + 0.5))
    height = max(1, int((n - s) / ry + 0.5))
    return OutputGrid(crs, float(w), float(n), float(res), width, height,
                      None if res_y is None else float(res_y))


def check_output_size(bounds, res: float, opts: OrthoOptions,
                      res_y: float | None = None) -> None:
    """Refuse an output larger than ``opts.max_output_mpx`` before any work (``--res 1e-300``
    would otherwise grow without bound)."""
    w, s, e, n = bounds
    mpx = ((e - w) / res) * ((n - s) / (res if res_y is None else res_y)) / 1e6
    if not (np.isfinite(mpx) and mpx <= opts.max_output_mpx):
        raise OptionError(f"--res {res:g}: the output would be {mpx:.3g} Mpx, more than "
                          f"--max-output-mpx {opts.max_output_mpx:g}; give a coarser --res, "
                          "smaller --bounds or raise the limit")

#: GDAL's COG creation options that its GTiff driver does not know (GDAL 3.6 and 3.10):
#: not given to the temporary GeoTIFF of ``--cog`` (GTiff warned "does not support").
COG_ONLY = frozenset({
    "ADD_ALPHA", "ALIGNED_LEVELS", "BLOCKSIZE", "EXTENT", "LEVEL", "OVERVIEWS",
    "OVERVIEW_COMPRESS", "OVERVIEW_COUNT", "OVERVIEW_PREDICTOR", "OVERVIEW_QUALITY",
    "OVERVIEW_RESAMPLING", "QUALITY", "RES", "RESAMPLING", "STATISTICS", "TARGET_SRS",
    "TILING_SCHEME", "WARP_RESAMPLING", "ZOOM_LEVEL", "ZOOM_LEVEL_STRATEGY"})

#: the options of a GTiff codec (its choice, levels, quality, error bound)
CODEC_KEYS = frozenset({"COMPRESS", "JPEG_QUALITY", "JPEGTABLESMODE", "WEBP_LEVEL",
                        "WEBP_LOSSLESS", "MAX_Z_ERROR", "MAX_Z_ERROR_OVERVIEW", "JXL_LOSSLESS",
                        "JXL_EFFORT", "JXL_DISTANCE", "JXL_ALPHA_DISTANCE", "ZLEVEL",
                        "ZSTD_LEVEL", "LZMA_PRESET", "PREDICTOR"})


def lossy(co: dict) -> bool:
    """Whether creation options ``co`` (upper-case keys) compress with loss: JPEG, WEBP
    (unless ``WEBP_LOSSLESS``), JXL with ``JXL_LOSSLESS=NO``, LERC with ``MAX_Z_ERROR`` > 0."""
    c = str(co.get("COMPRESS", "")).upper()
    if c in ("JPEG", "WEBP"):
        return not (c == "WEBP" and str(co.get("WEBP_LOSSLESS", "")).upper() in
                    ("YES", "TRUE", "ON", "1"))
    if c == "JXL":
        return str(co.get("JXL_LOSSLESS", "YES")).upper() in ("NO", "FALSE", "OFF", "0")
    if c.startswith("LERC"):
        try:
            return float(co.get("MAX_Z_ERROR", 0)) > 0
        except ValueError:
            return False
    return False


@dataclass
class OutputPlan:
    """What the writer of an output needs (picklable: it travels from a worker to the writer)."""

    profile: dict
    tiles: list[tuple[int, int, int, int]]
    crs: str
    res: float
    width: int
    height: int
    bounds: list[float]
    meta: dict  # model, dem, device: the file's ORTHORECT tag
    # the output bands' colour interpretations (rasterio ColorInterp names) and descriptions,
    # from the image (:mod:`.bands`); None: GDAL's defaults
    colorinterp: list[str] | None = None
    descriptions: list[str | None] | None = None
    res_y: float | None = None  # the pixels' height when not res (rectangular pixels)
    colormap: dict | None = None  # band 1's colour table (a paletted image's)

    @classmethod
    def build(cls, grid: OutputGrid, opts: OrthoOptions, bands: int, dtype: str,
              nodata: float | None, meta: dict, colorinterp: list[str] | None = None,
              descriptions: list[str | None] | None = None) -> OutputPlan:
        """The GeoTIFF profile (tiled 512, BigTIFF if needed, then ``--co``) and the tiles.
        ``nodata`` None: no nodata (an alpha band says what is valid); ``colorinterp``
        starting red, green, blue: a TIFF of photometric RGB; ending alpha: ``ALPHA``."""
        profile = {
            "driver": "GTiff", "width": grid.width, "height": grid.height,
            "count": bands, "dtype": dtype, "crs": grid.crs.to_wkt(),
            "transform": grid.transform, "nodata": nodata, "tiled": True,
            "blockxsize": 512, "blockysize": 512, "BIGTIFF": "IF_SAFER",
        }
        if colorinterp and colorinterp[:3] == ["red", "green", "blue"]:
            profile["photometric"] = "RGB"
        if colorinterp and colorinterp[-1] == "alpha":  # the TIFF's ExtraSamples say alpha
            profile["alpha"] = "NON-PREMULTIPLIED"  # GDAL's name of unassociated alpha
        # with --cog this GTiff is the COG driver's input: the COG's own options are its alone
        co = {k: v for k, v in opts.creation_options.items()
              if not (opts.cog and k.upper() in COG_ONLY)}
        if opts.cog and lossy(co):  # decoded by the COG driver, which compresses again: a
            # lossy codec here compressed the pixels twice and blurred the alpha band's edges
            # before the COG driver made its mask of them
            co = {k: v for k, v in co.items() if k.upper() not in CODEC_KEYS}
            co["COMPRESS"] = "DEFLATE"
        profile.update({k.lower() if k.lower() in ("compress", "tiled") else k: v
                        for k, v in co.items()})
        return cls(profile=profile, tiles=grid.tiles(opts.tile), crs=grid.crs.to_string(),
                   res=grid.res, width=grid.width, height=grid.height,
                   bounds=[grid.west, grid.north - grid.height * grid.yres,
                           grid.west + grid.width * grid.res, grid.north], res_y=grid.res_y,
                   meta=meta, colorinterp=colorinterp, descriptions=descriptions)


def abs_path(path: str) -> str:
    """A file path as the output's tag records it: absolute, so that ``ortho`` run from any
    folder and ``batch`` (absolute paths) write the same bytes."""
    return str(Path(path).resolve()) if path and os.path.exists(path) else path
