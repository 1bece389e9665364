"""numpy twins of the OpenCL kernels: the same arithmetic, vectorised, written to be read.

Each function names its kernel and is tested against it. Image coordinates ``(line, sample)`` are
0-based with integers at pixel centres.
"""

from __future__ import annotations

import numpy as np

# ---- resample: twin of kernels/resample.cl ----------------------------------------------------


def resample_weights(method: str, frac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 1-D taps of the interpolating methods at fractions ``0 <= frac < 1``.

    Parameters
    ----------
    method : str
        ``bilinear``, ``bicubic`` (Keys, a = -0.5) or ``lanczos`` (Lanczos-3, normalised).
    frac : array (m,)
        ``x - floor(x)``.

    Returns
    -------
    offsets : array (k,) int
        Tap positions relative to ``floor(x)``.
    weights : array (m, k) float64
        The weight of each tap. Where ``frac == 0`` it is exactly 1 on offset 0 and 0 elsewhere.
    """
    f = np.asarray(frac, dtype=np.float64)[:, None]
    if method == "bilinear":
        offsets = np.array([0, 1])
        w = np.concatenate([1.0 - f, f], axis=1)
    elif method == "bicubic":
        offsets = np.arange(-1, 3)
        a = -0.5
        x = np.abs(f - offsets)
        near = ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0                # |x| < 1
        far = ((a * x - 5.0 * a) * x + 8.0 * a) * x - 4.0 * a           # 1 <= |x| < 2
        w = np.where(x < 1.0, near, np.where(x < 2.0, far, 0.0))
    elif method == "lanczos":
        offsets = np.arange(-2, 4)
        x = f - offsets
        w = np.sinc(x) * np.sinc(x / 3.0)
        w = w / w.sum(axis=1, keepdims=True)
    else:
        raise ValueError(f"no interpolation weights for method {method!r}")
    w = np.where(f == 0.0, (offsets == 0).astype(np.float64), w)
    return offsets, w


def _resample_axis(x: np.ndarray, method: str, img_n: int, win0: int,
                   win_n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Window indices, weights and the used-tap mask, each (m, k), along one axis."""
    if method == "nearest":
        idx = np.floor(x + 0.5)[:, None]
        w = np.ones_like(idx)
        used = np.ones(idx.shape, dtype=bool)
    else:
        fl = np.floor(x)
        frac = x - fl
        wrap = frac >= 1.0                  # x in (-2**-54, 0): x - floor(x) rounds to 1
        fl, frac = np.where(wrap, fl + 1.0, fl), np.where(wrap, 0.0, frac)
        offsets, w = resample_weights(method, frac)
        idx = fl[:, None] + offsets
        # an integer coordinate uses its centre tap only
        used = (frac[:, None] != 0.0) | (offsets == 0)
    # replicate the image edge, then stay inside the window
    idx = np.clip(np.clip(idx, 0, img_n - 1) - win0, 0, win_n - 1).astype(np.intp)
    return idx, w, used


def resample(src: np.ndarray, row0: int, col0: int, img_lines: int, img_samples: int,
             coords: np.ndarray, method: str, src_nodata: float | None, dst_nodata: float,
             chunk: int = 65536) -> np.ndarray:
    """Twin of the ``resample`` kernel (host wrapper: ``orthorect.engine.resample.resample``).

    Same arguments and result: ``src`` (bands, rows, cols) is a window of the image whose first
    pixel is image pixel ``(row0, col0)``; ``coords`` (..., 2) are full-image ``(line, sample)``;
    the result is (bands, ...) float32. Like the kernel, neighbours the window lacks are clamped to
    it (the host wrapper refuses such windows). ``chunk`` bounds the memory per step.
    """
    src = np.asarray(src, dtype=np.float32)
    bands, rows, cols = src.shape
    coords = np.asarray(coords, dtype=np.float64)
    pts = coords.reshape(-1, 2)
    line, sample = pts[:, 0], pts[:, 1]
    out = np.full((bands, pts.shape[0]), dst_nodata, dtype=np.float32)
    inside = ((line >= -0.5) & (line <= img_lines - 0.5)        # False for NaN
              & (sample >= -0.5) & (sample <= img_samples - 0.5))
    todo = np.flatnonzero(inside)
    nodata = None if src_nodata is None else np.float32(src_nodata)

    for start in range(0, todo.size, chunk):
        sel = todo[start:start + chunk]
        ri, wr, ur = _resample_axis(line[sel], method, img_lines, row0, rows)
        ci, wc, uc = _resample_axis(sample[sel], method, img_samples, col0, cols)
        # values (bands, m, taps_r, taps_c) and which of them the result uses
        v = src[:, ri[:, :, None], ci[:, None, :]].astype(np.float64)
        used = ur[:, :, None] & uc[:, None, :]
        v = np.where(used, v, 0.0)
        # separable sum, in the kernel's order: along samples, then along lines
        res = (wr * (wc[:, None, :] * v).sum(axis=-1)).sum(axis=-1)
        if nodata is not None:
            is_nd = np.isnan(v) if np.isnan(nodata) else v == nodata
            bad = (is_nd & used).any(axis=(-2, -1))
            res = np.where(bad, dst_nodata, res)
        out[:, sel] = res
    return out.reshape((bands,) + coords.shape[:-1])
