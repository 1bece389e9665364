"""The scene model file ``orthorect-scene/1``: load, validate, save.

The format is specified in ``shared/scene-model.md`` and treated as public. Loading turns the JSON
into a :class:`SceneModel` of validated float64 numpy arrays; every malformed input raises one
:class:`~orthorect.errors.SceneError` that names the file, the key path (with the index) and the
offending value -- never a traceback from inside numpy.

One concept a module: :mod:`.camera` (look angles, mounting, correction), :mod:`.motion` (line
time, attitude, ephemeris, Earth orientation, interpolation), :mod:`.check` (the checks of JSON
values), :mod:`.parse` (each part from its JSON),
:mod:`.model` (:class:`SceneModel`, :func:`from_dict`, :func:`to_dict`), :mod:`.io`
(:func:`load`, :func:`save`); every public name is importable from here.
"""

from __future__ import annotations

from .camera import Correction, LookAngles, Mounting
from .io import load, save
from .model import FORMAT, REQUIRED_TOP, TOP_KEYS, SceneModel, from_dict, to_dict
from .motion import Attitude, EarthOrientation, Ephemeris, Interpolation, LineTime
from .parse import FRAMES, sign_consistent

__all__ = [
    "FORMAT", "FRAMES", "REQUIRED_TOP", "TOP_KEYS",
    "Attitude", "Correction", "EarthOrientation", "Ephemeris", "Interpolation", "LineTime",
    "LookAngles", "Mounting", "SceneModel",
    "from_dict", "load", "save", "sign_consistent", "to_dict",
]
