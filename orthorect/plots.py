"""Pictures (matplotlib, loaded when a picture is asked for, drawn off-screen): the ortho's
quicklook, the comparison with a reference (checkerboard and difference), a fitted RPC's
error map, a refinement's residuals before and after with a 1 px key, the map of a batch's
footprints.

Every picture is written to a temporary name and renamed (:func:`orthorect.io.raster.
atomic_path`): a failed run leaves none.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .io.outputs import atomic_path


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: str | os.PathLike, dpi: int = 100) -> None:
    plt = _pyplot()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)


def _stretch(v: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Values to 0..1 between their 2nd and 98th percentiles over ``valid`` (0 elsewhere)."""
    if not valid.any():
        return np.zeros(v.shape)
    lo, hi = np.percentile(v[valid], [2, 98])
    out = np.clip((v - lo) / (hi - lo if hi > lo else 1.0), 0, 1)
    return np.where(valid, out, 0.0)


def read_small(path: str | os.PathLike, max_px: int = 1024, bands: int = 3
               ) -> tuple[np.ndarray, np.ndarray, object]:
    """The first ``bands`` data bands of a raster read at most ``max_px`` a side (GDAL's
    overviews or nearest decimation), its validity (dataset mask) and the reduced transform."""
    import rasterio
    from rasterio.enums import ColorInterp
    from rasterio.transform import Affine

    with rasterio.open(path) as ds:
        f = max(1, math.ceil(max(ds.width, ds.height) / max_px))
        shape = (max(1, ds.height // f), max(1, ds.width // f))
        data = [i + 1 for i, c in enumerate(ds.colorinterp) if c != ColorInterp.alpha]
        idx = data[:3] if len(data) >= 3 and bands >= 3 else data[:1]
        v = ds.read(idx, out_shape=(len(idx), *shape)).astype(np.float64)
        valid = ds.dataset_mask(out_shape=shape) > 0
        t = ds.transform @ Affine.scale(ds.width / shape[1], ds.height / shape[0])
    valid &= np.all(np.isfinite(v), axis=0)
    return v, valid, t


def quicklook(raster: str | os.PathLike, png: str | os.PathLike, max_px: int = 1024) -> None:
    """A PNG of the raster, at most ``max_px`` a side: grey or RGB (the first three data
    bands), each band stretched between its 2nd and 98th percentiles, transparent where the
    dataset mask says no value. Written by GDAL's PNG driver (no matplotlib to load: ~1 s)."""
    import warnings

    import rasterio
    import rasterio.errors

    v, valid, _ = read_small(raster, max_px)
    rgb = [np.rint(_stretch(b, valid) * 255).astype(np.uint8) for b in v]
    rgb = rgb * 3 if len(rgb) == 1 else rgb
    bands = np.stack(rgb + [np.where(valid, 255, 0).astype(np.uint8)])
    with atomic_path(png) as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)  # a picture
        with rasterio.open(tmp, "w", driver="PNG", width=bands.shape[2],
                           height=bands.shape[1], count=4, dtype="uint8") as dst:
            dst.write(bands)


def compare_plot(png: str | os.PathLike, ortho: str, reference: str, result: dict,
                 squares: int = 8) -> None:
    """Checkerboard of the ortho and the reference resampled on its grid (squares alternate
    between them: an offset shows as broken edges) and their difference after each is
    normalised (mean 0, unit standard deviation over the common pixels); the title gives the
    measured shift and PSNR."""
    from .validate import reference_on_grid

    plt = _pyplot()
    a, b, m = reference_on_grid(reference, ortho)
    na = np.where(m, (a - a[m].mean()) / (a[m].std() or 1.0), np.nan)
    nb = np.where(m, (b - b[m].mean()) / (b[m].std() or 1.0), np.nan)
    rows, cols = np.indices(a.shape)
    step = max(1, max(a.shape) // squares)
    board = np.where(((rows // step + cols // step) % 2) == 0, na, nb)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.5))
    axes[0].imshow(board, cmap="gray", vmin=-2.5, vmax=2.5, interpolation="nearest")
    axes[0].set_title(f"checkerboard: ortho / reference ({step} px squares)")
    d = na - nb
    lim = float(np.nanpercentile(np.abs(d), 99)) if m.any() else 1.0
    im = axes[1].imshow(d, cmap="RdBu_r", vmin=-lim, vmax=lim, interpolation="nearest")
    axes[1].set_title("ortho - reference (normalised)")
    fig.colorbar(im, ax=axes[1], shrink=0.8, label="standard deviations")
    for ax in axes:
        ax.set_xlabel("column (px)")
        ax.set_ylabel("row (px)")
    fig.suptitle(f"{os.path.basename(ortho)} vs {os.path.basename(reference)}: shift "
                 f"{result['shift_px']:.3f} px (rows {result['shift_rows_px']:+.3f}, cols "
                 f"{result['shift_cols_px']:+.3f}), PSNR {result['psnr_db']:.2f} dB")
    fig.tight_layout()
    _save(fig, png)


def rpc_error_map(png: str | os.PathLike, model, rpc, heights: tuple[float, float],
                  n: int = 41) -> dict:
    """The fitted RPC against its rigorous model on an ``n`` x ``n`` grid of the image at
    three heights (the range's ends and middle): each image point located by the model at a
    height, projected back by the RPC, the image distance (px) shown as a map of the largest
    over the heights. Returns the map's max and RMS (px)."""
    plt = _pyplot()
    ll, ss = np.meshgrid(np.linspace(0, model.lines - 1, n), np.linspace(0, model.samples - 1,
                                                                         n), indexing="ij")
    errs = []
    for h in (heights[0], 0.5 * (heights[0] + heights[1]), heights[1]):
        lon, lat, hh = model.to_ground(ll.ravel(), ss.ravel(), np.full(ll.size, float(h)))
        line, sample = rpc.to_image(lon, lat, hh)
        errs.append(np.hypot(line - ll.ravel(), sample - ss.ravel()).reshape(ll.shape))
    e = np.nanmax(np.stack(errs), axis=0)
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    im = ax.imshow(e, extent=(-0.5, model.samples - 0.5, model.lines - 0.5, -0.5),
                   cmap="viridis", interpolation="nearest", aspect="auto")
    fig.colorbar(im, ax=ax, label="RPC - rigorous model (px)")
    ax.set_xlabel("sample")
    ax.set_ylabel("line")
    stats = {"max_px": float(np.nanmax(e)), "rms_px": float(np.sqrt(np.nanmean(e * e)))}
    ax.set_title(f"RPC error over {heights[0]:g}..{heights[1]:g} m (worst of 3 heights):\n"
                 f"max {stats['max_px']:.2e} px, RMS {stats['rms_px']:.2e} px")
    fig.tight_layout()
    _save(fig, png)
    return stats


def residual_panels(png: str | os.PathLike, before, after, g, title: str) -> None:
    """Image residuals (projected minus measured, px) of the points ``g`` before and after a
    refinement, side by side on the same scale, with a 1 px key; control points red, check
    points blue (as seed 000 figs. 2-4 draw them)."""
    from .refine.report import image_errors, plot_extent

    plt = _pyplot()
    eb, ea = image_errors(before, g), image_errors(after, g)
    lines, samples = plot_extent(after, g)
    big = float(np.nanmax(np.abs(np.concatenate([eb, ea])))) if len(g.line) else 1.0
    # the largest residual drawn a tenth of the image wide (at least 1 px per px)
    per_px = max(0.1 * max(lines, samples) / max(big, 1e-9), 1.0)
    fig, axes = plt.subplots(1, 2, figsize=(12, 6), sharex=True, sharey=True)
    ctrl = np.asarray(g.role) == "control"
    for ax, e, name in ((axes[0], eb, "before"), (axes[1], ea, "after")):
        q = None
        for sel, colour, label in ((ctrl, "tab:red", "control"), (~ctrl, "tab:blue",
                                                                  "check")):
            if np.any(sel):
                q = ax.quiver(g.sample[sel], g.line[sel], e[sel, 1], e[sel, 0], color=colour,
                              angles="xy", scale_units="xy", scale=1.0 / per_px, label=label,
                              width=0.004)
                ax.plot(g.sample[sel], g.line[sel], ".", color=colour, ms=3)
        if q is not None:
            ax.quiverkey(q, 0.82, 1.03, 1.0, "1 px", labelpos="E", coordinates="axes",
                         color="black")
        rms = float(np.sqrt(np.nanmean(np.sum(e * e, axis=1)))) if len(e) else float("nan")
        ax.set_title(f"{name}: image RMSE {rms:.3f} px", loc="left")
        ax.set_xlim(0, samples)
        ax.set_ylim(lines, 0)
        ax.set_xlabel("sample")
        ax.legend(loc="lower right")
    axes[0].set_ylabel("line")
    fig.suptitle(f"{title} (vectors x{per_px:.3g})")
    fig.tight_layout()
    _save(fig, png)


def footprint_map(png: str | os.PathLike, jobs: list[dict]) -> int:
    """The outlines of the batch's outputs (each ``ok`` job's ``bounds`` in its ``crs``, its
    edges densified) in longitude/latitude, labelled by job id; failed jobs listed under the
    map. Returns how many outlines were drawn."""
    from pyproj import Transformer

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 6))
    drawn = 0
    for j in jobs:
        b, crs = j.get("bounds"), j.get("crs")
        if j.get("status") != "ok" or not b or not crs:
            continue
        w, s, e, n = b
        t = np.linspace(0, 1, 16)
        x = np.concatenate([w + (e - w) * t, np.full(16, e), e - (e - w) * t, np.full(16, w)])
        y = np.concatenate([np.full(16, s), s + (n - s) * t, np.full(16, n), n - (n - s) * t])
        lon, lat = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(x, y)
        ax.fill(lon, lat, alpha=0.25)
        ax.plot(lon, lat, lw=1)
        ax.annotate(str(j.get("id")), (float(np.mean(lon)), float(np.mean(lat))),
                    ha="center", va="center", fontsize=8)
        drawn += 1
    failed = [str(j.get("id")) for j in jobs if j.get("status") == "failed"]
    ax.set_xlabel("longitude (deg)")
    ax.set_ylabel("latitude (deg)")
    ax.set_aspect(1.0 / max(math.cos(math.radians(float(np.mean(ax.get_ylim())))), 0.05))
    ax.set_title(f"{drawn} output footprint(s)" + (f"; failed: {', '.join(failed[:8])}"
                                                    if failed else ""))
    ax.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, png)
    return drawn
