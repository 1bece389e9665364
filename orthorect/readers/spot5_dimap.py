"""SPOT-5 DIMAP scene metadata (``METADATA.DIM``, ``Dimap_Document``) → scene model.

What is read (paths below ``Dimap_Document``):

* ``Dataset_Sources/Source_Information/Scene_Source/MISSION``, ``MISSION_INDEX`` (must be SPOT,
  5), ``INSTRUMENT``, ``INSTRUMENT_INDEX``: the sensor name;
* ``Raster_Dimensions/NCOLS``, ``NROWS``: the image size; ``Data_Processing/Regions_Of_Interest/
  Region_Of_Interest/COL_MIN``, ``ROW_MIN`` (optional): where a sub-image starts in the scene;
* ``Data_Strip/Sensor_Configuration/Time_Stamp/LINE_PERIOD`` (s), ``SCENE_CENTER_TIME`` (UTC),
  ``SCENE_CENTER_LINE``: line → time;
* ``Data_Strip/Sensor_Configuration/Instrument_Look_Angles_List/Instrument_Look_Angles/
  Look_Angles_List/Look_Angles``: ``DETECTOR_ID``, ``PSI_X``, ``PSI_Y`` (rad) of each detector;
* ``Data_Strip/Ephemeris/Points/Point``: ``Location`` (m), ``Velocity`` (m/s), ECEF (ITRF /
  WGS84), ``TIME`` (UTC). The ``Doris_Points`` (other units, the raw DORIS fixes) are not used;
* ``Data_Strip/Satellite_Attitudes/Corrected_Attitudes/Corrected_Attitude/Angles``: ``TIME``,
  ``YAW``, ``PITCH``, ``ROLL`` (rad), ``OUT_OF_RANGE``.

Conventions. The model is the one ``orthorect.readers.spot5`` proved on OSSIM's results for the
same sensor (0.41 mm): look direction ``(-tan psi_y, tan psi_x, -1)`` (the ``table`` form,
mounting identity), OSSIM's pitch/roll/yaw matrix ``R_orbit<-body`` and the orbital frame from
the ECEF position and velocity (:func:`~orthorect.readers.spot5.attitude_matrix`,
:func:`~orthorect.readers.spot5.orbital_frame`), body → ITRF quaternions formed at every attitude
sample. What the DIMAP form adds, settled against OSSIM's own reading of this format
(``ossimSpotDimapSupportData``, ``ossimSpot5Model``) and then by the file's own ground points:

* image coordinates: DIMAP rows and columns count from 1 at pixel centres
  (``Raster_CS/PIXEL_ORIGIN`` 1); our 0-based ``(line, sample)`` is ``(row - 1, col - 1)``,
  and ``t(line) = SCENE_CENTER_TIME + LINE_PERIOD * (line - (SCENE_CENTER_LINE - 1))`` (minus
  ``ROW_MIN - 1`` for a sub-image; OSSIM does the same). A half-line shift misses the
  reference corners by 2.5 m;
* detectors: sample ``s`` takes the look angles of ``DETECTOR_ID = s + 1`` (plus ``COL_MIN - 1``
  for a sub-image), linear between detectors. The IDs must be consecutive and cover every
  column; more detectors than columns is allowed (the first ones are used, by ID), fewer is an
  error. On ``hrs_antarctica_METADATA.DIM.xml`` (a copy cropped to the first 300 of the 12000
  HRS detectors, ``NCOLS`` 300 to match) the scene is 300 samples wide; its tie points and the
  location polynomials still describe the full 12000-column scene;
* attitude: the ``Corrected_Attitudes`` angles (``PITCH``, ``ROLL``, ``YAW`` of the satellite
  with respect to the orbital frame, 8 Hz), as OSSIM takes them; samples flagged
  ``OUT_OF_RANGE`` other than ``N`` are left out (as OSSIM does). The ``Raw_Attitudes`` (AOCS
  angles and ``Angular_Speeds``) and the star-tracker quaternions are not used: the raw angles
  miss the reference corners by 1.1 km, and a file without corrected attitudes is refused. The
  quaternions are slerped (= OSSIM's linear interpolation of the angles; 8-point Lagrange on them
  misses by 3 m);
* where the image lines run past the corrected attitude samples (by 0.017 s at the start and
  0.18 s at the end on the reference file), the angles are extrapolated linearly from the two end
  samples, as OSSIM does (holding the end values instead misses the last-line corner by 0.15 m
  instead of 0.04 m); more than ``MAX_ATTITUDE_EXTRAPOLATION`` s is an error;
* ephemeris by 8-point Lagrange (OSSIM's), frame ITRF, no Earth orientation needed;
* times: every time in the file is UTC as written (no scale conversion: the line, attitude
  and ephemeris times share it); the scene epoch is the whole second of ``SCENE_CENTER_TIME``.

Proof, on ``hrs_antarctica_METADATA.DIM.xml`` (``tests/test_spot5_dimap.py``):

* the file's own ground points: the ``Dataset_Frame`` vertices / ``Tie_Point`` s at column 1
  (rows 1 and 96168, height 0 m: ``TIE_POINT_CRS_Z``), given to 1e-6 deg (0.11 m in latitude),
  are reproduced to 0.027 m and 0.037 m (0.005 line, 0.003 sample); the corners at column 12000
  and the scene centre lie outside the 300 cropped detectors;
* the ``Simplified_Location_Model`` (found: ``Direct_Location_Model`` gives lon = lc·T, lat =
  pc·T with ``T = (1, row, col, row·col, row², col²)``, 1-based; ``Reverse_Location_Model``
  gives row = lc·G, col = pc·G with ``G = (1, lat, lon, lat·lon, lat², lon²)``, degrees; both at
  0 m, the tie points' height, where of -500..3000 m their largest residuals are smallest): the
  file states no accuracy for it (the only ``ERROR_ESTIMATION`` elements are those of the
  ``Doris_Points``, i.e. the orbit's), and it is a second-degree fit to a 480 km strip at
  77-80° S: it misses the file's own four corner tie points by 0.79-1.05 km and the direct →
  reverse round trip drifts by up to 243 rows and 118 columns. Against it, over 49 x 7 points of
  the 300 columns at 0 m, the rigorous model differs from the direct polynomial by 1073 m max,
  651 m median (156 / 97 rows, 89 / 45 columns) and from the reverse one by 107 / 58 rows,
  26 / 17 columns (574 / 343 m; max / median): less than the polynomials' disagreement with
  each other. With the raw AOCS angles instead the same figures grow to 1812 / 1237 m and
  314 / 212 rows, 57 / 31 columns.

The XML is parsed with :mod:`defusedxml` (no DTD, entity or external reference accepted); every
error is a :class:`~orthorect.errors.SceneError` naming the file, the element path and the value.
"""

from __future__ import annotations

import math
import os
import re
from datetime import datetime, timedelta
from pathlib import Path
from xml.etree.ElementTree import Element

import numpy as np

from ..errors import SceneError
from ..io.xml import child, children, local
from ..scene.camera import LookAngles
from ..scene.model import SceneModel
from ..scene.motion import Interpolation
from ._conventions import convention
from ._parse import element, fail, parse_dimap, seconds, text
from ._scene import check_size, itrf_scene
from .spot5 import body_quaternions

#: the largest count (size, index, detector ID) a DIMAP file holds: 2^31 - 1, beyond any
#: image (the image size has its own bound, :data:`orthorect.scene.limits.MAX_LINES`)
MAX_COUNT = 2**31 - 1

__all__ = ["read_spot5_dimap", "MAX_ATTITUDE_EXTRAPOLATION", "CONVENTIONS"]

READER = "spot5-dimap"
MAX_ATTITUDE_EXTRAPOLATION = 1.0  # s of image lines past the corrected attitude samples
_TIME = re.compile(r"^\s*(\d{4})-(\d{2})-(\d{2})T(\d{2}):(\d{2}):(\d{2})(\.\d*)?Z?\s*$")
_ORBIT_RADIUS = (6.5e6, 8.0e6)  # m: a SPOT orbit, to catch other units (the DORIS points' cm)

CONVENTIONS = (
    "image (row, col) of the DIMAP counts from 1 at pixel centres (PIXEL_ORIGIN 1): our 0-based "
    "(line, sample) = (row - 1, col - 1); t(line) = SCENE_CENTER_TIME + LINE_PERIOD * (line - "
    "(SCENE_CENTER_LINE - 1)), UTC as written, epoch the whole second of SCENE_CENTER_TIME "
    "(OSSIM's reading; the file's corner tie points to 0.04 m)",
    "sample s takes the look angles of DETECTOR_ID s + 1 (+ Region_Of_Interest COL_MIN - 1), "
    "line of sight (-tan PSI_Y, tan PSI_X, -1), linear between detectors; the scene is NCOLS "
    "samples wide, using the detectors those IDs name",
    "attitude: Corrected_Attitudes angles PITCH, ROLL, YAW w.r.t. the orbital frame (Z = P/|P|, "
    "X = V x Z), OSSIM's SPOT-5 matrix, slerped; Raw_Attitudes, Angular_Speeds and star-tracker "
    "quaternions unused; ephemeris Points by 8-point Lagrange, ITRF",
)
_EXTRAPOLATED = ("image lines past the corrected attitude samples (by at most "
                 f"{MAX_ATTITUDE_EXTRAPOLATION:g} s): angles extrapolated linearly from the two "
                 "end samples, as OSSIM does")
_DROPPED = "attitude samples flagged OUT_OF_RANGE other than N are left out, as OSSIM does"


# ----------------------------------------------------------------------------------------------
# element access: every failure names the file, the element path and the value
# ----------------------------------------------------------------------------------------------


class _Doc:
    def __init__(self, path: Path):
        self.path = path

    def fail(self, where: str, message: str) -> SceneError:
        return fail(self.path, where, message)

    def node(self, node: Element, where: str, *names: str) -> tuple[Element, str]:
        """The element reached from ``node`` through the child tags ``names``, and its path."""
        return element(self.path, node, where, *names)

    def text(self, node: Element, where: str, *names: str) -> tuple[str, str]:
        """The stripped text of an element that must be present and not empty."""
        value, where = text(self.path, node, where, *names)
        if not value:
            raise self.fail(where, "empty")
        return value, where

    def value(self, node: Element, where: str, *names: str) -> float:
        text, where = self.text(node, where, *names)
        try:
            v = float(text)
        except ValueError:
            raise self.fail(where, f"not a number: {text[:80]!r}") from None
        if not math.isfinite(v):
            raise self.fail(where, f"not finite: {text!r}")
        return v

    def count(self, node: Element, where: str, *names: str, minimum: int = 1) -> int:
        text, w = self.text(node, where, *names)
        try:
            v = int(text)
        except ValueError:
            raise self.fail(w, f"not an integer: {text[:80]!r}") from None
        if v < minimum:
            raise self.fail(w, f"{v} is less than {minimum}")
        if v > MAX_COUNT:
            raise self.fail(w, f"{v} is beyond any count of a DIMAP file (at most {MAX_COUNT})")
        return v

    def time(self, node: Element, where: str, *names: str) -> datetime:
        """``2008-03-04T12:31:03.081912`` (UTC) to the microsecond."""
        text, where = self.text(node, where, *names)
        m = _TIME.match(text)
        if not m:
            raise self.fail(where, f"not a date and time: {text[:80]!r}")
        try:
            whole = datetime(*(int(g) for g in m.groups()[:6]))
        except ValueError:
            raise self.fail(where, f"not a valid date and time: {text!r}") from None
        return whole + timedelta(microseconds=round(float(m.group(7) or "0") * 1e6))


def _increasing(doc: _Doc, times: np.ndarray, labels: list[str], texts: list[str]) -> None:
    bad = np.flatnonzero(~(np.diff(times) > 0))
    if bad.size:
        k = int(bad[0]) + 1
        raise doc.fail(labels[k], f"times not increasing: {texts[k]!r} follows {texts[k - 1]!r}")


# ----------------------------------------------------------------------------------------------
# the reader
# ----------------------------------------------------------------------------------------------


def _look_angles(doc: _Doc, strip: Element, band: int | None) -> tuple[np.ndarray, ...]:
    """DETECTOR_ID, PSI_X, PSI_Y of the chosen band's look angles."""
    lst, lw = doc.node(strip, "Dimap_Document/Data_Strip", "Sensor_Configuration",
                       "Instrument_Look_Angles_List")
    sets = children(lst, "Instrument_Look_Angles")
    if not sets:
        raise doc.fail(lw, "missing <Instrument_Look_Angles>")
    bands = []
    for i, s in enumerate(sets):
        bands.append(doc.count(s, f"{lw}/Instrument_Look_Angles[{i + 1}]", "BAND_INDEX"))
    if band is None:
        if len(sets) > 1:
            raise doc.fail(lw, f"look angles for several bands (BAND_INDEX {bands}): choose one "
                           "with band=")
        i = 0
    elif band in bands:
        i = bands.index(band)
    else:
        raise doc.fail(lw, f"no look angles for band {band} (BAND_INDEX {bands})")
    sw = f"{lw}/Instrument_Look_Angles[{i + 1}]"
    entries_el, ew = doc.node(sets[i], sw, "Look_Angles_List")
    entries = children(entries_el, "Look_Angles")
    if len(entries) < 2:
        raise doc.fail(ew, f"{len(entries)} <Look_Angles>, at least 2 needed")
    ids = np.empty(len(entries), dtype=np.int64)
    psi = np.empty((len(entries), 2))
    for k, e in enumerate(entries):
        w = f"{ew}/Look_Angles[{k + 1}]"
        ids[k] = doc.count(e, w, "DETECTOR_ID")
        psi[k] = doc.value(e, w, "PSI_X"), doc.value(e, w, "PSI_Y")
        if k and ids[k] != ids[k - 1] + 1:
            raise doc.fail(f"{w}/DETECTOR_ID", f"{ids[k]} does not follow {ids[k - 1]}: the "
                           "detector IDs must be consecutive")
        if max(abs(psi[k, 0]), abs(psi[k, 1])) >= math.pi / 2:
            raise doc.fail(w, f"|psi| >= pi/2 rad: PSI_X {psi[k, 0]!r}, PSI_Y {psi[k, 1]!r}")
    return ids, psi[:, 0], psi[:, 1], ew


def read_spot5_dimap(path: str | os.PathLike, band: int | None = None) -> SceneModel:
    """The scene model of a SPOT-5 DIMAP ``METADATA.DIM`` (see the module docstring).

    Parameters
    ----------
    path
        The ``METADATA.DIM`` (any file name).
    band
        ``BAND_INDEX`` of the look angles to use when the file has several (multispectral
        products); ``None`` requires exactly one set.

    Raises
    ------
    SceneError
        For anything missing, empty, malformed or unsupported, naming the file, the element path
        and the value.
    """
    path = Path(path)
    doc = _Doc(path)
    root = parse_dimap(path)
    r = "Dimap_Document"
    if local(root.tag) != r:
        raise doc.fail(local(root.tag) or "root", "not a SPOT DIMAP document (root element is "
                       "not <Dimap_Document>)")
    fmt, fw = doc.text(root, r, "Metadata_Id", "METADATA_FORMAT")
    if fmt != "DIMAP":
        raise doc.fail(fw, f"not a DIMAP document: {fmt!r}")
    src, sw = doc.node(root, r, "Dataset_Sources", "Source_Information", "Scene_Source")
    mission, mw = doc.text(src, sw, "MISSION")
    index, iw = doc.text(src, sw, "MISSION_INDEX")
    if mission != "SPOT" or index != "5":
        raise doc.fail(mw if mission != "SPOT" else iw, f"not a SPOT-5 product (MISSION "
                       f"{mission!r}, MISSION_INDEX {index!r})")
    instrument = doc.text(src, sw, "INSTRUMENT")[0]
    inst_index = (getattr(child(src, "INSTRUMENT_INDEX"), "text", "") or "").strip()

    # -- image size and sub-image offset -------------------------------------------------------
    samples = doc.count(root, r, "Raster_Dimensions", "NCOLS", minimum=2)
    lines = doc.count(root, r, "Raster_Dimensions", "NROWS", minimum=2)
    check_size(path, lines, samples, (f"{r}/Raster_Dimensions/NROWS",
                                      f"{r}/Raster_Dimensions/NCOLS"))
    col_off = row_off = 0
    processing = child(root, "Data_Processing")
    roi = None if processing is None else child(processing, "Regions_Of_Interest")
    if roi is not None and child(roi, "Region_Of_Interest") is not None:
        rw = f"{r}/Data_Processing/Regions_Of_Interest"
        col_off = doc.count(roi, rw, "Region_Of_Interest", "COL_MIN") - 1
        row_off = doc.count(roi, rw, "Region_Of_Interest", "ROW_MIN") - 1

    # -- line time -----------------------------------------------------------------------------
    strip, dw = doc.node(root, r, "Data_Strip")
    ts, tw = doc.node(strip, dw, "Sensor_Configuration", "Time_Stamp")
    period = doc.value(ts, tw, "LINE_PERIOD")
    if not period > 0:
        raise doc.fail(f"{tw}/LINE_PERIOD", f"not a positive period: {period!r}")
    center = doc.time(ts, tw, "SCENE_CENTER_TIME")
    center_line = doc.value(ts, tw, "SCENE_CENTER_LINE")
    epoch = center.replace(microsecond=0)
    t_ref = seconds(center, epoch)
    reference_line = center_line - 1.0 - row_off
    t_first = t_ref + period * (-0.5 - reference_line)
    t_last = t_ref + period * (lines - 0.5 - reference_line)

    # -- look angles: sample s is DETECTOR_ID s + 1 + col_off ----------------------------------
    ids, psi_x, psi_y, lw = _look_angles(doc, strip, band)
    first, last = 1 + col_off, samples + col_off
    if first < ids[0] or last > ids[-1]:
        raise doc.fail(lw, f"detectors {ids[0]}..{ids[-1]} do not cover the {samples} columns "
                       f"(DETECTOR_ID {first}..{last} needed: NCOLS {samples}"
                       + (f", COL_MIN {col_off + 1})" if col_off else ")"))
    sel = slice(first - ids[0], last - ids[0] + 1)

    # -- ephemeris -----------------------------------------------------------------------------
    pts_el, pw = doc.node(strip, dw, "Ephemeris", "Points")
    points = children(pts_el, "Point")
    if len(points) < 8:
        raise doc.fail(pw, f"{len(points)} <Point>, at least 8 needed (8-point Lagrange)")
    n = len(points)
    eph_t, pos, vel = np.empty(n), np.empty((n, 3)), np.empty((n, 3))
    labels, texts = [], []
    for k, pt in enumerate(points):
        w = f"{pw}/Point[{k + 1}]"
        t = doc.time(pt, w, "TIME")
        eph_t[k] = seconds(t, epoch)
        labels.append(f"{w}/TIME")
        texts.append(doc.text(pt, w, "TIME")[0])
        pos[k] = [doc.value(pt, w, "Location", c) for c in "XYZ"]
        vel[k] = [doc.value(pt, w, "Velocity", c) for c in "XYZ"]
        radius = float(np.linalg.norm(pos[k]))
        if not _ORBIT_RADIUS[0] < radius < _ORBIT_RADIUS[1]:
            raise doc.fail(f"{w}/Location", f"{radius:.6g} m from the geocentre is no SPOT "
                           "orbit (metres expected)")
    _increasing(doc, eph_t, labels, texts)

    # -- attitude: corrected angles w.r.t. the orbital frame -> body -> ITRF quaternions --------
    satt, aw = doc.node(strip, dw, "Satellite_Attitudes")
    corr = child(satt, "Corrected_Attitudes")
    if corr is None:
        raise doc.fail(aw, "missing <Corrected_Attitudes> (the raw AOCS angles are not used: "
                       "they miss by a kilometre)")
    aw = f"{aw}/Corrected_Attitudes"
    blocks = children(corr, "Corrected_Attitude")
    if not blocks:
        raise doc.fail(aw, "missing <Corrected_Attitude>")
    att_t, angles, labels, texts = [], [], [], []
    dropped = 0
    for b, block in enumerate(blocks):
        bw = f"{aw}/Corrected_Attitude" + (f"[{b + 1}]" if len(blocks) > 1 else "")
        for k, a in enumerate(children(block, "Angles")):
            w = f"{bw}/Angles[{k + 1}]"
            flag, _ = doc.text(a, w, "OUT_OF_RANGE")
            if flag != "N":
                if flag != "Y":
                    raise doc.fail(f"{w}/OUT_OF_RANGE", f"not N or Y: {flag!r}")
                dropped += 1
                continue
            att_t.append(seconds(doc.time(a, w, "TIME"), epoch))
            labels.append(f"{w}/TIME")
            texts.append(doc.text(a, w, "TIME")[0])
            angles.append([doc.value(a, w, c) for c in ("PITCH", "ROLL", "YAW")])
    if len(att_t) < 2:
        raise doc.fail(aw, f"{len(att_t)} usable <Angles> (OUT_OF_RANGE N), at least 2 needed")
    att_t, angles = np.array(att_t), np.array(angles)
    _increasing(doc, att_t, labels, texts)
    if np.max(np.abs(angles)) >= math.pi / 2:
        raise doc.fail(aw, f"an attitude angle of {np.max(np.abs(angles))!r} rad is no SPOT "
                       "attitude w.r.t. its orbital frame (radians expected)")

    # lines past the samples: extrapolate the angles linearly (OSSIM), at most 1 s
    extrapolated = []
    covered = (float(att_t[0]), float(att_t[-1]))
    if t_first < att_t[0]:
        extrapolated.append(("start", att_t[0] - t_first))
        rate = (angles[1] - angles[0]) / (att_t[1] - att_t[0])
        angles = np.vstack([angles[0] + rate * (t_first - att_t[0]), angles])
        att_t = np.concatenate([[t_first], att_t])
    if t_last > att_t[-1]:
        extrapolated.append(("end", t_last - att_t[-1]))
        rate = (angles[-1] - angles[-2]) / (att_t[-1] - att_t[-2])
        angles = np.vstack([angles, angles[-1] + rate * (t_last - att_t[-1])])
        att_t = np.concatenate([att_t, [t_last]])
    for where, gap in extrapolated:
        if gap > MAX_ATTITUDE_EXTRAPOLATION:
            raise doc.fail(aw, f"the image lines run {gap:.3f} s past the {where} of the "
                           f"corrected attitude samples (at most {MAX_ATTITUDE_EXTRAPOLATION:g} "
                           f"s is extrapolated): lines {t_first:.6f} .. {t_last:.6f} s, "
                           f"attitude {covered[0]:.6f} .. {covered[1]:.6f} s after "
                           f"{epoch.isoformat()}Z")
    if eph_t[0] > att_t[0] or eph_t[-1] < att_t[-1]:
        raise doc.fail(pw, f"the ephemeris covers {eph_t[0]:.3f} .. {eph_t[-1]:.3f} s, the "
                       f"image lines and attitude {att_t[0]:.3f} .. {att_t[-1]:.3f} s after "
                       f"{epoch.isoformat()}Z")
    quats = body_quaternions(eph_t, pos, vel, att_t, angles)

    convention(READER, *CONVENTIONS)
    if extrapolated:
        convention(READER, _EXTRAPOLATED)
    if dropped:
        convention(READER, _DROPPED)

    return itrf_scene(
        path, lines=lines, samples=samples, epoch=epoch,
        reference_line=reference_line, reference_time=t_ref, line_period=period,
        look=LookAngles("table", psi_x=psi_x[sel].copy(), psi_y=psi_y[sel].copy()),
        attitude_times=att_t, quaternions=quats, attitude_interpolation=Interpolation("slerp"),
        ephemeris_times=eph_t, positions=pos, velocities=vel,
        sensor=f"SPOT5-{instrument}{inst_index}",
        extra={"reader": "orthorect.readers.spot5_dimap", "format": "SPOT-5 DIMAP METADATA.DIM",
               "detector_ids": [int(first), int(last)], "detectors_in_file": int(ids.size),
               "sub_image_offset_rows_cols": [row_off, col_off],
               "attitude_samples_out_of_range_dropped": dropped,
               "attitude_extrapolated_s": {w: float(g) for w, g in extrapolated},
               "attitude_angles_pitch_roll_yaw": angles.tolist()},
    )
