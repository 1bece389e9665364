"""Warnings a command-line user should not see (ERFA's 'dubious year' for future dates,
rasterio's note that a raw image has no georeferencing)."""

from __future__ import annotations

import warnings


def quiet_warnings() -> None:
    warnings.filterwarnings("ignore", message=".*dubious year.*")
    # erfa.ErfaWarning is a UserWarning raised from erfa's modules: caught by this filter
    # without importing erfa here (0.14 s of every command's start, an RPC job needs no ERFA)
    warnings.filterwarnings("ignore", category=UserWarning, module="erfa")
    try:
        from rasterio.errors import NotGeoreferencedWarning

        warnings.filterwarnings("ignore", category=NotGeoreferencedWarning)
    except ImportError:  # pragma: no cover
        pass
