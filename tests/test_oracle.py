"""The oracle (``tests/oracle.py``, the spec written out independently) checked under pytest:
its own round trips on the foreign scenes, against orthorect on the simulator's truth scenes (a
third implementation, ``orthorect/simulate``, wrote them), and against OSSIM's direct location
on a real SPOT-5 product."""

from __future__ import annotations

import numpy as np
import oracle
import pytest
from conftest import data_required, shared_data

from orthorect.earth import ecef_to_geodetic, geodetic_to_ecef
from orthorect.model.locate import ground_at_height, image_from_ground
from orthorect.model.sensor import SensorModel
from orthorect.scene import load, to_dict


def test_oracle_self_check(capsys):
    """Image -> ground -> image within 1e-6 px on every foreign scene kind (one seed and two
    heights here; ``python tests/oracle.py`` runs two seeds and four)."""
    assert oracle._self_check(seeds=(0,), heights=(0.0, 3000.0)) == 0
    assert "PASS" in capsys.readouterr().out


@pytest.mark.parametrize("sensor", ["zy3-nadir", "zy3-fore", "spot5-hrs-aft"])
def test_oracle_agrees_with_orthorect_on_simulator_truth(simulated, sensor):
    """The simulator's truth scene (look-angle tables for ZY-3, a focal plane for SPOT-5) read
    by the oracle from its own JSON, orthorect's model from the same file: ground points within
    1 mm, image points within 1e-6 px."""
    out = simulated(sensor, seed=9, lines=300, samples=240, n_gcps=0, render=False)
    doc = oracle.load(out / "truth.json")
    model = SensorModel(load(out / "truth.json"))
    rng = np.random.default_rng(9)
    line, samp = rng.uniform(0, 299, 6), rng.uniform(0, 239, 6)
    h = rng.uniform(-100, 3000, 6)
    ours = ground_at_height(model, line, samp, h)
    lon, lat, hh = ecef_to_geodetic(ours)
    back_l, back_s = image_from_ground(model, ours)
    for i in range(line.size):
        o = oracle.ground_from_image(doc, line[i], samp[i], h[i])
        assert np.linalg.norm(oracle.ecef_from_geodetic(*o) - ours[i]) < 1e-3, (sensor, i)
        ol, os_ = oracle.image_from_ground(doc, lon[i], lat[i], hh[i])
        assert abs(ol - back_l[i]) < 1e-6 and abs(os_ - back_s[i]) < 1e-6, (sensor, i)
        assert abs(ol - line[i]) < 1e-6 and abs(os_ - samp[i]) < 1e-6


@data_required("spot5/spot5-1.geom", "spot5/spot5-1.gcp")
def test_oracle_reproduces_ossim_on_a_real_spot5_product():
    """OTB's 36 OSSIM direct locations on ``spot5-1.geom`` (columns x y lon lat h; our
    (line, sample) = (y − 0.5, x − 1)) through the oracle on orthorect's reading of the file:
    within 1 mm (orthorect's own model: 0.41 mm, ``test_spot5.py``); 12 of them, spread."""
    from orthorect.readers.spot5 import read_spot5_geom

    d = shared_data() / "spot5"
    doc = to_dict(read_spot5_geom(d / "spot5-1.geom"))
    x, y, lon, lat, h = np.loadtxt(d / "spot5-1.gcp")[::3, :5].T
    truth = geodetic_to_ecef(lon, lat, h)
    for i in range(x.size):
        o = oracle.ground_from_image(doc, y[i] - 0.5, x[i] - 1.0, h[i])
        assert np.linalg.norm(oracle.ecef_from_geodetic(*o) - truth[i]) < 1e-3, i
