"""Nominal geometry of a simulated scene: a circular orbit, nadir-ish attitude, a camera.

The orbit is Keplerian and circular in J2000 (GCRS), placed so that the scene looks at a target
point; positions go to ITRF with ERFA's ``c2t06a`` called directly at every sample time (not the
engine's decomposed, interpolated form), velocities by central differences of the ITRF positions.
Body frame: ``z`` = zenith (away from the Earth), ``y`` = flight direction, ``x = y × z`` (right of
track); the camera looks along ``−z`` so that seed 000's ``u = (−tan ψy, tan ψx, −1)`` points down.
"""

from __future__ import annotations

import erfa
import numpy as np

from ..earth import GM, EarthRotation, geodetic_to_ecef
from ..geometry import rotvec_matrix
from ..model.los import matrix_quaternion
from ..scene import (
    Attitude,
    EarthOrientation,
    Ephemeris,
    Interpolation,
    LineTime,
    LookAngles,
    Mounting,
    SceneModel,
)
from .sensors import Sensor

R_EQ = 6378137.0


def _epoch(rng: np.random.Generator) -> str:
    """A morning (descending-node) acquisition on a random day of 2021-2024, whole seconds."""
    jd0 = erfa.dtf2d("UTC", 2021, 1, 1, 0, 0, 0.0)
    day = int(rng.integers(0, 4 * 365))
    secs = int(rng.integers(2 * 3600, 4 * 3600))
    y, mo, d, hmsf = erfa.d2dtf("UTC", 0, jd0[0], jd0[1] + day + secs / 86400.0)
    return f"{y:04d}-{mo:02d}-{d:02d}T{hmsf[0]:02d}:{hmsf[1]:02d}:{hmsf[2]:02d}.000000Z"


class Orbit:
    """A circular orbit through a target, with its nadir-pointing body frame, in J2000."""

    def __init__(self, sensor: Sensor, epoch: str, tc: float, lon: float, lat: float):
        self.a = R_EQ + sensor.altitude
        self.n = np.sqrt(GM / self.a**3)
        inc = np.radians(sensor.inclination_deg)
        earth = EarthRotation(epoch, (tc - 1, tc + 1))
        rt = earth.exact(np.array(tc))
        target = geodetic_to_ecef(lon, lat, 0.0)
        rj = rt.T @ (target / np.linalg.norm(target))
        # descending pass: argument of latitude in (90°, 270°)
        u_t = np.pi - np.arcsin(np.clip(rj[2] / np.sin(inc), -1, 1))
        alpha = np.arctan2(rj[1], rj[0])
        raan = alpha - np.arctan2(np.cos(inc) * np.sin(u_t), np.cos(u_t))
        # put the satellite behind (fore view) or ahead (aft view) of the target: a ray at
        # off-nadir angle v from radius a meets the sphere of radius r at the central angle
        # asin(a/r sin v) - v (the flat-Earth h tan v is 2 km short at 22 deg from 505 km)
        view = np.radians(sensor.along_view_deg)
        r_t = float(np.linalg.norm(target))
        a_sat = R_EQ + sensor.altitude
        gamma = np.arcsin(np.clip(a_sat / r_t * np.sin(abs(view)), -1, 1)) - abs(view)
        self.u0 = u_t - np.sign(view) * gamma
        self.p = np.array([np.cos(raan), np.sin(raan), 0.0])
        self.q = np.array([-np.cos(inc) * np.sin(raan), np.cos(inc) * np.cos(raan), np.sin(inc)])
        self.tc = tc

    def state(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        u = self.u0 + self.n * (np.asarray(t, np.float64) - self.tc)
        cu, su = np.cos(u)[..., None], np.sin(u)[..., None]
        r = self.a * (cu * self.p + su * self.q)
        v = self.a * self.n * (-su * self.p + cu * self.q)
        return r, v

    def body_matrix(self, t: np.ndarray) -> np.ndarray:
        """``R_J2000←body`` of the nominal nadir-pointing frame, columns x, y, z."""
        r, v = self.state(t)
        z = r / np.linalg.norm(r, axis=-1, keepdims=True)
        y = v - np.sum(v * z, axis=-1, keepdims=True) * z
        y /= np.linalg.norm(y, axis=-1, keepdims=True)
        x = np.cross(y, z)
        return np.stack([x, y, z], axis=-1)

    @property
    def ground_speed(self) -> float:
        return self.a * self.n * R_EQ / self.a


def make_scene(sensor: Sensor, rng: np.random.Generator, lines: int, samples: int,
               lon: float | None = None, lat: float | None = None,
               jitter: float = 1.0, roll_deg: float = 0.0) -> SceneModel:
    """The nominal scene model of a simulated acquisition; ``roll_deg`` turns the view across
    track (+: right of the flight direction; table cameras), so the footprint lies
    ``altitude · tan(roll)`` to the side of the target."""
    lon = float(rng.uniform(-5.0, 120.0)) if lon is None else lon
    lat = float(rng.uniform(20.0, 50.0)) if lat is None else lat
    epoch = _epoch(rng)
    eph_dt = 1.0 / sensor.ephemeris_rate_hz
    att_dt = 1.0 / sensor.attitude_rate_hz
    pad = max(6.0, 5.0 * eph_dt)
    tc = pad + 10.0  # scene centre, seconds after the epoch
    orbit = Orbit(sensor, epoch, tc, lon, lat)
    view = np.radians(sensor.along_view_deg)
    period = sensor.gsd_along / orbit.ground_speed
    duration = lines * period
    t_lo, t_hi = tc - duration / 2 - pad, tc + duration / 2 + pad

    # ephemeris: ITRF from J2000 with c2t06a itself at each sample
    eph_t = np.arange(np.floor(t_lo / eph_dt), np.ceil(t_hi / eph_dt) + 1) * eph_dt
    earth = EarthRotation(epoch, (eph_t[0] - 2, eph_t[-1] + 2))
    h = 0.05

    def itrf(t: np.ndarray) -> np.ndarray:
        r, _ = orbit.state(t)
        return np.einsum("...ij,...j->...i", earth.exact(t), r)

    pos = itrf(eph_t)
    vel = (itrf(eph_t + h) - itrf(eph_t - h)) / (2 * h)

    # attitude: nadir frame plus a slow wobble of a few µrad (so interpolation matters)
    att_t = np.arange(np.floor(t_lo / att_dt), np.ceil(t_hi / att_dt) + 1) * att_dt
    amp = rng.uniform(2e-6, 8e-6, 3) * jitter  # jitter = 0: a smooth attitude
    freq = rng.uniform(0.05, 0.4, 3)
    phase = rng.uniform(0, 2 * np.pi, 3)
    wob = amp * np.sin(2 * np.pi * freq * att_t[:, None] + phase)
    r_jb = orbit.body_matrix(att_t) @ rotvec_matrix(wob)

    slant = sensor.altitude / np.cos(view)
    centre = (samples - 1) / 2.0
    mounting = Mounting()
    if sensor.camera == "focal_plane":
        if roll_deg:
            raise ValueError(f"{sensor.name}: --roll is for the table cameras (zy3-*)")
        look = LookAngles("focal_plane", focal_length=sensor.focal_length,
                          pixel_size=sensor.pixel_size, center_sample=centre)
        mounting = Mounting(roll=view)  # eq. 4's r turns the view about X, i.e. along track
        attitude = Attitude("ITRF", att_t,
                            matrix_quaternion(earth.exact(att_t) @ r_jb),
                            Interpolation("linear"))
        ephemeris = Ephemeris("ITRF", eph_t, pos, vel, Interpolation("hermite"))
    else:
        # with u = (-tan psi_y, tan psi_x, -1), a step of tan psi_y turns the line of sight by
        # only cos(psi_x) of it across track: scale so that one detector spans gsd_across
        ifov = sensor.gsd_across / slant / np.cos(view)
        # field position on the full detector array (the image is its centre part): -1 .. 1 at
        # the array ends, so the lens curvature per pixel is that of the real camera
        x = (np.arange(samples) - centre) / (sensor.detectors / 2.0)
        # u_x = -tan psi_y points right of track: a roll to the right is psi_y = -roll
        psi_y = (-np.arctan((np.arange(samples) - centre) * ifov) + 2e-5 * x**2
                 - np.radians(roll_deg))
        psi_x = view + 1.5e-5 * x**2 - 3e-6 * x
        look = LookAngles("table", psi_x=psi_x, psi_y=psi_y)
        attitude = Attitude("J2000", att_t, matrix_quaternion(r_jb), Interpolation("slerp"))
        ephemeris = Ephemeris("ITRF", eph_t, pos, vel, Interpolation("lagrange", 8))
    return SceneModel(
        lines=lines,
        samples=samples,
        epoch=epoch,
        line_time=LineTime(reference_line=(lines - 1) / 2.0, reference_time=tc,
                           line_period=period),
        look_angles=look,
        attitude=attitude,
        ephemeris=ephemeris,
        mounting=mounting,
        earth_orientation=EarthOrientation("iers"),
        sensor=sensor.label,
        extra={"simulator": {"sensor": sensor.name, "target_lon": lon, "target_lat": lat}},
    )

