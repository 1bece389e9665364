"""The whole scene, :class:`SceneModel`, and its ``orthorect-scene/1`` JSON document:
:func:`from_dict` validates one, :func:`to_dict` writes one."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .camera import Correction, LookAngles, Mounting
from .check import Checker, show
from .limits import check_limits, size_problem
from .motion import Attitude, EarthOrientation, Ephemeris, LineTime
from .parse import (
    check_angles,
    parse_attitude,
    parse_correction,
    parse_eop,
    parse_ephemeris,
    parse_epoch,
    parse_line_time,
    parse_look,
    parse_mounting,
)

__all__ = ["FORMAT", "TOP_KEYS", "REQUIRED_TOP", "SceneModel", "from_dict", "to_dict"]

FORMAT = "orthorect-scene/1"
TOP_KEYS = {
    "format", "sensor", "image", "epoch", "line_time", "look_angles", "mounting", "attitude",
    "ephemeris", "earth_orientation", "correction", "extra",
}
REQUIRED_TOP = ["format", "image", "epoch", "line_time", "look_angles", "attitude", "ephemeris"]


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


def from_dict(raw: Any, source: str = "<memory>", base: Path | None = None) -> SceneModel:
    """Validate a parsed JSON document and build the :class:`SceneModel`."""
    ck = Checker(source, base)
    obj = ck.obj(raw, "(top level)")
    ck.unknown(obj, TOP_KEYS, "")
    for key in REQUIRED_TOP:
        ck.need(obj, key, "")
    if obj["format"] != FORMAT:
        raise ck.fail("format", f"expected {FORMAT!r}, got {show(obj['format'])}")
    image = ck.obj(obj["image"], "image")
    ck.unknown(image, {"lines", "samples"}, "image")
    lines = ck.integer(ck.need(image, "lines", "image"), "image.lines")
    samples = ck.integer(ck.need(image, "samples", "image"), "image.samples")
    too_big = size_problem(lines, samples)
    if too_big:
        raise ck.fail(*too_big)
    look = parse_look(ck, obj["look_angles"], samples)
    correction = parse_correction(ck, obj.get("correction"))
    if correction is not None and look.kind in ("focal_plane", "look_vectors"):
        raise ck.fail("correction", f"does not apply to look_angles.{look.kind} "
                      "(a reader converts its own corrections)")
    check_angles(ck, look, correction, lines, samples)
    extra = obj.get("extra", {})
    if not isinstance(extra, dict):
        raise ck.fail("extra", f"expected an object, got {show(extra)}")
    sensor = obj.get("sensor", "")
    scene = SceneModel(
        lines=lines,
        samples=samples,
        epoch=parse_epoch(ck, obj["epoch"]),
        line_time=parse_line_time(ck, obj["line_time"]),
        look_angles=look,
        attitude=parse_attitude(ck, obj["attitude"]),
        ephemeris=parse_ephemeris(ck, obj["ephemeris"]),
        mounting=parse_mounting(ck, obj.get("mounting")),
        earth_orientation=parse_eop(ck, obj.get("earth_orientation")),
        correction=correction,
        sensor=ck.string(sensor, "sensor"),
        extra=copy.deepcopy(extra),
        source=source,
    )
    check_limits(scene, ck.fail)
    return scene


def _look_dict(la: LookAngles) -> dict:
    if la.kind == "table":
        return {"psi_x": la.psi_x.tolist(), "psi_y": la.psi_y.tolist()}
    if la.kind == "polynomial":
        return {"polynomial": {"psi_x": la.coeffs_x.tolist(), "psi_y": la.coeffs_y.tolist(),
                               "center": la.center, "scale": la.scale}}
    if la.kind == "focal_plane":
        return {"focal_plane": {"focal_length": la.focal_length, "pixel_size": la.pixel_size,
                                "center_sample": la.center_sample}}
    return {"look_vectors": la.vectors.tolist()}


def to_dict(scene: SceneModel) -> dict:
    """The JSON document of a scene (plain lists; round-trips through :func:`from_dict`)."""
    lt = scene.line_time
    if lt.is_table:
        line_time = {"lines": lt.lines.tolist(), "times": lt.times.tolist()}
    else:
        line_time = {"reference_line": lt.reference_line, "reference_time": lt.reference_time,
                     "line_period": lt.line_period}
    att, eph, eop = scene.attitude, scene.ephemeris, scene.earth_orientation
    doc: dict = {
        "format": FORMAT,
        "sensor": scene.sensor,
        "image": {"lines": scene.lines, "samples": scene.samples},
        "epoch": scene.epoch,
        "line_time": line_time,
        "look_angles": _look_dict(scene.look_angles),
        "mounting": {"roll": scene.mounting.roll, "pitch": scene.mounting.pitch,
                     "yaw": scene.mounting.yaw},
        "attitude": {"frame": att.frame, "times": att.times.tolist(),
                     "quaternions": att.quaternions.tolist(),
                     "interpolation": att.interpolation.name},
        "ephemeris": {"frame": eph.frame, "times": eph.times.tolist(),
                      "positions": eph.positions.tolist(),
                      "interpolation": eph.interpolation.name},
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
