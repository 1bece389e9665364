"""The time-dependent parts of a scene: line → time, attitude, ephemeris, Earth orientation,
and how their samples are interpolated. Arrays are float64, SI units, radians."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Interpolation", "LineTime", "Attitude", "Ephemeris", "EarthOrientation"]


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
