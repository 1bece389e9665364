"""Accuracy reports as the papers print them (seed 000 tables 1-3, seed 001 table 1).

Ground errors at check (and control) points: each point's image coordinates are located at its
own height through the model and compared with its ground coordinates in a local east/north/up
frame: per axis max, min, mean absolute and RMSE, and the planimetric RMSE. Image errors: the
ground point projected into the image vs. the measured coordinates (px).
"""

from __future__ import annotations

import json

import numpy as np

from ..earth import geodetic_to_ecef, up_vector
from ..errors import OrthorectError
from ..gcps import GcpSet
from ..geomodel import GeoModel


def enu_errors(model: GeoModel, g: GcpSet) -> np.ndarray:
    """(n, 3) east/north/up error (m) of located minus surveyed ground points: each point's
    image coordinates located at its own height through the model (any kind)."""
    p = geodetic_to_ecef(*model.to_ground(g.line, g.sample, g.height))
    d = p - g.xyz
    lon, lat = np.radians(g.lon), np.radians(g.lat)
    east = np.stack([-np.sin(lon), np.cos(lon), np.zeros_like(lon)], axis=-1)
    north = np.stack([-np.sin(lat) * np.cos(lon), -np.sin(lat) * np.sin(lon), np.cos(lat)],
                     axis=-1)
    up = up_vector(g.lon, g.lat)
    return np.stack([np.sum(d * east, -1), np.sum(d * north, -1), np.sum(d * up, -1)], axis=-1)


def image_errors(model: GeoModel, g: GcpSet) -> np.ndarray:
    """(n, 2) projected minus measured (line, sample), px."""
    line, sample = model.to_image(g.lon, g.lat, g.height)
    return np.stack([line - g.line, sample - g.sample], axis=-1)


def axis_stats(e: np.ndarray) -> dict:
    a = np.abs(e)
    return {"max": float(a.max()), "min": float(a.min()), "mean_abs": float(a.mean()),
            "rmse": float(np.sqrt(np.mean(e * e)))}


def point_report(model: GeoModel, g: GcpSet) -> dict:
    """Statistics of one set of points (control or check)."""
    if len(g) == 0:
        return {"n": 0}
    enu = enu_errors(model, g)
    img = image_errors(model, g)
    return {
        "n": len(g),
        "E": axis_stats(enu[:, 0]), "N": axis_stats(enu[:, 1]),
        "planimetric_rmse_m": float(np.sqrt(np.mean(enu[:, 0] ** 2 + enu[:, 1] ** 2))),
        "image_line": axis_stats(img[:, 0]), "image_sample": axis_stats(img[:, 1]),
        "image_rmse_px": float(np.sqrt(np.mean(np.sum(img * img, axis=1)))),
        "points": [{"id": str(g.ids[i]), "e_m": float(enu[i, 0]), "n_m": float(enu[i, 1]),
                    "dline_px": float(img[i, 0]), "dsample_px": float(img[i, 1])}
                   for i in range(len(g))],
    }


def markdown_table(title: str, rep: dict) -> str:
    """A seed 000 table 1-style block: per axis max / min / mean abs / RMSE (m), planimetric."""
    if rep.get("n", 0) == 0:
        return f"**{title}**: no points\n"
    rows = [f"**{title}** ({rep['n']} points)", "",
            "| axis | max | min | mean abs | RMSE |", "|---|---|---|---|---|"]
    for ax, name in (("E", "E (m)"), ("N", "N (m)"), ("image_line", "line (px)"),
                     ("image_sample", "sample (px)")):
        s = rep[ax]
        rows.append(f"| {name} | {s['max']:.3f} | {s['min']:.3f} | {s['mean_abs']:.3f} | "
                    f"{s['rmse']:.3f} |")
    rows.append(f"| planimetric (m) | | | | {rep['planimetric_rmse_m']:.3f} |")
    rows.append(f"| image 2-D (px) | | | | {rep['image_rmse_px']:.3f} |")
    return "\n".join(rows) + "\n"


def plot_extent(model: GeoModel, g: GcpSet) -> tuple[float, float]:
    """(lines, samples) of a residual plot (:func:`orthorect.plots.residual_panels`): the
    image's, or the points' when the model states no size (an RPC file alone)."""
    try:
        return float(model.lines), float(model.samples)
    except OrthorectError:
        return float(np.max(g.line)) * 1.05 + 1, float(np.max(g.sample)) * 1.05 + 1


def dumps(rep: dict) -> str:
    return json.dumps(rep, indent=1)
