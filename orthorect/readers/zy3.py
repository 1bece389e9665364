"""ZY-3 (ZiYuan-3) nadir camera auxiliary files → :class:`~orthorect.scene.SceneModel`.

The product's own text formats (described in ``ZY3数据说明.txt``):

* ``*_att.txt`` -- ``attData_NN = { timeCode = ...; q1 = ...; ... q4 = ...; }`` blocks: the
  body → J2000 attitude quaternion, ``q4`` the scalar, ``v_J2000 = R(q) v_body`` (with the file's
  signs the body +z axis points at the geocentre);
* ``*_gps.txt`` -- ``gpsData_NN`` blocks: WGS84 (ITRF) position ``PX..PZ`` (m) and velocity
  ``VX..VZ`` (m/s) of the projection centre;
* ``*_imagingTime.txt`` -- ``RelLine Time deltaTime`` rows: the time of every image line;
* ``*.cbr`` -- a count, then ``index Fx Fy`` rows: the look angles (rad) of every CCD detector in
  the camera frame, the line of sight being ``(tan Fy, tan Fx, 1)`` with camera +z towards the
  ground (``Fx`` the across-track angle, ``Fy`` the along-track one);
* ``NAD.txt`` -- ``pitch = ...`` / ``roll = ...`` / ``yaw = ...``: the camera → body mounting.

Times: ``timeCode`` counts calendar seconds since 2009-01-01 00:00:00 UTC *without* leap seconds,
i.e. the UTC calendar time ``datetime(2009, 1, 1) + timedelta(seconds=timeCode)`` (each record's
``dateTime`` says the same instant, which the reader checks). The scene epoch is the whole UTC
second at or before the first line, so every scene time is ``timeCode - floor(timeCode_line0)``
exactly (no leap second can fall inside one scene): the reader keeps every ``timeCode`` as the
decimal written (a float64 of ~4e8 s steps by 6e-8 s) and subtracts the epoch before rounding.

Image coordinates: line ``i`` of the image is row ``i`` of the imaging-time file and sample ``j``
is detector ``j`` of the ``.cbr`` file (the format note: the first image pixel is aligned with the
0th look-angle pair), at pixel centres: the engine's 0-based convention, no shift. The image may
be narrower than the ``.cbr`` (the note says so): when the folder holds one image (``.tif`` /
``.jpg``) its size is the scene's, otherwise every detector and every imaging-time row is.

Other cameras and copies: the mounting file is ``NAD.txt``, else the one named like the ``.cbr``
(``FWD.cbr`` + ``FWD.txt``, prefixed names too), else the one ``*NAD*`` / ``*FWD*`` / ``*BWD*``
``.txt`` that is not an attitude, GPS, time, RPC or note file; with none, the mounting is zero
(logged). A ``.cbr`` may lack its count line (logged). The sensor name (``ZY3-NAD``, ``-FWD``,
``-BWD``) comes from the attitude file's name.

Camera frame: the engine's camera looks along ``-z`` (``u = (-tan psi_y, tan psi_x, -1)``), ZY-3's
along ``+z``. The mounting carries the extra half turn about the body y axis, so
``R_body<-cam = M_NAD · Ry(pi)`` and ``psi_x = Fx``, ``psi_y = Fy`` -- settled against the
provider's RPC of the scene (``zy3_rpc.txt``), which this model reproduces to a few thousandths of
a pixel (see ``tests/test_zy3.py``).
"""

from __future__ import annotations

import math
import os
import re
from datetime import datetime, timedelta
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from ..errors import SceneError
from ..model.los import mounting_matrix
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
from ._conventions import convention

TIME_ORIGIN = datetime(2009, 1, 1)  # UTC calendar, no leap seconds counted
_ASSIGN = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.*?)\s*;?\s*(//.*)?$")
_BLOCK = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(//.*)?$")


def _fail(path: Path, where: str, message: str) -> SceneError:
    return SceneError(f"{path}: {where}: {message}")


def timecode_to_utc(tc: float) -> datetime:
    """UTC calendar time of a ZY-3 ``timeCode`` (to the microsecond)."""
    return TIME_ORIGIN + timedelta(seconds=float(tc))


def _find(folder: Path, pattern: str, what: str) -> Path:
    hits = sorted(p for p in folder.glob(pattern) if p.is_file())
    if not hits:
        raise SceneError(f"{folder}: no {what} file ({pattern}) in the folder")
    if len(hits) > 1:
        names = ", ".join(p.name for p in hits)
        raise SceneError(f"{folder}: several {what} files ({pattern}): {names}")
    return hits[0]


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
        raise _fail(path, where, f"not a number: {text!r}") from None
    if not math.isfinite(x):
        raise _fail(path, where, f"not a finite number: {text!r}")
    return x


def _timecode(path: Path, where: str, text: str) -> Decimal:
    """A ``timeCode`` / ``Time`` value, exactly as written: about 4e8 s, where a float64 steps by
    6e-8 s, so the times keep their decimals until the scene epoch is subtracted."""
    try:
        d = Decimal(text.strip())
    except InvalidOperation:
        raise _fail(path, where, f"not a number: {text!r}") from None
    if not d.is_finite():
        raise _fail(path, where, f"not a finite number: {text!r}")
    return d


def _seconds_after(times: list[Decimal], t0: int) -> np.ndarray:
    """Scene times ``times - t0`` (s), subtracted exactly, then rounded once to float64."""
    return np.array([float(t - t0) for t in times])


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
                raise _fail(path, f"line {no}", "unexpected '{'")
            current = {}
            blocks.append((pending[0], pending[1], current))
            pending = None
            continue
        if line.startswith("}"):
            if current is None:
                raise _fail(path, f"line {no}", "unexpected '}'")
            current = None
            continue
        m = _BLOCK.match(line)
        if m and current is None:
            pending = (m.group(1), no)
            continue
        m = _ASSIGN.match(line)
        if not m:
            raise _fail(path, f"line {no}", f"cannot parse {line!r}")
        (current if current is not None else header)[m.group(1)] = m.group(2).strip()
    if current is not None or pending is not None:
        raise _fail(path, "end of file", "unterminated block")
    return header, blocks


def _records(path: Path, prefix: str, keys: tuple[str, ...]
             ) -> tuple[list[Decimal], np.ndarray]:
    """``timeCode`` (exact decimals) and the ``keys`` of every ``prefix*`` block, checked
    against ``dateTime``."""
    header, blocks = _parse_blocks(path)
    blocks = [b for b in blocks if b[0].startswith(prefix)]
    if not blocks:
        raise _fail(path, prefix, "no records")
    if "groupNumber" in header:
        n = _float(path, "groupNumber", header["groupNumber"])
        if n != len(blocks):
            raise _fail(path, "groupNumber", f"says {header['groupNumber']} records, the file "
                        f"holds {len(blocks)}")
    times = np.empty(len(blocks))
    exact: list[Decimal] = []
    values = np.empty((len(blocks), len(keys)))
    for i, (name, no, rec) in enumerate(blocks):
        for j, key in enumerate(("timeCode",) + keys):
            if key not in rec:
                raise _fail(path, f"{name}.{key}", f"missing (record at line {no})")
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
        raise _fail(path, f"{blocks[k][0]}.timeCode", f"times not increasing: {times[k]!r} "
                    f"follows {times[k - 1]!r}")
    return exact, values


def _check_datetime(path: Path, where: str, text: str, tc: float) -> None:
    """``"2013 03 07 04:26: 0.000001"`` must be the UTC time of ``tc`` (to 1 ms)."""
    m = re.fullmatch(r'"?\s*(\d{4})\s+(\d{1,2})\s+(\d{1,2})\s+(\d{1,2})\s*:\s*(\d{1,2})\s*:'
                     r'\s*(\d{1,2}(?:\.\d*)?)\s*"?', text)
    if not m:
        raise _fail(path, where, f"not a date and time: {text!r}")
    y, mo, d, hh, mi = (int(g) for g in m.groups()[:5])
    try:
        t = datetime(y, mo, d, hh, mi) + timedelta(seconds=float(m.group(6)))
    except ValueError:
        raise _fail(path, where, f"not a valid date and time: {text!r}") from None
    diff = (t - timecode_to_utc(tc)).total_seconds()
    if abs(diff) > 1e-3:
        raise _fail(path, where, f"{text} disagrees with timeCode {tc!r} "
                    f"({timecode_to_utc(tc).isoformat()} UTC) by {diff:.6f} s")


def read_attitude(path: Path) -> tuple[list[Decimal], np.ndarray]:
    """``timeCode`` (exact) and scalar-first body → J2000 quaternions of an ``*_att.txt`` file."""
    times, q = _records(path, "attData", ("q1", "q2", "q3", "q4"))
    q = q[:, [3, 0, 1, 2]]
    norms = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-3)
    if bad.size:
        i = int(bad[0])
        raise _fail(path, f"record {i + 1} q1..q4", f"not a unit quaternion (norm {norms[i]:.6g})")
    return times, q / norms[:, None]


def read_gps(path: Path) -> tuple[list[Decimal], np.ndarray, np.ndarray]:
    """``timeCode`` (exact), WGS84 positions and velocities of a ``*_gps.txt`` file."""
    header, _ = _parse_blocks(path)
    ctype = header.get("coordinateType", "WGS84").strip().upper()
    if ctype != "WGS84":
        raise _fail(path, "coordinateType", f"expected WGS84, got {header['coordinateType']!r}")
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
            raise _fail(path, f"line {no}", f"expected 'RelLine Time deltaTime', got {raw!r}")
        try:
            rel = int(parts[0])
        except ValueError:
            raise _fail(path, f"line {no} RelLine", f"not an integer: {parts[0]!r}") from None
        if rel != len(rows):
            raise _fail(path, f"line {no} RelLine", f"expected line {len(rows)}, got {rel}")
        rows.append(_timecode(path, f"line {no} Time", parts[1]))
    if len(rows) < 2:
        raise _fail(path, "Time", f"{len(rows)} line times, at least 2 needed")
    times = np.array([float(r) for r in rows])
    bad = np.flatnonzero(~(np.diff(times) > 0))
    if bad.size:
        k = int(bad[0]) + 1
        raise _fail(path, f"RelLine {k} Time", f"times not increasing: {times[k]!r} follows "
                    f"{times[k - 1]!r}")
    return rows


def read_cbr(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The (Fx, Fy) look angles (rad) of every detector of a ``.cbr`` file."""
    lines = [(no, raw) for no, raw in enumerate(_lines(path), start=1) if raw.strip()]
    if not lines:
        raise _fail(path, "count", "empty file")
    no, first = lines[0]
    if len(first.split()) == 3:  # no count line: the rows start at once (index Fx Fy)
        body, count = lines, len(lines)
        convention("zy3", f"{path.name} has no detector count line: every row is a detector")
    else:
        try:
            count = int(first.split()[0])
        except ValueError:
            raise _fail(path, f"line {no} count",
                        f"not an integer: {first.strip()!r}") from None
        body = lines[1:]
    if count <= 0 or len(body) != count:
        raise _fail(path, "count", f"says {count} detectors, the file holds {len(body)}")
    fx, fy = np.empty(count), np.empty(count)
    for k, (no, raw) in enumerate(body):
        parts = raw.split()
        if len(parts) != 3:
            raise _fail(path, f"line {no}", f"expected 'index Fx Fy', got {raw.strip()!r}")
        if not parts[0].isdigit() or int(parts[0]) != k:
            raise _fail(path, f"line {no} index", f"expected detector {k}, got {parts[0]!r}")
        fx[k] = _float(path, f"line {no} Fx", parts[1])
        fy[k] = _float(path, f"line {no} Fy", parts[2])
        if abs(fx[k]) >= math.pi / 2 or abs(fy[k]) >= math.pi / 2:
            raise _fail(path, f"line {no}", f"|angle| >= pi/2 rad: {raw.strip()!r}")
    return fx, fy


def read_mounting(path: Path) -> Mounting:
    """``NAD.txt``'s camera → body angles (rad); a missing angle is an error."""
    values: dict[str, str] = {}
    for no, raw in enumerate(_lines(path), start=1):
        line = raw.strip()
        if not line:
            continue
        m = _ASSIGN.match(line)
        if not m:
            raise _fail(path, f"line {no}", f"cannot parse {line!r}")
        values[m.group(1)] = m.group(2)
    angles = {}
    for key in ("roll", "pitch", "yaw"):
        if key not in values:
            raise _fail(path, key, "missing")
        angles[key] = _float(path, key, values[key])
    for key in ("Vroll", "Vpitch", "Vyaw"):
        if key in values and _float(path, key, values[key]) != 0.0:
            raise _fail(path, key, f"time-varying mounting is not supported: {values[key]!r}")
    return Mounting(angles["roll"], angles["pitch"], angles["yaw"])


def _wrap(a: float) -> float:
    """An angle in (-pi, pi]."""
    a = math.remainder(a, 2 * math.pi)
    return math.pi if a == -math.pi else a


def _euler_xyz(r: np.ndarray, near: Mounting) -> Mounting:
    """Angles of ``R = Rx(roll) · Ry(pitch) · Rz(yaw)`` with the signs of ``mounting_matrix``.

    Of the two solutions the one whose roll and yaw are nearest ``near``'s is returned.
    """
    # R[0,2] = -sin p; R[0,0] = cos p cos y; R[0,1] = -cos p sin y;
    # R[1,2] = -sin r cos p; R[2,2] = cos r cos p
    pitch = math.asin(max(-1.0, min(1.0, -r[0, 2])))
    yaw = math.atan2(-r[0, 1], r[0, 0])
    roll = math.atan2(-r[1, 2], r[2, 2])
    other = (roll + math.pi, math.pi - pitch, yaw + math.pi)
    cands = [tuple(_wrap(a) for a in c) for c in ((roll, pitch, yaw), other)]

    def distance(c: tuple[float, ...]) -> float:
        return abs(_wrap(c[0] - near.roll)) + abs(_wrap(c[2] - near.yaw))

    return Mounting(*min(cands, key=distance))


def camera_mounting(nad: Mounting) -> Mounting:
    """``R_body<-cam`` of the engine's camera (-z looking): ``M_NAD · Ry(pi)``.

    With NAD.txt's angles all zero (the product at hand) this is ``(roll, pitch, yaw) = (0, pi,
    0)``.
    """
    flip = np.diag([-1.0, 1.0, -1.0])  # Ry(pi): (-tan Fy, tan Fx, -1) -> (tan Fy, tan Fx, 1)
    want = mounting_matrix(nad) @ flip
    m = _euler_xyz(want, nad)
    if not np.allclose(mounting_matrix(m), want, atol=1e-12):  # pragma: no cover - gimbal lock
        raise SceneError(f"cannot express the mounting {nad} as roll/pitch/yaw angles")
    return m


def read_zy3(folder: str | os.PathLike, samples: int | None = None) -> SceneModel:
    """The scene model of a ZY-3 nadir product folder (see the module docstring).

    ``samples`` is the image width when it is smaller than the ``.cbr`` detector count (the
    image starts at detector 0); by default every detector is an image sample.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise SceneError(f"{folder}: not a folder")
    att_path = _find(folder, "*_att.txt", "attitude")
    gps_path = _find(folder, "*_gps.txt", "GPS ephemeris")
    time_path = _find(folder, "*_imagingTime.txt", "imaging time")
    cbr_path = _find(folder, "*.cbr", "look angle (.cbr)")
    nad_path = _mounting_file(folder, cbr_path)

    att_t, quats = read_attitude(att_path)
    gps_t, pos, vel = read_gps(gps_path)
    line_tc = read_imaging_time(time_path)
    fx, fy = read_cbr(cbr_path)
    if nad_path is None:
        nad = Mounting(0.0, 0.0, 0.0)
        convention("zy3", f"{folder}: no camera mounting file (NAD.txt): mounting angles taken "
                          "as zero (as the product at hand has them)")
    else:
        nad = read_mounting(nad_path)

    lines = len(line_tc)
    if samples is None:
        size = _image_size(folder)
        if size is None:
            samples = fx.size
            convention("zy3", "no single image (.tif/.jpg) in the product folder: the scene is as "
                              "wide as the .cbr has detectors and as long as the imaging-time "
                              "file has rows")
        else:
            image, height, samples = size
            if samples > fx.size:
                raise _fail(image, "width", f"{samples} samples, but {cbr_path.name} has "
                            f"{fx.size} detectors")
            if height > lines:
                raise _fail(image, "height", f"{height} lines, but {time_path.name} times "
                            f"{lines}")
            lines = height
            convention("zy3", "image size from the product's image file (its first line = "
                              "imaging-time row 0, its first sample = .cbr detector 0, as the "
                              "format note says)")
    if not 0 < samples <= fx.size:
        raise _fail(cbr_path, "count", f"{fx.size} detectors for an image of {samples} samples")
    line_tc = line_tc[:lines]

    _log_conventions()
    t0 = math.floor(line_tc[0])  # Decimal floor: exact
    epoch = timecode_to_utc(t0).strftime("%Y-%m-%dT%H:%M:%S.%fZ")
    return SceneModel(
        lines=lines,
        samples=int(samples),
        epoch=epoch,
        line_time=LineTime(lines=np.arange(lines, dtype=np.float64),
                           times=_seconds_after(line_tc, t0)),
        look_angles=LookAngles("table", psi_x=fx[:samples].copy(), psi_y=fy[:samples].copy()),
        attitude=Attitude("J2000", _seconds_after(att_t, t0), _sign_consistent(quats),
                          Interpolation("slerp")),
        ephemeris=Ephemeris("ITRF", _seconds_after(gps_t, t0), pos, vel,
                            Interpolation("lagrange", 8)),
        mounting=camera_mounting(nad),
        earth_orientation=EarthOrientation("iers"),
        sensor=_sensor_name(att_path),
        extra={"reader": "orthorect.readers.zy3", "timecode_origin": "2009-01-01T00:00:00 UTC",
               "timecode_epoch": float(t0), "nad_mounting": [nad.roll, nad.pitch, nad.yaw]},
        source=str(folder),
    )


CONVENTIONS = (
    "timeCode = UTC calendar seconds since 2009-01-01 00:00:00 without leap seconds (each "
    "record's dateTime says the same instant); the scene epoch is the whole second at or before "
    "line 0",
    "*_att.txt q1..q3 = vector part, q4 = scalar, body -> J2000 (v_J2000 = R(q) v_body); "
    "attitude slerped, WGS84 = ITRF ephemeris by 8-point Lagrange, IERS Earth orientation",
    "line of sight (tan Fy, tan Fx, 1) with camera +z to the ground: R_body<-cam = M_NAD * "
    "Ry(pi), psi_x = Fx, psi_y = Fy -- settled by the provider's RPC (zy3_rpc.txt, 0.003 px)",
    "NAD.txt roll/pitch/yaw as R = Rx(roll) Ry(pitch) Rz(yaw) with seed 000 eq. 4's signs -- "
    "unverified by data: the real product's angles are all zero",
    "pixel origin: line i = imaging-time row i, sample j = .cbr detector j (the format note), "
    "0-based pixel centres, no shift (mean RPC residual < 0.002 px)",
)


def _log_conventions() -> None:
    for text in CONVENTIONS:
        convention("zy3", text)


_NOT_MOUNTING = re.compile(r"(_att|_gps|_imagingtime|rpc|说明|readme)", re.IGNORECASE)


def _mounting_file(folder: Path, cbr_path: Path) -> Path | None:
    """The camera mounting file: ``NAD.txt``, else the ``.txt`` named like the ``.cbr``
    (``FWD.cbr`` + ``FWD.txt``, ``x_NAD.cbr`` + ``x_NAD.txt``), else the one ``*NAD*.txt`` /
    ``*FWD*.txt`` / ``*BWD*.txt`` that is not an attitude, GPS, time, RPC or note file; None
    when there is none; several candidates are an error."""
    for p in (folder / "NAD.txt", cbr_path.with_suffix(".txt")):
        if p.is_file():
            return p
    hits = sorted(p for p in folder.glob("*.txt") if p.is_file()
                  and re.search(r"(NAD|FWD|BWD)", p.stem, re.IGNORECASE)
                  and not _NOT_MOUNTING.search(p.name))
    if len(hits) > 1:
        raise SceneError(f"{folder}: several camera mounting files: "
                         f"{', '.join(p.name for p in hits)}")
    return hits[0] if hits else None


def _sensor_name(att_path: Path) -> str:
    """``ZY3-NAD`` / ``ZY3-FWD`` / ``ZY3-BWD`` / ``ZY3-MUX`` from the attitude file's name."""
    m = re.search(r"ZY3[_-]?(NAD|FWD|BWD|MUX)", att_path.name, re.IGNORECASE)
    return f"ZY3-{m.group(1).upper()}" if m else "ZY3"


def _image_size(folder: Path) -> tuple[Path, int, int] | None:
    """(file, lines, samples) of the one image of a product folder; None: none or several."""
    hits = [p for p in sorted(folder.iterdir()) if p.is_file()
            and p.suffix.lower() in (".tif", ".tiff", ".jpg", ".jpeg")]
    if len(hits) != 1:
        return None
    import warnings

    import rasterio
    from rasterio.errors import NotGeoreferencedWarning, RasterioIOError

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", NotGeoreferencedWarning)  # a level-1 image is not
            with rasterio.open(hits[0]) as ds:
                return hits[0], int(ds.height), int(ds.width)
    except RasterioIOError as exc:
        raise SceneError(f"{hits[0]}: the product's image does not open: {exc}") from None


def _sign_consistent(q: np.ndarray) -> np.ndarray:
    q = q.copy()
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return q
