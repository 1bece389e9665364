"""Host of kernels/rpc.cl: the RPC00B model's device twin (see :mod:`orthorect.engine.models`).

Numpy twin: :meth:`orthorect.rpc.model.Rpc.project`.
"""

from __future__ import annotations

import numpy as np

from .device import Engine
from .launch import const_buffer


class RpcDevice:
    """Coefficients and normalisation on the device; grid nodes by the host's own evaluation
    (closed form), every pixel by ``ortho_rpc``."""

    exact_kernel = "ortho_rpc"
    newton = False  # a closed form: no first guess needed

    @classmethod
    def for_model(cls, rpc, engine: Engine) -> RpcDevice:
        return cls(rpc, engine)

    def __init__(self, rpc, engine: Engine):
        self.rpc = rpc
        # 20 x 4: term i of the four polynomials side by side (rpc.cl sums them as double4)
        coef = np.stack([rpc.line_num, rpc.line_den, rpc.samp_num, rpc.samp_den], axis=1)
        norm = np.array([rpc.line_off, rpc.samp_off, rpc.lat_off, rpc.lon_off, rpc.h_off,
                         rpc.line_scale, rpc.samp_scale, rpc.lat_scale, rpc.lon_scale,
                         rpc.h_scale, *np.asarray(rpc.bias, float).ravel(),
                         1.0 / rpc.lat_scale, 1.0 / rpc.lon_scale, 1.0 / rpc.h_scale])
        self._args = [const_buffer(engine, coef), const_buffer(engine, norm)]

    def nodes(self, lon: np.ndarray, lat: np.ndarray, h: np.ndarray) -> np.ndarray:
        lo, la, hh = np.broadcast_arrays(lon, lat, h)
        line, samp = self.rpc.project(lo, la, hh)
        return np.stack([line, samp], axis=-1)

    def args(self) -> list:
        return list(self._args)
