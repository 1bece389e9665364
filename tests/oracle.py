"""Independent reference implementation ("oracle") of the orthorect-scene/1 pushbroom model.

Written from ``/work/shared/scene-model.md`` and seeds 000 / 001 alone, without looking at the
production code in ``orthorect/``, so that agreement between the two proves something.  It is
deliberately plain: one point at a time, Python loops, scipy's ``brentq`` for every 1-D solve,
pyproj (EPSG:4978 <-> EPSG:4979) for geodetic <-> ECEF, ERFA only for time scales and the
celestial-to-terrestrial matrix.  Speed does not matter here.

Model (scene-model.md, seed 000 eq. 1-12)::

    t      = line time (reference form, or piecewise-linear table, extrapolated linearly)
    u(s)   = normalise(-tan psi_y, tan psi_x, -1)    psi + optional linear correction
             (or the focal-plane vector ((s - c) * pixel, 0, -f), or interpolated look vectors)
    M      = Rx(roll) * Ry(pitch) * Rz(yaw)          seed 000 eq. 4, signs exactly as printed
    v      = C(t) * R(q(t)) * M * u                  C = c2t06a(t) if attitude frame is J2000
    S      = S_itrf(t)   or   C(t) * S_j2000(t)
    P      = S + m * v,  m > 0, geodetic height of P = h

Conventions: image coordinates are 0-based with integer values at pixel centres; times are
seconds since the scene epoch (UTC); quaternions are scalar first with v_frame = R(q) v_body.

Public functions: :func:`load`, :func:`ground_from_image`, :func:`image_from_ground`,
:func:`position_and_los` (projection centre and unit line of sight in ITRF, for tests) and
:func:`ecef_from_geodetic` / :func:`geodetic_from_ecef` (the pyproj transforms used here).

Run ``python tests/oracle.py`` for a self-check on the scenes of ``tests/foreign_scenes.py``.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import re
from pathlib import Path

import erfa
import numpy as np
import pyproj
from scipy.optimize import brentq

WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_B = WGS84_A * (1.0 - WGS84_F)

_TO_GEODETIC = pyproj.Transformer.from_crs("EPSG:4978", "EPSG:4979", always_xy=True)
_TO_ECEF = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)

_ARCSEC_TO_RAD = math.pi / (180.0 * 3600.0)


# --------------------------------------------------------------------------------------------
# small helpers
# --------------------------------------------------------------------------------------------


def load(path_or_dict) -> dict:
    """Read an orthorect-scene/1 JSON file (or copy a dict already read).  No validation.

    String values ``"@name.npy"`` (large tables, scene-model.md) are replaced by the array read
    from that file, relative to the JSON file's folder, as nested lists.
    """
    if isinstance(path_or_dict, dict):
        return copy.deepcopy(path_or_dict)
    path = Path(path_or_dict)
    with open(path, encoding="utf-8") as fh:
        scene = json.load(fh)

    def resolve(node):
        if isinstance(node, dict):
            return {k: resolve(v) for k, v in node.items()}
        if isinstance(node, list):
            return [resolve(v) for v in node]
        if isinstance(node, str) and node.startswith("@") and node.endswith(".npy"):
            return np.load(path.parent / node[1:]).tolist()
        return node

    return resolve(scene)


def ecef_from_geodetic(lon_deg: float, lat_deg: float, h: float) -> np.ndarray:
    """WGS84 geodetic (degrees, metres) -> ECEF metres, via pyproj."""
    x, y, z = _TO_ECEF.transform(float(lon_deg), float(lat_deg), float(h))
    return np.array([x, y, z], dtype=float)


def geodetic_from_ecef(p) -> tuple[float, float, float]:
    """ECEF metres -> WGS84 (lon_deg, lat_deg, h), via pyproj."""
    lon, lat, h = _TO_GEODETIC.transform(float(p[0]), float(p[1]), float(p[2]))
    return float(lon), float(lat), float(h)


def _normalise(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / math.sqrt(float(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    # seed 000 eq. 4 as printed: [[cos p, 0, -sin p], [0, 1, 0], [sin p, 0, cos p]]
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def mounting_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R_body<-cam = Rx(roll) * Ry(pitch) * Rz(yaw), seed 000 eq. 4."""
    return _rx(roll) @ _ry(pitch) @ _rz(yaw)


def quat_to_matrix(q) -> np.ndarray:
    """Seed 001 eq. 2 (Hamilton, scalar first); q is expected to be unit."""
    q0, q1, q2, q3 = (float(x) for x in q)
    a, b, c, d = q0 * q0, q1 * q1, q2 * q2, q3 * q3
    return np.array(
        [
            [a + b - c - d, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
            [2 * (q1 * q2 + q0 * q3), a - b + c - d, 2 * (q2 * q3 - q0 * q1)],
            [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), a - b - c + d],
        ]
    )


def _parse_interpolation(name: str) -> tuple[str, int]:
    """'linear' | 'slerp' | 'hermite' | 'lagrange' (= 8) | 'lagrangeN' -> (kind, N)."""
    name = str(name).strip().lower()
    if name in ("linear", "slerp", "hermite"):
        return name, 2
    m = re.fullmatch(r"lagrange(\d*)", name)
    if m:
        n = int(m.group(1)) if m.group(1) else 8
        if n < 2:
            raise ValueError(f"bad interpolation {name!r}")
        return "lagrange", n
    raise ValueError(f"unknown interpolation {name!r}")


def _last_le(times: np.ndarray, t: float) -> int:
    """k = index of the last sample with time <= t (-1 when t precedes every sample)."""
    k = -1
    for i in range(len(times)):
        if times[i] <= t:
            k = i
        else:
            break
    return k


def _pair_index(times: np.ndarray, t: float) -> int:
    """Interval [k, k+1] used by linear / slerp / hermite (clamped at the ends: extrapolation)."""
    k = _last_le(times, t)
    return min(max(k, 0), len(times) - 2)


def _lagrange_window(times: np.ndarray, t: float, n_pts: int) -> int:
    n = len(times)
    if n < n_pts:
        raise ValueError(f"lagrange{n_pts} needs at least {n_pts} samples, got {n}")
    k = _last_le(times, t)
    return min(max(k - n_pts // 2 + 1, 0), n - n_pts)


def _lagrange(times: np.ndarray, values: np.ndarray, t: float, start: int, n_pts: int):
    out = np.zeros(values.shape[1])
    for j in range(start, start + n_pts):
        w = 1.0
        for m in range(start, start + n_pts):
            if m != j:
                w *= (t - times[m]) / (times[j] - times[m])
        out = out + w * values[j]
    return out


def _slerp(qa: np.ndarray, qb: np.ndarray, f: float) -> np.ndarray:
    qa = qa / np.linalg.norm(qa)
    qb = qb / np.linalg.norm(qb)
    if float(np.dot(qa, qb)) < 0.0:  # shortest arc: q and -q are the same rotation
        qb = -qb
    # angle between the 4-vectors, accurate for tiny angles
    theta = 2.0 * math.atan2(float(np.linalg.norm(qa - qb)), float(np.linalg.norm(qa + qb)))
    if theta < 1e-12:
        q = (1.0 - f) * qa + f * qb
    else:
        st = math.sin(theta)
        q = (math.sin((1.0 - f) * theta) / st) * qa + (math.sin(f * theta) / st) * qb
    return q / np.linalg.norm(q)


def _sign_consistent(quats: np.ndarray) -> np.ndarray:
    q = np.array(quats, dtype=float, copy=True)
    for i in range(1, len(q)):
        if float(np.dot(q[i], q[i - 1])) < 0.0:
            q[i] = -q[i]
    return q


# --------------------------------------------------------------------------------------------
# Earth orientation
# --------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def _iers_table():
    """eopc04 (IERS B) table: MJD, x(rad), y(rad), UT1-UTC (s), TAI-UTC (s) at the nodes."""
    import astropy_iers_data

    rows = []
    with open(astropy_iers_data.IERS_B_FILE, encoding="ascii", errors="replace") as fh:
        for line in fh:
            if line.startswith("#") or not line.strip():
                continue
            parts = line.split()
            if len(parts) < 8:
                continue
            try:
                yr, mo, dy = int(parts[0]), int(parts[1]), int(parts[2])
                mjd, x, y, dut = float(parts[4]), float(parts[5]), float(parts[6]), float(parts[7])
            except ValueError:
                continue
            rows.append((yr, mo, dy, mjd, x, y, dut))
    yr = np.array([r[0] for r in rows], dtype=np.int32)
    mo = np.array([r[1] for r in rows], dtype=np.int32)
    dy = np.array([r[2] for r in rows], dtype=np.int32)
    mjd = np.array([r[3] for r in rows])
    xp = np.array([r[4] for r in rows]) * _ARCSEC_TO_RAD
    yp = np.array([r[5] for r in rows]) * _ARCSEC_TO_RAD
    dut1 = np.array([r[6] for r in rows])
    dat = np.asarray(erfa.dat(yr, mo, dy, np.zeros(len(rows))), dtype=float)
    return mjd, xp, yp, dut1, dat


def iers_eop(utc1: float, utc2: float) -> tuple[float, float, float]:
    """(dut1 s, xp rad, yp rad) at a UTC two-part JD, linear in MJD between the daily nodes.

    Leap seconds: UT1-UTC jumps by 1 s at a leap second, so what is interpolated is the
    continuous UT1-TAI (= UT1-UTC - (TAI-UTC)); TAI-UTC of the instant itself is added back.
    """
    mjd_t, xp_t, yp_t, dut_t, dat_t = _iers_table()
    mjd = (utc1 - 2400000.5) + utc2
    if not (mjd_t[0] <= mjd <= mjd_t[-1]):
        raise ValueError(f"MJD {mjd:.5f} outside the IERS table {mjd_t[0]}..{mjd_t[-1]}")
    i = int(np.searchsorted(mjd_t, mjd, side="right")) - 1
    i = min(max(i, 0), len(mjd_t) - 2)
    f = (mjd - mjd_t[i]) / (mjd_t[i + 1] - mjd_t[i])
    xp = xp_t[i] + f * (xp_t[i + 1] - xp_t[i])
    yp = yp_t[i] + f * (yp_t[i + 1] - yp_t[i])
    ut1_tai_a = dut_t[i] - dat_t[i]
    ut1_tai_b = dut_t[i + 1] - dat_t[i + 1]
    ut1_tai = ut1_tai_a + f * (ut1_tai_b - ut1_tai_a)
    iy, im, iday, fd = erfa.jd2cal(utc1, utc2)
    dat_now = float(erfa.dat(int(iy), int(im), int(iday), float(fd)))
    return float(ut1_tai + dat_now), float(xp), float(yp)


def epoch_jd(epoch: str) -> tuple[float, float]:
    """ISO-8601 UTC string -> ERFA two-part UTC quasi-JD."""
    m = re.fullmatch(
        r"\s*(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2}(?:\.\d*)?)\s*(Z|UTC|\+00:00)?\s*",
        epoch,
    )
    if not m:
        raise ValueError(f"cannot parse epoch {epoch!r}")
    y, mo, d, hh, mm = (int(m.group(i)) for i in range(1, 6))
    sec = float(m.group(6))
    d1, d2 = erfa.dtf2d("UTC", y, mo, d, hh, mm, sec)
    return float(d1), float(d2)


# --------------------------------------------------------------------------------------------
# the scene model, one instance per public call (so that a caller mutating its dict is safe)
# --------------------------------------------------------------------------------------------


class _Model:
    def __init__(self, scene: dict):
        self.scene = scene
        self.lines = int(scene["image"]["lines"])
        self.samples = int(scene["image"]["samples"])
        self.jd1, self.jd2 = epoch_jd(scene["epoch"])

        lt = scene["line_time"]
        if "lines" in lt:
            self.lt_lines = np.asarray(lt["lines"], dtype=float)
            self.lt_times = np.asarray(lt["times"], dtype=float)
            self.lt_ref = None
        else:
            self.lt_lines = None
            self.lt_ref = (
                float(lt["reference_line"]),
                float(lt["reference_time"]),
                float(lt["line_period"]),
            )

        la = scene["look_angles"]
        self.look_kind = None
        if "psi_x" in la and "psi_y" in la:
            self.look_kind = "table"
            self.psi_x_tab = np.asarray(la["psi_x"], dtype=float)
            self.psi_y_tab = np.asarray(la["psi_y"], dtype=float)
        elif "polynomial" in la:
            self.look_kind = "polynomial"
            p = la["polynomial"]
            self.poly_x = [float(c) for c in p["psi_x"]]
            self.poly_y = [float(c) for c in p["psi_y"]]
            self.poly_center = float(p.get("center", 0.0))
            self.poly_scale = float(p.get("scale", 1.0))
        elif "focal_plane" in la:
            self.look_kind = "focal_plane"
            fp = la["focal_plane"]
            self.fp_f = float(fp["focal_length"])
            self.fp_pix = float(fp["pixel_size"])
            self.fp_c = float(fp["center_sample"])
        elif "look_vectors" in la:
            self.look_kind = "look_vectors"
            self.look_vecs = np.asarray(la["look_vectors"], dtype=float)
        else:
            raise ValueError("unknown look_angles form")

        corr = scene.get("correction")
        self.corr = None
        if corr and self.look_kind in ("table", "polynomial"):
            self.corr = (
                [float(c) for c in corr.get("psi_x", [0.0, 0.0, 0.0])],
                [float(c) for c in corr.get("psi_y", [0.0, 0.0, 0.0])],
            )

        mnt = scene.get("mounting") or {}
        self.mount = mounting_matrix(
            float(mnt.get("roll", 0.0)), float(mnt.get("pitch", 0.0)), float(mnt.get("yaw", 0.0))
        )

        att = scene["attitude"]
        self.att_frame = str(att.get("frame", "J2000")).upper()
        self.att_t = np.asarray(att["times"], dtype=float)
        self.att_kind, self.att_n = _parse_interpolation(att.get("interpolation", "slerp"))
        if self.att_kind == "hermite":
            raise ValueError("hermite is not an attitude interpolation")
        q = np.asarray(att["quaternions"], dtype=float)
        if self.att_kind in ("lagrange", "linear"):
            q = _sign_consistent(q)
        self.att_q = q

        eph = scene["ephemeris"]
        self.eph_frame = str(eph.get("frame", "ITRF")).upper()
        self.eph_t = np.asarray(eph["times"], dtype=float)
        self.eph_p = np.asarray(eph["positions"], dtype=float)
        vel = eph.get("velocities")
        self.eph_v = None if vel is None else np.asarray(vel, dtype=float)
        self.eph_kind, self.eph_n = _parse_interpolation(eph.get("interpolation", "lagrange8"))
        if self.eph_kind == "slerp":
            raise ValueError("slerp is not an ephemeris interpolation")
        if self.eph_kind == "hermite" and self.eph_v is None:
            raise ValueError("hermite ephemeris interpolation needs velocities")

        for frame in (self.att_frame, self.eph_frame):
            if frame not in ("J2000", "GCRF", "ITRF", "WGS84"):
                raise ValueError(f"unknown frame {frame!r}")

        self.eo = scene.get("earth_orientation") or {"dut1": 0.0, "xp": 0.0, "yp": 0.0}
        self._c2t_cache: dict[float, np.ndarray] = {}

    # --- time -------------------------------------------------------------------------------

    def line_time(self, line: float) -> float:
        line = float(line)
        if self.lt_lines is None:
            l0, t0, dt = self.lt_ref
            return t0 + dt * (line - l0)
        ls, ts = self.lt_lines, self.lt_times
        i = _last_le(ls, line)
        i = min(max(i, 0), len(ls) - 2)
        f = (line - ls[i]) / (ls[i + 1] - ls[i])
        return float(ts[i] + f * (ts[i + 1] - ts[i]))

    def covered(self) -> tuple[float, float]:
        return (
            max(float(self.att_t[0]), float(self.eph_t[0])),
            min(float(self.att_t[-1]), float(self.eph_t[-1])),
        )

    def check_time(self, t: float, line: float) -> None:
        lo, hi = self.covered()
        if not (lo <= t <= hi):
            raise ValueError(
                f"line {line}: time {t:.6f} s outside the attitude/ephemeris coverage "
                f"[{lo:.6f}, {hi:.6f}] s (pass extrapolate=True to allow it)"
            )

    def c2t(self, t: float) -> np.ndarray:
        """ITRF <- GCRS (J2000) at scene time t, IAU 2006/2000A, evaluated at t itself."""
        t = float(t)
        hit = self._c2t_cache.get(t)
        if hit is not None:
            return hit
        u1, u2 = self.jd1, self.jd2 + t / 86400.0
        tai1, tai2 = erfa.utctai(u1, u2)
        tt1, tt2 = erfa.taitt(tai1, tai2)
        if "source" in self.eo:
            if str(self.eo["source"]).lower() != "iers":
                raise ValueError(f"unknown earth_orientation source {self.eo['source']!r}")
            dut1, xp, yp = iers_eop(u1, u2)
        else:
            dut1 = float(self.eo.get("dut1", 0.0))
            xp = float(self.eo.get("xp", 0.0))
            yp = float(self.eo.get("yp", 0.0))
        ut11, ut12 = erfa.utcut1(u1, u2, dut1)
        mat = np.asarray(erfa.c2t06a(tt1, tt2, ut11, ut12, xp, yp), dtype=float)
        self._c2t_cache[t] = mat
        return mat

    # --- attitude / ephemeris -----------------------------------------------------------------

    def quaternion(self, t: float) -> np.ndarray:
        ts, qs = self.att_t, self.att_q
        if self.att_kind == "slerp":
            k = _pair_index(ts, t)
            f = (t - ts[k]) / (ts[k + 1] - ts[k])
            return _slerp(qs[k], qs[k + 1], f)
        if self.att_kind == "linear":
            k = _pair_index(ts, t)
            f = (t - ts[k]) / (ts[k + 1] - ts[k])
            q = (1.0 - f) * qs[k] + f * qs[k + 1]
            return q / np.linalg.norm(q)
        start = _lagrange_window(ts, t, self.att_n)
        q = _lagrange(ts, qs, t, start, self.att_n)
        return q / np.linalg.norm(q)

    def r_itrf_body(self, t: float) -> np.ndarray:
        r = quat_to_matrix(self.quaternion(t))
        if self.att_frame in ("J2000", "GCRF"):
            r = self.c2t(t) @ r
        return r

    def position(self, t: float) -> np.ndarray:
        ts, ps = self.eph_t, self.eph_p
        if self.eph_kind == "linear":
            k = _pair_index(ts, t)
            f = (t - ts[k]) / (ts[k + 1] - ts[k])
            p = (1.0 - f) * ps[k] + f * ps[k + 1]
        elif self.eph_kind == "hermite":
            k = _pair_index(ts, t)
            h = ts[k + 1] - ts[k]
            s = (t - ts[k]) / h
            h00 = 2 * s**3 - 3 * s**2 + 1
            h10 = s**3 - 2 * s**2 + s
            h01 = -2 * s**3 + 3 * s**2
            h11 = s**3 - s**2
            vs = self.eph_v
            p = h00 * ps[k] + h10 * h * vs[k] + h01 * ps[k + 1] + h11 * h * vs[k + 1]
        else:
            start = _lagrange_window(ts, t, self.eph_n)
            p = _lagrange(ts, ps, t, start, self.eph_n)
        if self.eph_frame in ("J2000", "GCRF"):
            p = self.c2t(t) @ p
        return np.asarray(p, dtype=float)

    # --- camera -------------------------------------------------------------------------------

    def psi(self, line: float, sample: float) -> tuple[float, float]:
        s = float(sample)
        if self.look_kind == "table":
            n = len(self.psi_x_tab)
            i = min(max(int(math.floor(s)), 0), n - 2)
            f = s - i
            px = self.psi_x_tab[i] + f * (self.psi_x_tab[i + 1] - self.psi_x_tab[i])
            py = self.psi_y_tab[i] + f * (self.psi_y_tab[i + 1] - self.psi_y_tab[i])
        else:
            x = (s - self.poly_center) / self.poly_scale
            px = sum(c * x**i for i, c in enumerate(self.poly_x))
            py = sum(c * x**i for i, c in enumerate(self.poly_y))
        if self.corr is not None:
            (ax, bx, cx), (ay, by, cy) = self.corr
            px = px + ax + bx * float(line) + cx * s
            py = py + ay + by * float(line) + cy * s
        return float(px), float(py)

    def look_cam(self, line: float, sample: float) -> np.ndarray:
        """Camera-frame line of sight, not normalised."""
        s = float(sample)
        if self.look_kind in ("table", "polynomial"):
            px, py = self.psi(line, s)
            return np.array([-math.tan(py), math.tan(px), -1.0])
        if self.look_kind == "focal_plane":
            return np.array([(s - self.fp_c) * self.fp_pix, 0.0, -self.fp_f])
        v = self.look_vecs
        n = len(v)
        i = min(max(int(math.floor(s)), 0), n - 2)
        f = s - i
        return v[i] + f * (v[i + 1] - v[i])

    def r_itrf_cam(self, t: float) -> np.ndarray:
        return self.r_itrf_body(t) @ self.mount

    def pose(self, line: float, sample: float, extrapolate: bool):
        t = self.line_time(line)
        if not extrapolate:
            self.check_time(t, line)
        s_pos = self.position(t)
        v = self.r_itrf_cam(t) @ _normalise(self.look_cam(line, sample))
        return t, s_pos, _normalise(v)


# --------------------------------------------------------------------------------------------
# image -> ground
# --------------------------------------------------------------------------------------------


def position_and_los(scene: dict, line: float, sample: float, extrapolate: bool = False):
    """(t, S, v): line time, projection centre (ITRF, m) and unit line of sight (ITRF)."""
    return _Model(scene).pose(line, sample, extrapolate)


def _intersect_height(s_pos: np.ndarray, v: np.ndarray, height: float) -> np.ndarray:
    """First point of the ray S + m v (m > 0) at geodetic height `height` (pyproj heights)."""

    def resid(m: float) -> float:
        return geodetic_from_ecef(s_pos + m * v)[2] - height

    # first guess (seed 000 eq. 11 with A = a + h, B = b + h), then a bracket around it
    aa, bb = WGS84_A + height, WGS84_B + height
    qa = (v[0] ** 2 + v[1] ** 2) / aa**2 + v[2] ** 2 / bb**2
    qb = 2.0 * ((s_pos[0] * v[0] + s_pos[1] * v[1]) / aa**2 + s_pos[2] * v[2] / bb**2)
    qc = (s_pos[0] ** 2 + s_pos[1] ** 2) / aa**2 + s_pos[2] ** 2 / bb**2 - 1.0
    disc = qb * qb - 4.0 * qa * qc
    m_far = max(-float(np.dot(s_pos, v)), 0.0)  # closest approach to the Earth's centre
    if disc >= 0.0:
        m0 = (-qb - math.sqrt(disc)) / (2.0 * qa)
    else:
        m0 = m_far
    if m0 <= 0.0:
        raise ValueError("the line of sight does not descend to the requested height")
    w = 100.0
    lo, hi = max(m0 - w, 0.0), m0 + w
    while resid(lo) <= 0.0:
        if lo == 0.0:
            raise ValueError("the projection centre is below the requested height")
        w *= 2.0
        lo = max(m0 - w, 0.0)
    w = 100.0
    while resid(hi) >= 0.0:
        w *= 2.0
        hi = m0 + w
        if hi > 2.0 * m_far + 1e5:
            raise ValueError("the line of sight misses the requested height surface")
    m = brentq(resid, lo, hi, xtol=1e-10, rtol=1e-15, maxiter=500)
    return s_pos + m * v


def ground_from_image(
    scene: dict, line: float, sample: float, height: float, extrapolate: bool = False
) -> tuple[float, float, float]:
    """Ground point (lon_deg, lat_deg, h) at WGS84 geodetic height `height` seen by (line, sample).

    Times outside the attitude/ephemeris coverage raise ValueError unless `extrapolate`.
    """
    model = _Model(scene)
    _, s_pos, v = model.pose(line, sample, extrapolate)
    p = _intersect_height(s_pos, v, float(height))
    return geodetic_from_ecef(p)


# --------------------------------------------------------------------------------------------
# ground -> image
# --------------------------------------------------------------------------------------------


def _bracket_root(fun, x0: float, w0: float, wmax: float) -> float:
    """Root of a monotone scalar function: symmetric bracket around x0, widened, then brentq."""
    w = w0
    while True:
        a, b = x0 - w, x0 + w
        fa, fb = fun(a), fun(b)
        if fa == 0.0:
            return a
        if fb == 0.0:
            return b
        if (fa < 0.0) != (fb < 0.0):
            return brentq(fun, a, b, xtol=1e-12, rtol=1e-15, maxiter=500)
        w *= 4.0
        if w > wmax:
            raise ValueError("no root found: the ground point is not seen by this scene")


def image_from_ground(
    scene: dict, lon_deg: float, lat_deg: float, h: float, extrapolate: bool = False
) -> tuple[float, float]:
    """Image point (line, sample) whose line of sight passes through the ground point.

    Method (not Newton on angles): in the camera frame at line l, the ground point G has the
    direction d(l) = R_ITRF<-cam(t(l))^T (G - S(t(l))); it is seen by detector s at line l iff
    d(l) is parallel to u(l, s), i.e. the two ratios d_x/d_z = u_x/u_z (across-track) and
    d_y/d_z = u_y/u_z (along-track) both hold.  The two 1-D problems are solved alternately with
    brentq -- the along-track one in l with s fixed (G crosses the scan plane), the across-track
    one in s with l fixed -- until neither changes by more than 1e-10 px.  Which camera axis is
    across-track is read from the detector array (the ratio that varies with s).
    """
    model = _Model(scene)
    g = ecef_from_geodetic(lon_deg, lat_deg, h)
    lines, samples = model.lines, model.samples

    def ratios_u(line: float, sample: float) -> tuple[float, float]:
        u = model.look_cam(line, sample)
        return u[0] / u[2], u[1] / u[2]

    def dir_cam(line: float) -> np.ndarray:
        t = model.line_time(line)
        return model.r_itrf_cam(t).T @ (g - model.position(t))

    lc, sc = 0.5 * (lines - 1), 0.5 * (samples - 1)
    a0 = ratios_u(lc, 0.0)
    a1 = ratios_u(lc, samples - 1.0)
    across = 0 if abs(a1[0] - a0[0]) >= abs(a1[1] - a0[1]) else 1
    along = 1 - across

    def f_line(line: float, sample: float) -> float:
        d = dir_cam(line)
        return d[along] / d[2] - ratios_u(line, sample)[along]

    def f_sample(line: float, sample: float, d: np.ndarray) -> float:
        return ratios_u(line, sample)[across] - d[across] / d[2]

    line, sample = lc, sc
    first = True
    converged = False
    for _ in range(100):
        w_l = 0.6 * lines if first else 2.0
        w_s = 0.6 * samples if first else 2.0
        s_fix = sample
        new_line = _bracket_root(lambda x, s=s_fix: f_line(x, s), line, w_l, 64.0 * lines)
        d_fix = dir_cam(new_line)
        new_sample = _bracket_root(
            lambda x, ln=new_line, d=d_fix: f_sample(ln, x, d), sample, w_s, 64.0 * samples
        )
        dl, ds = abs(new_line - line), abs(new_sample - sample)
        line, sample = new_line, new_sample
        first = False
        if dl < 1e-10 and ds < 1e-10:
            converged = True
            break
    if not converged and (dl > 1e-8 or ds > 1e-8):
        raise ValueError(f"inverse location did not converge (last steps {dl:.2e}, {ds:.2e} px)")

    t = model.line_time(line)
    if not extrapolate:
        model.check_time(t, line)
    d = dir_cam(line)
    u = model.look_cam(line, sample)
    if float(np.dot(d, u)) <= 0.0:
        raise ValueError("the ground point is behind the camera")
    return float(line), float(sample)


# --------------------------------------------------------------------------------------------
# self-check
# --------------------------------------------------------------------------------------------


def _self_check(seeds=(0, 1), heights=(-100.0, 0.0, 1500.0, 3000.0)) -> int:
    """Round trips image -> ground -> image on every kind of ``tests/foreign_scenes.py``: 0
    when all are within 1e-6 px (pytest runs it with fewer seeds and heights)."""
    import os
    import sys

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from foreign_scenes import KINDS, make_scene

    worst_px = 0.0
    worst_h = 0.0
    worst_perp = 0.0
    failures = 0
    for kind in KINDS:
        for seed in seeds:
            scene = make_scene(kind, seed)
            nl, ns = scene["image"]["lines"], scene["image"]["samples"]
            rng = np.random.default_rng(1000 + seed)
            points = [(0.0, 0.0), (nl - 1.0, ns - 1.0), (0.5 * (nl - 1), 0.5 * (ns - 1))]
            points += [(rng.uniform(0, nl - 1), rng.uniform(0, ns - 1)) for _ in range(2)]
            kind_px = 0.0
            for ln, sm in points:
                for h in heights:
                    lon, lat, hh = ground_from_image(scene, ln, sm, h)
                    _, s_pos, v = position_and_los(scene, ln, sm)
                    p = ecef_from_geodetic(lon, lat, hh)
                    perp = float(np.linalg.norm(np.cross(p - s_pos, v)))  # distance to the ray
                    l2, s2 = image_from_ground(scene, lon, lat, hh)
                    err = math.hypot(l2 - ln, s2 - sm)
                    kind_px = max(kind_px, err)
                    worst_h = max(worst_h, abs(hh - h))
                    worst_perp = max(worst_perp, perp)
                    if err > 1e-6:
                        failures += 1
                        print(f"  FAIL {kind} seed {seed} ({ln:.3f}, {sm:.3f}) h={h}: {err:.3e} px")
            lon, lat, _ = ground_from_image(scene, 0.5 * (nl - 1), 0.5 * (ns - 1), 0.0)
            worst_px = max(worst_px, kind_px)
            print(
                f"{kind:16s} seed {seed}: {len(points) * len(heights):2d} points, "
                f"max round trip {kind_px:.3e} px   centre lon {lon:9.4f} lat {lat:8.4f}"
            )
    print(f"max |h - requested| {worst_h:.3e} m, max ground point to ray {worst_perp:.3e} m")
    print(f"max round trip image -> ground -> image: {worst_px:.3e} px")
    print("PASS" if failures == 0 else f"FAIL ({failures} points over 1e-6 px)")
    return 0 if failures == 0 else 1


if __name__ == "__main__":
    raise SystemExit(_self_check())
