"""The scene model of a crop of a scene's image: ``lines`` x ``samples`` pixels starting at pixel
``(line0, sample0)`` of the full image (a sensor crop, ``gdal_translate -srcwin`` of the raw
image). Each part of the model that depends on image coordinates is re-expressed in the
crop's: line time, look directions, LOS correction; the motion (attitude, ephemeris) is
untouched.
"""

from __future__ import annotations

import copy

import numpy as np

from ..errors import SceneError
from .camera import Correction
from .model import SceneModel


def crop_scene(scene: SceneModel, line0: int, sample0: int, lines: int, samples: int
               ) -> SceneModel:
    """The model of the crop: crop pixel ``(l, s)`` sees what full pixel ``(l + line0,
    s + sample0)`` sees.

    Exact for the line time (both forms), the polynomial and focal-plane look directions and
    the seed 000 correction (``ψ' = ψ + a + b·l + c·s`` becomes ``a + b·line0 + c·sample0``
    in the crop); a look table (``table`` / ``look_vectors``) keeps the crop's detectors, so
    beyond its first and last detector (the outer half pixel) it extends the crop's end
    segments rather than the full table's neighbours (differences of 1e-9 rad on smooth
    tables).
    """
    if not (0 <= line0 and 0 <= sample0 and lines >= 1 and samples >= 1
            and line0 + lines <= scene.lines and sample0 + samples <= scene.samples):
        raise SceneError(f"{scene.source}: a crop of {lines} x {samples} at line {line0}, "
                         f"sample {sample0} is not inside its {scene.lines} x "
                         f"{scene.samples} image")
    out = copy.deepcopy(scene)
    out.lines, out.samples = int(lines), int(samples)
    lt = out.line_time
    if lt.is_table:
        lt.lines = lt.lines - line0
    else:
        lt.reference_line = lt.reference_line - line0
    la = out.look_angles
    sl = slice(sample0, sample0 + samples)
    if la.kind == "table":
        la.psi_x, la.psi_y = la.psi_x[sl].copy(), la.psi_y[sl].copy()
    elif la.kind == "look_vectors":
        la.vectors = la.vectors[sl].copy()
    elif la.kind == "polynomial":
        la.center = la.center - sample0
    elif la.kind == "focal_plane":
        la.center_sample = la.center_sample - sample0
    else:  # pragma: no cover - the parser admits these four
        raise SceneError(f"{scene.source}: look_angles of kind {la.kind!r} cannot be cropped")
    c = out.correction
    if c is not None:
        out.correction = Correction(_shift(c.psi_x, line0, sample0),
                                    _shift(c.psi_y, line0, sample0))
    return out


def _shift(abc: np.ndarray, line0: int, sample0: int) -> np.ndarray:
    """``a + b·l + c·s`` in full-image coordinates as the same function of crop ones."""
    a, b, c = (float(x) for x in abc)
    return np.array([a + b * line0 + c * sample0, b, c])
