"""The scene model file ``orthorect-scene/1``: load, validate, save.

The format is specified in ``shared/scene-model.md`` and treated as public. Loading turns the JSON
into a :class:`SceneModel` of validated float64 numpy arrays; every malformed input raises one
:class:`~orthorect.errors.SceneError` that names the file, the key path (with the index) and the
offending value -- never a traceback from inside numpy.
"""

from __future__ import annotations

import calendar
import copy
import json
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import SceneError

FORMAT = "orthorect-scene/1"
TOP_KEYS = {
    "format", "sensor", "image", "epoch", "line_time", "look_angles", "mounting", "attitude",
    "ephemeris", "earth_orientation", "correction", "extra",
}
REQUIRED_TOP = ["format", "image", "epoch", "line_time", "look_angles", "attitude", "ephemeris"]
FRAMES = ("J2000", "ITRF")
_EPOCH_RE = re.compile(
    r"^(\d{4})-(\d{2})-(\d{2})[T ](\d{2}):(\d{2}):(\d{2}(?:\.\d+)?)(Z|UTC|\+00:00)?$"
)


# ----------------------------------------------------------------------------------------------
# the model, as the engine holds it
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Interpolation:
    """A parsed interpolation name: ``linear``, ``slerp``, ``lagrangeN`` or ``hermite``."""

    method: str  # "linear" | "slerp" | "lagrange" | "hermite"
    order: int = 2  # number of samples of a Lagrange window

    @property
    def name(self) -> str:
        return f"lagrange{self.order}" if self.method == "lagrange" else self.method


@dataclass
class LineTime:
    """Line → time, seed 000 eq. 1 (linear form) or a piecewise-linear table."""

    reference_line: float | None = None
    reference_time: float | None = None
    line_period: float | None = None
    lines: np.ndarray | None = None
    times: np.ndarray | None = None

    @property
    def is_table(self) -> bool:
        return self.lines is not None


@dataclass
class LookAngles:
    """Camera-frame look directions, one of the four forms of the spec.

    ``kind`` is ``"table"`` (``psi_x``, ``psi_y`` per detector), ``"polynomial"`` (``coeffs_x``,
    ``coeffs_y``, ``center``, ``scale``), ``"focal_plane"`` (``focal_length``, ``pixel_size``,
    ``center_sample``) or ``"look_vectors"`` (``vectors``, one row per detector).
    """

    kind: str
    psi_x: np.ndarray | None = None
    psi_y: np.ndarray | None = None
    coeffs_x: np.ndarray | None = None
    coeffs_y: np.ndarray | None = None
    center: float = 0.0
    scale: float = 1.0
    focal_length: float = 0.0
    pixel_size: float = 0.0
    center_sample: float = 0.0
    vectors: np.ndarray | None = None


@dataclass
class Mounting:
    """Camera → body mounting angles (radians), seed 000 eq. 4."""

    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0


@dataclass
class Attitude:
    frame: str
    times: np.ndarray
    quaternions: np.ndarray  # (n, 4), scalar first, unit, sign-consistent
    interpolation: Interpolation


@dataclass
class Ephemeris:
    frame: str
    times: np.ndarray
    positions: np.ndarray  # (n, 3) metres
    velocities: np.ndarray | None  # (n, 3) m/s
    interpolation: Interpolation


@dataclass
class EarthOrientation:
    """Either ``source == "iers"`` (tables of astropy-iers-data) or fixed values."""

    source: str = "iers"  # "iers" | "fixed"
    dut1: float = 0.0  # s
    xp: float = 0.0  # rad
    yp: float = 0.0  # rad


@dataclass
class Correction:
    """Seed 000's linear LOS correction: ``psi' = psi + a + b*line + c*sample``."""

    psi_x: np.ndarray = field(default_factory=lambda: np.zeros(3))
    psi_y: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass
class SceneModel:
    """A validated ``orthorect-scene/1`` scene: everything in float64, SI units, radians."""

    lines: int
    samples: int
    epoch: str
    line_time: LineTime
    look_angles: LookAngles
    attitude: Attitude
    ephemeris: Ephemeris
    mounting: Mounting = field(default_factory=Mounting)
    earth_orientation: EarthOrientation = field(default_factory=EarthOrientation)
    correction: Correction | None = None
    sensor: str = ""
    extra: dict = field(default_factory=dict)
    source: str = "<memory>"

    def copy(self) -> SceneModel:
        """A deep copy (the simulator perturbs copies)."""
        return from_dict(to_dict(self), source=self.source)


# ----------------------------------------------------------------------------------------------
# validation helpers: every check names the file, the key path and the value
# ----------------------------------------------------------------------------------------------


def _show(value: Any) -> str:
    if isinstance(value, np.generic):
        value = value.item()
    text = json.dumps(value, default=repr) if not isinstance(value, np.ndarray) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


class _Checker:
    def __init__(self, source: str, base: Path | None):
        self.source = source
        self.base = base

    def fail(self, path: str, message: str) -> SceneError:
        return SceneError(f"{self.source}: {path}: {message}")

    def obj(self, value: Any, path: str) -> dict:
        if not isinstance(value, dict):
            raise self.fail(path, f"expected an object, got {_show(value)}")
        return value

    def need(self, obj: dict, key: str, path: str) -> Any:
        if key not in obj:
            raise self.fail(f"{path}.{key}" if path else key, "missing")
        return obj[key]

    def unknown(self, obj: dict, allowed: set[str], path: str) -> None:
        for key in obj:
            if key not in allowed:
                where = f"{path}.{key}" if path else key
                raise self.fail(where, f"unknown key (allowed: {', '.join(sorted(allowed))})")

    def number(self, value: Any, path: str, *, positive: bool = False) -> float:
        if isinstance(value, bool | np.bool_) or not isinstance(
            value, int | float | np.integer | np.floating
        ):
            raise self.fail(path, f"expected a number, got {_show(value)}")
        try:
            x = float(value)
        except OverflowError:
            raise self.fail(path, f"not a finite number: {_show(value)}") from None
        if not math.isfinite(x):
            raise self.fail(path, f"not a finite number: {_show(value)}")
        if positive and x <= 0:
            raise self.fail(path, f"must be > 0, got {_show(value)}")
        return x

    def integer(self, value: Any, path: str) -> int:
        if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or (
            value <= 0
        ):
            raise self.fail(path, f"expected a positive integer, got {_show(value)}")
        return int(value)

    def string(self, value: Any, path: str) -> str:
        if not isinstance(value, str):
            raise self.fail(path, f"expected a string, got {_show(value)}")
        return value

    def array(self, value: Any, path: str, width: int | None = None) -> np.ndarray:
        """A JSON array of numbers (``width`` None) or of ``width``-number rows, or ``@f.npy``."""
        origin = ""
        if isinstance(value, str) and value.startswith("@"):
            origin = f" in {value[1:]!r}"
            value = self._npy(value[1:], path)
        if isinstance(value, np.ndarray):
            if not np.issubdtype(value.dtype, np.number) or np.iscomplexobj(value):
                raise self.fail(path, f"array of {value.dtype} values{origin}, expected numbers")
            arr = value.astype(np.float64)
            if width is None and arr.ndim != 1 or width is not None and (
                arr.ndim != 2 or arr.shape[1] != width
            ):
                raise self.fail(path, f"array of shape {arr.shape}, expected "
                                + ("(n,)" if width is None else f"(n, {width})"))
        else:
            if not isinstance(value, list) or not value:
                raise self.fail(path, f"expected a non-empty array, got {_show(value)}")
            rows = []
            for i, item in enumerate(value):
                if width is None:
                    rows.append(self.number(item, f"{path}[{i}]"))
                else:
                    if not isinstance(item, list) or len(item) != width:
                        raise self.fail(
                            f"{path}[{i}]", f"expected {width} numbers, got {_show(item)}"
                        )
                    rows.append([self.number(x, f"{path}[{i}][{j}]") for j, x in enumerate(item)])
            arr = np.asarray(rows, dtype=np.float64)
        bad = np.argwhere(~np.isfinite(arr))
        if bad.size:
            idx = "".join(f"[{int(k)}]" for k in bad[0])
            raise self.fail(f"{path}{idx}",
                            f"not a finite number: {float(arr[tuple(bad[0])])!r}")
        return arr

    def _npy(self, name: str, path: str) -> np.ndarray:
        file = (self.base / name) if self.base else Path(name)
        try:
            return np.load(file, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise self.fail(path, f"cannot read array file {str(file)!r}: {exc}") from None

    def increasing(self, times: np.ndarray, path: str) -> None:
        steps = np.diff(times)
        bad = np.flatnonzero(~(steps > 0))
        if bad.size:
            i = int(bad[0]) + 1
            raise self.fail(
                f"{path}[{i}]",
                f"times not increasing: {float(times[i])!r} follows {float(times[i - 1])!r}",
            )

    def interpolation(self, value: Any, path: str, allowed: tuple[str, ...]) -> Interpolation:
        name = self.string(value, path)
        m = re.fullmatch(r"lagrange(\d*)", name)
        if m and "lagrange" in allowed:
            order = int(m.group(1)) if m.group(1) else 8
            if order < 2:
                raise self.fail(path, f"Lagrange interpolation needs N >= 2, got {name!r}")
            return Interpolation("lagrange", order)
        if name in allowed and name != "lagrange":
            return Interpolation(name)
        names = ", ".join("lagrangeN" if a == "lagrange" else a for a in allowed)
        raise self.fail(path, f"unknown interpolation {name!r} (expected one of {names})")


# ----------------------------------------------------------------------------------------------
# dict <-> SceneModel
# ----------------------------------------------------------------------------------------------


def _parse_epoch(ck: _Checker, value: Any) -> str:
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


def _parse_line_time(ck: _Checker, raw: Any) -> LineTime:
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


def _parse_look(ck: _Checker, raw: Any, samples: int) -> LookAngles:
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


def _parse_mounting(ck: _Checker, raw: Any) -> Mounting:
    if raw is None:
        return Mounting()
    obj = ck.obj(raw, "mounting")
    ck.unknown(obj, {"roll", "pitch", "yaw"}, "mounting")
    keys = ("roll", "pitch", "yaw")
    return Mounting(*(ck.number(obj.get(k, 0.0), f"mounting.{k}") for k in keys))


def _sign_consistent(q: np.ndarray) -> np.ndarray:
    """Flip quaternions so that consecutive ones have a positive dot product (q ≡ −q)."""
    q = q.copy()
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return q


def _parse_attitude(ck: _Checker, raw: Any) -> Attitude:
    p = "attitude"
    obj = ck.obj(raw, p)
    ck.unknown(obj, {"frame", "times", "quaternions", "interpolation"}, p)
    frame = ck.string(ck.need(obj, "frame", p), f"{p}.frame")
    if frame not in FRAMES:
        raise ck.fail(f"{p}.frame", f"unknown frame {frame!r} (expected J2000 or ITRF)")
    times = ck.array(ck.need(obj, "times", p), f"{p}.times")
    q = ck.array(ck.need(obj, "quaternions", p), f"{p}.quaternions", width=4)
    if q.shape[0] != times.size:
        raise ck.fail(f"{p}.quaternions", f"{q.shape[0]} quaternions for {times.size} times")
    ck.increasing(times, f"{p}.times")
    norms = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > 1e-2)
    if bad.size:
        i = int(bad[0])
        raise ck.fail(f"{p}.quaternions[{i}]", f"not a unit quaternion (norm {norms[i]:.6g}): "
                      f"{_show(q[i].tolist())}")
    interp = ck.interpolation(obj.get("interpolation", "slerp"), f"{p}.interpolation",
                              ("linear", "slerp", "lagrange"))
    if times.size < max(2, interp.order):
        raise ck.fail(f"{p}.times", f"{times.size} samples, {interp.name} needs {interp.order}")
    # leave unit quaternions bit-exact (a round trip through a file must not move them by 1 ulp)
    norms = np.where(np.abs(norms - 1.0) <= 8 * np.finfo(np.float64).eps, 1.0, norms)
    return Attitude(frame, times, _sign_consistent(q / norms[:, None]), interp)


def _parse_ephemeris(ck: _Checker, raw: Any) -> Ephemeris:
    p = "ephemeris"
    obj = ck.obj(raw, p)
    ck.unknown(obj, {"frame", "times", "positions", "velocities", "interpolation"}, p)
    frame = ck.string(ck.need(obj, "frame", p), f"{p}.frame")
    if frame not in FRAMES:
        raise ck.fail(f"{p}.frame", f"unknown frame {frame!r} (expected ITRF or J2000)")
    times = ck.array(ck.need(obj, "times", p), f"{p}.times")
    pos = ck.array(ck.need(obj, "positions", p), f"{p}.positions", width=3)
    if pos.shape[0] != times.size:
        raise ck.fail(f"{p}.positions", f"{pos.shape[0]} positions for {times.size} times")
    vel = None
    if "velocities" in obj and obj["velocities"] is not None:
        vel = ck.array(obj["velocities"], f"{p}.velocities", width=3)
        if vel.shape[0] != times.size:
            raise ck.fail(f"{p}.velocities", f"{vel.shape[0]} velocities for {times.size} times")
    ck.increasing(times, f"{p}.times")
    interp = ck.interpolation(obj.get("interpolation", "lagrange8"), f"{p}.interpolation",
                              ("linear", "lagrange", "hermite"))
    if interp.method == "hermite" and vel is None:
        raise ck.fail(f"{p}.interpolation", "'hermite' needs ephemeris.velocities")
    if times.size < max(2, interp.order):
        raise ck.fail(f"{p}.times", f"{times.size} samples, {interp.name} needs {interp.order}")
    return Ephemeris(frame, times, pos, vel, interp)


def _parse_eop(ck: _Checker, raw: Any) -> EarthOrientation:
    if raw is None:
        return EarthOrientation()
    p = "earth_orientation"
    obj = ck.obj(raw, p)
    if "source" in obj:
        ck.unknown(obj, {"source"}, p)
        if obj["source"] != "iers":
            raise ck.fail(f"{p}.source", f"unknown source {_show(obj['source'])} "
                          "(expected 'iers' or fixed dut1/xp/yp)")
        return EarthOrientation("iers")
    ck.unknown(obj, {"dut1", "xp", "yp"}, p)
    vals = [ck.number(ck.need(obj, k, p), f"{p}.{k}") for k in ("dut1", "xp", "yp")]
    if abs(vals[0]) > 1.0:
        raise ck.fail(f"{p}.dut1", f"|UT1-UTC| must be < 1 s, got {vals[0]!r}")
    return EarthOrientation("fixed", *vals)


def _parse_correction(ck: _Checker, raw: Any) -> Correction | None:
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


def from_dict(raw: Any, source: str = "<memory>", base: Path | None = None) -> SceneModel:
    """Validate a parsed JSON document and build the :class:`SceneModel`."""
    ck = _Checker(source, base)
    obj = ck.obj(raw, "(top level)")
    ck.unknown(obj, TOP_KEYS, "")
    for key in REQUIRED_TOP:
        ck.need(obj, key, "")
    if obj["format"] != FORMAT:
        raise ck.fail("format", f"expected {FORMAT!r}, got {_show(obj['format'])}")
    image = ck.obj(obj["image"], "image")
    ck.unknown(image, {"lines", "samples"}, "image")
    lines = ck.integer(ck.need(image, "lines", "image"), "image.lines")
    samples = ck.integer(ck.need(image, "samples", "image"), "image.samples")
    look = _parse_look(ck, obj["look_angles"], samples)
    correction = _parse_correction(ck, obj.get("correction"))
    if correction is not None and look.kind in ("focal_plane", "look_vectors"):
        raise ck.fail("correction", f"does not apply to look_angles.{look.kind} "
                      "(a reader converts its own corrections)")
    extra = obj.get("extra", {})
    if not isinstance(extra, dict):
        raise ck.fail("extra", f"expected an object, got {_show(extra)}")
    sensor = obj.get("sensor", "")
    return SceneModel(
        lines=lines,
        samples=samples,
        epoch=_parse_epoch(ck, obj["epoch"]),
        line_time=_parse_line_time(ck, obj["line_time"]),
        look_angles=look,
        attitude=_parse_attitude(ck, obj["attitude"]),
        ephemeris=_parse_ephemeris(ck, obj["ephemeris"]),
        mounting=_parse_mounting(ck, obj.get("mounting")),
        earth_orientation=_parse_eop(ck, obj.get("earth_orientation")),
        correction=correction,
        sensor=ck.string(sensor, "sensor"),
        extra=copy.deepcopy(extra),
        source=source,
    )


def load(path: str | os.PathLike) -> SceneModel:
    """Read and validate an ``orthorect-scene/1`` file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not a UTF-8 text file (is it the image rather than its "
                         "scene model?)") from None
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SceneError(f"{path}: not valid JSON: {exc.msg} at line {exc.lineno} "
                         f"column {exc.colno}") from None
    return from_dict(raw, source=str(path), base=path.parent)


def _interp_name(i: Interpolation) -> str:
    return i.name


def to_dict(scene: SceneModel) -> dict:
    """The JSON document of a scene (plain lists; round-trips through :func:`from_dict`)."""
    lt = scene.line_time
    if lt.is_table:
        line_time = {"lines": lt.lines.tolist(), "times": lt.times.tolist()}
    else:
        line_time = {"reference_line": lt.reference_line, "reference_time": lt.reference_time,
                     "line_period": lt.line_period}
    la = scene.look_angles
    if la.kind == "table":
        look: dict = {"psi_x": la.psi_x.tolist(), "psi_y": la.psi_y.tolist()}
    elif la.kind == "polynomial":
        look = {"polynomial": {"psi_x": la.coeffs_x.tolist(), "psi_y": la.coeffs_y.tolist(),
                               "center": la.center, "scale": la.scale}}
    elif la.kind == "focal_plane":
        look = {"focal_plane": {"focal_length": la.focal_length, "pixel_size": la.pixel_size,
                                "center_sample": la.center_sample}}
    else:
        look = {"look_vectors": la.vectors.tolist()}
    att, eph, eop = scene.attitude, scene.ephemeris, scene.earth_orientation
    doc: dict = {
        "format": FORMAT,
        "sensor": scene.sensor,
        "image": {"lines": scene.lines, "samples": scene.samples},
        "epoch": scene.epoch,
        "line_time": line_time,
        "look_angles": look,
        "mounting": {"roll": scene.mounting.roll, "pitch": scene.mounting.pitch,
                     "yaw": scene.mounting.yaw},
        "attitude": {"frame": att.frame, "times": att.times.tolist(),
                     "quaternions": att.quaternions.tolist(),
                     "interpolation": _interp_name(att.interpolation)},
        "ephemeris": {"frame": eph.frame, "times": eph.times.tolist(),
                      "positions": eph.positions.tolist(),
                      "interpolation": _interp_name(eph.interpolation)},
        "earth_orientation": ({"source": "iers"} if eop.source == "iers"
                              else {"dut1": eop.dut1, "xp": eop.xp, "yp": eop.yp}),
    }
    if eph.velocities is not None:
        doc["ephemeris"]["velocities"] = eph.velocities.tolist()
    if scene.correction is not None:
        doc["correction"] = {"psi_x": scene.correction.psi_x.tolist(),
                             "psi_y": scene.correction.psi_y.tolist()}
    if scene.extra:
        doc["extra"] = scene.extra
    return doc


def save(scene: SceneModel, path: str | os.PathLike) -> None:
    """Write a scene file atomically (temporary name, then rename)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        try:
            text = json.dumps(to_dict(scene), indent=1, allow_nan=False)
        except ValueError as exc:
            raise SceneError(f"{path}: cannot write a non-finite number ({exc})") from None
        tmp.write_text(text + "\n", encoding="utf-8")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
