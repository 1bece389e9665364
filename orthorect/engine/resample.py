"""Host wrapper of the ``resample`` kernel (``kernels/resample.cl``).

numpy twin: :func:`orthorect.engine.reference.resample`. Image coordinates ``(line, sample)`` are
0-based with integers at pixel centres; the source is a window of the image whose first pixel is
image pixel ``(row0, col0)``. See the kernel's header for the rules (outside points, edge
replication, nodata).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from ..errors import OrthorectError
from .device import Engine, get_engine
from .launch import const_buffer, launch, read_back, work_buffer

METHODS = {"nearest": 0, "bilinear": 1, "bicubic": 2, "lanczos": 3}

# source pixels each method needs beyond floor/ceil of a coordinate (a safe margin for sizing
# windows; the exact need is `source_window`)
_MARGIN = {"nearest": 1, "bilinear": 1, "bicubic": 2, "lanczos": 3}

# taps before and after floor(x) of each interpolating method (nearest uses floor(x + 0.5))
_TAPS = {"bilinear": (0, 1), "bicubic": (1, 2), "lanczos": (2, 3)}

_INT32_MAX = 2**31 - 1


class WindowError(OrthorectError, ValueError):
    """The source window does not hold every pixel the resampling of the points needs."""


def _check_method(method: str) -> int:
    try:
        return METHODS[method]
    except (KeyError, TypeError):
        raise ValueError(f"unknown resampling method {method!r}; methods: "
                         + ", ".join(METHODS)) from None


def support_margin(method: str) -> int:
    """How many source pixels beyond ``floor``/``ceil`` of a coordinate ``method`` may read.

    nearest 1, bilinear 1, bicubic 2, lanczos 3: a window ``[floor(min) - m, ceil(max) + m]``
    always covers the support (it is one pixel more generous than strictly needed).
    """
    _check_method(method)
    return _MARGIN[method]


def _axis_range(lo: float, hi: float, method: str, size: int) -> tuple[int, int]:
    """First and last image index (inclusive, clamped to the image) the support of points with
    coordinates in ``[lo, hi]`` along one axis may touch with a non-zero weight."""
    if method == "nearest":
        first, last = math.floor(lo + 0.5), math.floor(hi + 0.5)
    else:
        before, after = _TAPS[method]
        # a point with a fraction touches floor - before .. floor + after = ceil + after - 1;
        # an integer point touches only itself
        first, last = math.floor(lo) - before, math.ceil(hi) + after - 1
    return min(max(first, 0), size - 1), min(max(last, 0), size - 1)


def source_window(coords: np.ndarray, method: str, img_lines: int,
                  img_samples: int) -> tuple[int, int, int, int] | None:
    """The image region the resampling of ``coords`` reads, as slice bounds.

    Parameters
    ----------
    coords : array (..., 2)
        ``(line, sample)`` in full-image coordinates; NaN and points outside the image are
        ignored (they read nothing).
    method : str
        A key of :data:`METHODS`.
    img_lines, img_samples : int
        The size of the whole image.

    Returns
    -------
    (line_start, line_stop, sample_start, sample_stop), half-open, or None when no point is
    inside the image.
    """
    _check_method(method)
    pts = np.asarray(coords, dtype=np.float64).reshape(-1, 2)
    if pts.shape[0] == 0:
        return None
    line, sample = pts[:, 0], pts[:, 1]
    lb = (float(line.min()), float(line.max()))
    sb = (float(sample.min()), float(sample.max()))
    # fast path: every point inside (a NaN makes min and max NaN and fails the test)
    if not (-0.5 <= lb[0] and lb[1] <= img_lines - 0.5
            and -0.5 <= sb[0] and sb[1] <= img_samples - 0.5):
        inside = (line >= -0.5) & (line <= img_lines - 0.5)
        inside &= sample >= -0.5
        inside &= sample <= img_samples - 0.5
        if not inside.any():
            return None

        def bounds(x: np.ndarray) -> tuple[float, float]:
            return (float(np.min(x, where=inside, initial=np.inf)),
                    float(np.max(x, where=inside, initial=-np.inf)))

        lb, sb = bounds(line), bounds(sample)
    l0, l1 = _axis_range(*lb, method, img_lines)
    s0, s1 = _axis_range(*sb, method, img_samples)
    return l0, l1 + 1, s0, s1 + 1


def resample_coords(eng: Engine, coords_buf, n: int, src: np.ndarray, row0: int, col0: int,
                    img_lines: int, img_samples: int, method: int, src_nodata: float | None,
                    dst_nodata: float, out_dtype: str | None = None, queue=None,
                    wait_for=None, wait: bool = True):
    """resample.cl at ``n`` coordinates already on the device (``coords_buf``, n x 2 doubles),
    as is (no window check): ``(bands, n)`` float32, or ``out_dtype`` (an integer type of
    :data:`DEVICE_INT_TYPES`) converted on the device exactly as :func:`to_dtype` converts on
    the host. ``queue``, ``wait_for``: where to run, after which events (the pipeline's side
    queue, after the coordinates are computed); ``wait=False``: an
    :class:`~orthorect.engine.launch.InFlight` of the block, at once."""
    src = np.ascontiguousarray(src, dtype=np.float32)
    bands, rows, cols = src.shape
    if n == 0:
        return np.empty((bands, 0), dtype=out_dtype or np.float32)
    b_out = work_buffer(eng, bands * n * 4)
    has_nd = src_nodata is not None
    launch(eng, "resample", n, const_buffer(eng, src, np.float32), np.int32(bands),
           np.int32(rows), np.int32(cols), np.int32(row0), np.int32(col0),
           np.int32(img_lines), np.int32(img_samples), coords_buf, b_out, np.int32(n),
           np.int32(method), np.float32(src_nodata if has_nd else 0.0), np.int32(has_nd),
           np.float32(dst_nodata), queue=queue, wait_for=wait_for)
    if out_dtype is None:
        return read_back(eng, b_out, (bands, n), np.float32, queue=queue, wait=wait)
    b_typed = work_buffer(eng, bands * n * np.dtype(out_dtype).itemsize)
    launch(eng, DEVICE_INT_TYPES[out_dtype], bands * n, b_out, b_typed, np.int32(bands * n),
           np.float64(dst_nodata), queue=queue)
    return read_back(eng, b_typed, (bands, n), out_dtype, queue=queue, wait=wait)


def resample(src: np.ndarray, row0: int, col0: int, img_lines: int, img_samples: int,
             coords: np.ndarray, method: str, src_nodata: float | None, dst_nodata: float,
             engine: Engine | None = None) -> np.ndarray:
    """Resample an image window at fractional image coordinates on the OpenCL device.

    Parameters
    ----------
    src : array (bands, rows, cols), any numeric dtype
        A window of the image; ``src[:, 0, 0]`` is image pixel ``(row0, col0)``. It is converted
        to float32 (exact for 8- and 16-bit integers).
    row0, col0 : int
        Image line and sample of the window's first pixel.
    img_lines, img_samples : int
        The size of the whole image (points outside it give ``dst_nodata``; neighbours beyond
        its edge replicate the edge pixel).
    coords : array (..., 2) float64
        ``(line, sample)`` in full-image coordinates; NaN means no value.
    method : str
        ``nearest``, ``bilinear``, ``bicubic`` (Keys, a = -0.5) or ``lanczos`` (Lanczos-3).
    src_nodata : float or None
        Source pixels equal to it (NaN matches NaN) poison any result that gives them a
        non-zero weight, band by band.
    dst_nodata : float
        The value of points without a result.
    engine : Engine, optional
        Defaults to :func:`orthorect.engine.device.get_engine`.

    Returns
    -------
    array (bands, ...) float32

    Raises
    ------
    WindowError
        If the window does not hold every image pixel the points' support needs
        (see :func:`source_window`).
    """
    code = _check_method(method)
    src = np.asarray(src)
    if src.ndim != 3 or 0 in src.shape:
        raise ValueError(f"src must be a non-empty (bands, rows, cols) array, got shape "
                         f"{src.shape}")
    if not (np.issubdtype(src.dtype, np.number) and not np.iscomplexobj(src)):
        raise ValueError(f"src must be a real numeric array, got dtype {src.dtype}")
    coords = np.asarray(coords, dtype=np.float64)
    if coords.ndim < 1 or coords.shape[-1] != 2:
        raise ValueError(f"coords must have shape (..., 2), got {coords.shape}")
    if img_lines < 1 or img_samples < 1:
        raise ValueError(f"image size must be positive, got {img_lines} x {img_samples}")
    pts = np.ascontiguousarray(coords.reshape(-1, 2))
    bands, rows, cols = src.shape
    if pts.shape[0] > _INT32_MAX:
        raise ValueError(f"too many points for one launch: {pts.shape[0]}")
    if row0 < 0 or col0 < 0 or row0 + rows > img_lines or col0 + cols > img_samples:
        raise WindowError(f"the source window, lines [{row0}, {row0 + rows}) and samples "
                          f"[{col0}, {col0 + cols}), is not inside the {img_lines} x "
                          f"{img_samples} image")
    need = source_window(pts, method, img_lines, img_samples)
    if need is not None:
        l0, l1, s0, s1 = need
        if l0 < row0 or l1 > row0 + rows or s0 < col0 or s1 > col0 + cols:
            raise WindowError(
                f"{method} resampling of these points needs image lines [{l0}, {l1}) and "
                f"samples [{s0}, {s1}), but the source window holds lines [{row0}, "
                f"{row0 + rows}) and samples [{col0}, {col0 + cols}); widen it by "
                f"support_margin({method!r}) = {_MARGIN[method]} pixels around the points")
    eng = engine or get_engine()
    n = pts.shape[0]
    b_pts = const_buffer(eng, pts) if n else None
    out = resample_coords(eng, b_pts, n, src, row0, col0, img_lines, img_samples, code,
                          src_nodata, dst_nodata)
    return out.reshape((bands,) + coords.shape[:-1])


DEVICE_INT_TYPES = {"uint8": "to_uint8", "int8": "to_int8", "uint16": "to_uint16",
                    "int16": "to_int16", "uint32": "to_uint32", "int32": "to_int32"}


def check_nodata(dt: np.dtype, nodata: float) -> None:
    """``nodata`` must be an integer value of the integer dtype ``dt``."""
    info = np.iinfo(dt)
    if not (math.isfinite(nodata) and nodata == int(nodata)
            and info.min <= int(nodata) <= info.max):
        raise ValueError(f"nodata {nodata!r} is not a value of {dt}")


def to_dtype(values: np.ndarray, dtype: npt.DTypeLike, nodata: float | None) -> np.ndarray:
    """Convert resampled float32 values to the image's dtype.

    Integer dtypes: rounded to nearest (ties to even, ``np.rint``) and clipped to the dtype's
    range; values equal to ``nodata`` (and NaN, which no integer can hold) become ``nodata``.
    Float dtypes: a plain cast.

    Raises
    ------
    ValueError
        If ``nodata`` is not an integer inside the range of an integer ``dtype``, or if the values
        hold NaN and there is no ``nodata`` to put there.
    """
    dt = np.dtype(dtype)
    v = np.asarray(values)
    if dt.kind == "f":
        return v.astype(dt)
    if dt.kind not in "iu":
        raise ValueError(f"cannot convert resampled values to dtype {dt}")
    info = np.iinfo(dt)
    v = v.astype(np.float64)
    nan = np.isnan(v)
    if nodata is None:
        if nan.any():
            raise ValueError(f"values hold NaN but {dt} has no nodata value to put there")
        mask = nan
    else:
        check_nodata(dt, nodata)
        mask = nan | (v == nodata)
    hi = float(info.max)
    if int(hi) > info.max:  # 64-bit maxima round up in float64
        hi = float(np.nextafter(hi, -np.inf))
    out = np.clip(np.rint(np.where(mask, 0.0, v)), float(info.min), hi).astype(dt)
    if nodata is not None:
        out[mask] = int(nodata)
    return out
