"""SPOT-5 HRG/HRS OSSIM keyword list (``*.geom``, ``type: ossimSpot5Model``) → scene model.

What is read (``key:  value`` lines; lists are space-separated inside ``\"\"\"...\"\"\"``):

* ``number_lines``, ``number_samples``: the image size;
* ``support_data.pixel_lookat_angle_x`` / ``_y``: the look angles (rad) of every detector;
* ``support_data.ephemeris_sample_times``, ``position_ecf_samples``, ``velocity_ecf_samples``:
  ECEF (ITRF / WGS84) positions (m) and velocities (m/s);
* ``support_data.attitude_sample_times``, ``attitude_samples``: three angles (rad) per sample,
  the attitude of the satellite with respect to its orbital frame;
* ``support_data.line_sampling_period`` (s), ``reference_line_time``,
  ``reference_line_time_line``: line → time; ``support_data.image_date``: the UTC date and time
  of ``reference_line_time`` (the two agree in their fractions of a second, which is checked).

Conventions -- OSSIM's ``ossimSpot5Model::imagingRay``; they reproduce the 36 OSSIM
direct-location results ``spot5-1.gcp`` (columns ``x y lon lat h``, the last two repeated) to
0.41 mm (slerp; 8-point Lagrange on the attitude gives 32 mm, the samples being noisy), see
``tests/test_spot5.py``:

* our 0-based pixel-centre ``(line, sample)`` of a ``.gcp`` point ``(x, y)`` is ``(y - 0.5,
  x - 1)``; the line time is ``reference_line_time + period * (line - reference_line_time_line)``
  with our line (``reference_line_time_line - 0.5`` misses by 5 m); detector ``k`` of the
  look-angle lists is our sample ``k`` (linear between detectors, like OSSIM);
* the camera-frame line of sight is ``(-tan psi_y, tan psi_x, -1)``: the engine's ``table`` form
  directly, mounting identity;
* the attitude sample ``(a0, a1, a2)`` is ``pitch = a0, roll = a1, yaw = a2`` in OSSIM's matrix
  ``[[cr cy, -cr sy, -sr], [cp sy + sp sr cy, cp cy - sp sr sy, sp cr],
  [-sp sy + cp sr cy, -sp cy - cp sr sy, cp cr]]`` (``R_orbit<-body``; the other 191
  orderings, signs, transposes and orbital-frame handednesses tried miss by 0.48 m to km);
* the orbital frame ``R_ECEF<-orbit = [X Y Z]`` with ``Z = P/|P|``, ``X = unit(V x Z)``,
  ``Y = Z x X`` from the ephemeris at that time (8-point Lagrange on positions and velocities);
* the engine needs body → frame quaternions: at every attitude sample time the reader forms
  ``R_ECEF<-body = R_ECEF<-orbit · R_orbit<-body`` and converts it (frame ``ITRF``, no Earth
  orientation needed). OSSIM interpolates the angles linearly between samples; slerp of these
  quaternions differs from that by far less than the references' own rounding.

Times: the file counts seconds from an origin of its own; the scene epoch is ``image_date``
moved back to the whole second at or before ``reference_line_time``, so scene times are
``T - floor(reference_line_time)`` computed in decimal (no float rounding of the 5.7e8 s values).
The references were computed by OSSIM with those absolute times in float64 (ulp 1.2e-7 s, i.e.
up to 0.4 mm along track): emulating that arithmetic brings the residual to 0.045 mm, the
README's "0.05 mm"; the model itself cannot carry that rounding noise.

Not supported (an error, not a silent misreading): a non-zero ``support_data.sub_image_offset``
and non-zero OSSIM adjustment parameters.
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
from ..model.interp import lagrange
from ..model.los import matrix_quaternion
from ..scene.camera import LookAngles
from ..scene.model import SceneModel
from ..scene.motion import Interpolation
from ._conventions import convention
from ._parse import fail, numbers
from ._scene import check_size, itrf_scene

__all__ = ["read_spot5_geom", "attitude_matrix", "orbital_frame", "body_quaternions",
           "parse_keywords"]

_MAX_BYTES = 64 * 1024 * 1024
_KEY = re.compile(r"^\s*([A-Za-z0-9_.\[\]]+)\s*:\s?(.*)$")
_DATE = re.compile(r"^\s*(\d{4})-(\d{2})-(\d{2})T(\d{2}):(\d{2}):(\d{2})(\.\d*)?Z?\s*$")
SP = "support_data."

CONVENTIONS = (
    "(line, sample) of an OSSIM image point (x, y) = (y - 0.5, x - 1); line time = "
    "reference_line_time + period * (line - reference_line_time_line) -- settled by OSSIM's "
    "spot5-1.gcp (0.41 mm)",
    "camera line of sight (-tan psi_y, tan psi_x, -1), detector k = sample k, mounting identity",
    "attitude samples (pitch, roll, yaw) in OSSIM's R_orbit<-body matrix, orbital frame Z = P/|P|,"
    " X = unit(V x Z), Y = Z x X; body -> ECEF quaternions slerped",
)


def parse_keywords(path: Path) -> dict[str, str]:
    """The ``key: value`` pairs of an OSSIM keyword list (triple-quoted values may span lines)."""
    try:
        size = path.stat().st_size
        if size > _MAX_BYTES:
            raise SceneError(f"{path}: {size} bytes is too large for an OSSIM keyword list")
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not a text file") from None
    out: dict[str, str] = {}
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        no, raw = i + 1, lines[i]
        i += 1
        if not raw.strip() or raw.lstrip().startswith("//"):
            continue
        m = _KEY.match(raw)
        if not m:
            raise fail(path, f"line {no}", f"not a 'key: value' line: {raw[:80]!r}")
        key, value = m.group(1), m.group(2).strip()
        if value.startswith('"""'):
            parts = [value[3:]]  # (joined once: growing one string was quadratic)
            while '"""' not in parts[-1]:
                if i >= len(lines):
                    raise fail(path, f"line {no} {key}", 'unterminated """ value')
                parts.append(lines[i])
                i += 1
            body = " ".join(parts)
            value = body[: body.index('"""')].strip()
        if key in out:
            raise fail(path, f"line {no}", f"duplicate key {key!r}")
        out[key] = value
    return out


class _Keys:
    def __init__(self, path: Path, kv: dict[str, str]):
        self.path, self.kv = path, kv

    def text(self, key: str) -> str:
        if key not in self.kv:
            raise fail(self.path, key, "missing")
        return self.kv[key]

    def numbers(self, key: str, n: int | None = None) -> np.ndarray:
        return numbers(self.path, self.text(key), key, n)

    def number(self, key: str) -> float:
        return float(self.numbers(key, 1)[0])

    def count(self, key: str) -> int:
        v = self.number(key)
        if v != int(v) or v < 1:
            raise fail(self.path, key, f"not a positive count: {self.text(key)!r}")
        return int(v)

    def decimals(self, key: str) -> list[Decimal]:
        try:
            vals = [Decimal(x) for x in self.text(key).split()]
        except InvalidOperation:
            raise fail(self.path, key, f"not a list of numbers: {self.text(key)[:80]!r}") from None
        if not vals or not all(v.is_finite() for v in vals):
            raise fail(self.path, key, "empty or not finite")
        return vals

    def times(self, key: str, origin: Decimal, n: int | None = None) -> np.ndarray:
        vals = self.decimals(key)
        if n is not None and len(vals) != n:
            raise fail(self.path, key, f"{len(vals)} times, expected {n}")
        t = np.array([float(v - origin) for v in vals])
        bad = np.flatnonzero(~(np.diff(t) > 0))
        if bad.size:
            k = int(bad[0]) + 1
            raise fail(self.path, key, f"times not increasing: entry {k + 1} ({vals[k]}) "
                        f"follows {vals[k - 1]}")
        return t


def attitude_matrix(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """OSSIM's SPOT-5 ``R_orbit<-body`` of roll, pitch, yaw (rad); shape ``(..., 3, 3)``."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    m = np.empty(np.shape(roll) + (3, 3))
    m[..., 0, 0], m[..., 0, 1], m[..., 0, 2] = cr * cy, -cr * sy, -sr
    m[..., 1, 0] = cp * sy + sp * sr * cy
    m[..., 1, 1] = cp * cy - sp * sr * sy
    m[..., 1, 2] = sp * cr
    m[..., 2, 0] = -sp * sy + cp * sr * cy
    m[..., 2, 1] = -sp * cy - cp * sr * sy
    m[..., 2, 2] = cp * cr
    return m


def orbital_frame(position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """``R_ECEF<-orbit`` = columns ``X = unit(V x Z)``, ``Y = Z x X``, ``Z = unit(P)``."""
    z = position / np.linalg.norm(position, axis=-1, keepdims=True)
    x = np.cross(velocity, z)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def body_quaternions(eph_t: np.ndarray, pos: np.ndarray, vel: np.ndarray, att_t: np.ndarray,
                     angles: np.ndarray) -> np.ndarray:
    """Body → ECEF quaternions (scalar first) at the times ``att_t`` of the SPOT-5 attitude
    samples ``angles`` = (pitch, roll, yaw) with respect to the orbital frame, that frame from
    the ephemeris ``eph_t``, ``pos``, ``vel`` by 8-point Lagrange:
    ``R_ECEF<-body = R_ECEF<-orbit · R_orbit<-body``."""
    p_att = lagrange(eph_t, pos, att_t, 8)
    v_att = lagrange(eph_t, vel, att_t, 8)
    rot = orbital_frame(p_att, v_att) @ attitude_matrix(angles[:, 1], angles[:, 0], angles[:, 2])
    return matrix_quaternion(rot)


def _utc(path: Path, key: str, text: str) -> tuple[datetime, Decimal]:
    """``2003-07-23T07:27:43.889716``: the whole second and the fraction (exact)."""
    m = _DATE.match(text)
    if not m:
        raise fail(path, key, f"not a date and time: {text!r}")
    try:
        whole = datetime(*(int(g) for g in m.groups()[:6]))
    except ValueError:
        raise fail(path, key, f"not a valid date and time: {text!r}") from None
    return whole, Decimal(m.group(7) or "0")


def read_spot5_geom(path: str | os.PathLike) -> SceneModel:
    """The scene model of a SPOT-5 OSSIM ``.geom`` keyword list (see the module docstring)."""
    path = Path(path)
    convention("spot5-geom", *CONVENTIONS)
    k = _Keys(path, parse_keywords(path))
    if k.kv.get("type", "").strip() != "ossimSpot5Model":
        raise fail(path, "type", f"not an ossimSpot5Model keyword list "
                    f"(type: {k.kv.get('type', '<missing>')!r})")

    lines, samples = k.count("number_lines"), k.count("number_samples")
    check_size(path, lines, samples, ("number_lines", "number_samples"))
    if SP + "sub_image_offset" in k.kv and np.any(k.numbers(SP + "sub_image_offset", 2) != 0):
        raise fail(path, SP + "sub_image_offset", f"a non-zero sub-image offset is not "
                    f"supported: {k.text(SP + 'sub_image_offset')!r}")
    for key, value in k.kv.items():
        if re.fullmatch(r"adjustment_\d+\.adj_param_\d+\.parameter", key) and value.strip():
            if float(k.number(key)) != 0.0:
                raise fail(path, key, f"non-zero OSSIM adjustment parameters are not "
                            f"supported: {value!r}")

    # -- time origin -------------------------------------------------------------------------
    ref_dec = k.decimals(SP + "reference_line_time")
    if len(ref_dec) != 1:
        raise fail(path, SP + "reference_line_time", "expected one number")
    origin = Decimal(math.floor(ref_dec[0]))
    whole, frac = _utc(path, SP + "image_date", k.text(SP + "image_date"))
    ref_frac = ref_dec[0] - origin
    diff = (frac - ref_frac + Decimal("0.5")) % 1 - Decimal("0.5")
    if abs(diff) > Decimal("0.001"):
        raise fail(path, SP + "image_date", f"its fraction of a second ({frac}) is not that of "
                    f"reference_line_time ({ref_dec[0]}): cannot place the scene in UTC")
    epoch = whole + timedelta(seconds=round(float(frac - ref_frac - diff)))
    t_ref = float(ref_frac)
    ref_line = k.number(SP + "reference_line_time_line")
    period = k.number(SP + "line_sampling_period")
    if not period > 0:
        raise fail(path, SP + "line_sampling_period", f"not a positive period: {period!r}")

    # -- look angles -------------------------------------------------------------------------
    nx = k.count(SP + "number_of_pixel_lookat_angle_x")
    ny = k.count(SP + "number_of_pixel_lookat_angle_y")
    psi_x = k.numbers(SP + "pixel_lookat_angle_x", nx)
    psi_y = k.numbers(SP + "pixel_lookat_angle_y", ny)
    if nx != ny or nx < samples:
        raise fail(path, SP + "pixel_lookat_angle_x", f"{nx} / {ny} look angles for an image "
                    f"of {samples} samples")
    if max(np.max(np.abs(psi_x)), np.max(np.abs(psi_y))) >= math.pi / 2:
        raise fail(path, SP + "pixel_lookat_angle_x", "|psi| >= pi/2 rad")

    # -- ephemeris ---------------------------------------------------------------------------
    ne = k.count(SP + "number_of_ephemeris_sample_times")
    eph_t = k.times(SP + "ephemeris_sample_times", origin, ne)
    if ne < 8:
        raise fail(path, SP + "ephemeris_sample_times", f"{ne} samples, at least 8 needed "
                    "(8-point Lagrange)")
    pos = k.numbers(SP + "position_ecf_samples", 3 * ne).reshape(ne, 3)
    vel = k.numbers(SP + "velocity_ecf_samples", 3 * ne).reshape(ne, 3)

    # -- attitude: (pitch, roll, yaw) w.r.t. the orbital frame -> body -> ITRF quaternions -----
    na = k.count(SP + "number_of_attitude_sample_times")
    att_t = k.times(SP + "attitude_sample_times", origin, na)
    if na < 2:
        raise fail(path, SP + "attitude_sample_times", "at least 2 samples needed")
    angles = k.numbers(SP + "attitude_samples", 3 * na).reshape(na, 3)
    if eph_t[0] > att_t[0] or eph_t[-1] < att_t[-1]:
        raise fail(path, SP + "ephemeris_sample_times", f"the ephemeris ({eph_t[0]:.3f} .. "
                    f"{eph_t[-1]:.3f} s) does not cover the attitude samples ({att_t[0]:.3f} .. "
                    f"{att_t[-1]:.3f} s after {epoch.isoformat()}Z)")
    quats = body_quaternions(eph_t, pos, vel, att_t, angles)

    # -- line time and coverage --------------------------------------------------------------
    reference_line = ref_line  # OSSIM's image line is ours (the .gcp's y - 0.5)
    t_first = t_ref + period * (-0.5 - reference_line)
    t_last = t_ref + period * (lines - 0.5 - reference_line)
    for what, tt in (("attitude", att_t), ("ephemeris", eph_t)):
        if t_first < tt[0] or t_last > tt[-1]:
            raise fail(path, SP + f"{what}_sample_times", f"the {what} covers {tt[0]:.6f} .. "
                        f"{tt[-1]:.6f} s after {epoch.isoformat()}Z, the image lines "
                        f"{t_first:.6f} .. {t_last:.6f} s")

    return itrf_scene(
        path, lines=lines, samples=samples, epoch=epoch,
        reference_line=reference_line, reference_time=t_ref, line_period=period,
        look=LookAngles("table", psi_x=psi_x[:samples].copy(), psi_y=psi_y[:samples].copy()),
        attitude_times=att_t, quaternions=quats, attitude_interpolation=Interpolation("slerp"),
        ephemeris_times=eph_t, positions=pos, velocities=vel,
        sensor=f"SPOT5-{k.kv.get(SP + 'instrument', 'HRG').strip()}"
               f"{k.kv.get(SP + 'instrument_index', '').strip()}",
        extra={"reader": "orthorect.readers.spot5", "format": "OSSIM ossimSpot5Model geom",
               "time_origin_value": str(origin),
               "attitude_angles_pitch_roll_yaw": angles.tolist()},
    )
