"""The errors of refinement: a method that cannot be fitted or used."""

from __future__ import annotations

from ..errors import OrthorectError


class RefineError(OrthorectError, ValueError):
    """A refinement cannot be made: unknown method, wrong model kind, too few points left ..."""


class QdeError(RefineError):
    """A QDE fit cannot be made or used (too few points, not converged, wrong camera)."""
