"""What ``orthorect info`` reports about a scene: size, time span, footprint, GSD, view angles."""

from __future__ import annotations

import numpy as np

from .earth import ecef_to_geodetic, up_vector
from .model.locate import ground_at_height
from .model.sensor import SensorModel


def corners(model: SensorModel) -> dict[str, tuple[float, float]]:
    """Image points (line, sample) of the four corner pixel centres and the centre."""
    lmax, smax = model.lines - 1.0, model.samples - 1.0
    return {
        "first-line-first-sample": (0.0, 0.0),
        "first-line-last-sample": (0.0, smax),
        "last-line-last-sample": (lmax, smax),
        "last-line-first-sample": (lmax, 0.0),
        "centre": (lmax / 2, smax / 2),
    }


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    """Angle between two vectors, accurate when small (atan2 of |a×b| and a·b)."""
    return float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b))))


def describe(model: SensorModel, height: float = 0.0) -> dict:
    """A summary of the scene at a reference height (m above the ellipsoid)."""
    sc = model.scene
    cs = corners(model)
    ll = np.array([c[0] for c in cs.values()])
    ss = np.array([c[1] for c in cs.values()])
    p = ground_at_height(model, ll, ss, np.full(ll.size, height))
    lon, lat, _ = ecef_to_geodetic(p)
    lc, scn = cs["centre"]
    # ground sample distance: ground distance between neighbouring pixels at the centre
    q = ground_at_height(model, np.array([lc, lc + 1, lc]), np.array([scn, scn, scn + 1]),
                         np.full(3, height))
    gsd_along = float(np.linalg.norm(q[1] - q[0]))
    gsd_across = float(np.linalg.norm(q[2] - q[0]))
    s, v = model.los(np.array([lc]), np.array([scn]))
    glon, glat, _ = ecef_to_geodetic(q[0])
    up = up_vector(glon, glat)
    incidence = _angle_deg(-v[0], up[0] if up.ndim > 1 else up)
    off_nadir = _angle_deg(v[0], -s[0] / np.linalg.norm(s[0]))
    # azimuth of the satellite seen from the ground point (clockwise from north)
    lo, la = np.radians(glon), np.radians(glat)
    east = np.array([-np.sin(lo), np.cos(lo), 0.0])
    north = np.array([-np.sin(la) * np.cos(lo), -np.sin(la) * np.sin(lo), np.cos(la)])
    azimuth = float(np.degrees(np.arctan2(-v[0] @ east, -v[0] @ north)) % 360)
    t = model.line_time(np.array([0.0, model.lines - 1.0]))
    return {
        "source": sc.source,
        "sensor": sc.sensor,
        "lines": sc.lines,
        "samples": sc.samples,
        "epoch": sc.epoch,
        "time_first_line": float(t[0]),
        "time_last_line": float(t[1]),
        "duration_s": float(abs(t[1] - t[0])),
        "covered_time": [float(model.t_first), float(model.t_last)],
        "attitude": f"{sc.attitude.frame}, {len(sc.attitude.times)} samples, "
                    f"{sc.attitude.interpolation.name}",
        "ephemeris": f"{sc.ephemeris.frame}, {len(sc.ephemeris.times)} samples, "
                     f"{sc.ephemeris.interpolation.name}",
        "look_angles": sc.look_angles.kind,
        "reference_height_m": height,
        "footprint": {name: [float(lon[i]), float(lat[i])] for i, name in enumerate(cs)},
        "gsd_along_m": gsd_along,
        "gsd_across_m": gsd_across,
        "off_nadir_deg": off_nadir,
        "incidence_deg": incidence,
        "satellite_azimuth_deg": azimuth,
        "satellite_height_km": float(ecef_to_geodetic(s[0])[2] / 1000.0),
    }


def format_text(d: dict) -> str:
    lines = [
        f"{d['source']}  ({d['sensor'] or 'unnamed sensor'})",
        f"  image            {d['lines']} lines x {d['samples']} samples",
        f"  epoch            {d['epoch']}",
        f"  lines cover      {d['time_first_line']:.6f} .. {d['time_last_line']:.6f} s "
        f"({d['duration_s']:.3f} s)",
        f"  samples cover    {d['covered_time'][0]:.3f} .. {d['covered_time'][1]:.3f} s",
        f"  attitude         {d['attitude']}",
        f"  ephemeris        {d['ephemeris']}",
        f"  look angles      {d['look_angles']}",
        f"  GSD              {d['gsd_across_m']:.3f} m across x {d['gsd_along_m']:.3f} m along",
        f"  view             off-nadir {d['off_nadir_deg']:.3f} deg, incidence "
        f"{d['incidence_deg']:.3f} deg, satellite azimuth {d['satellite_azimuth_deg']:.2f} deg",
        f"  satellite height {d['satellite_height_km']:.3f} km",
        f"  footprint at {d['reference_height_m']:g} m (lon, lat):",
    ]
    for name, (lon, lat) in d["footprint"].items():
        lines.append(f"    {name:26s} {lon:14.9f} {lat:14.9f}")
    return "\n".join(lines)
