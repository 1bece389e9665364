"""A STAC Item for an ortho (SpatioTemporal Asset Catalog 1.x, written by pystac): what a
catalogue or a STAC-reading pipeline needs to find and open the GeoTIFF without opening it.

- ``geometry``: the outline of the valid pixels in WGS84 (the GeoTIFF's dataset mask -- its
  nodata or alpha, as GDAL reads it -- reduced by blocks of at most :data:`FOOTPRINT_PX` px a
  side, a block valid when any pixel of it is, traced by ``rasterio.features.shapes`` and
  transformed by ``rasterio.warp.transform_geom``: it contains every valid pixel and exceeds
  them by less than one block); ``bbox`` is the geometry's;
- ``datetime``: the scene's middle line (rigorous models: the epoch plus its time), with
  ``start_datetime`` / ``end_datetime`` the first and last lines; a model without time (an
  RPC) takes ``--datetime`` or the image's GDAL metadata (``ACQUISITIONDATETIME``,
  ``TIFFTAG_DATETIME``), and else the processing time, said in the Item and in a warning;
- the projection extension (``proj:code`` or ``proj:wkt2``, ``proj:shape``,
  ``proj:transform``, ``proj:bbox``); the asset: the GeoTIFF, relative to the Item's folder,
  roles ``data``; the processing extension (software and versions, lineage) and the run's
  provenance and measured accuracy under ``orthorect:`` (model kind and file, DEM, geoid,
  mode, resampling, grid error max / RMS in px, a refinement's check RMSE when given).
"""

from __future__ import annotations

import datetime as dt
import logging
import math
import os
from pathlib import Path

log = logging.getLogger("orthorect.stac")

#: the largest side (blocks) of the reduced mask traced into the footprint
FOOTPRINT_PX = 256
PROCESSING_EXT = "https://stac-extensions.github.io/processing/v1.2.0/schema.json"


def valid_footprint(path: str | os.PathLike, max_px: int = FOOTPRINT_PX) -> dict | None:
    """The outline of the valid pixels of a raster in WGS84 (a GeoJSON Polygon or
    MultiPolygon), None when no pixel is valid (see the module docstring)."""
    import numpy as np
    import rasterio
    from rasterio.features import shapes
    from rasterio.transform import Affine
    from rasterio.warp import transform_geom
    from rasterio.windows import Window

    with rasterio.open(path) as ds:
        f = max(1, math.ceil(max(ds.width, ds.height) / max_px))
        hb, wb = math.ceil(ds.height / f), math.ceil(ds.width / f)
        small = np.zeros((hb, wb), dtype=np.uint8)
        for i in range(hb):  # one strip of f rows at a time: memory of f rows
            r0 = i * f
            m = ds.dataset_mask(window=Window(0, r0, ds.width, min(f, ds.height - r0))) > 0
            pad = np.zeros((f, wb * f), dtype=bool)
            pad[:m.shape[0], :m.shape[1]] = m
            small[i] = pad.reshape(f, wb, f).any(axis=(0, 2))
        t = ds.transform @ Affine.scale(f, f)
        crs = ds.crs
        polys = [g for g, v in shapes(small, mask=small > 0, transform=t, connectivity=8)
                 if v > 0]
    if not polys:
        return None
    if len(polys) == 1:
        geom = {"type": "Polygon", "coordinates": polys[0]["coordinates"]}
    else:
        geom = {"type": "MultiPolygon", "coordinates": [p["coordinates"] for p in polys]}
    out = transform_geom(crs, "EPSG:4326", geom, precision=9)
    return {"type": out["type"], "coordinates": _lists(out["coordinates"])}


def _lists(c):
    return [_lists(x) for x in c] if isinstance(c, list | tuple) and c and isinstance(
        c[0], list | tuple) else list(c)


def _bbox(geom: dict) -> list[float]:
    pts = []

    def walk(c):
        if c and isinstance(c[0], int | float):
            pts.append(c)
        else:
            for x in c:
                walk(x)

    walk(geom["coordinates"])
    lon, lat = [p[0] for p in pts], [p[1] for p in pts]
    return [min(lon), min(lat), max(lon), max(lat)]


def parse_time(text: str) -> dt.datetime | None:
    """An ISO-8601 time (``Z`` or an offset; UTC when none) or GDAL's ``YYYY:MM:DD HH:MM:SS``;
    None when it is neither."""
    try:
        t = dt.datetime.fromisoformat(str(text).strip().replace("Z", "+00:00"))
    except ValueError:
        try:  # GDAL's TIFFTAG_DATETIME: "YYYY:MM:DD HH:MM:SS"
            t = dt.datetime.strptime(str(text).strip(), "%Y:%m:%d %H:%M:%S")
        except ValueError:
            return None
    return t if t.tzinfo else t.replace(tzinfo=dt.UTC)


def scene_times(model, image: str | None = None, given: str | None = None,
                image_tags: dict | None = None
                ) -> tuple[dt.datetime, dt.datetime | None, dt.datetime | None, str]:
    """``(datetime, start, end, source)`` of the scene (see the module docstring); ``source``
    names where the time came from. ``image_tags``: the image's default and ``IMAGERY``
    metadata when already read (:attr:`orthorect.io.image.ImageInfo.tags`), else read from
    ``image``."""
    if given:
        t = parse_time(given)
        if t is None:
            from .errors import UsageError

            raise UsageError(f"--datetime {given!r}: not an ISO-8601 time")
        return t, None, None, "--datetime"
    d = model.describe()
    epoch = parse_time(d["epoch"]) if d.get("epoch") else None
    if epoch is not None and d.get("time_first_line") is not None:
        a = epoch + dt.timedelta(seconds=float(d["time_first_line"]))
        b = epoch + dt.timedelta(seconds=float(d["time_last_line"]))
        a, b = min(a, b), max(a, b)
        return a + (b - a) / 2, a, b, "model"
    if image_tags is None and image:
        from .io.image import read_image_info

        image_tags = read_image_info(image).tags
    if image_tags:
        for key in ("ACQUISITIONDATETIME", "TIFFTAG_DATETIME"):
            t = parse_time(image_tags[key]) if image_tags.get(key) else None
            if t is not None:
                return t, None, None, f"image {key}"
    now = dt.datetime.now(dt.UTC)
    log.warning("--stac: the model gives no acquisition time (an RPC): the Item's datetime "
                "is the processing time; give --datetime")
    return now, None, None, "processing time (none known)"


def refine_accuracy(path: str | os.PathLike) -> dict:
    """The measured accuracy of a refinement, from the JSON report ``orthorect refine
    --report`` wrote: its method and its check points after refinement (count, planimetric
    RMSE in m, image RMSE in px), as the Item's ``orthorect:`` fields. A file that is not such
    a report is a usage error naming it."""
    import json

    from .errors import UsageError

    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
        check = doc["after"]["check"]
        out = {"refine_method": str(doc["method"]), "check_points": int(check.get("n", 0))}
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError, AttributeError
            ) as exc:
        raise UsageError(f"--refine-report {path}: not the JSON report of orthorect refine "
                         f"({type(exc).__name__}: {exc})") from None
    if out["check_points"]:
        out["check_planimetric_rmse_m"] = check.get("planimetric_rmse_m")
        out["check_image_rmse_px"] = check.get("image_rmse_px")
    return out


def ortho_item(out: str | os.PathLike, report: dict, model, item_path: str | os.PathLike,
               image: str | None = None, geoid: str | None = None, when: str | None = None,
               accuracy: dict | None = None, image_tags: dict | None = None):
    """The :class:`pystac.Item` of the ortho ``out`` that ``orthorectify`` reported in
    ``report``, to be written at ``item_path`` (the asset's href is relative to it);
    ``image_tags`` as :func:`scene_times` takes them."""
    import pystac
    import rasterio
    from pystac.extensions.projection import ProjectionExtension

    from .versions import versions

    geom = valid_footprint(out)
    with rasterio.open(out) as ds:
        crs, transform, shape = ds.crs, ds.transform, [ds.height, ds.width]
        bounds, count, dtype = list(ds.bounds), ds.count, ds.dtypes[0]
    if geom is None:
        from .errors import OrthoError

        raise OrthoError(f"--stac: {out} has no valid pixel, no footprint to describe")
    t, start, end, source = scene_times(model, image, when, image_tags)
    props: dict = {"orthorect:datetime_source": source}
    if start is not None:
        props.update(start_datetime=pystac.utils.datetime_to_str(start),
                     end_datetime=pystac.utils.datetime_to_str(end))
    stem = Path(out).stem
    item = pystac.Item(id=stem, geometry=geom, bbox=_bbox(geom), datetime=t, properties=props)
    proj = ProjectionExtension.ext(item, add_if_missing=True)
    auth = crs.to_authority()
    proj.apply(code=f"{auth[0]}:{auth[1]}" if auth else None,
               wkt2=None if auth else crs.to_wkt(), shape=shape,
               transform=list(transform)[:6], bbox=bounds)
    if crs.is_projected and crs.linear_units in ("metre", "meter"):
        item.common_metadata.gsd = float(report["res"])
    v = versions()
    item.stac_extensions.append(PROCESSING_EXT)
    item.properties.update({
        "processing:software": {"orthorect": v["orthorect"], "GDAL": v["gdal"],
                                "PROJ": v["proj"], "pyopencl": v["pyopencl"]},
        "processing:lineage": (
            f"Orthorectified by orthorect from {image or 'the image'} with a "
            f"{model.kind} model ({report.get('model')}) onto the DEM {report.get('dem')}"
            + (f" (orthometric, geoid {geoid})" if geoid else "")
            + f": {report.get('mode')} inverse, {report.get('resampling')} resampling, on "
              f"{report.get('device')}"),
        "processing:datetime": pystac.utils.datetime_to_str(dt.datetime.now(dt.UTC)),
        "orthorect:model_kind": model.kind, "orthorect:model": report.get("model"),
        "orthorect:dem": report.get("dem"), "orthorect:geoid": geoid,
        "orthorect:mode": report.get("mode"), "orthorect:resampling": report.get("resampling"),
        "orthorect:grid_error_max_px": report.get("grid_error_max_px"),
        "orthorect:grid_error_rms_px": report.get("grid_error_rms_px"),
        "orthorect:tolerance_px": report.get("tolerance_px"),
    })
    for k, val in (accuracy or {}).items():
        item.properties[f"orthorect:{k}"] = val
    href = os.path.relpath(Path(out).resolve(), Path(item_path).resolve().parent)
    with rasterio.open(out) as ds:
        cog = ds.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") == "COG"
    item.add_asset("data", pystac.Asset(
        href=href, media_type=pystac.MediaType.COG if cog else pystac.MediaType.GEOTIFF,
        roles=["data"], title=f"orthoimage, {count} band(s) {dtype}"))
    return item


def write_item(item, path: str | os.PathLike) -> None:
    """The Item as JSON at ``path``, whole or not at all (its hrefs as built: relative)."""
    import json

    from .io.raster import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(item.to_dict(include_self_link=False, transform_hrefs=False),
                                  indent=1) + "\n", encoding="utf-8")


def stac_path(out: str | os.PathLike) -> Path:
    """Where ``batch --stac`` writes an ortho's Item: beside it, ``NAME.stac.json``."""
    out = Path(out)
    return out.with_name(out.stem + ".stac.json")


def write_job_item(job: dict, rep: dict, model, image_tags: dict | None = None) -> str:
    """A batch job's Item beside its output (:func:`stac_path`); its path."""
    path = stac_path(job["out"])
    write_item(ortho_item(job["out"], rep, model, path, image=job["image"],
                          geoid=job.get("geoid"), image_tags=image_tags), path)
    return str(path)
