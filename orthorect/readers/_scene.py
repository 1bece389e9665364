"""The scene model of a product whose attitude and ephemeris are both given in ITRF (Pléiades,
SPOT-5): body → ECEF quaternions and ECEF positions, so no Earth orientation is needed; the camera
frame is the body frame (identity mounting); the ephemeris is interpolated by 8-point Lagrange."""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

import numpy as np

from ..scene.camera import LookAngles, Mounting
from ..scene.limits import check_limits, size_problem
from ..scene.model import SceneModel
from ..scene.motion import Attitude, EarthOrientation, Ephemeris, Interpolation, LineTime
from ..scene.parse import sign_consistent
from ._parse import fail

__all__ = ["check_size", "epoch_text", "itrf_scene"]


def epoch_text(epoch: datetime) -> str:
    """A scene epoch (UTC) as the scene model writes it: ``2018-12-26T10:48:55.000000Z``."""
    return epoch.strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def itrf_scene(path: Path, *, lines: int, samples: int, epoch: datetime,
               reference_line: float, reference_time: float, line_period: float,
               look: LookAngles, attitude_times: np.ndarray, quaternions: np.ndarray,
               attitude_interpolation: Interpolation, ephemeris_times: np.ndarray,
               positions: np.ndarray, velocities: np.ndarray, sensor: str,
               extra: dict) -> SceneModel:
    """The scene of the file ``path``: times in seconds after ``epoch``, a linear line time
    (``reference_time + line_period * (line - reference_line)``), body → ITRF ``quaternions``
    (made sign-consistent here), ITRF ``positions`` and ``velocities``; the bounds of
    :mod:`orthorect.scene.limits` checked (a SceneError naming ``path``)."""
    scene = SceneModel(
        lines=lines,
        samples=samples,
        epoch=epoch_text(epoch),
        line_time=LineTime(reference_line=reference_line, reference_time=reference_time,
                           line_period=line_period),
        look_angles=look,
        attitude=Attitude("ITRF", attitude_times, sign_consistent(quaternions),
                          attitude_interpolation),
        ephemeris=Ephemeris("ITRF", ephemeris_times, positions, velocities,
                            Interpolation("lagrange", 8)),
        mounting=Mounting(0.0, 0.0, 0.0),
        earth_orientation=EarthOrientation("fixed"),
        sensor=sensor,
        extra=extra,
        source=str(path),
    )
    check_limits(scene, lambda key, message: fail(path, key, message))
    return scene


def check_size(path: Path, lines: float, samples: float, keys: tuple[str, str]) -> None:
    """A product's image size within :mod:`orthorect.scene.limits`' bounds, checked before
    anything of that size is allocated (``keys``: the file's names for the two)."""
    problem = size_problem(lines, samples, keys)
    if problem is not None:
        raise fail(path, *problem)
