"""RPC bias compensation from GCPs in image space (Grodecki & Dial 2003).

The residuals ``measured − RPC(ground)`` of the control points are fitted by a shift
(``a0``, ``b0``; ≥ 1 point) or an affine map of the image coordinates (``a0 + a1·line + a2·sample``
for lines, likewise for samples; ≥ 3 points). The result is the RPC with its ``bias`` set: a shift
folds into ``LINE_OFF``/``SAMP_OFF`` when written; an affine one stays with the model.
"""

from __future__ import annotations

import copy

import numpy as np

from ..gcps import GcpSet
from .model import Rpc

METHODS = {"shift": 1, "affine": 3}


def fit_bias(rpc: Rpc, gcps: GcpSet, method: str = "affine") -> Rpc:
    """The RPC compensated on the control points of ``gcps`` (check points never enter)."""
    if method not in METHODS:
        raise ValueError(f"unknown RPC bias method {method!r} (expected shift or affine)")
    g = gcps.control
    gcps.need(METHODS[method], f"RPC {method} bias compensation")
    base = copy.deepcopy(rpc)
    base.bias = np.zeros((2, 3))
    pl, ps = base.project(g.lon, g.lat, g.height)
    dl, ds = g.line - pl, g.sample - ps
    bias = np.zeros((2, 3))
    if method == "shift":
        bias[0, 0], bias[1, 0] = dl.mean(), ds.mean()
    else:
        a = np.stack([np.ones_like(pl), pl, ps], axis=1)
        bias[0] = np.linalg.lstsq(a, dl, rcond=None)[0]
        bias[1] = np.linalg.lstsq(a, ds, rcond=None)[0]
    out = copy.deepcopy(rpc)
    out.bias = bias
    out.extra = dict(out.extra, bias_compensation={"method": method, "control": len(g)})
    return out
