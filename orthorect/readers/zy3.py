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
from decimal import Decimal
from pathlib import Path

import numpy as np

from ..errors import SceneError
from ..model.los import mounting_matrix
from ..scene.camera import LookAngles, Mounting
from ..scene.limits import check_limits
from ..scene.model import SceneModel
from ..scene.motion import Attitude, EarthOrientation, Ephemeris, Interpolation, LineTime
from ..scene.parse import sign_consistent
from ._conventions import convention
from ._parse import fail
from ._scene import epoch_text
from .zy3_files import (
    TIME_ORIGIN,
    read_attitude,
    read_cbr,
    read_gps,
    read_imaging_time,
    read_mounting,
    timecode_to_utc,
)

__all__ = ["read_zy3", "camera_mounting", "timecode_to_utc", "TIME_ORIGIN", "CONVENTIONS"]


def _find(folder: Path, pattern: str, what: str) -> Path:
    hits = sorted(p for p in folder.glob(pattern) if p.is_file())
    if not hits:
        raise SceneError(f"{folder}: no {what} file ({pattern}) in the folder")
    if len(hits) > 1:
        names = ", ".join(p.name for p in hits)
        raise SceneError(f"{folder}: several {what} files ({pattern}): {names}")
    return hits[0]


def _seconds_after(times: list[Decimal], t0: int) -> np.ndarray:
    """Scene times ``times - t0`` (s), subtracted exactly, then rounded once to float64."""
    return np.array([float(t - t0) for t in times])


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
                raise fail(image, "width", f"{samples} samples, but {cbr_path.name} has "
                            f"{fx.size} detectors")
            if height > lines:
                raise fail(image, "height", f"{height} lines, but {time_path.name} times "
                            f"{lines}")
            lines = height
            convention("zy3", "image size from the product's image file (its first line = "
                              "imaging-time row 0, its first sample = .cbr detector 0, as the "
                              "format note says)")
    if not 0 < samples <= fx.size:
        raise fail(cbr_path, "count", f"{fx.size} detectors for an image of {samples} samples")
    line_tc = line_tc[:lines]

    convention("zy3", *CONVENTIONS)
    t0 = math.floor(line_tc[0])  # Decimal floor: exact
    epoch = epoch_text(timecode_to_utc(t0))
    scene = SceneModel(
        lines=lines,
        samples=int(samples),
        epoch=epoch,
        line_time=LineTime(lines=np.arange(lines, dtype=np.float64),
                           times=_seconds_after(line_tc, t0)),
        look_angles=LookAngles("table", psi_x=fx[:samples].copy(), psi_y=fy[:samples].copy()),
        attitude=Attitude("J2000", _seconds_after(att_t, t0), sign_consistent(quats),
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
    files = {"image.lines": time_path, "image.samples": cbr_path, "attitude": att_path,
             "ephemeris": gps_path, "line_time": time_path}
    check_limits(scene, lambda key, message: fail(
        next(f for k, f in files.items() if key.startswith(k)), key, message))
    return scene


CONVENTIONS = (
    "timeCode = UTC calendar seconds since 2009-01-01 00:00:00 without leap seconds (each "
    "record's dateTime says the same instant); the scene epoch is the whole second at or before "
    "line 0",
    "*_att.txt q1..q3 = vector part, q4 = scalar, body -> J2000 (v_J2000 = R(q) v_body); "
    "attitude slerped, WGS84 = ITRF ephemeris by 8-point Lagrange, IERS Earth orientation",
    "line of sight (tan Fy, tan Fx, 1) with camera +z to the ground: R_body<-cam = M_NAD * "
    "Ry(pi), psi_x = Fx, psi_y = Fy -- settled by the provider's RPC (zy3_rpc.txt, 0.003 px)",
    "NAD.txt roll/pitch/yaw as R = Rx(roll) Ry(pitch) Rz(yaw) with the signs of Yan, Jiang & "
    "Wang (2013) eq. 4 -- unverified by data: the real product's angles are all zero",
    "pixel origin: line i = imaging-time row i, sample j = .cbr detector j (the format note), "
    "0-based pixel centres, no shift (mean RPC residual < 0.002 px)",
)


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
