"""Bounds that no real product exceeds, checked before any work is done on a scene: an image
size, a time span, an orbit, an array declared in a file. Beyond them a value is a corrupted or
mistyped file, not a scene -- and working on it would hang (Earth rotation tabulated every 60 s
over 30 years), exhaust the memory (10^10 look angles) or give a wrong result without a word.

Each check returns ``(key, message)`` for the first value out of bounds (None: all inside), so
that the scene file (:func:`orthorect.scene.model.from_dict`), each vendor reader (naming its
own file) and :class:`~orthorect.model.sensor.SensorModel` (scenes built in memory) refuse the
same things with one :class:`~orthorect.errors.SceneError` naming the file, the key and the
value.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import SceneError

__all__ = ["MAX_LINES", "MAX_SAMPLES", "MAX_TIME_SPAN_S", "ORBIT_RADIUS_M", "MAX_ARRAY_VALUES",
           "size_problem", "radius_problem", "times_problem", "scene_problem", "check_limits"]

#: image lines: the longest strips are WorldView-3's (360 km at 0.31 m, about 1.2 million
#: lines) and Pléiades' (about 150 000); ten million leaves room for any of them
MAX_LINES = 10_000_000
#: image samples (detectors across): Pléiades 40 000, WorldView 35 000, ZY-3 24 576, SPOT-5
#: HRS 12 000; a million is 25 times the widest
MAX_SAMPLES = 1_000_000
#: the span of a scene's times (attitude, ephemeris, lines), and how far any of them lies from
#: the scene epoch: one day. A scene lasts seconds to minutes, its ephemeris a few orbits of
#: about 100 minutes each (the Earth rotation of a scene is tabulated every 60 s over the span)
MAX_TIME_SPAN_S = 86400.0
#: the distance of a projection centre from the geocentre (m): from below the lowest orbit
#: anyone flies an imager in (about 150 km above the polar radius of 6 356 752 m, i.e. 6.51e6)
#: to beyond the geostationary orbit (4.216e7 m)
ORBIT_RADIUS_M = (6.4e6, 5.0e7)
#: the values one array file (``@f.npy``) may declare: a day of 100 Hz quaternions is 3.5e7,
#: a look-vector table of MAX_SAMPLES detectors 3e6; refused before anything is allocated
MAX_ARRAY_VALUES = 50_000_000

Problem = tuple[str, str] | None


def size_problem(lines: float, samples: float, keys: tuple[str, str] = ("image.lines",
                                                                       "image.samples")
                 ) -> Problem:
    """An image size beyond :data:`MAX_LINES` x :data:`MAX_SAMPLES`."""
    for key, v, top in ((keys[0], lines, MAX_LINES), (keys[1], samples, MAX_SAMPLES)):
        if not v <= top:
            return key, f"{v!r} is beyond any real image (at most {top})"
    return None


def radius_problem(positions: np.ndarray, key: str = "ephemeris.positions") -> Problem:
    """A projection centre whose distance from the geocentre is outside
    :data:`ORBIT_RADIUS_M`."""
    r = np.linalg.norm(np.asarray(positions, dtype=np.float64).reshape(-1, 3), axis=1)
    lo, hi = ORBIT_RADIUS_M
    bad = np.flatnonzero(~((r >= lo) & (r <= hi)))
    if bad.size:
        i = int(bad[0])
        return (f"{key}[{i}]", f"{float(r[i]):.6g} m from the geocentre is no orbit (expected "
                f"{lo:g} .. {hi:g} m: ECEF or J2000 metres, not km or degrees?)")
    return None


def times_problem(series: dict[str, np.ndarray]) -> Problem:
    """Times (s since the epoch) of several ``key: times`` series farther than
    :data:`MAX_TIME_SPAN_S` from the epoch, or spanning more than it together."""
    lo = hi = None
    for key, t in series.items():
        t = np.asarray(t, dtype=np.float64).ravel()
        if not t.size:
            continue
        bad = np.flatnonzero(~(np.abs(t) <= MAX_TIME_SPAN_S))
        if bad.size:
            i = int(bad[0])
            return (f"{key}[{i}]" if t.size > 1 else key,
                    f"{float(t[i])!r} s from the scene epoch (at most {MAX_TIME_SPAN_S:g} s: a "
                    "scene lasts minutes)")
        a, b = float(t.min()), float(t.max())
        if lo is None or a < lo[1]:
            lo = (key, a)
        if hi is None or b > hi[1]:
            hi = (key, b)
    if lo is not None and hi[1] - lo[1] > MAX_TIME_SPAN_S:
        return (hi[0], f"the times span {hi[1] - lo[1]:.6g} s ({lo[0]} from {lo[1]!r}, {hi[0]} "
                f"to {hi[1]!r}); at most {MAX_TIME_SPAN_S:g} s")
    return None


def _line_times(scene) -> np.ndarray:
    """The times of a scene's first and last lines (the line-time form of the scene)."""
    lt = scene.line_time
    if lt.is_table:
        return np.asarray(lt.times, dtype=np.float64)
    ends = np.array([0.0, scene.lines - 1.0])
    with np.errstate(all="ignore"):
        return lt.reference_time + lt.line_period * (ends - lt.reference_line)


def scene_problem(scene) -> Problem:
    """The first bound a :class:`~orthorect.scene.model.SceneModel` exceeds."""
    eph = scene.ephemeris
    return (size_problem(scene.lines, scene.samples)
            or radius_problem(eph.positions)
            or times_problem({"attitude.times": scene.attitude.times,
                              "ephemeris.times": eph.times, "line_time": _line_times(scene)}))


def check_limits(scene, fail: Callable[[str, str], Exception] | None = None) -> None:
    """Raise ``fail(key, message)`` (default: a SceneError naming ``scene.source``) for the
    first bound ``scene`` exceeds."""
    problem = scene_problem(scene)
    if problem is not None:
        key, message = problem
        if fail is None:
            raise SceneError(f"{scene.source}: {key}: {message}")
        raise fail(key, message)
