"""RPC00B term order without any data file: one non-zero coefficient per term, values by hand.

The order is NITF STDI-0002 RPC00B's (L = normalised longitude, P = latitude, H = height)::

    1 L P H LP LH PH L² P² H² PLH L³ LP² LH² L²P P³ PH² L²H P²H H³

At (L, P, H) = (2, 3, 5) the twenty monomials are distinct integers, written out below by hand,
so a swap of any two terms (e.g. L²H and P²H) changes a value. The numpy model
(:meth:`orthorect.rpc.model.Rpc.project`) and the kernel (``kernels/rpc.cl`` through
:class:`orthorect.engine.rpc.RpcDevice`) are each held to these names, in all four polynomials
(line and sample numerators and denominators).
"""

from __future__ import annotations

import numpy as np
import pytest

from orthorect.rpc.model import Rpc

NAMES = ["1", "L", "P", "H", "LP", "LH", "PH", "LL", "PP", "HH", "PLH", "LLL", "LPP", "LHH",
         "LLP", "PPP", "PHH", "LLH", "PPH", "HHH"]
# the monomials at L = 2, P = 3, H = 5, by hand
AT_235 = [1, 2, 3, 5, 6, 10, 15, 4, 9, 25, 30, 8, 18, 50, 12, 27, 75, 20, 45, 125]


def _monomial(name: str, x, y, z):
    """The term named by its letters (L: x, P: y, H: z), not by orthorect's table."""
    return x ** name.count("L") * y ** name.count("P") * z ** name.count("H")


def _unit(k: int) -> np.ndarray:
    c = np.zeros(20)
    c[k] = 1.0
    return c


def _rpc(line_num, line_den, samp_num, samp_den, off=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0)):
    """lon = off[0] + scale[0]·L, lat = off[1] + scale[1]·P, h = off[2] + scale[2]·H; image
    offsets 0 and scales 1, so line = num / den exactly."""
    return Rpc(line_num, line_den, samp_num, samp_den, 0.0, 0.0, off[1], off[0], off[2], 1.0,
               1.0, scale[1], scale[0], scale[2])


def test_hand_values_are_the_names():
    assert len(set(AT_235)) == 20
    assert [_monomial(n, 2, 3, 5) for n in NAMES] == AT_235


@pytest.mark.parametrize("k", range(20))
def test_numpy_term_order(k):
    one = _unit(0)
    rev = 19 - k
    # numerators: line term k, sample term 19 - k
    line, samp = _rpc(_unit(k), one, _unit(rev), one).project(2.0, 3.0, 5.0)
    assert (float(line), float(samp)) == (AT_235[k], AT_235[rev]), NAMES[k]
    # denominators
    line, samp = _rpc(one, _unit(k), one, _unit(rev)).project(2.0, 3.0, 5.0)
    assert float(line) == pytest.approx(1.0 / AT_235[k], rel=1e-15), NAMES[k]
    assert float(samp) == pytest.approx(1.0 / AT_235[rev], rel=1e-15), NAMES[rev]


def test_numpy_normalisation_and_offsets():
    """lon, lat, h -> (L, P, H) = ((lon − LON_OFF)/LON_SCALE, ...); line = num/den · LINE_SCALE +
    LINE_OFF (by hand: L = 2, P = 3, H = 5 at lon 5.2, lat 44.45, h 1500)."""
    r = Rpc(_unit(17), _unit(0), _unit(18), _unit(0), 1000.0, 2000.0, 44.0, 5.0, 500.0,
            10.0, 20.0, 0.15, 0.1, 200.0)
    line, samp = r.project(5.2, 44.45, 1500.0)
    assert float(line) == pytest.approx(20 * 10.0 + 1000.0, abs=1e-9)  # L²H
    assert float(samp) == pytest.approx(45 * 20.0 + 2000.0, abs=1e-9)  # P²H


def test_kernel_term_order(simulated):
    """The kernel at every pixel of a small tile equals the named monomial of the pixel's
    normalised ground point, for each term in the four polynomials (to 1e-8 relative: the
    kernel's pixel geodetic and the numpy twin's differ at ~1e-11; a swapped term is off by
    tens of per cent)."""
    from orthorect.dem import Dem
    from orthorect.engine.device import get_engine
    from orthorect.engine.grids import Geodesy, coarse_grids
    from orthorect.engine.reference_ortho import pixel_geodetic
    from orthorect.engine.rpc import RpcDevice
    from orthorect.engine.tile import TileKernels
    from orthorect.model.sensor import SensorModel
    from orthorect.ortho import OrthoOptions, plan_output
    from orthorect.scene import load

    out = simulated("zy3-nadir", 11, lines=64, samples=64, n_gcps=0, render=False)
    dem = Dem.open(out / "dem.tif")
    grid = plan_output(SensorModel(load(out / "truth.json")), dem, OrthoOptions())
    cg = coarse_grids(Geodesy(grid, dem), 4, 4, 12, 10)
    g = pixel_geodetic(cg, dem.grid.data, 12, 10)
    ok = np.isfinite(g[..., 2])
    assert ok.mean() > 0.9
    lon, lat, h = g[..., 0][ok], g[..., 1][ok], g[..., 2][ok]
    # normalise so that (L, P, H) spans about (1.5..2.5, 2.5..3.5, 4.5..5.5) over the tile
    sc = (np.ptp(lon) or 1e-6, np.ptp(lat) or 1e-6, np.ptp(h) or 1.0)
    off = (lon.min() - 1.5 * sc[0], lat.min() - 2.5 * sc[1], h.min() - 4.5 * sc[2])
    x, y, z = (lon - off[0]) / sc[0], (lat - off[1]) / sc[1], (h - off[2]) / sc[2]
    eng, one = get_engine(), _unit(0)
    for k in range(20):
        rev = 19 - k
        for num_den in (True, False):
            if num_den:
                r = _rpc(_unit(k), one, _unit(rev), one, off, sc)
                exp_l, exp_s = _monomial(NAMES[k], x, y, z), _monomial(NAMES[rev], x, y, z)
            else:
                r = _rpc(one, _unit(k), one, _unit(rev), off, sc)
                exp_l = 1.0 / _monomial(NAMES[k], x, y, z)
                exp_s = 1.0 / _monomial(NAMES[rev], x, y, z)
            got = TileKernels(RpcDevice.for_model(r, eng), dem.grid.data).exact(cg, 12, 10)
            np.testing.assert_allclose(got[..., 0][ok], exp_l, rtol=1e-8, err_msg=NAMES[k])
            np.testing.assert_allclose(got[..., 1][ok], exp_s, rtol=1e-8, err_msg=NAMES[rev])
