"""Pléiades DIMAP v1.4 physical model (``PHRDIMAP_*.XML``) → :class:`~orthorect.scene.SceneModel`.

What is read (``PHR_Dimap_Document``):

* ``Raster_Dimensions/NROWS``, ``NCOLS``: the image size;
* ``Geometric_Data/Sensor_Model_Characteristics``:

  - ``UTC_Sensor_Model_Range/START``: the time of the first line, ``SENSOR_LINE_PERIOD`` (ms);
  - ``Sensor_Ephemeris/Point_List/Point``: ``LOCATION_VALUES`` (m), ``VELOCITY_VALUES`` (m/s),
    ``UTC_TIME`` -- ECEF (ITRF / WGS84) positions of the projection centre;
  - ``Sensor_Attitudes/Polynomial_Models/Q0..Q3`` (``DEGREE``, ``COEFFICIENTS``), ``OFFSET``,
    ``SCALE``: ``q_k(t) = sum c_i ((t - OFFSET) / SCALE)^i`` with ``t`` the UTC seconds of the
    day, ``Q0`` the scalar, ``v_ECEF = R(q) v_sensor``;
  - ``Sensor_Viewing_Model/Viewing_Directions/PsiX_Model``, ``PsiY_Model``: polynomials of the
    column.

Conventions (they reproduce the CNES direct-location grid of the scene,
``grids/P1BP--2018122638935449CP/GRID_*.tif``, to a fraction of a millimetre -- see
``tests/test_pleiades.py``):

* our 0-based pixel-centre line ``l`` is at ``t(l) = START + l * SENSOR_LINE_PERIOD``
  (the grid's 0.5-based row ``row`` is ``l + 0.5``);
* the look direction of our 0-based sample ``s`` in the sensor frame is
  ``(psi_Y(s), -psi_X(s), 1)`` with the polynomial values used directly (not their tangents):
  the scene's ``look_vectors`` form, camera frame = sensor frame, mounting identity;
* the attitude polynomials are sampled every ``SCALE / 1000`` s over their whole domain
  ``OFFSET ± SCALE`` and interpolated by 8-point Lagrange (frame ``ITRF``, no Earth
  orientation needed); the ephemeris points by 8-point Lagrange (frame ``ITRF``);
* no light-time or aberration correction.

The XML is parsed with :mod:`defusedxml` (no DTD, entity or external reference accepted).
"""

from __future__ import annotations

import math
import os
import re
from datetime import datetime, timedelta
from pathlib import Path
from xml.etree.ElementTree import Element

import numpy as np

from ..io.xml import children, local
from ..scene.camera import LookAngles
from ..scene.model import SceneModel
from ..scene.motion import Interpolation
from ._conventions import convention
from ._parse import element, fail, numbers, parse_dimap, seconds, text
from ._scene import check_size, itrf_scene

ATTITUDE_SAMPLES = 2001  # samples of the attitude polynomials over OFFSET ± SCALE
_TIME = re.compile(r"^\s*(\d{4})-(\d{2})-(\d{2})T(\d{2}):(\d{2}):(\d{2}(?:\.\d*)?)Z?\s*$")

__all__ = ["read_dimap_physical", "ATTITUDE_SAMPLES"]

CONVENTIONS = (
    "line l (0-based pixel centre) at START + l * SENSOR_LINE_PERIOD (CNES grid rows are "
    "l + 0.5) -- settled by the CNES direct-location grid (0.2 mm)",
    "look direction (psiY(s), -psiX(s), 1) with the polynomial values used directly (not "
    "tangents), s = the 0-based column; sensor frame = camera frame, mounting identity",
    "Q0 = scalar, sensor -> ECEF; attitude polynomials sampled every SCALE/1000 s, 8-point "
    "Lagrange; ephemeris 8-point Lagrange; no light-time or aberration correction",
)


def _number(path: Path, node: Element, where: str, *names: str) -> float:
    return float(numbers(path, *text(path, node, where, *names), 1)[0])


def _utc(path: Path, value: str, where: str) -> datetime:
    """``2018-12-26T10:48:55.4490000Z`` to the microsecond (further digits are rounded)."""
    m = _TIME.match(value)
    if not m:
        raise fail(path, where, f"not a UTC date and time: {value!r}")
    y, mo, d, hh, mi = (int(g) for g in m.groups()[:5])
    try:
        day = datetime(y, mo, d, hh, mi)
    except ValueError:
        raise fail(path, where, f"not a valid date and time: {value!r}") from None
    return day + timedelta(microseconds=round(float(m.group(6)) * 1e6))


def _polynomial(path: Path, node: Element, where: str) -> np.ndarray:
    """``<DEGREE>`` + ``<COEFFICIENTS>`` (constant first)."""
    deg = _number(path, node, where, "DEGREE")
    if deg != int(deg) or deg < 0:
        raise fail(path, f"{where}/DEGREE", f"not a degree: {deg!r}")
    return numbers(path, *text(path, node, where, "COEFFICIENTS"), int(deg) + 1)


def _polyval(c: np.ndarray, x: np.ndarray) -> np.ndarray:
    return np.polynomial.polynomial.polyval(x, c)


def read_dimap_physical(path: str | os.PathLike) -> SceneModel:
    """The scene model of a Pléiades DIMAP v1.4 ``PHRDIMAP_*.XML`` (see the module docstring)."""
    path = Path(path)
    convention("pleiades", *CONVENTIONS)
    root = parse_dimap(path)
    if local(root.tag) != "PHR_Dimap_Document":
        raise fail(path, local(root.tag) or "root", "not a Pléiades DIMAP v1 document "
                   "(root element is not <PHR_Dimap_Document>)")
    r = "PHR_Dimap_Document"
    lines = _number(path, root, r, "Raster_Dimensions", "NROWS")
    samples = _number(path, root, r, "Raster_Dimensions", "NCOLS")
    for name, v in (("NROWS", lines), ("NCOLS", samples)):
        if v != int(v) or v < 2:
            raise fail(path, f"{r}/Raster_Dimensions/{name}", f"not an image size: {v!r}")
    check_size(path, lines, samples, (f"{r}/Raster_Dimensions/NROWS",
                                      f"{r}/Raster_Dimensions/NCOLS"))
    lines, samples = int(lines), int(samples)

    smc, w = element(path, root, r, "Geometric_Data", "Sensor_Model_Characteristics")
    start = _utc(path, *text(path, smc, w, "UTC_Sensor_Model_Range", "START"))
    period_ms = _number(path, smc, w, "SENSOR_LINE_PERIOD")
    if not period_ms > 0:
        raise fail(path, f"{w}/SENSOR_LINE_PERIOD", f"not a positive period: {period_ms!r}")
    epoch = start.replace(microsecond=0)
    day = start.replace(hour=0, minute=0, second=0, microsecond=0)

    # -- ephemeris ------------------------------------------------------------------------
    point_list, ew = element(path, smc, w, "Sensor_Ephemeris", "Point_List")
    points = children(point_list, "Point")
    if len(points) < 8:
        raise fail(path, ew, f"{len(points)} <Point>, at least 8 needed (8-point Lagrange)")
    eph_t = np.empty(len(points))
    pos = np.empty((len(points), 3))
    vel = np.empty((len(points), 3))
    for k, pt in enumerate(points):
        pw = f"{ew}/Point[{k + 1}]"
        eph_t[k] = seconds(_utc(path, *text(path, pt, pw, "UTC_TIME")), epoch)
        pos[k] = numbers(path, *text(path, pt, pw, "LOCATION_VALUES"), 3)
        vel[k] = numbers(path, *text(path, pt, pw, "VELOCITY_VALUES"), 3)
    bad = np.flatnonzero(~(np.diff(eph_t) > 0))
    if bad.size:
        raise fail(path, f"{ew}/Point[{int(bad[0]) + 2}]/UTC_TIME", "times not increasing")

    # -- attitude: the polynomials sampled densely ----------------------------------------
    att, aw = element(path, smc, w, "Sensor_Attitudes")
    offset = _number(path, att, aw, "OFFSET")
    scale = _number(path, att, aw, "SCALE")
    if not scale > 0:
        raise fail(path, f"{aw}/SCALE", f"not a positive scale: {scale!r}")
    models, mw = element(path, att, aw, "Polynomial_Models")
    coeffs = [_polynomial(path, *element(path, models, mw, f"Q{i}")) for i in range(4)]
    x = np.linspace(-1.0, 1.0, ATTITUDE_SAMPLES)
    quats = np.stack([_polyval(c, x) for c in coeffs], axis=1)
    norms = np.linalg.norm(quats, axis=1)
    if np.any(np.abs(norms - 1.0) > 1e-2):
        i = int(np.argmax(np.abs(norms - 1.0)))
        raise fail(path, mw, f"not a unit quaternion at normalised time "
                   f"{x[i]:.4f} (norm {norms[i]:.6g})")
    quats /= norms[:, None]
    att_t = offset + scale * x - seconds(epoch, day)

    # -- line time and coverage -------------------------------------------------------------
    t0 = seconds(start, epoch)
    period = period_ms * 1e-3
    t_last = t0 + (lines - 1) * period
    for what, tt in (("attitude", att_t), ("ephemeris", eph_t)):
        if t0 < tt[0] or t_last > tt[-1]:
            raise fail(path, w, f"the {what} covers {tt[0]:.6f} .. {tt[-1]:.6f} s after "
                       f"{epoch.isoformat()}Z, the image lines {t0:.6f} .. {t_last:.6f} s")

    # -- viewing directions -----------------------------------------------------------------
    vd, vw = element(path, smc, w, "Sensor_Viewing_Model", "Viewing_Directions")
    cx = _polynomial(path, *element(path, vd, vw, "PsiX_Model"))
    cy = _polynomial(path, *element(path, vd, vw, "PsiY_Model"))
    s = np.arange(samples, dtype=np.float64)
    psi_x, psi_y = _polyval(cx, s), _polyval(cy, s)
    if np.max(np.abs(psi_x)) >= math.pi / 2 or np.max(np.abs(psi_y)) >= math.pi / 2:
        raise fail(path, vw, "|psi| >= pi/2 rad")
    vectors = np.stack([psi_y, -psi_x, np.ones(samples)], axis=1)

    return itrf_scene(
        path, lines=lines, samples=samples, epoch=epoch,
        reference_line=0.0, reference_time=t0, line_period=period,
        look=LookAngles("look_vectors", vectors=vectors),
        attitude_times=att_t, quaternions=quats,
        attitude_interpolation=Interpolation("lagrange", 8),
        ephemeris_times=eph_t, positions=pos, velocities=vel, sensor="PHR-PA",
        extra={"reader": "orthorect.readers.pleiades", "format": "DIMAP v1.4 physical model",
               "psi_x_coefficients": cx.tolist(), "psi_y_coefficients": cy.tolist(),
               "attitude_offset_s_of_day": offset, "attitude_scale_s": scale},
    )
