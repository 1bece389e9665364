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
