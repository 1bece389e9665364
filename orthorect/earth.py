"""Time scales, Earth orientation and WGS84 geodesy, all through ERFA (pyerfa).

* UTC → TT with ERFA's own leap-second table (``utctai`` then ``taitt``).
* UT1 − UTC and polar motion from the IERS tables shipped by ``astropy-iers-data`` (EOP 20 C04
  where it covers the date, then IERS A ``finals2000A`` with its predictions), or fixed values.
* J2000 (GCRS) → ITRF with the IAU 2006/2000A, CIO-based celestial-to-terrestrial matrix, the
  product that ``erfa.c2t06a`` returns: ``RPOM(xp, yp, s') · R3(ERA(UT1)) · RC2I(TT)``.

The scene epoch is held as a two-part Julian date ``(jd1, jd2)`` in UTC; times are float64
seconds since it, added to the second part only (resolution ~1e-11 s).
"""

from __future__ import annotations

import functools
import re

import erfa
import numpy as np

from .errors import EarthOrientationError, SceneError

WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_B = WGS84_A * (1.0 - WGS84_F)
ARCSEC = np.pi / (180.0 * 3600.0)
DAY = 86400.0
GM = 3.986004418e14  # m³/s², WGS84: Earth's gravitational constant (with its atmosphere)
OMEGA_EARTH = 7.292115e-5  # rad/s, WGS84: Earth's nominal rotation rate


# ----------------------------------------------------------------------------------------------
# epochs and time scales
# ----------------------------------------------------------------------------------------------

_ISO = re.compile(r"(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2}(?:\.\d+)?)")


def epoch_jd(epoch: str) -> tuple[float, float]:
    """Two-part UTC Julian date of an ISO-8601 epoch (``2012-02-03T03:12:00.000000Z``)."""
    m = _ISO.match(epoch)
    if not m:
        raise SceneError(f"epoch: not an ISO-8601 UTC time: {epoch!r}")
    y, mo, d, hh, mm = (int(g) for g in m.groups()[:5])
    sec = float(m.group(6))
    try:
        jd1, jd2 = erfa.dtf2d("UTC", y, mo, d, hh, mm, sec)
    except (erfa.ErfaError, ValueError) as exc:
        raise SceneError(f"epoch: not a valid UTC time: {epoch!r} ({exc})") from None
    return float(jd1), float(jd2)


def utc_parts(epoch_utc: tuple[float, float], t: np.ndarray) -> tuple[float, np.ndarray]:
    """UTC two-part JD of times ``t`` (s since the epoch)."""
    return epoch_utc[0], epoch_utc[1] + np.asarray(t, dtype=np.float64) / DAY


def tt_parts(epoch_utc: tuple[float, float], t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """TT two-part JD of UTC times: ERFA ``utctai`` (leap seconds) then ``taitt``."""
    u1, u2 = utc_parts(epoch_utc, t)
    a1, a2 = erfa.utctai(u1, u2)
    return erfa.taitt(a1, a2)


# ----------------------------------------------------------------------------------------------
# IERS earth orientation parameters
# ----------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def _iers_table() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(MJD UTC, xp rad, yp rad, UT1−UTC s), C04 final values then IERS A beyond them."""
    import astropy_iers_data as iers

    c04 = np.loadtxt(iers.IERS_B_FILE, comments="#", usecols=(4, 5, 6, 7))
    mjd, xp, yp, dut = c04.T
    rows = []
    with open(iers.IERS_A_FILE, encoding="ascii", errors="replace") as fh:
        for line in fh:
            # finals2000A fixed columns (1-based): MJD 8-15, x 19-27, y 38-46, UT1-UTC 59-68.
            if len(line) < 68 or not line[58:68].strip() or not line[18:27].strip():
                continue
            m = float(line[7:15])
            if m > mjd[-1]:
                rows.append((m, float(line[18:27]), float(line[37:46]), float(line[58:68])))
    if rows:
        a = np.asarray(rows)
        mjd = np.concatenate([mjd, a[:, 0]])
        xp = np.concatenate([xp, a[:, 1]])
        yp = np.concatenate([yp, a[:, 2]])
        dut = np.concatenate([dut, a[:, 3]])
    return mjd, xp * ARCSEC, yp * ARCSEC, dut


def iers_eop(mjd_utc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """UT1−UTC (s), xp, yp (rad) at UTC MJDs, linear between the daily IERS values.

    UT1−UTC jumps by one second at a leap second; the jump is removed before interpolating.
    """
    mjd, xp, yp, dut = _iers_table()
    mjd_utc = np.asarray(mjd_utc, dtype=np.float64)
    lo, hi = float(np.min(mjd_utc)), float(np.max(mjd_utc))
    if lo < mjd[0] or hi > mjd[-1]:
        first, last = erfa.d2dtf("UTC", 0, 2400000.5, mjd[[0, -1]])
        raise EarthOrientationError(
            f"IERS tables of astropy-iers-data cover MJD {mjd[0]:.0f}-{mjd[-1]:.0f} "
            f"({first[0]}-{first[1]:02d}-{first[2]:02d} to {last[0]}-{last[1]:02d}-{last[2]:02d});"
            f" the scene needs MJD {lo:.3f}-{hi:.3f}. Update astropy-iers-data or give fixed "
            "earth_orientation {dut1, xp, yp}."
        )
    k = np.clip(np.searchsorted(mjd, mjd_utc, side="right") - 1, 0, len(mjd) - 2)
    f = (mjd_utc - mjd[k]) / (mjd[k + 1] - mjd[k])
    d0, d1 = dut[k], dut[k + 1]
    d1 = d1 - np.round(d1 - d0)  # a leap second between the two days
    return d0 + f * (d1 - d0), xp[k] + f * (xp[k + 1] - xp[k]), yp[k] + f * (yp[k + 1] - yp[k])


# ----------------------------------------------------------------------------------------------
# celestial → terrestrial
# ----------------------------------------------------------------------------------------------


def _rot3(angle: np.ndarray) -> np.ndarray:
    """ERFA's R3 rotation (frame rotation about z by ``angle``), stacked."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(np.shape(angle) + (3, 3))
    out[..., 0, 0], out[..., 0, 1] = c, s
    out[..., 1, 0], out[..., 1, 1] = -s, c
    out[..., 2, 2] = 1.0
    return out


class EarthRotation:
    """J2000 (GCRS) → ITRF rotation for the times of one scene.

    Parameters
    ----------
    epoch:
        The scene epoch, ISO-8601 UTC.
    t_range:
        (first, last) second since the epoch that will be asked for; the slowly moving
        precession-nutation matrix RC2I is computed with ``erfa.c2i06a`` at nodes no more than
        ``node_step`` seconds apart over this span and interpolated linearly (its second
        derivative is below 1e-17 rad/s², so the interpolation error is under 1e-13 rad).
        The Earth rotation angle ``era00`` and ``pom00`` are evaluated exactly at every time.
    dut1, xp, yp:
        Fixed values, or None to read the IERS tables.
    """

    def __init__(self, epoch: str, t_range: tuple[float, float], dut1: float | None = None,
                 xp: float | None = None, yp: float | None = None, node_step: float = 60.0):
        self.epoch = epoch
        self.jd = epoch_jd(epoch)
        self.fixed = dut1 is not None
        self.dut1, self.xp, self.yp = dut1, xp, yp
        t0, t1 = float(t_range[0]) - 1.0, float(t_range[1]) + 1.0
        n = max(2, int(np.ceil((t1 - t0) / node_step)) + 1)
        self._nodes = np.linspace(t0, t1, n)
        tt1, tt2 = tt_parts(self.jd, self._nodes)
        self._c2i = erfa.c2i06a(tt1, tt2)

    def eop(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """UT1−UTC (s), xp, yp (rad) at times ``t``."""
        t = np.asarray(t, dtype=np.float64)
        if self.fixed:
            full = np.full(t.shape, 1.0)
            return self.dut1 * full, self.xp * full, self.yp * full
        u1, u2 = utc_parts(self.jd, t)
        return iers_eop((u1 - 2400000.5) + u2)

    def c2i(self, t: np.ndarray) -> np.ndarray:
        """Celestial-to-intermediate matrix (IAU 2006/2000A) at ``t``, interpolated."""
        t = np.asarray(t, dtype=np.float64)
        nodes = self._nodes
        k = np.clip(np.searchsorted(nodes, t, side="right") - 1, 0, len(nodes) - 2)
        if np.any(t < nodes[0] - 600) or np.any(t > nodes[-1] + 600):
            # far outside the prepared span: compute exactly rather than extrapolate
            tt1, tt2 = tt_parts(self.jd, t)
            return erfa.c2i06a(tt1, tt2)
        f = ((t - nodes[k]) / (nodes[k + 1] - nodes[k]))[..., None, None]
        return self._c2i[k] * (1.0 - f) + self._c2i[k + 1] * f

    def _arguments(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(tt1, tt2, ut1a, ut1b, xp, yp)`` at ``t``: the arguments of ``erfa.c2t06a``."""
        dut1, xp, yp = self.eop(t)
        u1, u2 = utc_parts(self.jd, t)
        ut1a, ut1b = erfa.utcut1(u1, u2, dut1)
        tt1, tt2 = tt_parts(self.jd, t)
        return tt1, tt2, ut1a, ut1b, xp, yp

    def matrix(self, t: np.ndarray) -> np.ndarray:
        """``R_ITRF←J2000(t)`` as ``erfa.c2t06a`` defines it, shape ``t.shape + (3, 3)``."""
        t = np.asarray(t, dtype=np.float64)
        tt1, tt2, ut1a, ut1b, xp, yp = self._arguments(t)
        era = erfa.era00(ut1a, ut1b)
        rpom = erfa.pom00(xp, yp, erfa.sp00(tt1, tt2))
        return rpom @ _rot3(era) @ self.c2i(t)

    def exact(self, t: np.ndarray) -> np.ndarray:
        """``erfa.c2t06a`` called directly (slow: the full series at every time)."""
        return erfa.c2t06a(*self._arguments(np.asarray(t, dtype=np.float64)))


# ----------------------------------------------------------------------------------------------
# WGS84 geodesy (ERFA's gc2gd / gd2gc, ellipsoid 1 = WGS84)
# ----------------------------------------------------------------------------------------------


def geodetic_to_ecef(lon_deg: np.ndarray, lat_deg: np.ndarray, h: np.ndarray) -> np.ndarray:
    """ECEF (m), shape ``(..., 3)``, of geodetic longitude, latitude (degrees), height (m)."""
    lon, lat, h = np.broadcast_arrays(np.radians(lon_deg), np.radians(lat_deg),
                                      np.asarray(h, dtype=np.float64))
    return erfa.gd2gc(1, lon, lat, h)


def ecef_to_geodetic(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Geodetic longitude, latitude (degrees) and height (m) of ECEF points ``(..., 3)``;
    NaN for points that are not finite (ERFA alone would give lon 0, lat 90 there)."""
    xyz = np.asarray(xyz, dtype=np.float64)
    bad = ~np.all(np.isfinite(xyz), axis=-1)
    if np.any(bad):
        xyz = np.where(bad[..., None], 0.0, xyz)
        with np.errstate(invalid="ignore"):
            lon, lat, h = erfa.gc2gd(1, xyz)
        return (np.where(bad, np.nan, np.degrees(lon)), np.where(bad, np.nan, np.degrees(lat)),
                np.where(bad, np.nan, h))
    lon, lat, h = erfa.gc2gd(1, xyz)
    return np.degrees(lon), np.degrees(lat), h


def up_vector(lon_deg: np.ndarray, lat_deg: np.ndarray) -> np.ndarray:
    """Unit ellipsoid normal (local vertical) at geodetic longitude/latitude, ``(..., 3)``."""
    lon, lat = np.radians(lon_deg), np.radians(lat_deg)
    cl = np.cos(lat)
    return np.stack([cl * np.cos(lon), cl * np.sin(lon), np.sin(lat)], axis=-1)
