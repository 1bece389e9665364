"""Open the :class:`~orthorect.geomodel.GeoModel` a job names: a scene model file or an RPC.

The one place where a path becomes a model; everything above (the ortho pipeline, ``locate``,
``info``, ``refine``, ``batch``) takes the model.
"""

from __future__ import annotations

import os

from .errors import OrthorectError
from .geomodel import GeoModel
from .io.image import ImageInfo
from .rpc.read import read_rpc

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
    if model is not None:  # (ERFA and the scene reader load only for a scene model)
        from .model.sensor import SensorModel
        from .scene import load

        return SensorModel(load(model))
    if str(rpc) == RPC_IN_IMAGE:
        if image is None:
            raise OrthorectError("the RPC of the image was asked for, but no image was given")
        rpc = image
    return read_rpc(rpc)


def image_offset(image: str | os.PathLike) -> tuple[int, int] | None:
    """The offset (line, sample) in its sensor image that a crop's geotransform states
    (:attr:`~orthorect.io.image.ImageInfo.offset`); None when the image says nothing of the
    kind, or cannot be read (the pipeline names the unreadable image)."""
    from .io.image import ImageError, read_image_info

    try:
        return read_image_info(image).offset
    except ImageError:
        return None


def model_for_image(model: GeoModel, image: str | os.PathLike, from_image: bool,
                    offset: tuple[int, int] | None = None, say=None,
                    info: ImageInfo | None = None) -> GeoModel:
    """``model`` for the pixels of ``image``: a crop's offset applied when the model comes from
    outside the image (``from_image`` False: a scene file, an RPC file of the full product).

    ``offset``: (line, sample) to use instead of the image's own (``(0, 0)`` disables it).
    ``say``: where the offset read from the image is reported (once, a line).
    ``info``: the image's :class:`~orthorect.io.image.ImageInfo`, read once by the caller
    (default: read here when needed).
    """
    if offset is None and not from_image:
        if info is None:
            offset = image_offset(image)
        else:
            offset = info.offset
        if offset is not None and say is not None:
            say(f"{image}: its geotransform is a pure translation without CRS, read as its "
                f"offset in the sensor image: line {offset[0]}, sample {offset[1]} "
                "(--image-offset 0 0 to ignore it)")
    if not offset or offset == (0, 0):
        return model
    if info is None:
        from .io.image import read_image_info

        info = read_image_info(image)
    return model.crop(offset[0], offset[1], info.height, info.width)
