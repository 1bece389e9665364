"""The versions of orthorect and of what it runs on (``orthorect --version``, the STAC Item's
``processing:software``, the run reports)."""

from __future__ import annotations


def versions() -> dict:
    """orthorect, Python, GDAL, PROJ (pyproj's and rasterio's), pyopencl and each OpenCL
    platform's version."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    def pkg(name: str) -> str:
        try:
            return version(name)
        except PackageNotFoundError:
            return "not installed"

    out = {"orthorect": pkg("orthorect"), "python": platform.python_version()}
    try:
        import rasterio

        out["gdal"] = rasterio.__gdal_version__
        out["rasterio"] = rasterio.__version__
    except ImportError:  # pragma: no cover - a dependency
        out["gdal"] = "not installed"
    try:
        import pyproj

        out["proj"] = pyproj.proj_version_str
        out["pyproj"] = pyproj.__version__
    except ImportError:  # pragma: no cover
        out["proj"] = "not installed"
    out["pyopencl"] = pkg("pyopencl")
    try:
        import pyopencl as cl

        out["opencl"] = [f"{p.name.strip()}: {p.version.strip()}" for p in cl.get_platforms()]
    except Exception as exc:  # noqa: BLE001 - no ICD loader / platform: say so, not fail
        out["opencl"] = [f"none ({exc})"]
    return out
