"""The ZY-3 product's own text files (described in ``ZY3数据说明.txt``), each to arrays: the
attitude (``*_att.txt``), the GPS ephemeris (``*_gps.txt``), the line times
(``*_imagingTime.txt``), the detector look angles (``*.cbr``) and the camera mounting
(``NAD.txt``). Times are kept as the decimals written (:func:`_timecode`); what they mean, and
how the files make a scene, is :mod:`orthorect.readers.zy3`'s.
"""

from __future__ import annotations

import math
import re
from datetime import datetime, timedelta
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from ..errors import SceneError
from ..scene.camera import Mounting
from ._conventions import convention
from ._parse import fail

__all__ = ["TIME_ORIGIN", "timecode_to_utc", "read_attitude", "read_gps", "read_imaging_time",
           "read_cbr", "read_mounting"]

TIME_ORIGIN = datetime(2009, 1, 1)  # UTC calendar, no leap seconds counted
#: the ``timeCode`` values a product can hold (s): from the count's origin (2009; ZY-3 flies
#: since 2012) to 2110 -- beyond, a value is corrupted (and no calendar date past year 9999)
TIMECODE_RANGE = (0.0, 3.2e9)
_KEY = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*=")
_BLOCK = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(//.*)?$")


def _assignment(line: str) -> tuple[str, str] | None:
    """``key = value ;  // comment`` -> ``(key, value)``; None for another line. (Split by
    hand: the one regular expression of it backtracked in cubic time on long runs of blanks.)"""
    m = _KEY.match(line)
    if m is None:
        return None
    value = line[m.end():].split("//", 1)[0].strip()
    return m.group(1), (value[:-1].rstrip() if value.endswith(";") else value)


def timecode_to_utc(tc: float) -> datetime:
    """UTC calendar time of a ZY-3 ``timeCode`` (to the microsecond)."""
    return TIME_ORIGIN + timedelta(seconds=float(tc))


def _lines(path: Path) -> list[str]:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc.strerror or exc}") from None
    for enc in ("utf-8", "gb18030"):
        try:
            return data.decode(enc).splitlines()
        except UnicodeDecodeError:
            continue
    raise SceneError(f"{path}: not a text file")


def _float(path: Path, where: str, text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise fail(path, where, f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise fail(path, where, f"not a finite number: {text!r}")
    return x


def _timecode(path: Path, where: str, text: str) -> Decimal:
    """A ``timeCode`` / ``Time`` value, exactly as written: about 4e8 s, where a float64 steps by
    6e-8 s, so the times keep their decimals until the scene epoch is subtracted."""
    try:
        d = Decimal(text.strip())
    except InvalidOperation:
        raise fail(path, where, f"not a number: {text!r}") from None
    if not d.is_finite():
        raise fail(path, where, f"not a finite number: {text!r}")
    lo, hi = TIMECODE_RANGE
    if not lo <= d <= hi:
        raise fail(path, where, f"{text.strip()} s after 2009-01-01 is no ZY-3 time (expected "
                   f"{lo:g} .. {hi:g} s, 2009 to 2110)")
    return d


def _parse_blocks(path: Path) -> tuple[dict[str, str], list[tuple[str, int, dict[str, str]]]]:
    """Top-level ``key = value ;`` pairs and the ``name = { key = value ; ... }`` blocks."""
    header: dict[str, str] = {}
    blocks: list[tuple[str, int, dict[str, str]]] = []
    current: dict[str, str] | None = None
    pending: tuple[str, int] | None = None
    for no, raw in enumerate(_lines(path), start=1):
        line = raw.strip()
        if not line or line.startswith("//") or line.startswith("#"):
            continue
        if line.startswith("{"):
            if pending is None or current is not None:
                raise fail(path, f"line {no}", "unexpected '{'")
            current = {}
            blocks.append((pending[0], pending[1], current))
            pending = None
            continue
        if line.startswith("}"):
            if current is None:
                raise fail(path, f"line {no}", "unexpected '}'")
            current = None
            continue
        m = _BLOCK.match(line)
        if m and current is None:
            pending = (m.group(1), no)
            continue
        kv = _assignment(line)
        if kv is None:
            raise fail(path, f"line {no}", f"cannot parse {line[:80]!r}")
        (current if current is not None else header)[kv[0]] = kv[1]
    if current is not None or pending is not None:
        raise fail(path, "end of file", "unterminated block")
    return header, blocks


def _records(path: Path, prefix: str, keys: tuple[str, ...]
             ) -> tuple[list[Decimal], np.ndarray]:
    """``timeCode`` (exact decimals) and the ``keys`` of every ``prefix*`` block, checked
    against ``dateTime``."""
    header, blocks = _parse_blocks(path)
    blocks = [b for b in blocks if b[0].startswith(prefix)]
    if not blocks:
        raise fail(path, prefix, "no records")
    if "groupNumber" in header:
        n = _float(path, "groupNumber", header["groupNumber"])
        if n != len(blocks):
            raise fail(path, "groupNumber", f"says {header['groupNumber']} records, the file "
                        f"holds {len(blocks)}")
    times = np.empty(len(blocks))
    exact: list[Decimal] = []
    values = np.empty((len(blocks), len(keys)))
    for i, (name, no, rec) in enumerate(blocks):
        for j, key in enumerate(("timeCode",) + keys):
            if key not in rec:
                raise fail(path, f"{name}.{key}", f"missing (record at line {no})")
            if j == 0:
                exact.append(_timecode(path, f"{name}.{key}", rec[key]))
                times[i] = float(exact[-1])
            else:
                values[i, j - 1] = _float(path, f"{name}.{key}", rec[key])
        if "dateTime" in rec:
            _check_datetime(path, f"{name}.dateTime", rec["dateTime"], times[i])
    bad = np.flatnonzero(~(np.diff(times) > 0))
    if bad.size:
        k = int(bad[0]) + 1
        raise fail(path, f"{blocks[k][0]}.timeCode", f"times not increasing: {times[k]!r} "
                    f"follows {times[k - 1]!r}")
    return exact, values


def _check_datetime(path: Path, where: str, text: str, tc: float) -> None:
    """``"2013 03 07 04:26: 0.000001"`` must be the UTC time of ``tc`` (to 1 ms)."""
    m = re.fullmatch(r'"?\s*(\d{4})\s+(\d{1,2})\s+(\d{1,2})\s+(\d{1,2})\s*:\s*(\d{1,2})\s*:'
                     r'\s*(\d{1,2}(?:\.\d*)?)\s*"?', text)
    if not m:
        raise fail(path, where, f"not a date and time: {text!r}")
    y, mo, d, hh, mi = (int(g) for g in m.groups()[:5])
    try:
        t = datetime(y, mo, d, hh, mi) + timedelta(seconds=float(m.group(6)))
    except ValueError:
        raise fail(path, where, f"not a valid date and time: {text!r}") from None
    diff = (t - timecode_to_utc(tc)).total_seconds()
    if abs(diff) > 1e-3:
        raise fail(path, where, f"{text} disagrees with timeCode {tc!r} "
                    f"({timecode_to_utc(tc).isoformat()} UTC) by {diff:.6f} s")


def read_attitude(path: Path) -> tuple[list[Decimal], np.ndarray]:
    """``timeCode`` (exact) and scalar-first body → J2000 quaternions of an ``*_att.txt`` file."""
    times, q = _records(path, "attData", ("q1", "q2", "q3", "q4"))
    q = q[:, [3, 0, 1, 2]]
    norms = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-3)
    if bad.size:
        i = int(bad[0])
        raise fail(path, f"record {i + 1} q1..q4", f"not a unit quaternion (norm {norms[i]:.6g})")
    return times, q / norms[:, None]


def read_gps(path: Path) -> tuple[list[Decimal], np.ndarray, np.ndarray]:
    """``timeCode`` (exact), WGS84 positions and velocities of a ``*_gps.txt`` file."""
    header, _ = _parse_blocks(path)
    ctype = header.get("coordinateType", "WGS84").strip().upper()
    if ctype != "WGS84":
        raise fail(path, "coordinateType", f"expected WGS84, got {header['coordinateType']!r}")
    times, v = _records(path, "gpsData", ("PX", "PY", "PZ", "VX", "VY", "VZ"))
    return times, v[:, :3], v[:, 3:]


def read_imaging_time(path: Path) -> list[Decimal]:
    """The ``timeCode`` (exact) of every image line of an ``*_imagingTime.txt`` file."""
    rows = []
    for no, raw in enumerate(_lines(path), start=1):
        parts = raw.split()
        if not parts or (no == 1 and not parts[0].lstrip("+-").isdigit()):
            continue  # the "RelLine Time deltaTime" header, blank lines
        if len(parts) < 2:
            raise fail(path, f"line {no}", f"expected 'RelLine Time deltaTime', got {raw!r}")
        try:
            rel = int(parts[0])
        except ValueError:
            raise fail(path, f"line {no} RelLine", f"not an integer: {parts[0]!r}") from None
        if rel != len(rows):
            raise fail(path, f"line {no} RelLine", f"expected line {len(rows)}, got {rel}")
        rows.append(_timecode(path, f"line {no} Time", parts[1]))
    if len(rows) < 2:
        raise fail(path, "Time", f"{len(rows)} line times, at least 2 needed")
    times = np.array([float(r) for r in rows])
    bad = np.flatnonzero(~(np.diff(times) > 0))
    if bad.size:
        k = int(bad[0]) + 1
        raise fail(path, f"RelLine {k} Time", f"times not increasing: {times[k]!r} follows "
                    f"{times[k - 1]!r}")
    return rows


def read_cbr(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The (Fx, Fy) look angles (rad) of every detector of a ``.cbr`` file."""
    lines = [(no, raw) for no, raw in enumerate(_lines(path), start=1) if raw.strip()]
    if not lines:
        raise fail(path, "count", "empty file")
    no, first = lines[0]
    if len(first.split()) == 3:  # no count line: the rows start at once (index Fx Fy)
        body, count = lines, len(lines)
        convention("zy3", f"{path.name} has no detector count line: every row is a detector")
    else:
        try:
            count = int(first.split()[0])
        except ValueError:
            raise fail(path, f"line {no} count",
                        f"not an integer: {first.strip()!r}") from None
        body = lines[1:]
    if count <= 0 or len(body) != count:
        raise fail(path, "count", f"says {count} detectors, the file holds {len(body)}")
    fx, fy = np.empty(count), np.empty(count)
    for k, (no, raw) in enumerate(body):
        parts = raw.split()
        if len(parts) != 3:
            raise fail(path, f"line {no}", f"expected 'index Fx Fy', got {raw.strip()!r}")
        if not parts[0].isdigit() or int(parts[0]) != k:
            raise fail(path, f"line {no} index", f"expected detector {k}, got {parts[0]!r}")
        fx[k] = _float(path, f"line {no} Fx", parts[1])
        fy[k] = _float(path, f"line {no} Fy", parts[2])
        if abs(fx[k]) >= math.pi / 2 or abs(fy[k]) >= math.pi / 2:
            raise fail(path, f"line {no}", f"|angle| >= pi/2 rad: {raw.strip()!r}")
    return fx, fy


def read_mounting(path: Path) -> Mounting:
    """``NAD.txt``'s camera → body angles (rad); a missing angle is an error."""
    values: dict[str, str] = {}
    for no, raw in enumerate(_lines(path), start=1):
        line = raw.strip()
        if not line:
            continue
        kv = _assignment(line)
        if kv is None:
            raise fail(path, f"line {no}", f"cannot parse {line[:80]!r}")
        values[kv[0]] = kv[1]
    angles = {}
    for key in ("roll", "pitch", "yaw"):
        if key not in values:
            raise fail(path, key, "missing")
        angles[key] = _float(path, key, values[key])
    for key in ("Vroll", "Vpitch", "Vyaw"):
        if key in values and _float(path, key, values[key]) != 0.0:
            raise fail(path, key, f"time-varying mounting is not supported: {values[key]!r}")
    return Mounting(angles["roll"], angles["pitch"], angles["yaw"])
