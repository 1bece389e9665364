"""Running GDAL's ``gdalwarp -rpc`` beside our engine on the same inputs (benchmarks, tests)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import rasterio

from ..io.outputs import write_text
from .model import Rpc
from .write import rpc_to_rasterio


def attach_rpc(src: str | Path, dst: str | Path, rpc: Rpc) -> None:
    """Copy a raster to a GeoTIFF carrying ``rpc`` in its RPC tags."""
    with rasterio.open(src) as s:
        prof = s.profile | {"driver": "GTiff"}
        prof.pop("transform", None)
        prof.pop("crs", None)
        data = s.read()
    with rasterio.open(dst, "w", **prof, rpcs=rpc_to_rasterio(rpc)) as d:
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


def write_ossim_geom(rpc: Rpc, path: str | Path, lines: int, samples: int) -> None:
    """An OSSIM keyword list (``type: ossimRpcModel``) for OTB; origin unchanged (OSSIM's =
    ours, checked by the reader's tests against OTB's own reference points)."""
    d = rpc.as_dict()
    out = ["type:  ossimRpcModel", "polynomial_format:  B", f"number_lines:  {lines}",
           f"number_samples:  {samples}", f"rect:  0 0 {samples - 1} {lines - 1}",
           "bias_error:  0", "rand_error:  0"]
    keys = {"LINE_OFF": "line_off", "SAMP_OFF": "samp_off", "LAT_OFF": "lat_off",
            "LONG_OFF": "long_off", "HEIGHT_OFF": "height_off", "LINE_SCALE": "line_scale",
            "SAMP_SCALE": "samp_scale", "LAT_SCALE": "lat_scale", "LONG_SCALE": "long_scale",
            "HEIGHT_SCALE": "height_scale"}
    out += [f"{v}:  {float(d[k])!r}" for k, v in keys.items()]
    for key, name in (("LINE_NUM_COEFF", "line_num_coeff"), ("LINE_DEN_COEFF", "line_den_coeff"),
                      ("SAMP_NUM_COEFF", "samp_num_coeff"), ("SAMP_DEN_COEFF", "samp_den_coeff")):
        out += [f"{name}_{i:02d}:  {float(c)!r}" for i, c in enumerate(d[key])]
    write_text(path, "\n".join(out) + "\n")
