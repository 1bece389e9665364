"""Shift estimates on simulated pairs with known sub-pixel shifts: ``orthorect.validate``'s
phase correlation against ``skimage.registration.phase_cross_correlation``
(``upsample_factor=100``), as called plainly and with our Hann window without normalisation.

    .venv/bin/python bench/phase_correlation.py

The pairs: 256 x 256 px analytic non-periodic textures (80 random plane waves, a flat spectrum
0.02-0.3 cycles/px or a 1/f one 0.005-0.3), ``b(x) = a(x + d)`` with ``d`` uniform (-3, 3) px
in both axes, Gaussian noise of a fraction of the image's standard deviation added to each.
Prints the RMS, median and largest error (px) and the time per pair; the table is in
``orthorect/validate.py``'s docstring.
"""

from __future__ import annotations

import time

import numpy as np
from skimage.registration import phase_cross_correlation

from orthorect.validate import phase_correlation


def texture(rng: np.random.Generator, spectrum: str, k: int = 80):
    """``f(y, x)``: a sum of ``k`` plane waves (flat or 1/f amplitudes)."""
    if spectrum == "1/f":
        f = np.exp(rng.uniform(np.log(0.005), np.log(0.3), k))
        amp = 1 / f
    else:
        f, amp = rng.uniform(0.02, 0.3, k), np.ones(k)
    th, ph = rng.uniform(0, 2 * np.pi, k), rng.uniform(0, 2 * np.pi, k)

    def at(y: np.ndarray, x: np.ndarray) -> np.ndarray:
        out = np.zeros(np.broadcast(y, x).shape)
        for fi, ti, pi, ai in zip(f, th, ph, amp, strict=True):
            out += ai * np.cos(2 * np.pi * fi * (np.cos(ti) * x + np.sin(ti) * y) + pi)
        return out

    return at


def windowed(a: np.ndarray) -> np.ndarray:
    a = a - a.mean()
    return a * np.outer(np.hanning(a.shape[0]), np.hanning(a.shape[1]))


def run(spectrum: str, noise: float, n: int = 256, trials: int = 30, seed: int = 0) -> dict:
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:n, 0:n].astype(float)
    methods = {
        "ours": lambda a, b, m: phase_correlation(a, b, m),
        "skimage": lambda a, b, m: phase_cross_correlation(a, b, upsample_factor=100)[0],
        "skimage+hann,norm=None": lambda a, b, m: phase_cross_correlation(
            windowed(a), windowed(b), upsample_factor=100, normalization=None)[0],
    }
    err: dict[str, list[float]] = {k: [] for k in methods}
    secs = dict.fromkeys(methods, 0.0)
    for _ in range(trials):
        at = texture(rng, spectrum)
        d = rng.uniform(-3, 3, 2)
        a, b = at(yy, xx), at(yy + d[0], xx + d[1])  # a(x) = b(x - d)
        s = a.std()
        a = a + rng.normal(0, noise * s, a.shape)
        b = b + rng.normal(0, noise * s, b.shape)
        m = np.ones(a.shape, bool)
        for k, f in methods.items():
            t = time.perf_counter()
            r = np.asarray(f(a, b, m), dtype=float)
            secs[k] += time.perf_counter() - t
            err[k].append(float(np.hypot(*(r - d))))
    return {k: {"rms": float(np.sqrt(np.mean(np.square(e)))), "median": float(np.median(e)),
                "max": float(np.max(e)), "ms": 1e3 * secs[k] / trials}
            for k, e in err.items()}


if __name__ == "__main__":
    for spectrum in ("flat", "1/f"):
        for noise in (0.0, 0.05, 0.2):
            res = run(spectrum, noise)
            print(f"{spectrum:4s} noise {noise:4.2f}: " + "  ".join(
                f"{k} rms {v['rms']:.4f} med {v['median']:.4f} max {v['max']:.3f} "
                f"({v['ms']:.0f} ms)" for k, v in res.items()), flush=True)
