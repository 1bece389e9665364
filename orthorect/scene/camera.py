"""The camera of a scene: its look directions, its mounting on the body, and the linear
correction of its lines of sight."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["LookAngles", "Mounting", "Correction"]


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
class Correction:
    """Seed 000's linear LOS correction: ``psi' = psi + a + b*line + c*sample``."""

    psi_x: np.ndarray = field(default_factory=lambda: np.zeros(3))
    psi_y: np.ndarray = field(default_factory=lambda: np.zeros(3))
