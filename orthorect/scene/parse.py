"""Each part of an ``orthorect-scene/1`` document validated into its :mod:`.camera` or
:mod:`.motion` class (the whole document: :func:`orthorect.scene.model.from_dict`)."""

from __future__ import annotations

import calendar
import math
import re
from typing import Any

import numpy as np

from .camera import Correction, LookAngles, Mounting
from .check import Checker, show
from .motion import Attitude, EarthOrientation, Ephemeris, Interpolation, LineTime

FRAMES = ("J2000", "ITRF")
_EPOCH_RE = re.compile(
    r"^(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2}(?:\.\d+)?)(Z|UTC|\+00:00)?$"
)


def parse_epoch(ck: Checker, value: Any) -> str:
    text = ck.string(value, "epoch")
    m = _EPOCH_RE.match(text.strip())
    if not m:
        raise ck.fail("epoch", f"not an ISO-8601 UTC time: {text!r}")
    y, mo, d, hh, mm = (int(g) for g in m.groups()[:5])
    sec = float(m.group(6))
    if not (1 <= mo <= 12 and 1 <= d <= calendar.monthrange(y, mo)[1] and hh < 24 and mm < 60
            and sec < 61):
        raise ck.fail("epoch", f"not a valid date/time: {text!r}")
    return text.strip()


def parse_line_time(ck: Checker, raw: Any) -> LineTime:
    obj = ck.obj(raw, "line_time")
    if "lines" in obj or "times" in obj:
        ck.unknown(obj, {"lines", "times"}, "line_time")
        lines = ck.array(ck.need(obj, "lines", "line_time"), "line_time.lines")
        times = ck.array(ck.need(obj, "times", "line_time"), "line_time.times")
        if lines.size != times.size or lines.size < 2:
            raise ck.fail("line_time", f"lines ({lines.size}) and times ({times.size}) must have "
                          "the same length, at least 2")
        ck.increasing(lines, "line_time.lines")
        ck.increasing(times, "line_time.times")
        return LineTime(lines=lines, times=times)
    ck.unknown(obj, {"reference_line", "reference_time", "line_period"}, "line_time")
    return LineTime(
        reference_line=ck.number(ck.need(obj, "reference_line", "line_time"),
                                 "line_time.reference_line"),
        reference_time=ck.number(ck.need(obj, "reference_time", "line_time"),
                                 "line_time.reference_time"),
        line_period=ck.number(ck.need(obj, "line_period", "line_time"), "line_time.line_period",
                              positive=True),
    )


def parse_look(ck: Checker, raw: Any, samples: int) -> LookAngles:
    obj = ck.obj(raw, "look_angles")
    p = "look_angles"
    if "polynomial" in obj:
        ck.unknown(obj, {"polynomial"}, p)
        poly = ck.obj(obj["polynomial"], f"{p}.polynomial")
        pp = f"{p}.polynomial"
        ck.unknown(poly, {"psi_x", "psi_y", "center", "scale"}, pp)
        scale = ck.number(poly.get("scale", 1.0), f"{pp}.scale")
        if scale == 0:
            raise ck.fail(f"{pp}.scale", "must not be 0")
        return LookAngles(
            "polynomial",
            coeffs_x=ck.array(ck.need(poly, "psi_x", pp), f"{pp}.psi_x"),
            coeffs_y=ck.array(ck.need(poly, "psi_y", pp), f"{pp}.psi_y"),
            center=ck.number(poly.get("center", 0.0), f"{pp}.center"),
            scale=scale,
        )
    if "focal_plane" in obj:
        ck.unknown(obj, {"focal_plane"}, p)
        fp = ck.obj(obj["focal_plane"], f"{p}.focal_plane")
        pp = f"{p}.focal_plane"
        ck.unknown(fp, {"focal_length", "pixel_size", "center_sample"}, pp)
        return LookAngles(
            "focal_plane",
            focal_length=ck.number(ck.need(fp, "focal_length", pp), f"{pp}.focal_length",
                                   positive=True),
            pixel_size=ck.number(ck.need(fp, "pixel_size", pp), f"{pp}.pixel_size",
                                 positive=True),
            center_sample=ck.number(ck.need(fp, "center_sample", pp), f"{pp}.center_sample"),
        )
    if "look_vectors" in obj:
        ck.unknown(obj, {"look_vectors"}, p)
        vec = ck.array(obj["look_vectors"], f"{p}.look_vectors", width=3)
        if vec.shape[0] != samples:
            raise ck.fail(f"{p}.look_vectors", f"{vec.shape[0]} vectors for {samples} samples")
        norms = np.linalg.norm(vec, axis=1)
        bad = np.flatnonzero(norms == 0)
        if bad.size:
            raise ck.fail(f"{p}.look_vectors[{int(bad[0])}]", "zero vector")
        return LookAngles("look_vectors", vectors=vec)
    ck.unknown(obj, {"psi_x", "psi_y"}, p)
    psi_x = ck.array(ck.need(obj, "psi_x", p), f"{p}.psi_x")
    psi_y = ck.array(ck.need(obj, "psi_y", p), f"{p}.psi_y")
    for name, arr in (("psi_x", psi_x), ("psi_y", psi_y)):
        if arr.size != samples:
            raise ck.fail(f"{p}.{name}", f"{arr.size} entries for {samples} samples")
        big = np.flatnonzero(np.abs(arr) >= math.pi / 2)
        if big.size:
            i = int(big[0])
            raise ck.fail(f"{p}.{name}[{i}]", f"|angle| >= pi/2 rad: {float(arr[i])!r}")
    return LookAngles("table", psi_x=psi_x, psi_y=psi_y)


def check_angles(ck: Checker, look: LookAngles, correction: Correction | None, lines: int,
                 samples: int) -> None:
    """The look angles of every sample (the polynomial evaluated, the correction added at the
    first and the last line) below pi/2 in size, as the table form's must be."""
    if look.kind not in ("table", "polynomial"):
        return
    s = np.arange(samples, dtype=np.float64)
    if look.kind == "table":
        psi = {"psi_x": look.psi_x, "psi_y": look.psi_y}
    else:
        x = (s - look.center) / look.scale
        with np.errstate(all="ignore"):
            psi = {k: np.polynomial.polynomial.polyval(x, c)
                   for k, c in (("psi_x", look.coeffs_x), ("psi_y", look.coeffs_y))}
    for k, angles in psi.items():
        checks = [] if look.kind == "table" else [(f"look_angles.polynomial.{k}", "", angles)]
        if correction is not None:
            c0, c1, c2 = getattr(correction, k)
            with np.errstate(all="ignore"):
                checks += [(f"correction.{k}", f"line {line:g}, ", angles + c0 + c1 * line
                            + c2 * s) for line in (0.0, lines - 1.0)]
        for key, at, a in checks:
            big = np.flatnonzero(~(np.abs(a) < math.pi / 2))
            if big.size:
                i = int(big[0])
                raise ck.fail(key, f"|angle| >= pi/2 rad at {at}sample {i}: {float(a[i])!r}")


def parse_mounting(ck: Checker, raw: Any) -> Mounting:
    if raw is None:
        return Mounting()
    obj = ck.obj(raw, "mounting")
    ck.unknown(obj, {"roll", "pitch", "yaw"}, "mounting")
    keys = ("roll", "pitch", "yaw")
    return Mounting(*(ck.number(obj.get(k, 0.0), f"mounting.{k}") for k in keys))


def sign_consistent(q: np.ndarray) -> np.ndarray:
    """Flip quaternions so that consecutive ones have a positive dot product (q ≡ −q)."""
    q = q.copy()
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return q


def _series(ck: Checker, raw: Any, p: str, keys: set[str], frames: str
            ) -> tuple[dict, str, np.ndarray]:
    """The object at ``p`` of time samples, its frame and its times (not yet checked to
    increase); ``frames`` is said where the frame is not one of :data:`FRAMES`."""
    obj = ck.obj(raw, p)
    ck.unknown(obj, keys, p)
    frame = ck.string(ck.need(obj, "frame", p), f"{p}.frame")
    if frame not in FRAMES:
        raise ck.fail(f"{p}.frame", f"unknown frame {frame!r} (expected {frames})")
    return obj, frame, ck.array(ck.need(obj, "times", p), f"{p}.times")


def _per_time(ck: Checker, obj: dict, p: str, key: str, width: int, times: np.ndarray,
              what: str) -> np.ndarray:
    """The ``width``-number rows ``obj[key]``, one per time."""
    rows = ck.array(ck.need(obj, key, p), f"{p}.{key}", width=width)
    if rows.shape[0] != times.size:
        raise ck.fail(f"{p}.{key}", f"{rows.shape[0]} {what} for {times.size} times")
    return rows


def _enough(ck: Checker, p: str, times: np.ndarray, interp: Interpolation) -> None:
    if times.size < max(2, interp.order):
        raise ck.fail(f"{p}.times", f"{times.size} samples, {interp.name} needs {interp.order}")


def parse_attitude(ck: Checker, raw: Any) -> Attitude:
    p = "attitude"
    obj, frame, times = _series(ck, raw, p, {"frame", "times", "quaternions", "interpolation"},
                                "J2000 or ITRF")
    q = _per_time(ck, obj, p, "quaternions", 4, times, "quaternions")
    ck.increasing(times, f"{p}.times")
    norms = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-2)
    if bad.size:
        i = int(bad[0])
        raise ck.fail(f"{p}.quaternions[{i}]", f"not a unit quaternion (norm {norms[i]:.6g}): "
                      f"{show(q[i].tolist())}")
    interp = ck.interpolation(obj.get("interpolation", "slerp"), f"{p}.interpolation",
                              ("linear", "slerp", "lagrange"))
    _enough(ck, p, times, interp)
    # leave unit quaternions bit-exact (a round trip through a file must not move them by 1 ulp)
    norms = np.where(np.abs(norms - 1.0) <= 8 * np.finfo(np.float64).eps, 1.0, norms)
    return Attitude(frame, times, sign_consistent(q / norms[:, None]), interp)


def parse_ephemeris(ck: Checker, raw: Any) -> Ephemeris:
    p = "ephemeris"
    obj, frame, times = _series(ck, raw, p, {"frame", "times", "positions", "velocities",
                                             "interpolation"}, "ITRF or J2000")
    pos = _per_time(ck, obj, p, "positions", 3, times, "positions")
    vel = None
    if "velocities" in obj and obj["velocities"] is not None:
        vel = _per_time(ck, obj, p, "velocities", 3, times, "velocities")
    ck.increasing(times, f"{p}.times")
    interp = ck.interpolation(obj.get("interpolation", "lagrange8"), f"{p}.interpolation",
                              ("linear", "lagrange", "hermite"))
    if interp.method == "hermite" and vel is None:
        raise ck.fail(f"{p}.interpolation", "'hermite' needs ephemeris.velocities")
    _enough(ck, p, times, interp)
    return Ephemeris(frame, times, pos, vel, interp)


def parse_eop(ck: Checker, raw: Any) -> EarthOrientation:
    if raw is None:
        return EarthOrientation()
    p = "earth_orientation"
    obj = ck.obj(raw, p)
    if "source" in obj:
        ck.unknown(obj, {"source"}, p)
        if obj["source"] != "iers":
            raise ck.fail(f"{p}.source", f"unknown source {show(obj['source'])} "
                          "(expected 'iers' or fixed dut1/xp/yp)")
        return EarthOrientation("iers")
    ck.unknown(obj, {"dut1", "xp", "yp"}, p)
    vals = [ck.number(ck.need(obj, k, p), f"{p}.{k}") for k in ("dut1", "xp", "yp")]
    if abs(vals[0]) > 1.0:
        raise ck.fail(f"{p}.dut1", f"|UT1-UTC| must be < 1 s, got {vals[0]!r}")
    return EarthOrientation("fixed", *vals)


def parse_correction(ck: Checker, raw: Any) -> Correction | None:
    if raw is None:
        return None
    p = "correction"
    obj = ck.obj(raw, p)
    ck.unknown(obj, {"psi_x", "psi_y"}, p)
    out = []
    for k in ("psi_x", "psi_y"):
        arr = ck.array(obj.get(k, [0.0, 0.0, 0.0]), f"{p}.{k}")
        if arr.size != 3:
            raise ck.fail(f"{p}.{k}", f"expected 3 numbers [a, b, c], got {arr.size}")
        out.append(arr)
    return Correction(*out)
