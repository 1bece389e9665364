"""The device twin of each model kind: what the tile pipeline needs of a model on the device.

A twin offers ``nodes(lon, lat, h)`` (exact image coordinates of ground points, on the host's
side of the pipeline: the grid nodes), ``exact_kernel`` and ``args()`` (the kernel that gives
every pixel's exact coordinates, launched with ortho_exact's arguments of grid3d.cl: the
first guesses, the ground and the 3-D grid, then these), and ``newton`` (whether that kernel
wants a first guess per pixel: from the tile's grid, interpolated in the kernel). The
pipeline never asks a model's kind: it looks the twin up here by :attr:`GeoModel.kind
<orthorect.geomodel.GeoModel.kind>`, so a new kind registers its twin and nothing else changes.
"""

from __future__ import annotations

from ..errors import OrthorectError
from ..geomodel import GeoModel
from .device import Engine
from .inverse import RigorousDevice
from .rpc import RpcDevice

DEVICE_MODELS: dict[str, type] = {"rigorous": RigorousDevice, "rpc": RpcDevice}


def device_model(model: GeoModel, engine: Engine):
    """The device twin of ``model`` on ``engine``."""
    twin = DEVICE_MODELS.get(model.kind)
    if twin is None:
        raise OrthorectError(f"{model.name}: no OpenCL twin for models of kind "
                             f"{model.kind!r} (known: {', '.join(DEVICE_MODELS)})")
    return twin.for_model(model, engine)
