"""A scene model written out as ZY-3 auxiliary files, the layout of ``shared/data/zy3/``.

:func:`write_zy3_aux` is the inverse of :func:`orthorect.readers.zy3.read_zy3`: the files it
writes read back as the same model (``orthorect import DIR``). It writes, each atomically
(temporary name in the folder, then ``os.replace``):

* ``<prefix>_att.txt`` -- a blank line, `` ##att parameter: ``, ``att_roll_fixed_error``,
  ``att_pitch_fixed_error``, ``att_yaw_fixed_error`` (0), ``AttMode = 0``, ``groupNumber``, then
  ``attData_01``, ``attData_02``, ... blocks (1-based, at least two digits, as in the real file;
  the format note's example starts at ``_00``) with ``timeCode``, ``dateTime``, ``eulor1..3``,
  ``roll_velocity``, ``pitch_velocity``, ``yaw_velocity``, ``q1..q4``;
* ``<prefix>_gps.txt`` -- a blank line, `` ##gps parameter: ``, ``coordinateType = WGS84``,
  ``dataType = GPS``, ``groupNumber``, then ``gpsData_NN`` blocks with ``timeCode``,
  ``dateTime``, ``PX PY PZ VX VY VZ``;
* ``<prefix>_imagingTime.txt`` -- ``RelLine\\t\\t\\t\\tTime\\t\\t\\t\\tdeltaTime``, then one
  ``RelLine\\tTime\\tdeltaTime`` row per image line, the numbers right-aligned in 39 columns;
* ``NAD.cbr`` -- the detector count, then ``%08d\\tFx\\tFy`` rows, the angles right-aligned in 20
  columns;
* ``NAD.txt`` -- ``starttime``, ``pitch``, ``Vpitch``, ``roll``, ``Vroll``, ``yaw``, ``Vyaw``
  (``key = value`` without ``;``, no newline after the last line).

Every file has CRLF line ends and ASCII text, as the real ones. ``NAD.cbr`` and ``NAD.txt`` keep
these names for every view (``read_zy3`` looks for ``NAD.txt``); ``prefix`` names the other three.

Conventions the writer had to choose (the reader's own are in :mod:`orthorect.readers.zy3`):

* **timeCode** -- UTC calendar seconds since 2009-01-01 00:00:00 without leap seconds. The scene
  epoch string (whatever its fraction of a second) is turned into an exact ``Decimal`` count of
  seconds and the exact binary value of each float64 scene time is added to it, so no rounding
  happens before printing. ``timeCode`` is printed with the real files' 10 decimals unless those
  would change the float64 the value reads as, then with 20; the imaging-time ``Time`` column
  with 20 decimals (the real file's width; its values are rounded to 1e-8 s and padded with
  zeros, ours are the exact value to 1e-20 s). *Limit*: a reader that parses ``timeCode`` into a
  float64 (``read_zy3`` does) holds it to the float64 spacing at ~1e8..5e8 s, ``2**-26`` s
  (1.5e-8 s) for 2011-2013 and ``2**-24`` s (6e-8 s) for 2017-2026, so line times arbitrary to
  the ulp come back rounded to that grid (half of it at most: 7.5e-9 s / 3.0e-8 s, i.e. about
  5e-5 / 2e-4 m along track); attitude and ephemeris times on whole quarter seconds come back
  exactly.
* **dateTime** -- the same instant rounded to the microsecond, ``"%04d %02d %02d %02d:%02d:%9.6f"``
  (the seconds space-padded: ``"2013 03 07 04:26: 0.000001"``, as in the real files).
* **deltaTime** -- the difference from the previous row's ``Time`` (row 0: its own ``Time``, the
  difference from zero), which is what the real file holds (its rows are 1560/2**22 s apart, row 0
  repeats its time). ``read_zy3`` does not read it.
* **eulor1..3**, ``*_velocity``, ``att_*_fixed_error``, ``AttMode`` -- written as 0. The
  body → orbit angles are not part of the rigorous model (the format note builds it from
  ``q1..q4``) and their convention is not pinned by it; ``read_zy3`` ignores them.
* **numbers** -- the shortest decimal that reads back as the same float64 (Python's ``repr``),
  in fixed point, padded with zeros to the real files' decimals (8 for ``q1..q4``, 10 for
  ``PX..VZ``, 16 for ``Fx``/``Fy``, 15 for the NAD angles): the real files' look where their
  precision is exact, more digits where it is not (a quaternion needs ~17, a look angle ~19).
* **quaternions** -- ``q1..q3`` the vector part, ``q4`` the scalar (body → J2000), the scene's
  own sign.
* **frames and interpolation** -- ZY-3 files hold a J2000 attitude and a WGS84 (= ITRF)
  ephemeris, and ``read_zy3`` assigns ``slerp`` and ``lagrange8`` and the IERS Earth orientation.
  A scene with anything else is refused (:class:`~orthorect.errors.SceneError`) rather than
  converted: an ITRF attitude turned into J2000 samples is slerped in another frame by the
  reader, i.e. a different model between samples, which the round trip would hide.
* **look angles** -- a ``table`` is written as it is, ``Fx = psi_x``, ``Fy = psi_y`` (the reader's
  mapping; the simulator's across-track angle is ``psi_y``, so its ``.cbr`` has the across-track
  angle in ``Fy``, where the real product has it in ``Fx``). ``polynomial``, ``focal_plane`` and
  ``look_vectors`` are converted to the angles of each detector (exact there; between detectors
  the reader interpolates the angles linearly, so the model differs there by the curvature of
  the original, < 1e-11 rad for the simulator's SPOT-5 camera). A ``correction``'s constant and
  sample terms are folded into the table (exact: they are linear in the sample); a line term is
  refused.
* **mounting** -- ``M_NAD = R_body<-cam · Ry(pi)``, the inverse of the reader's
  ``camera_mounting``, as ``roll``/``pitch``/``yaw`` of ``Rx · Ry · Rz``
  (:func:`orthorect.model.los.mounting_matrix`); of the two angle triples of that matrix the one
  is written that ``read_zy3`` turns back into the scene's own angles. The simulator's body frame
  has +z at the zenith (ZY-3's: at the geocentre), so its ``NAD.txt`` carries the half turn
  (angles near ``(0, pi, 0)``) plus the injected mounting errors.
* **lines** -- one row per image line; the time of line ``i`` is the linear law evaluated exactly
  (``Decimal``) or the scene's line-time table evaluated at ``i`` by the engine; ``read_zy3``
  makes a piecewise-linear table through the rows, the same model at and between lines.
"""

from __future__ import annotations

import math
import os
import re
from datetime import date, datetime, timedelta
from decimal import ROUND_HALF_EVEN, Decimal, localcontext
from pathlib import Path

import numpy as np

from ..errors import SceneError
from ..io.raster import atomic_path
from ..model.los import focal_plane_vector, look_angles, mounting_matrix, table_vector
from ..model.los import line_time as eval_line_time
from ..readers.zy3 import TIME_ORIGIN, camera_mounting
from ..scene import Interpolation, Mounting, SceneModel

CRLF = "\r\n"
_EPOCH = re.compile(r"(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2}(?:\.\d+)?)(Z|UTC|\+00:00)?")
_FLIP = np.diag([-1.0, 1.0, -1.0])  # Ry(pi)
_E10 = Decimal("1e-10")
_E20 = Decimal("1e-20")


# ----------------------------------------------------------------------------------------------
# numbers and times
# ----------------------------------------------------------------------------------------------


def _fixed(x: float, decimals: int) -> str:
    """Shortest round-trip decimal of ``x`` in fixed point, zero-padded to ``decimals``."""
    x = float(x)
    if not math.isfinite(x):
        raise SceneError(f"cannot write a non-finite number: {x!r}")
    whole, _, frac = format(Decimal(repr(x)), "f").partition(".")
    text = f"{whole}.{frac.ljust(decimals, '0')}"
    if float(text) != x:  # pragma: no cover - repr is the shortest round-trip decimal
        raise RuntimeError(f"{text} does not read back as {x!r}")
    return text


def epoch_timecode(epoch: str) -> Decimal:
    """The ZY-3 ``timeCode`` of a scene epoch (ISO-8601 UTC), exactly."""
    m = _EPOCH.fullmatch(epoch.strip())
    if not m:
        raise SceneError(f"epoch: not an ISO-8601 UTC time: {epoch!r}")
    y, mo, d, hh, mi = (int(g) for g in m.groups()[:5])
    sec = Decimal(m.group(6))
    if sec >= 60:
        raise SceneError(f"epoch: {epoch!r} is a leap second; ZY-3 timeCode does not count them")
    days = (date(y, mo, d) - TIME_ORIGIN.date()).days
    return Decimal(days * 86400 + hh * 3600 + mi * 60) + sec


def _timecodes(base: Decimal, times: np.ndarray) -> list[Decimal]:
    """``base + t`` exactly for float64 times (Decimal of a float is its exact binary value)."""
    with localcontext() as ctx:
        ctx.prec = 120
        return [base + Decimal(float(t)) for t in times]


def _timecode_text(tc: Decimal) -> str:
    """``timeCode`` with the real files' 10 decimals unless they change the float64 read."""
    with localcontext() as ctx:
        ctx.prec = 120
        ten = tc.quantize(_E10, rounding=ROUND_HALF_EVEN)
        if float(ten) == float(tc):
            return format(ten, "f")
        return format(tc.quantize(_E20, rounding=ROUND_HALF_EVEN), "f")


def _date_text(tc: Decimal) -> str:
    """``dateTime`` of a timeCode: the instant to the microsecond, as the real files print it."""
    us = int((tc * 1_000_000).to_integral_value(rounding=ROUND_HALF_EVEN))
    t: datetime = TIME_ORIGIN + timedelta(microseconds=us)
    return (f'"{t.year:04d} {t.month:02d} {t.day:02d} {t.hour:02d}:{t.minute:02d}:'
            f'{t.second:2d}.{t.microsecond:06d}"')


def _check_times(name: str, tcs: list[Decimal]) -> None:
    if tcs[0] < 0:
        raise SceneError(f"{name}: time {tcs[0]} s before 2009-01-01, ZY-3 timeCode origin")
    reads = [float(t) for t in tcs]
    bad = [i for i in range(1, len(reads)) if not reads[i] > reads[i - 1]]
    if bad:
        i = bad[0]
        raise SceneError(f"{name}: times {tcs[i - 1]} and {tcs[i]} read as the same or "
                         "decreasing float64 timeCode (read_zy3 needs increasing times)")


# ----------------------------------------------------------------------------------------------
# the model parts in the ZY-3 form
# ----------------------------------------------------------------------------------------------


def _line_times(scene: SceneModel, base: Decimal) -> list[Decimal]:
    lt = scene.line_time
    n = scene.lines
    if lt.is_table:
        return _timecodes(base, eval_line_time(lt, np.arange(n, dtype=np.float64)))
    with localcontext() as ctx:
        ctx.prec = 120
        t0, dt = Decimal(lt.reference_time), Decimal(lt.line_period)
        l0 = Decimal(lt.reference_line)
        return [base + t0 + dt * (Decimal(i) - l0) for i in range(n)]


def _detector_angles(scene: SceneModel) -> tuple[np.ndarray, np.ndarray]:
    """``(Fx, Fy)`` of every detector: ``psi_x``, ``psi_y`` at the integer samples."""
    la = scene.look_angles
    s = np.arange(scene.samples, dtype=np.float64)
    if la.kind == "table":
        fx, fy = la.psi_x.copy(), la.psi_y.copy()
    elif la.kind == "polynomial":
        fx, fy = look_angles(la, s)
    else:
        u = focal_plane_vector(la, s) if la.kind == "focal_plane" else table_vector(la, s)
        if np.any(u[:, 2] >= 0):
            i = int(np.flatnonzero(u[:, 2] >= 0)[0])
            raise SceneError(f"look_angles.{la.kind}: detector {i} does not look along -z "
                             "(no look angles for it)")
        # u ∝ (-tan psi_y, tan psi_x, -1)
        fx = np.arctan2(u[:, 1], -u[:, 2])
        fy = np.arctan2(-u[:, 0], -u[:, 2])
    corr = scene.correction
    if corr is not None:
        if corr.psi_x[1] != 0.0 or corr.psi_y[1] != 0.0:
            raise SceneError("correction: a line term (b) cannot be written to a ZY-3 .cbr "
                             f"(psi_x b = {corr.psi_x[1]!r}, psi_y b = {corr.psi_y[1]!r})")
        fx = fx + corr.psi_x[0] + corr.psi_x[2] * s
        fy = fy + corr.psi_y[0] + corr.psi_y[2] * s
    big = np.flatnonzero((np.abs(fx) >= math.pi / 2) | (np.abs(fy) >= math.pi / 2))
    if big.size:
        raise SceneError(f"look angles of detector {int(big[0])} reach pi/2")
    return np.asarray(fx, np.float64), np.asarray(fy, np.float64)


def _wrap(a: float) -> float:
    a = math.remainder(a, 2 * math.pi)
    return math.pi if a == -math.pi else a


def _euler_candidates(r: np.ndarray) -> list[Mounting]:
    """Both ``(roll, pitch, yaw)`` with ``mounting_matrix(m) == r`` (``Rx · Ry · Rz``)."""
    pitch = math.asin(max(-1.0, min(1.0, -r[0, 2])))
    yaw = math.atan2(-r[0, 1], r[0, 0])
    roll = math.atan2(-r[1, 2], r[2, 2])
    return [Mounting(roll, pitch, yaw),
            Mounting(_wrap(roll + math.pi), _wrap(math.pi - pitch), _wrap(yaw + math.pi))]


def nad_angles(mounting: Mounting) -> Mounting:
    """``NAD.txt``'s angles for an engine mounting: the inverse of the reader's
    ``camera_mounting`` (``M_NAD = R_body<-cam · Ry(pi)``), the triple that reads back as
    ``mounting``'s own angles (angles below 1e-14 rad written as 0 where that reads back as
    well: ``(0, pi, 0)``, the real product's engine mounting, gives NAD's ``(0, 0, 0)``)."""
    want = mounting_matrix(mounting)
    target = np.array([mounting.roll, mounting.pitch, mounting.yaw])

    def miss(nad: Mounting) -> float:
        back = camera_mounting(nad)
        return float(np.abs([_wrap(a) for a in np.array([back.roll, back.pitch, back.yaw])
                             - target]).sum())

    def snapped(m: Mounting) -> Mounting:  # sin(pi) = 1.2e-16 is no angle: write 0
        return Mounting(*(0.0 if abs(a) < 1e-14 else a for a in (m.roll, m.pitch, m.yaw)))

    cands = [c for m in _euler_candidates(want @ _FLIP) for c in (snapped(m), m)]
    best = min(cands, key=miss)  # the first of equals: the snapped one
    if not np.allclose(mounting_matrix(camera_mounting(best)), want, atol=1e-13, rtol=0):
        raise SceneError(f"mounting {mounting}: cannot be written as NAD.txt angles (gimbal "
                         "lock)")  # pragma: no cover - pitch of M_NAD at +-pi/2
    return best


def _check_scene(scene: SceneModel) -> None:
    att, eph = scene.attitude, scene.ephemeris
    if att.frame != "J2000":
        raise SceneError(f"attitude.frame: ZY-3 *_att.txt holds body -> J2000 quaternions, the "
                         f"scene's are {att.frame}; converting them would make read_zy3 slerp in "
                         "another frame (a different model between samples), so it is refused")
    if att.interpolation != Interpolation("slerp"):
        raise SceneError(f"attitude.interpolation: read_zy3 slerps the ZY-3 attitude, the scene "
                         f"uses {att.interpolation.name}")
    if eph.frame != "ITRF":
        raise SceneError(f"ephemeris.frame: ZY-3 *_gps.txt holds WGS84 (ITRF) positions, the "
                         f"scene's are {eph.frame}")
    if eph.interpolation != Interpolation("lagrange", 8):
        raise SceneError(f"ephemeris.interpolation: read_zy3 uses lagrange8 on the ZY-3 "
                         f"ephemeris, the scene uses {eph.interpolation.name}")
    if scene.earth_orientation.source != "iers":
        raise SceneError("earth_orientation: ZY-3 files carry none and read_zy3 uses the IERS "
                         "tables; the scene has fixed dut1/xp/yp")


# ----------------------------------------------------------------------------------------------
# the files
# ----------------------------------------------------------------------------------------------


def _att_text(tcs: list[Decimal], q: np.ndarray) -> str:
    zero = "0.00000000"
    out = ["", " ##att parameter: ", f"att_roll_fixed_error = {zero} ;",
           f"att_pitch_fixed_error = {zero} ;", f"att_yaw_fixed_error = {zero} ;",
           "AttMode = 0 ;", f"groupNumber = {len(tcs)} ;"]
    for i, (tc, qi) in enumerate(zip(tcs, q, strict=True), start=1):
        out += [f"attData_{i:02d} = ", "{",
                f"    timeCode = {_timecode_text(tc)} ;", f"    dateTime = {_date_text(tc)} ;"]
        out += [f"    {k} = {zero} ;" for k in ("eulor1", "eulor2", "eulor3", "roll_velocity",
                                                  "pitch_velocity", "yaw_velocity")]
        out += [f"    q{k} = {_fixed(qi[j], 8)} ;" for k, j in ((1, 1), (2, 2), (3, 3), (4, 0))]
        out.append("}")
    return CRLF.join(out) + CRLF


def _gps_text(tcs: list[Decimal], pos: np.ndarray, vel: np.ndarray) -> str:
    out = ["", " ##gps parameter: ", "coordinateType = WGS84 ;", "dataType = GPS ;",
           f"groupNumber = {len(tcs)} ;"]
    for i, tc in enumerate(tcs):
        out += [f"gpsData_{i + 1:02d} = ", "{",
                f"    timeCode = {_timecode_text(tc)} ;", f"    dateTime = {_date_text(tc)} ;"]
        out += [f"    P{k} = {_fixed(pos[i, j], 10)} ;" for j, k in enumerate("XYZ")]
        out += [f"    V{k} = {_fixed(vel[i, j], 10)} ;" for j, k in enumerate("XYZ")]
        out.append("}")
    return CRLF.join(out) + CRLF


def _imaging_time_text(tcs: list[Decimal]) -> str:
    out = ["RelLine\t\t\t\tTime\t\t\t\tdeltaTime"]
    prev = Decimal(0)
    with localcontext() as ctx:
        ctx.prec = 120
        for i, tc in enumerate(tcs):
            t = format(tc.quantize(_E20, rounding=ROUND_HALF_EVEN), "f")
            d = format((tc - prev).quantize(_E20, rounding=ROUND_HALF_EVEN), "f")
            out.append(f"{i}\t{t:>39}\t{d:>39}")
            prev = tc
    return CRLF.join(out) + CRLF


def _cbr_text(fx: np.ndarray, fy: np.ndarray) -> str:
    out = [str(fx.size)]
    out += [f"{k:08d}\t{_fixed(a, 16):>20}\t{_fixed(b, 16):>20}"
            for k, (a, b) in enumerate(zip(fx, fy, strict=True))]
    return CRLF.join(out) + CRLF


def _nad_text(nad: Mounting) -> str:
    zero = "0.000000000000000"
    return CRLF.join([f"starttime = {zero}", f"pitch = {_fixed(nad.pitch, 15)}",
                      f"Vpitch = {zero}", f"roll = {_fixed(nad.roll, 15)}", f"Vroll = {zero}",
                      f"yaw = {_fixed(nad.yaw, 15)}", f"Vyaw = {zero}"])


def write_zy3_aux(scene: SceneModel, folder: str | os.PathLike, *,
                  prefix: str = "DX_ZY3_NAD") -> dict[str, Path]:
    """Write ``scene`` as ZY-3 auxiliary files into ``folder`` (see the module docstring).

    Returns the paths written: keys ``att``, ``gps``, ``imaging_time``, ``cbr``, ``nad``.
    Raises :class:`~orthorect.errors.SceneError` for a scene the ZY-3 files cannot hold
    exactly, or a folder that already holds other ZY-3 files ``read_zy3`` could not tell apart.
    """
    folder = Path(folder)
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", prefix):
        raise SceneError(f"prefix {prefix!r}: letters, digits, '_', '.', '-' only")
    _check_scene(scene)
    paths = {"att": folder / f"{prefix}_att.txt", "gps": folder / f"{prefix}_gps.txt",
             "imaging_time": folder / f"{prefix}_imagingTime.txt", "cbr": folder / "NAD.cbr",
             "nad": folder / "NAD.txt"}
    folder.mkdir(parents=True, exist_ok=True)
    ours = set(paths.values())
    for pattern in ("*_att.txt", "*_gps.txt", "*_imagingTime.txt", "*.cbr"):
        others = sorted(p.name for p in folder.glob(pattern) if p not in ours)
        if others:
            raise SceneError(f"{folder}: already holds {', '.join(others)}; read_zy3 could not "
                             "tell the scenes apart (use an empty folder)")

    base = epoch_timecode(scene.epoch)
    att, eph = scene.attitude, scene.ephemeris
    att_tc = _timecodes(base, att.times)
    gps_tc = _timecodes(base, eph.times)
    line_tc = _line_times(scene, base)
    for name, tcs in (("attitude.times", att_tc), ("ephemeris.times", gps_tc),
                      ("line_time", line_tc)):
        _check_times(name, tcs)
    vel = eph.velocities
    if vel is None:  # informative only: lagrange8 does not use them
        vel = np.gradient(eph.positions, eph.times, axis=0, edge_order=2)
    fx, fy = _detector_angles(scene)

    texts = {
        "att": _att_text(att_tc, att.quaternions),
        "gps": _gps_text(gps_tc, eph.positions, vel),
        "imaging_time": _imaging_time_text(line_tc),
        "cbr": _cbr_text(fx, fy),
        "nad": _nad_text(nad_angles(scene.mounting)),
    }
    for key, text in texts.items():
        with atomic_path(paths[key]) as tmp:
            tmp.write_bytes(text.encode("ascii"))
    return paths
