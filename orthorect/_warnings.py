"""Warnings a command-line user should not see (ERFA's 'dubious year' for future dates,
rasterio's note that a raw image has no georeferencing)."""

from __future__ import annotations

import warnings


def quiet_warnings() -> None:
    warnings.filterwarnings("ignore", message=".*dubious year.*")
    warnings.filterwarnings("ignore", category=UserWarning, module="erfa")
    try:
        import erfa

        warnings.filterwarnings("ignore", category=erfa.ErfaWarning)
    except (ImportError, AttributeError):  # pragma: no cover
        pass
    try:
        from rasterio.errors import NotGeoreferencedWarning

        warnings.filterwarnings("ignore", category=NotGeoreferencedWarning)
    except ImportError:  # pragma: no cover
        pass
