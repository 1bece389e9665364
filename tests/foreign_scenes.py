"""Scenes "the project has never seen": orthorect-scene/1 dicts made from the spec and basic
orbital mechanics alone (Kepler orbit, nadir-pointing body frame, ERFA for J2000 -> ITRF),
independently of the production simulator in ``orthorect/simulate``.

``make_scene(kind, seed)`` returns a plain JSON-ready dict.  Kinds (``KINDS``):

* ``j2000_table``    attitude J2000 (slerp, 0.25 s), ephemeris ITRF (lagrange8, 1 s, with
                     velocities), fixed earth orientation (dut1 ~ 0.3 s, xp, yp ~ 1e-6 rad),
                     per-detector psi_x / psi_y tables with a small quadratic curvature.
* ``itrf_table``     the same with the attitude given in ITRF, psi_x of a few degrees (the
                     camera looks forward), and a linear LOS ``correction``.
* ``poly_hermite``   polynomial look angles, hermite ephemeris, lagrange (8) attitude whose
                     quaternions have random sign flips (the spec makes readers fix the signs),
                     piecewise-linear line-time table ("lines" / "times") with a varying rate,
                     and a ``correction``.
* ``focal_j2000eph`` focal-plane camera, ephemeris and attitude in J2000, mounting rolled by
                     +-20 deg about camera X (an oblique along-track view: fore for even seeds,
                     aft for odd seeds).
* ``iers_lookvec``   look vectors of non-unit, varying norm, earth orientation from the IERS
                     tables, attitude J2000 "linear", ephemeris ITRF "lagrange6".

Geometry: near-circular orbit (e ~ 1e-3) 500-800 km high at inclination ~97.4 deg, body z =
geocentric zenith, body y = flight direction (velocity made perpendicular to z), x = y x z, so
that u = (-tan psi_y, tan psi_x, -1) looks down and sample increases towards +x (right of
track).  A small sinusoidal attitude wobble (~1e-5 rad, 0.1-0.6 Hz) makes the interpolation
rule matter.  Images are ~2000 lines x ~1500 samples at a GSD of 2-4 m; attitude and ephemeris
cover the image with at least 6 s of margin on both sides.  Epochs are in 2015-2024, never on
the last day of a month (no leap-second days).
"""

from __future__ import annotations

import math
import zlib

import erfa
import numpy as np

KINDS = ("j2000_table", "itrf_table", "poly_hermite", "focal_j2000eph", "iers_lookvec")

GM = 3.986004418e14
R_EARTH = 6378137.0


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _small_rotation(wx, wy, wz):
    """Rotation by the vector (wx, wy, wz) (Rodrigues)."""
    w = np.array([wx, wy, wz], dtype=float)
    th = float(np.linalg.norm(w))
    if th == 0.0:
        return np.eye(3)
    k = w / th
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(th) * kx + (1.0 - math.cos(th)) * (kx @ kx)


def matrix_to_quaternion(r) -> np.ndarray:
    """Inverse of seed 001 eq. 2 (Shepperd's method), scalar first, q0 >= 0."""
    r = np.asarray(r, dtype=float)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    cands = [tr, r[0, 0], r[1, 1], r[2, 2]]
    i = int(np.argmax(cands))
    if i == 0:
        q0 = 0.5 * math.sqrt(1.0 + tr)
        q = [
            q0,
            (r[2, 1] - r[1, 2]) / (4 * q0),
            (r[0, 2] - r[2, 0]) / (4 * q0),
            (r[1, 0] - r[0, 1]) / (4 * q0),
        ]
    elif i == 1:
        q1 = 0.5 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [
            (r[2, 1] - r[1, 2]) / (4 * q1),
            q1,
            (r[0, 1] + r[1, 0]) / (4 * q1),
            (r[0, 2] + r[2, 0]) / (4 * q1),
        ]
    elif i == 2:
        q2 = 0.5 * math.sqrt(1.0 - r[0, 0] + r[1, 1] - r[2, 2])
        q = [
            (r[0, 2] - r[2, 0]) / (4 * q2),
            (r[0, 1] + r[1, 0]) / (4 * q2),
            q2,
            (r[1, 2] + r[2, 1]) / (4 * q2),
        ]
    else:
        q3 = 0.5 * math.sqrt(1.0 - r[0, 0] - r[1, 1] + r[2, 2])
        q = [
            (r[1, 0] - r[0, 1]) / (4 * q3),
            (r[0, 2] + r[2, 0]) / (4 * q3),
            (r[1, 2] + r[2, 1]) / (4 * q3),
            q3,
        ]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0.0 else -q


# --------------------------------------------------------------------------------------------
# orbit and Earth rotation
# --------------------------------------------------------------------------------------------


class _Orbit:
    """Two-body Kepler orbit in the inertial (J2000/GCRS) frame."""

    def __init__(self, a, e, inc, raan, argp, u_ref, t_ref):
        self.a, self.e = a, e
        self.n = math.sqrt(GM / a**3)
        self.q = _rz(raan) @ _rx(inc) @ _rz(argp)  # perifocal -> inertial
        nu0 = u_ref - argp
        e_anom = 2.0 * math.atan2(
            math.sqrt(1 - e) * math.sin(nu0 / 2), math.sqrt(1 + e) * math.cos(nu0 / 2)
        )
        self.m0 = e_anom - e * math.sin(e_anom)
        self.t_ref = t_ref

    def state(self, t):
        a, e = self.a, self.e
        m = self.m0 + self.n * (t - self.t_ref)
        ea = m
        for _ in range(30):
            ea = ea - (ea - e * math.sin(ea) - m) / (1.0 - e * math.cos(ea))
        nu = 2.0 * math.atan2(
            math.sqrt(1 + e) * math.sin(ea / 2), math.sqrt(1 - e) * math.cos(ea / 2)
        )
        p = a * (1 - e * e)
        r = a * (1 - e * math.cos(ea))
        pos = np.array([r * math.cos(nu), r * math.sin(nu), 0.0])
        vel = math.sqrt(GM / p) * np.array([-math.sin(nu), e + math.cos(nu), 0.0])
        return self.q @ pos, self.q @ vel


class _Earth:
    """GCRS -> ITRS at scene time t with fixed EOP (used only to express the truth in ITRF)."""

    def __init__(self, epoch_jd, dut1, xp, yp):
        self.jd1, self.jd2 = epoch_jd
        self.dut1, self.xp, self.yp = dut1, xp, yp

    def c2t(self, t):
        u1, u2 = self.jd1, self.jd2 + t / 86400.0
        a1, a2 = erfa.utctai(u1, u2)
        t1, t2 = erfa.taitt(a1, a2)
        b1, b2 = erfa.utcut1(u1, u2, self.dut1)
        return np.asarray(erfa.c2t06a(t1, t2, b1, b2, self.xp, self.yp))

    def to_itrf(self, t, pos, vel):
        c = self.c2t(t)
        dt = 0.5
        cdot = (self.c2t(t + dt) - self.c2t(t - dt)) / (2 * dt)
        return c @ pos, c @ vel + cdot @ pos


def _nadir_frame(pos, vel):
    """Columns x, y, z of the body frame: z zenith, y flight direction, x = y x z."""
    z = pos / np.linalg.norm(pos)
    y = vel - np.dot(vel, z) * z
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    return np.column_stack([x, y, z])


# --------------------------------------------------------------------------------------------
# the generator
# --------------------------------------------------------------------------------------------


def _epoch(rng):
    year = int(rng.integers(2015, 2025))
    month = int(rng.integers(1, 13))
    day = int(rng.integers(1, 29))
    hh, mm = int(rng.integers(0, 24)), int(rng.integers(0, 60))
    sec = round(float(rng.uniform(0, 59)), 6)
    text = f"{year:04d}-{month:02d}-{day:02d}T{hh:02d}:{mm:02d}:{sec:09.6f}Z"
    jd = erfa.dtf2d("UTC", year, month, day, hh, mm, sec)
    return text, (float(jd[0]), float(jd[1]))


def _lst(a):
    return [float(x) for x in np.asarray(a, dtype=float).ravel()]


def _rows(a):
    return [[float(x) for x in row] for row in np.asarray(a, dtype=float)]


def make_scene(kind: str, seed: int) -> dict:
    """An orthorect-scene/1 dict of the given kind (see ``KINDS``), deterministic in seed."""
    if kind not in KINDS:
        raise ValueError(f"unknown kind {kind!r}; one of {KINDS}")
    rng = np.random.default_rng([int(seed), zlib.crc32(kind.encode())])

    epoch_text, epoch_jd = _epoch(rng)

    # --- orbit ----------------------------------------------------------------------------
    alt = float(rng.uniform(500e3, 800e3))
    a = R_EARTH + alt
    ecc = float(rng.uniform(5e-4, 2e-3))
    inc = math.radians(97.4 + float(rng.uniform(-0.3, 0.3)))
    raan = float(rng.uniform(0, 2 * math.pi))
    argp = float(rng.uniform(0, 2 * math.pi))
    if rng.random() < 0.5:  # ascending or descending pass, |latitude| <~ 64 deg
        u_ref = math.radians(float(rng.uniform(-65, 65)))
    else:
        u_ref = math.radians(float(rng.uniform(115, 245)))
    t_ref = float(rng.uniform(20.0, 40.0))  # image centre, seconds after the epoch
    orbit = _Orbit(a, ecc, inc, raan, argp, u_ref, t_ref)

    if kind == "iers_lookvec":
        eo = {"source": "iers"}
        earth = _Earth(epoch_jd, 0.0, 0.0, 0.0)  # truth only needs to be roughly right here
    else:
        dut1 = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 0.4))
        xp = float(rng.uniform(-1.5e-6, 1.5e-6))
        yp = float(rng.uniform(0.5e-6, 2.5e-6))
        eo = {"dut1": dut1, "xp": xp, "yp": yp}
        earth = _Earth(epoch_jd, dut1, xp, yp)

    # --- image geometry -------------------------------------------------------------------
    lines = int(2000 + rng.integers(0, 200))
    samples = int(1500 + rng.integers(0, 100))
    gsd = float(rng.uniform(2.0, 4.0))
    v_orbit = math.sqrt(GM / a)
    v_ground = v_orbit * R_EARTH / a
    line_period = gsd / v_ground
    ref_line = 0.5 * (lines - 1) + float(rng.uniform(-20, 20))
    t_first = t_ref - ref_line * line_period
    t_last = t_first + (lines - 1) * line_period

    mount = {
        "roll": float(rng.uniform(-2e-3, 2e-3)),
        "pitch": float(rng.uniform(-2e-3, 2e-3)),
        "yaw": float(rng.uniform(-2e-3, 2e-3)),
    }
    slant = alt
    if kind == "focal_j2000eph":
        sign = 1.0 if seed % 2 == 0 else -1.0
        # Rx(r) (0, 0, -1) = (0, sin r, -cos r): r > 0 looks forward (+y = flight), and 20 deg
        # from the zenith axis is far from the Earth's limb (~65 deg at 700 km): it hits.
        mount["roll"] = sign * math.radians(20.0) + float(rng.uniform(-1e-3, 1e-3))
        slant = alt / math.cos(math.radians(20.0))
    ifov = gsd / slant

    c = 0.5 * (samples - 1)
    s = np.arange(samples, dtype=float)
    xn = (s - c) / c
    if kind in ("j2000_table", "itrf_table", "iers_lookvec"):
        psi_x0 = 0.05 + float(rng.uniform(-0.01, 0.01)) if kind == "itrf_table" else 0.002
        psi_y = (
            -(s - c) * ifov
            + float(rng.uniform(-3e-5, 3e-5)) * xn**2
            + float(rng.uniform(-5e-5, 5e-5))
        )
        psi_x = psi_x0 + float(rng.uniform(-3e-5, 3e-5)) * xn**2 + 2e-6 * xn
        look = {"psi_x": _lst(psi_x), "psi_y": _lst(psi_y)}
        if kind == "iers_lookvec":
            norm = 1.0 + 0.2 * (s / samples) + 0.05 * xn**2
            vecs = np.column_stack([-np.tan(psi_y), np.tan(psi_x), -np.ones(samples)])
            look = {"look_vectors": _rows(vecs * norm[:, None])}
    elif kind == "poly_hermite":
        k = c
        look = {
            "polynomial": {
                "psi_x": [-0.003, 2e-6, float(rng.uniform(-3e-5, 3e-5)), 1e-7],
                "psi_y": [
                    float(rng.uniform(-5e-5, 5e-5)),
                    -ifov * k,
                    float(rng.uniform(-3e-5, 3e-5)),
                    float(rng.uniform(-1e-6, 1e-6)),
                ],
                "center": c,
                "scale": k,
            }
        }
    else:  # focal_j2000eph
        pixel = 7.0e-6
        look = {
            "focal_plane": {
                "focal_length": pixel / ifov,
                "pixel_size": pixel,
                "center_sample": c + float(rng.uniform(-5, 5)),
            }
        }

    if kind == "poly_hermite":
        nodes = np.array([0.0, 400.0, 900.0, 1300.0, 1750.0, lines - 1.0])
        periods = line_period * (1.0 + rng.uniform(-2e-3, 2e-3, size=len(nodes) - 1))
        times = np.concatenate([[t_first], t_first + np.cumsum(np.diff(nodes) * periods)])
        line_time = {"lines": _lst(nodes), "times": _lst(times)}
        t_last = float(times[-1])
    else:
        line_time = {
            "reference_line": ref_line,
            "reference_time": t_ref,
            "line_period": line_period,
        }

    # --- ephemeris ------------------------------------------------------------------------
    eph_frame = "J2000" if kind == "focal_j2000eph" else "ITRF"
    e0 = math.floor(t_first) - 10.0 + round(float(rng.uniform(0, 0.9)), 3)
    eph_t = e0 + np.arange(0.0, math.ceil(t_last - e0) + 11.0, 1.0)
    pos, vel = [], []
    for t in eph_t:
        p, v = orbit.state(t)
        if eph_frame == "ITRF":
            p, v = earth.to_itrf(t, p, v)
        pos.append(p)
        vel.append(v)
    eph_interp = {
        "j2000_table": "lagrange8",
        "itrf_table": "lagrange8",
        "poly_hermite": "hermite",
        "focal_j2000eph": "lagrange8",
        "iers_lookvec": "lagrange6",
    }[kind]

    # --- attitude -------------------------------------------------------------------------
    att_frame = "ITRF" if kind == "itrf_table" else "J2000"
    a0 = t_first - 6.0 - round(float(rng.uniform(0, 0.2)), 3)
    att_t = a0 + 0.25 * np.arange(0, int(math.ceil((t_last + 6.0 - a0) / 0.25)) + 1)
    wob = [
        (
            float(rng.uniform(0.5e-5, 1.5e-5)),
            float(rng.uniform(0.1, 0.6)),
            float(rng.uniform(0, 2 * math.pi)),
        )
        for _ in range(3)
    ]
    bias = rng.uniform(-2e-4, 2e-4, size=3)
    quats = []
    for t in att_t:
        p, v = orbit.state(t)
        if att_frame == "ITRF":
            p, v = earth.to_itrf(t, p, v)
        r0 = _nadir_frame(p, v)
        ang = [
            bias[i] + amp * math.sin(2 * math.pi * f * t + ph) for i, (amp, f, ph) in enumerate(wob)
        ]
        quats.append(matrix_to_quaternion(r0 @ _small_rotation(*ang)))
    quats = np.array(quats)
    for i in range(1, len(quats)):  # sign-consistent ...
        if np.dot(quats[i], quats[i - 1]) < 0:
            quats[i] = -quats[i]
    att_interp = {
        "j2000_table": "slerp",
        "itrf_table": "slerp",
        "poly_hermite": "lagrange",
        "focal_j2000eph": "slerp",
        "iers_lookvec": "linear",
    }[kind]
    if att_interp == "lagrange":  # ... except where the spec says readers must fix the signs
        flips = rng.random(len(quats)) < 0.3
        quats[flips] = -quats[flips]

    scene = {
        "format": "orthorect-scene/1",
        "sensor": f"FOREIGN-{kind.upper()}",
        "image": {"lines": lines, "samples": samples},
        "epoch": epoch_text,
        "line_time": line_time,
        "look_angles": look,
        "mounting": mount,
        "attitude": {
            "frame": att_frame,
            "times": _lst(att_t),
            "quaternions": _rows(quats),
            "interpolation": att_interp,
        },
        "ephemeris": {
            "frame": eph_frame,
            "times": _lst(eph_t),
            "positions": _rows(pos),
            "velocities": _rows(vel),
            "interpolation": eph_interp,
        },
        "earth_orientation": eo,
        "extra": {
            "generator": "tests/foreign_scenes.py",
            "kind": kind,
            "seed": int(seed),
            "altitude_m": alt,
            "gsd_m": gsd,
        },
    }
    if kind in ("itrf_table", "poly_hermite"):
        scene["correction"] = {
            "psi_x": [
                float(rng.uniform(-2e-5, 2e-5)),
                float(rng.uniform(-2e-9, 2e-9)),
                float(rng.uniform(-2e-9, 2e-9)),
            ],
            "psi_y": [
                float(rng.uniform(-2e-5, 2e-5)),
                float(rng.uniform(-2e-9, 2e-9)),
                float(rng.uniform(-2e-9, 2e-9)),
            ],
        }
    return scene
