"""The full rigorous model of one scene (seed 000 eq. 12), evaluated directly.

``P = S(t) + m · R_ITRF←ref(t) · R(q(t)) · R_body←cam · u(p)`` where ``t`` is the line time,
``q(t)`` the attitude interpolated in its own frame, ``S(t)`` the ephemeris interpolated in its own
frame and both taken to ITRF with ``R_ITRF←J2000(t)`` at that same time when they are given in
J2000 (the spec's literal reading: interpolate, then rotate).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from ..earth import EarthRotation, ecef_to_geodetic, geodetic_to_ecef, up_vector
from ..errors import OutOfRangeError
from ..geomodel import GeoModel
from ..scene import SceneModel
from ..scene.limits import check_limits
from . import interp
from .locate import ground_at_height, image_from_ground, intersect_dem
from .los import line_time as _line_time
from .los import look_direction, mounting_matrix, quaternion_matrix, time_line


class SensorModel(GeoModel):
    """A scene model ready to evaluate: lines of sight in ITRF for image points; the rigorous
    :class:`~orthorect.geomodel.GeoModel`.

    All methods are vectorised over numpy arrays of points. ``extrapolate=False`` (the default)
    raises :class:`~orthorect.errors.OutOfRangeError` naming the line and the covered range when
    a line's time is outside the attitude or ephemeris samples.
    """

    kind = "rigorous"

    def __init__(self, scene: SceneModel):
        check_limits(scene)  # a scene built in memory too: before Earth rotation is tabulated
        self.scene = scene
        self.mounting = mounting_matrix(scene.mounting)
        att, eph = scene.attitude, scene.ephemeris
        self.t_first = max(att.times[0], eph.times[0])
        self.t_last = min(att.times[-1], eph.times[-1])
        self._earth: EarthRotation | None = None
        if "J2000" in (att.frame, eph.frame):
            eo = scene.earth_orientation
            fixed = eo.source == "fixed"
            lo = min(att.times[0], eph.times[0])
            hi = max(att.times[-1], eph.times[-1])
            self._earth = EarthRotation(
                scene.epoch, (lo, hi), dut1=eo.dut1 if fixed else None,
                xp=eo.xp if fixed else None, yp=eo.yp if fixed else None,
            )

    # -- time ------------------------------------------------------------------------------

    @property
    def lines(self) -> int:
        return self.scene.lines

    @property
    def samples(self) -> int:
        return self.scene.samples

    @property
    def name(self) -> str:
        return str(self.scene.source)

    def line_time(self, line: np.ndarray) -> np.ndarray:
        """Seed 000 eq. 1 (or the line-time table)."""
        return _line_time(self.scene.line_time, line)

    def time_line(self, t: np.ndarray) -> np.ndarray:
        return time_line(self.scene.line_time, t)

    @cached_property
    def covered_lines(self) -> tuple[float, float]:
        """The (fractional) line range whose times the attitude and ephemeris cover."""
        a, b = self.time_line(np.array([self.t_first, self.t_last]))
        return (float(min(a, b)), float(max(a, b)))

    def line_covered(self, line: np.ndarray) -> np.ndarray:
        t = self.line_time(line)
        return (t >= self.t_first) & (t <= self.t_last)

    def check_lines(self, line: np.ndarray) -> None:
        line = np.asarray(line, dtype=np.float64)
        ok = self.line_covered(line)
        if not np.all(ok):
            i = int(np.flatnonzero(~ok.ravel())[0])
            bad = line.ravel()[i]
            raise OutOfRangeError(
                f"{self.scene.source}: line {bad:.3f} (t = {self.line_time(bad):.6f} s) is "
                f"outside the covered time range [{self.t_first:.6f}, {self.t_last:.6f}] s "
                f"(lines {self.covered_lines[0]:.1f} to {self.covered_lines[1]:.1f})"
            )

    # -- platform --------------------------------------------------------------------------

    def earth(self, t: np.ndarray) -> np.ndarray:
        """``R_ITRF←J2000(t)``."""
        if self._earth is None:
            return np.broadcast_to(np.eye(3), np.shape(t) + (3, 3))
        return self._earth.matrix(t)

    def position(self, t: np.ndarray, extrapolate: bool = True) -> np.ndarray:
        """Projection centre ``S(t)`` in ITRF (m)."""
        eph = self.scene.ephemeris
        p = interp.interpolate_positions(eph.times, eph.positions, eph.velocities,
                                         eph.interpolation, t, extrapolate)
        if eph.frame == "J2000":
            p = np.einsum("...ij,...j->...i", self.earth(t), p)
        return p

    def body_rotation(self, t: np.ndarray, extrapolate: bool = True) -> np.ndarray:
        """``R_ITRF←body(t)`` (attitude interpolated in its frame, then taken to ITRF)."""
        att = self.scene.attitude
        q = interp.interpolate_quaternions(att.times, att.quaternions, att.interpolation, t,
                                           extrapolate)
        r = quaternion_matrix(q)
        if att.frame == "J2000":
            r = self.earth(t) @ r
        return r

    def camera_rotation(self, t: np.ndarray, extrapolate: bool = True) -> np.ndarray:
        """``R_ITRF←cam(t) = R_ITRF←ref · R(q) · R_body←cam`` (seed 000 eq. 9)."""
        return self.body_rotation(t, extrapolate) @ self.mounting

    def camera_direction(self, line: np.ndarray, sample: np.ndarray) -> np.ndarray:
        """Camera-frame unit look direction of image points (eqs. 2-3 and the other forms)."""
        return look_direction(self.scene.look_angles, self.scene.correction, line, sample)

    def los(self, line: np.ndarray, sample: np.ndarray,
            extrapolate: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Projection centre ``S`` and unit ITRF direction ``v`` of image points (eq. 12)."""
        line, sample = np.broadcast_arrays(np.asarray(line, np.float64),
                                           np.asarray(sample, np.float64))
        if not extrapolate:
            self.check_lines(line)
        t = self.line_time(line)
        s = self.position(t)
        r = self.camera_rotation(t)
        u = self.camera_direction(line, sample)
        v = np.einsum("...ij,...j->...i", r, u)
        return s, v

    def camera_frame(self, line: np.ndarray, xyz: np.ndarray) -> np.ndarray:
        """Direction ``R_cam←ITRF(t) · (P − S(t))`` of ground points seen from line ``line``."""
        t = self.line_time(line)
        s = self.position(t)
        r = self.camera_rotation(t)
        return np.einsum("...ji,...j->...i", r, xyz - s)

    # -- the GeoModel interface ------------------------------------------------------------

    def crop(self, line0: int, sample0: int, lines: int, samples: int) -> SensorModel:
        """The model of a crop of the image (:func:`~orthorect.scene.crop.crop_scene`)."""
        from ..scene.crop import crop_scene

        return SensorModel(crop_scene(self.scene, line0, sample0, lines, samples))

    def valid(self, line, sample) -> np.ndarray:
        """Inside the image and within the time range the attitude and ephemeris cover."""
        ok = super().valid(line, sample)
        return ok & self.line_covered(np.where(ok, line, 0.0))

    def to_ground(self, line, sample, h) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Eq. 11 then Newton on the height (:func:`~orthorect.model.locate.ground_at_height`)."""
        line, sample, h = np.broadcast_arrays(np.asarray(line, np.float64),
                                              np.asarray(sample, np.float64),
                                              np.asarray(h, np.float64))
        return ecef_to_geodetic(ground_at_height(self, line, sample, h))

    def to_ground_dem(self, line, sample, dem, extrapolate: bool = False
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The first crossing of the ray with the DEM (:func:`~orthorect.model.locate.
        intersect_dem`)."""
        return ecef_to_geodetic(intersect_dem(self, line, sample, dem, extrapolate=extrapolate))

    def to_image(self, lon, lat, h) -> tuple[np.ndarray, np.ndarray]:
        """Newton on eq. 13's angles (:func:`~orthorect.model.locate.image_from_ground`)."""
        return image_from_ground(self, geodetic_to_ecef(lon, lat, h))

    def gsd(self, h: float = 0.0) -> tuple[float, float]:
        """Across, along (m): ground distance between the centre pixel and its neighbours."""
        lc, sc = (self.lines - 1) / 2.0, (self.samples - 1) / 2.0
        q = ground_at_height(self, np.array([lc, lc + 1, lc]), np.array([sc, sc, sc + 1]),
                             np.full(3, float(h)))
        return float(np.linalg.norm(q[2] - q[0])), float(np.linalg.norm(q[1] - q[0]))

    def describe(self, h: float = 0.0) -> dict:
        """Sensor, epoch, times, attitude and ephemeris, view angles at the image centre."""
        sc = self.scene
        lc, scn = (self.lines - 1) / 2.0, (self.samples - 1) / 2.0
        q = ground_at_height(self, np.array([lc, lc + 1, lc]), np.array([scn, scn, scn + 1]),
                             np.full(3, float(h)))
        s, v = self.los(np.array([lc]), np.array([scn]))
        glon, glat, _ = ecef_to_geodetic(q[0])
        up = up_vector(glon, glat)
        incidence = _angle_deg(-v[0], up[0] if up.ndim > 1 else up)
        off_nadir = _angle_deg(v[0], -s[0] / np.linalg.norm(s[0]))
        # azimuth of the satellite seen from the ground point (clockwise from north)
        lo, la = np.radians(glon), np.radians(glat)
        east = np.array([-np.sin(lo), np.cos(lo), 0.0])
        north = np.array([-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)])
        azimuth = float(np.degrees(np.arctan2(-v[0] @ east, -v[0] @ north)) % 360)
        t = self.line_time(np.array([0.0, self.lines - 1.0]))
        return {
            "sensor": sc.sensor,
            "epoch": sc.epoch,
            "time_first_line": float(t[0]),
            "time_last_line": float(t[1]),
            "duration_s": float(abs(t[1] - t[0])),
            "covered_time": [float(self.t_first), float(self.t_last)],
            "attitude": f"{sc.attitude.frame}, {len(sc.attitude.times)} samples, "
                        f"{sc.attitude.interpolation.name}",
            "ephemeris": f"{sc.ephemeris.frame}, {len(sc.ephemeris.times)} samples, "
                         f"{sc.ephemeris.interpolation.name}",
            "look_angles": sc.look_angles.kind,
            "off_nadir_deg": off_nadir,
            "incidence_deg": incidence,
            "satellite_azimuth_deg": azimuth,
            "satellite_height_km": float(ecef_to_geodetic(s[0])[2] / 1000.0),
        }


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two vectors, accurate when small (atan2 of |a×b| and a·b)."""
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b))))
