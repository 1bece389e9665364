"""What ``orthorect info`` reports about a model: size, footprint, GSD, and the model kind's own
facts (for the rigorous model: time span, attitude, ephemeris, view angles)."""

from __future__ import annotations

import numpy as np

from .geomodel import GeoModel, corner_points


def corners(model: GeoModel) -> dict[str, tuple[float, float]]:
    """Image points (line, sample) of the four corner pixel centres and the centre."""
    return corner_points(model.lines, model.samples)


def describe(model: GeoModel, height: float = 0.0) -> dict:
    """A summary of the model at a reference height (m above the ellipsoid)."""
    cs = corners(model)
    ll = np.array([c[0] for c in cs.values()])
    ss = np.array([c[1] for c in cs.values()])
    lon, lat, _ = model.to_ground(ll, ss, np.full(ll.size, height))
    gsd_across, gsd_along = model.gsd(height)
    own = model.describe(height)
    d = {"source": model.name, "kind": model.kind, "sensor": own.pop("sensor", None),
         "lines": model.lines, "samples": model.samples}
    d.update({k: own.pop(k) for k in ("epoch", "time_first_line", "time_last_line",
                                      "duration_s", "covered_time", "attitude", "ephemeris",
                                      "look_angles") if k in own})
    d["reference_height_m"] = height
    d["footprint"] = {name: [float(lon[i]), float(lat[i])] for i, name in enumerate(cs)}
    d["gsd_along_m"], d["gsd_across_m"] = gsd_along, gsd_across
    d.update(own)
    return d


def format_text(d: dict) -> str:
    lines = [
        f"{d['source']}  ({d['sensor'] or 'unnamed sensor'})",
        f"  image            {d['lines']} lines x {d['samples']} samples",
    ]
    if "epoch" in d:
        lines += [
            f"  epoch            {d['epoch']}",
            f"  lines cover      {d['time_first_line']:.6f} .. {d['time_last_line']:.6f} s "
            f"({d['duration_s']:.3f} s)",
            f"  samples cover    {d['covered_time'][0]:.3f} .. {d['covered_time'][1]:.3f} s",
            f"  attitude         {d['attitude']}",
            f"  ephemeris        {d['ephemeris']}",
            f"  look angles      {d['look_angles']}",
        ]
    lines.append(f"  GSD              {d['gsd_across_m']:.3f} m across x "
                 f"{d['gsd_along_m']:.3f} m along")
    if "off_nadir_deg" in d:
        lines += [
            f"  view             off-nadir {d['off_nadir_deg']:.3f} deg, incidence "
            f"{d['incidence_deg']:.3f} deg, satellite azimuth "
            f"{d['satellite_azimuth_deg']:.2f} deg",
            f"  satellite height {d['satellite_height_km']:.3f} km",
        ]
    lines.append(f"  footprint at {d['reference_height_m']:g} m (lon, lat):")
    for name, (lon, lat) in d["footprint"].items():
        lines.append(f"    {name:26s} {lon:14.9f} {lat:14.9f}")
    return "\n".join(lines)
