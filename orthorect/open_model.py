"""Open the :class:`~orthorect.geomodel.GeoModel` a job names: a scene model file or an RPC.

The one place where a path becomes a model; everything above (the ortho pipeline, ``locate``,
``info``, ``refine``, ``batch``) takes the model.
"""

from __future__ import annotations

import os

from .errors import OrthorectError
from .geomodel import GeoModel
from .model.sensor import SensorModel
from .rpc.read import read_rpc
from .scene import load

#: the ``rpc`` value that means "the RPC inside the image itself"
RPC_IN_IMAGE = "@image"


def open_model(model: str | os.PathLike | GeoModel | None = None,
               rpc: str | os.PathLike | GeoModel | None = None,
               image: str | os.PathLike | None = None) -> GeoModel:
    """The model of exactly one of ``model`` (an orthorect-scene/1 JSON) and ``rpc`` (an RPC
    file: .RPB, _RPC.TXT, DIMAP/DG XML, .geom, a raster with RPC metadata, or
    :data:`RPC_IN_IMAGE` for the RPC of ``image``). A model object passes through."""
    if (model is None) == (rpc is None):
        raise OrthorectError("give exactly one of a scene model and an RPC")
    given = model if model is not None else rpc
    if isinstance(given, GeoModel):
        return given
    if model is not None:
        return SensorModel(load(model))
    if str(rpc) == RPC_IN_IMAGE:
        if image is None:
            raise OrthorectError("the RPC of the image was asked for, but no image was given")
        rpc = image
    return read_rpc(rpc)


def image_offset(image: str | os.PathLike) -> tuple[int, int] | None:
    """The offset (line, sample) in its sensor image that a crop's geotransform states: a pure
    integer translation without a CRS (what ``gdal_translate -srcwin`` of a raw image, OTB
    and shareloc write and read); None when the image says nothing of the kind."""
    import warnings

    import rasterio
    import rasterio.errors

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
            with rasterio.open(image) as ds:
                t, crs, gcps = ds.transform, ds.crs, ds.gcps[0]
    except rasterio.errors.RasterioIOError:
        return None  # the pipeline names the unreadable image
    if crs is not None or gcps or (t.a, t.b, t.d, t.e) != (1.0, 0.0, 0.0, 1.0):
        return None
    if (t.c, t.f) == (0.0, 0.0) or t.c != int(t.c) or t.f != int(t.f) or t.c < 0 or t.f < 0:
        return None
    return int(t.f), int(t.c)


def model_for_image(model: GeoModel, image: str | os.PathLike, from_image: bool,
                    offset: tuple[int, int] | None = None, say=None) -> GeoModel:
    """``model`` for the pixels of ``image``: a crop's offset applied when the model comes from
    outside the image (``from_image`` False: a scene file, an RPC file of the full product).

    ``offset``: (line, sample) to use instead of the image's own (``(0, 0)`` disables it).
    ``say``: where the offset read from the image is reported (once, a line).
    """
    import rasterio

    if offset is None and not from_image:
        offset = image_offset(image)
        if offset is not None and say is not None:
            say(f"{image}: its geotransform is a pure translation without CRS, read as its "
                f"offset in the sensor image: line {offset[0]}, sample {offset[1]} "
                "(--image-offset 0 0 to ignore it)")
    if not offset or offset == (0, 0):
        return model
    with rasterio.open(image) as ds:
        return model.crop(offset[0], offset[1], ds.height, ds.width)
