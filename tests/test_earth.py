"""Time scales and J2000 → ITRF against ERFA called directly, and the IERS tables read by hand."""

from __future__ import annotations

import astropy_iers_data
import erfa
import numpy as np
import pytest

from orthorect.earth import ARCSEC, EarthRotation, epoch_jd, iers_eop, tt_parts


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle of a @ b.T (rad), accurate when tiny."""
    d = a @ np.swapaxes(b, -1, -2)
    skew = np.stack([d[..., 2, 1] - d[..., 1, 2], d[..., 0, 2] - d[..., 2, 0],
                     d[..., 1, 0] - d[..., 0, 1]], axis=-1)
    return np.linalg.norm(skew, axis=-1) / 2


def test_tt_minus_utc_2021():
    # 37 leap seconds since 2017: TT - UTC = 32.184 + 37 = 69.184 s
    jd = epoch_jd("2021-06-01T00:00:00Z")
    tt1, tt2 = tt_parts(jd, np.array([0.0]))
    assert ((tt1 - jd[0]) + (tt2 - jd[1]))[0] * 86400 == pytest.approx(69.184, abs=1e-6)


def test_iers_values_against_file_rows():
    # rows of eopc04 read by hand for 2021-01-01 and 2021-01-02 (MJD 59215, 59216)
    rows = {}
    with open(astropy_iers_data.IERS_B_FILE) as fh:
        for line in fh:
            f = line.split()
            if len(f) > 7 and f[0] == "2021" and f[1] == "1" and f[2] in ("1", "2"):
                rows[int(f[2])] = (float(f[5]), float(f[6]), float(f[7]))
    dut, xp, yp = iers_eop(np.array([59215.25]))
    exp_dut = 0.75 * rows[1][2] + 0.25 * rows[2][2]
    assert dut[0] == pytest.approx(exp_dut, abs=1e-9)
    assert xp[0] == pytest.approx((0.75 * rows[1][0] + 0.25 * rows[2][0]) * ARCSEC, abs=1e-15)
    assert yp[0] == pytest.approx((0.75 * rows[1][1] + 0.25 * rows[2][1]) * ARCSEC, abs=1e-15)


def test_iers_leap_second_continuity():
    # 2016-12-31 leap second: UT1-UTC jumps by +1 s between MJD 57753 and 57754
    before, _, _ = iers_eop(np.array([57753.0]))
    after, _, _ = iers_eop(np.array([57754.0]))
    mid, _, _ = iers_eop(np.array([57753.5]))
    assert after[0] - before[0] == pytest.approx(1.0, abs=0.01)
    # the interpolation runs on the continuous part, not through the jump
    assert abs(mid[0] - before[0]) < 0.01


@pytest.mark.parametrize("fixed", [True, False])
def test_c2t_against_erfa_c2t06a(fixed):
    epoch = "2019-07-14T03:25:11.250000Z"
    kw = {"dut1": -0.21, "xp": 1.1e-6, "yp": 2.3e-6} if fixed else {}
    er = EarthRotation(epoch, (0.0, 300.0), **kw)
    t = np.linspace(-5.0, 305.0, 41)
    ours = er.matrix(t)
    jd = epoch_jd(epoch)
    u1, u2 = jd[0], jd[1] + t / 86400.0
    if fixed:
        dut1, xp, yp = kw["dut1"], kw["xp"], kw["yp"]
    else:
        dut1, xp, yp = iers_eop((u1 - 2400000.5) + u2)
    ut1a, ut1b = erfa.utcut1(u1, u2, dut1)
    tai1, tai2 = erfa.utctai(u1, u2)
    tt1, tt2 = erfa.taitt(tai1, tai2)
    ref = erfa.c2t06a(tt1, tt2, ut1a, ut1b, xp, yp)
    err = _angle(ours, ref)
    assert err.max() < 1e-12, err.max()
    # and the rotation is not trivial: the Earth turns 7.29e-5 rad/s
    assert _angle(ours[0], ours[-1]) == pytest.approx(7.292e-5 * 310, rel=1e-3)


def test_dut1_matters():
    """Ignoring UT1-UTC turns lines of sight by ~7.3 urad per 0.1 s (design.md)."""
    epoch = "2019-07-14T03:25:11Z"
    a = EarthRotation(epoch, (0, 1), dut1=0.0, xp=0.0, yp=0.0).matrix(np.array(0.5))
    b = EarthRotation(epoch, (0, 1), dut1=0.1, xp=0.0, yp=0.0).matrix(np.array(0.5))
    assert _angle(a, b) == pytest.approx(7.29e-6, rel=0.01)
