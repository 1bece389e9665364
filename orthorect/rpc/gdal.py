"""Running GDAL's ``gdalwarp -rpc`` beside our engine on the same inputs (benchmarks, tests)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import rasterio
from rasterio.rpc import RPC

from .model import Rpc


def to_rasterio(rpc: Rpc) -> RPC:
    """rasterio's RPC object (GeoTIFF RPC tags) of our model; same origin (pixel centres)."""
    d = rpc.as_dict()
    return RPC(height_off=d["HEIGHT_OFF"], height_scale=d["HEIGHT_SCALE"],
               lat_off=d["LAT_OFF"], lat_scale=d["LAT_SCALE"], line_den_coeff=d["LINE_DEN_COEFF"],
               line_num_coeff=d["LINE_NUM_COEFF"], line_off=d["LINE_OFF"],
               line_scale=d["LINE_SCALE"], long_off=d["LONG_OFF"], long_scale=d["LONG_SCALE"],
               samp_den_coeff=d["SAMP_DEN_COEFF"], samp_num_coeff=d["SAMP_NUM_COEFF"],
               samp_off=d["SAMP_OFF"], samp_scale=d["SAMP_SCALE"])


def attach_rpc(src: str | Path, dst: str | Path, rpc: Rpc) -> None:
    """Copy a raster to a GeoTIFF carrying ``rpc`` in its RPC tags."""
    with rasterio.open(src) as s:
        prof = s.profile | {"driver": "GTiff"}
        prof.pop("transform", None)
        prof.pop("crs", None)
        data = s.read()
    with rasterio.open(dst, "w", **prof, rpcs=to_rasterio(rpc)) as d:
        d.write(data)


def gdalwarp_rpc(src: str | Path, dst: str | Path, dem: str | Path, crs: str,
                 bounds: tuple[float, float, float, float], res: float,
                 resampling: str = "bilinear", threads: int = 2, exact: bool = True,
                 point_kernel: bool = True, extra: list[str] | None = None) -> list[str]:
    """Run ``gdalwarp -rpc`` on the same grid as ours; returns the command line.

    ``point_kernel``: ``-wo XSCALE=1 -wo YSCALE=1``, GDAL's resampling kernel at its nominal
    size. By default GDAL widens it where the output is coarser than the source (an
    anti-aliasing choice, not geometry); on a coordinate image that moves values by up to
    0.06 px in our tests, and with the flags GDAL agrees with us to 8e-5 px.
    """
    exe = shutil.which("gdalwarp")
    if exe is None:
        raise RuntimeError("gdalwarp is not installed (apt-get install -y gdal-bin)")
    cmd = [exe, "-q", "-overwrite", "-rpc", "-to", f"RPC_DEM={dem}", "-t_srs", crs,
           "-te", *(f"{v:.10f}" for v in bounds), "-tr", f"{res}", f"{res}", "-r", resampling,
           "-multi", "-wo", f"NUM_THREADS={threads}", "-co", "TILED=YES"]
    if exact:
        cmd += ["-et", "0"]
    if point_kernel:
        cmd += ["-wo", "XSCALE=1", "-wo", "YSCALE=1"]
    cmd += (extra or []) + [str(src), str(dst)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return cmd
