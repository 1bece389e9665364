"""The exceptions orthorect raises for bad input: each names the file, the key and the value."""

from __future__ import annotations


class OrthorectError(Exception):
    """Base class of every error orthorect reports to a user."""


class SceneError(OrthorectError, ValueError):
    """A scene model file is malformed.

    The message names the file, the key path (``attitude.quaternions[3]``) and the value.
    """


class OutOfRangeError(OrthorectError, ValueError):
    """A time (or line) lies outside what the attitude or ephemeris samples cover."""


class EarthOrientationError(OrthorectError, ValueError):
    """Earth orientation parameters are not available for a requested date."""


class OrthoError(OrthorectError, ValueError):
    """An ortho job cannot be done (the inputs do not go together, the DEM misses the scene)."""


class UsageError(OrthorectError, ValueError):
    """A value the user gave cannot be used (an option, an output path): nothing was done.
    The command line exits with status 2 (1 is for work that failed)."""

    exit_code = 2
