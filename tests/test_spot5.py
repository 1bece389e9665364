"""The SPOT-5 OSSIM keyword-list reader (orthorect.readers.spot5).

Reference: ``spot5/spot5-1.gcp`` (OTB), 36 OSSIM direct-location results on ``spot5-1.geom``,
columns ``x y lon lat h lon lat``; our (line, sample) = (y - 0.5, x - 1).
Measured with the reader's choices (slerp attitude, 8-point Lagrange ephemeris): 0.41 mm max,
0.23 mm mean (the along-track float64 rounding of OSSIM's absolute 5.7e8 s times is most of it;
hermite ephemeris gives 1.4 mm, 8-point Lagrange attitude 32 mm).

Test data are read in place, never copied into the repository.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import data_required, shared_data

from orthorect.earth import geodetic_to_ecef
from orthorect.errors import SceneError
from orthorect.model.locate import ground_at_height
from orthorect.model.sensor import SensorModel
from orthorect.readers.spot5 import read_spot5_geom

DATA = shared_data() / "spot5"
GEOM = DATA / "spot5-1.geom"
GCP = DATA / "spot5-1.gcp"

needs_data = data_required("spot5/spot5-1.geom", "spot5/spot5-1.gcp")


@needs_data
def test_scene_fields():
    sc = read_spot5_geom(GEOM)
    assert (sc.lines, sc.samples) == (6000, 6000)
    assert sc.epoch == "2003-07-23T07:27:43.000000Z"
    assert sc.line_time.reference_line == 3000.0
    assert sc.line_time.reference_time == pytest.approx(0.889716, abs=1e-9)
    assert sc.line_time.line_period == pytest.approx(0.0015039881399, rel=1e-12)
    assert sc.look_angles.kind == "table" and sc.look_angles.psi_x.size == 6000
    assert sc.look_angles.psi_x[0] == -0.0096318552297
    assert sc.look_angles.psi_y[0] == -0.12485656918
    assert sc.attitude.frame == "ITRF" and sc.ephemeris.frame == "ITRF"
    assert sc.attitude.interpolation.name == "slerp"
    assert sc.ephemeris.interpolation.name == "lagrange8"
    assert sc.attitude.quaternions.shape == (109, 4)
    np.testing.assert_allclose(np.linalg.norm(sc.attitude.quaternions, axis=1), 1.0, atol=1e-12)
    assert sc.ephemeris.times[0] == pytest.approx(569575528 - 569575663, abs=1e-9)


@needs_data
def test_reproduces_ossim_gcp():
    gcp = np.loadtxt(GCP)
    assert gcp.shape == (36, 7)
    x, y, lon, lat, h = gcp[:, :5].T
    np.testing.assert_array_equal(gcp[:, 5:], gcp[:, 2:4])
    p = ground_at_height(SensorModel(read_spot5_geom(GEOM)), y - 0.5, x - 1.0, h)
    err = np.linalg.norm(p - geodetic_to_ecef(lon, lat, h), axis=1)
    assert err.max() < 0.5e-3, f"{err.max() * 1e3:.3f} mm"  # measured 0.407 mm (mean 0.23)


def _edited(tmp_path: Path, key: str, value: str | None) -> Path:
    out = []
    for line in GEOM.read_text().splitlines():
        if line.startswith(key + ":"):
            if value is None:
                continue
            line = f"{key}:  {value}"
        out.append(line)
    p = tmp_path / "edited.geom"
    p.write_text("\n".join(out) + "\n")
    return p


def test_malformed_files(tmp_path):
    bad = tmp_path / "bad.geom"
    bad.write_text("type:  ossimSpot5Model\nthis line has no colon\n")
    with pytest.raises(SceneError, match="not a 'key: value' line"):
        read_spot5_geom(bad)
    other = tmp_path / "other.geom"
    other.write_text("type:  ossimRpcModel\n")
    with pytest.raises(SceneError, match="not an ossimSpot5Model"):
        read_spot5_geom(other)
    open_quote = tmp_path / "open.geom"
    open_quote.write_text('type:  ossimSpot5Model\nsupport_data.attitude_samples:  """1 2 3\n')
    with pytest.raises(SceneError, match="unterminated"):
        read_spot5_geom(open_quote)


@needs_data
def test_missing_and_wrong_counts(tmp_path):
    with pytest.raises(SceneError, match="support_data.line_sampling_period: missing"):
        read_spot5_geom(_edited(tmp_path, "support_data.line_sampling_period", None))
    with pytest.raises(SceneError, match="attitude_samples: 3 numbers, expected 327"):
        read_spot5_geom(_edited(tmp_path, "support_data.attitude_samples", '"""1 2 3 """'))
    with pytest.raises(SceneError, match="sub-image offset is not supported"):
        read_spot5_geom(_edited(tmp_path, "support_data.sub_image_offset", "10 0"))
