"""The line table + detector table: the one geometry the kernels consume (design.md).

* **Line table**: for every integer image line (plus a margin where the samples cover it) the
  projection centre ``S(l)`` in ITRF and ``R_ITRF←cam(l)``, both from the exact model at that
  line's time. Between lines both are interpolated linearly (element-wise for the matrix).
* **Detector table**: for every integer detector the look angles ``(ψx, ψy)`` (converted from
  the vector forms as ``tan ψy = x/z``, ``tan ψx = −y/z``), linear between detectors, plus the six
  numbers of seed 000's linear correction, added before the tangent.

What this costs against the direct model is measured by :func:`table_error` (tests report it):
within a line the platform moves ~2 m and turns ~0.3 µrad, so linear interpolation is off by
about 1e-7 m on the ground -- except in the one line that straddles an attitude sample of a
``slerp``/``linear`` attitude: the direct model has a kink there (the rate jumps), the table
does not, and the difference reaches ~3e-9 rad (1.5 mm from 500 km, 6e-4 px).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scene import Correction
from .los import camera_vector, corrected_angles, look_angles, look_direction
from .sensor import SensorModel


@dataclass
class LineTable:
    first_line: int
    positions: np.ndarray  # (n, 3) ITRF metres
    rotations: np.ndarray  # (n, 3, 3) R_ITRF<-cam
    times: np.ndarray  # (n,) seconds since the epoch

    @property
    def n(self) -> int:
        return len(self.times)

    def at(self, line: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``S(l)`` and ``R_ITRF←cam(l)`` at fractional lines (linear between table rows)."""
        x = np.asarray(line, dtype=np.float64) - self.first_line
        k = np.clip(np.floor(x).astype(np.int64), 0, self.n - 2)
        f = x - k
        s = self.positions[k] * (1 - f)[..., None] + self.positions[k + 1] * f[..., None]
        r = (self.rotations[k] * (1 - f)[..., None, None]
             + self.rotations[k + 1] * f[..., None, None])
        return s, r


@dataclass
class DetectorTable:
    psi_x: np.ndarray  # (samples,) radians
    psi_y: np.ndarray
    correction: Correction | None

    def direction(self, line: np.ndarray, sample: np.ndarray) -> np.ndarray:
        """Camera-frame unit look direction through the table (eqs. 2-3 + correction)."""
        s = np.asarray(sample, dtype=np.float64)
        n = self.psi_x.size
        k = np.clip(np.floor(s).astype(np.int64), 0, n - 2)
        f = s - k
        px = self.psi_x[k] * (1 - f) + self.psi_x[k + 1] * f
        py = self.psi_y[k] * (1 - f) + self.psi_y[k + 1] * f
        px, py = corrected_angles(px, py, self.correction, line, s)
        return camera_vector(px, py)


def line_table(model: SensorModel, margin: int = 4) -> LineTable:
    """Line table over the image lines, ``margin`` lines beyond each end where covered."""
    lo, hi = model.covered_lines
    first = int(max(np.ceil(lo), -margin))
    last = int(min(np.floor(hi), model.lines - 1 + margin))
    if last - first < 1:
        raise ValueError(f"{model.scene.source}: attitude/ephemeris cover fewer than 2 lines")
    lines = np.arange(first, last + 1, dtype=np.float64)
    t = model.line_time(lines)
    return LineTable(first, model.position(t), model.camera_rotation(t), t)


def detector_table(model: SensorModel) -> DetectorTable:
    """Detector table of the scene's look-angle form (all four forms reduce to angles)."""
    la = model.scene.look_angles
    s = np.arange(model.samples, dtype=np.float64)
    if la.kind in ("table", "polynomial"):
        px, py = look_angles(la, s)
        return DetectorTable(px, py, model.scene.correction)
    u = look_direction(la, None, np.zeros_like(s), s)
    return DetectorTable(np.arctan(-u[:, 1] / u[:, 2]), np.arctan(u[:, 0] / u[:, 2]), None)


@dataclass
class Tables:
    lines: LineTable
    detectors: DetectorTable

    @classmethod
    def from_model(cls, model: SensorModel) -> Tables:
        return cls(line_table(model), detector_table(model))

    def los(self, line: np.ndarray, sample: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``S`` and unit ITRF direction through the tables (what the kernels compute)."""
        line, sample = np.broadcast_arrays(np.asarray(line, np.float64),
                                           np.asarray(sample, np.float64))
        s, r = self.lines.at(line)
        u = self.detectors.direction(line, sample)
        v = np.einsum("...ij,...j->...i", r, u)
        return s, v / np.linalg.norm(v, axis=-1, keepdims=True)


def table_error(model: SensorModel, tables: Tables, n: int = 2000, h: float = 0.0,
                seed: int = 0) -> dict[str, float]:
    """Largest ground difference (m) between direct and table evaluation at random points."""
    from .locate import ray_at_height

    rng = np.random.default_rng(seed)
    lo = max(0.0, model.covered_lines[0])
    hi = min(model.lines - 1.0, model.covered_lines[1])
    line = rng.uniform(lo, hi, n)
    sample = rng.uniform(0, model.samples - 1, n)
    s1, v1 = model.los(line, sample)
    s2, v2 = tables.los(line, sample)
    p1, _ = ray_at_height(s1, v1, np.full(n, h))
    p2, _ = ray_at_height(s2, v2, np.full(n, h))
    ang = np.linalg.norm(np.cross(v1, v2), axis=-1)  # sin of the angle, exact when tiny
    return {
        "ground_max_m": float(np.max(np.linalg.norm(p1 - p2, axis=-1))),
        "position_max_m": float(np.max(np.linalg.norm(s1 - s2, axis=-1))),
        "angle_max_rad": float(np.max(ang)),
    }


class TableModel:
    """The tables dressed as a sensor model: the numpy twin of what the kernels evaluate.

    It offers what :mod:`orthorect.model.locate` needs (``los``, ``camera_frame``,
    ``camera_direction``, sizes, covered lines), so ``image_from_ground(TableModel(...), xyz)``
    is the reference of the exact-inverse kernel and ``intersect_dem`` the one of the ray kernel.
    """

    def __init__(self, model: SensorModel, tables: Tables | None = None):
        self.model = model
        self.tables = tables or Tables.from_model(model)
        lt = self.tables.lines
        self.lines, self.samples = model.lines, model.samples
        self.covered_lines = (float(lt.first_line), float(lt.first_line + lt.n - 1))
        self.scene = model.scene

    def los(self, line: np.ndarray, sample: np.ndarray,
            extrapolate: bool = False) -> tuple[np.ndarray, np.ndarray]:
        return self.tables.los(line, sample)

    def camera_frame(self, line: np.ndarray, xyz: np.ndarray) -> np.ndarray:
        s, r = self.tables.lines.at(line)
        return np.einsum("...ji,...j->...i", r, xyz - s)

    def camera_direction(self, line: np.ndarray, sample: np.ndarray) -> np.ndarray:
        return self.tables.detectors.direction(line, sample)

    def line_covered(self, line: np.ndarray) -> np.ndarray:
        lo, hi = self.covered_lines
        return (line >= lo) & (line <= hi)
