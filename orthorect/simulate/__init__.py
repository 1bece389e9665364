"""Scenes with known truth: ``orthorect simulate OUTDIR --sensor NAME --seed N``.

Writes ``scene.json`` (nominal model), ``truth.json`` (the same with injected errors: mounting,
constant attitude bias, look-angle bias, time offset; the values under ``extra.injected``),
``dem.tif`` (ellipsoidal heights, EPSG:4326), ``texture.tif`` (the georeferenced reference,
procedural, made by tiles: :mod:`orthorect.simulate.texture`), ``image.tif`` (the raw image:
every pixel's ground point found by DEM ray intersection through ``truth.json``, the texture
sampled there, bilinear) and ``gcps.csv`` (control and check points).

A seed (with the same options) reproduces a scene bit for bit within one version of the
simulator, not across versions (the texture was made otherwise before, and may be again).
Memory: the image, the DEM and a few texture tiles (the texture is never whole in memory).

Independence: the orbit and its ITRF ephemeris are built with ``erfa.c2t06a`` called directly and
with Keplerian motion, not with the engine's interpolated Earth rotation. The renderer casts the
rays with the ray kernel (the max-height pyramid march on the model's line + detector tables);
tests/test_ray.py holds it to the host reference model's ``intersect_dem`` on sampled pixels,
and the tests of that reference go to ERFA, pyproj and brute-force searches.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..dem import Dem, Grid
from ..earth import ecef_to_geodetic
from ..geometry import rotvec_matrix
from ..io.raster import atomic_path, write_geotiff
from ..model.locate import ground_at_height, intersect_dem
from ..model.los import matrix_quaternion, quaternion_matrix
from ..model.sensor import SensorModel
from ..scene import SceneModel, save
from . import sensors, terrain, texture
from .orbit import make_scene


@dataclass
class SimulationOptions:
    sensor: str = "zy3-nadir"
    seed: int = 0
    lines: int = 512
    samples: int = 512
    n_gcps: int = 30
    n_control: int = 6
    gcp_image_sigma: float = 0.3  # px
    gcp_ground_sigma: float = 0.5  # m, each axis
    relief: float | None = None  # m; default: up to 2000 m, limited by the footprint size
    lon: float | None = None
    lat: float | None = None
    dem_cell: float | None = None  # m; default 4 GSD, clipped to 8..30 m
    render: bool = True  # False: a procedural raw image (geometry-only scenes for benchmarks)
    jitter: float = 1.0  # scale of the attitude wobble (2-8 urad at 0.05-0.4 Hz); 0: smooth
    error_seed: int | None = None  # seed of the injected errors (default: seed); a stereo set
    # shares seed (epoch, orbit, terrain) and draws each view's errors from its own error_seed
    terrain: str = "natural"  # natural | city (box buildings on gentle terrain: true ortho)
    roll: float = 0.0  # deg across track (+ right), table cameras
    pitch: float | None = None  # deg along track (+ forward); default: the sensor's own view
    dem_crs: str = "EPSG:4326"  # or "utm": the DEM in the UTM zone of the scene (a projected DSM)


def inject_errors(nominal: SceneModel, rng: np.random.Generator) -> tuple[SceneModel, dict]:
    """The truth: nominal plus mounting, attitude bias, look-angle bias and a time offset.

    Magnitudes like seed 000 table 1 (tens of metres on the ground from 500 km).
    """
    truth = nominal.copy()
    d_mount = rng.normal(0.0, [30e-6, 30e-6, 100e-6])
    truth.mounting.roll += d_mount[0]
    truth.mounting.pitch += d_mount[1]
    truth.mounting.yaw += d_mount[2]
    bias = rng.normal(0.0, 50e-6, 3)
    rb = rotvec_matrix(bias)
    q = truth.attitude.quaternions
    truth.attitude.quaternions = matrix_quaternion(quaternion_matrix(q) @ rb)
    la = truth.look_angles
    look: dict = {}
    if la.kind == "table":
        dpx, dpy = rng.normal(0.0, 20e-6, 2)
        la.psi_x = la.psi_x + dpx
        la.psi_y = la.psi_y + dpy
        look = {"psi_x_bias": dpx, "psi_y_bias": dpy}
    elif la.kind == "focal_plane":
        dc = float(rng.normal(0.0, 1.0))
        la.center_sample += dc
        look = {"center_sample_shift": dc}
    dt = float(rng.choice([-1, 1]) * rng.uniform(1e-3, 3e-3))
    truth.line_time.reference_time += dt
    injected = {
        "mounting": {"roll": d_mount[0], "pitch": d_mount[1], "yaw": d_mount[2]},
        "attitude_bias_rotvec": bias.tolist(),
        "look_angles": look,
        "time_offset": dt,
    }
    injected = json.loads(json.dumps(injected, default=float))
    truth.extra = dict(truth.extra, injected=injected)
    return truth, injected


TERRAINS = ("natural", "city")
CITY_TOP = 150.0  # m: the tallest city tower (terrain.city)


def dem_grid(bounds: tuple[float, float, float, float], cell: float, crs: str):
    """Geotransform, rows, columns and CRS of a DEM of ``cell`` m covering lon/lat ``bounds``:
    ``EPSG:4326``, or ``utm`` (the zone of the bounds' centre, north-up metres)."""
    if crs.lower() != "utm":
        return (*terrain.grid_for(bounds, cell), "EPSG:4326")
    from affine import Affine
    from pyproj import Transformer

    from ..engine.grids import parse_crs

    w, s, e, n = bounds
    utm = parse_crs("utm", 0.5 * (w + e), 0.5 * (s + n))
    to = Transformer.from_crs("EPSG:4326", utm, always_xy=True)
    lon = np.linspace(w, e, 9)
    lat = np.linspace(s, n, 9)
    x, y = to.transform(*np.meshgrid(lon, lat))
    x0, y1 = np.floor(x.min() / cell) * cell, np.ceil(y.max() / cell) * cell
    nx = int(np.ceil((x.max() - x0) / cell)) + 1
    ny = int(np.ceil((y1 - y.min()) / cell)) + 1
    return Affine(cell, 0, x0, 0, -cell, y1), ny, nx, utm.to_string()


def roof_texture(tex: np.ndarray, ttr, dem: Dem, roofs: np.ndarray) -> np.ndarray:
    """The texture with the roofs of ``roofs`` (a mask on the DEM grid) painted bright."""
    ny, nx = tex.shape
    lon = ttr.c + (np.arange(nx) + 0.5) * ttr.a
    lat = ttr.f + (np.arange(ny) + 0.5) * ttr.e
    out = tex.copy()

    def cells(row, col):
        return (np.clip(np.rint(row), 0, roofs.shape[0] - 1).astype(int),
                np.clip(np.rint(col), 0, roofs.shape[1] - 1).astype(int))

    # a lon/lat DEM: its row is a function of the latitude alone, its column of the longitude
    # (the same numbers as on the full grids, one texture row / column each)
    row_r, col_r = dem.grid.pixel(np.full(ny, lon[0]), lat)
    row_c, col_c = dem.grid.pixel(lon, np.full(nx, lat[0]))
    separable = (dem.grid.crs.is_geographic and np.all(col_r == col_r[0])
                 and np.all(row_c == row_c[0]))
    ri1, ci1 = cells(row_r, col_c)
    for r0 in range(0, ny, 256):
        if separable:
            on = roofs[ri1[r0:r0 + 256, None], ci1[None, :]]
        else:
            lo, la = np.meshgrid(lon, lat[r0:r0 + 256])
            on = roofs[cells(*dem.grid.pixel(lo, la))]
        out[r0:r0 + 256][on] = 0.35 * out[r0:r0 + 256][on] + 600.0
    return out


def footprint_bounds(model: SensorModel, h_lo: float, h_hi: float, margin: float = 0.15
                     ) -> tuple[float, float, float, float]:
    """lon/lat box of the image border located at two heights, grown by ``margin``."""
    n = 16
    ll = np.concatenate([np.linspace(0, model.lines - 1, n), np.full(n, model.lines - 1),
                         np.linspace(0, model.lines - 1, n), np.zeros(n)])
    ss = np.concatenate([np.zeros(n), np.linspace(0, model.samples - 1, n),
                         np.full(n, model.samples - 1), np.linspace(0, model.samples - 1, n)])
    lons, lats = [], []
    for h in (h_lo, h_hi):
        lon, lat, _ = ecef_to_geodetic(ground_at_height(model, ll, ss, np.full(ll.size, h)))
        lons.append(lon)
        lats.append(lat)
    lon, lat = np.concatenate(lons), np.concatenate(lats)
    dx, dy = np.ptp(lon) * margin + 1e-4, np.ptp(lat) * margin + 1e-4
    return lon.min() - dx, lat.min() - dy, lon.max() + dx, lat.max() + dy


#: GeoTIFF creation options of the simulator's rasters: deflate at level 1 on all cores (the same
#: pixels and, on these smooth rasters, the same size as level 6; 3x faster to write)
FAST_DEFLATE = {"zlevel": 1, "num_threads": "ALL_CPUS"}
#: pixels per launch of the ray kernel in :func:`render` (~40 B of buffers per pixel)
RENDER_CHUNK_PIXELS = 1 << 18


def render(model: SensorModel, dem: Dem, tex, progress=None,
           chunk_pixels: int = RENDER_CHUNK_PIXELS) -> tuple[np.ndarray, int]:
    """Raw image through ``model``: DEM ray intersection per pixel, texture sampled there
    (``tex.sample(lon, lat)``: a :class:`~orthorect.dem.Grid` or the simulator's
    :class:`~orthorect.simulate.texture.TiledTexture`, bilinear, NaN outside).

    Returns the uint16 image (the texture value rounded; 0 where the ray misses the DEM or the
    texture) and the number of those holes. The rays go through the ray kernel's max-height
    pyramid march (kernels/ray.cl, on the line + detector tables of ``model``), by blocks of
    ``chunk_pixels``: memory is the image plus two blocks (the next block's rays run on the
    device while the host samples the texture of this one). Its agreement with the direct numpy
    model (:func:`~orthorect.model.locate.intersect_dem`, independent of the engine's tables)
    is measured in tests/test_ray.py on sampled pixels (~4e-5 m, the reference's bisection
    tolerance). A DEM the kernel does not take (projected: ``--dem-crs utm``) is rendered with
    the numpy model.
    """
    raw = np.zeros((model.lines, model.samples), dtype=np.uint16)
    holes = 0
    ss = np.arange(model.samples, dtype=np.float64)
    rows = max(1, chunk_pixels // model.samples)
    if dem.grid.crs.is_geographic:
        from ..engine.inverse import DeviceTables
        from ..engine.ray import intersect_dem_device_start
        from ..model.tables import TableModel

        dev = DeviceTables.upload(TableModel(model))

        def start(lg, sg):
            wait = intersect_dem_device_start(dev, lg, sg, dem, geodetic=True)
            return lambda: wait()[..., :2]
    else:
        def start(lg, sg):
            lon, lat, _ = ecef_to_geodetic(intersect_dem(model, lg, sg, dem))
            return lambda: np.stack([lon, lat], axis=-1)

    def block(l0):
        ll = np.arange(l0, min(l0 + rows, model.lines), dtype=np.float64)
        return start(*np.meshgrid(ll, ss, indexing="ij"))

    starts = list(range(0, model.lines, rows))
    pending = block(0)
    for k, l0 in enumerate(starts):
        ll = np.arange(l0, min(l0 + rows, model.lines))
        hits = pending()
        pending = block(starts[k + 1]) if k + 1 < len(starts) else None
        v = tex.sample(hits[..., 0], hits[..., 1])
        del hits
        bad = ~np.isfinite(v)
        holes += int(bad.sum())
        v[bad] = 0.0
        raw[l0:l0 + ll.size] = np.rint(v)
        if progress is not None:  # (stage, lines done, lines)
            progress("rendering", l0 + ll.size, model.lines)
    return raw, holes


def write_procedural_image(path: Path, lines: int, samples: int, rows: int = 512) -> None:
    """A uint16 raw image made in image space, written in strips (memory ~ one strip)."""
    import rasterio
    import rasterio.windows

    profile = {"driver": "GTiff", "width": samples, "height": lines, "count": 1,
               "dtype": "uint16", "nodata": 0, "tiled": True, "blockxsize": 512,
               "blockysize": 512, "BIGTIFF": "IF_SAFER"}
    cols = np.arange(samples)[None, :]
    with atomic_path(path) as tmp, rasterio.open(tmp, "w", **profile) as ds:
        for r0 in range(0, lines, rows):
            r = np.arange(r0, min(r0 + rows, lines))[:, None]
            img = 500 + 300 * np.sin(r / 37.0) * np.cos(cols / 23.0) + (r * 7 + cols * 3) % 97
            ds.write(np.rint(img).astype(np.uint16)[None],
                     window=rasterio.windows.Window(0, r0, samples, r.shape[0]))


def make_gcps(model: SensorModel, dem: Dem, opts: SimulationOptions,
              rng: np.random.Generator) -> list[dict]:
    """Control and check points on a jittered grid: true positions plus measurement noise."""
    n = opts.n_gcps
    k = int(np.ceil(np.sqrt(n)))
    cells = rng.permutation(k * k)[:n]
    li = (cells // k + rng.uniform(0.1, 0.9, n)) / k * (model.lines - 1)
    si = (cells % k + rng.uniform(0.1, 0.9, n)) / k * (model.samples - 1)
    p = intersect_dem(model, li, si, dem)
    lon, lat, h = ecef_to_geodetic(p)
    ok = np.isfinite(lon)
    li, si, lon, lat, h = li[ok], si[ok], lon[ok], lat[ok], h[ok]
    m = li.size
    sig_g = opts.gcp_ground_sigma
    north = rng.normal(0, sig_g, m) / 110574.0
    east = rng.normal(0, sig_g, m) / (111320.0 * np.cos(np.radians(lat)))
    rows = []
    order = rng.permutation(m)
    spread = spread_order(li[order], si[order], opts.n_control)
    order = order[spread]
    for rank, i in enumerate(order):
        rows.append({
            "id": f"G{rank + 1:03d}",
            "role": "control" if rank < opts.n_control else "check",
            "line": li[i] + rng.normal(0, opts.gcp_image_sigma),
            "sample": si[i] + rng.normal(0, opts.gcp_image_sigma),
            "lon": lon[i] + east[i],
            "lat": lat[i] + north[i],
            "height": h[i] + rng.normal(0, sig_g),
        })
    return rows


def spread_order(line: np.ndarray, sample: np.ndarray, k: int) -> np.ndarray:
    """An order of the points whose first ``k`` are well spread over the image: the largest
    triangle first, then each next point the farthest from those chosen (seed 000 uses 3
    control points spread over the scene)."""
    n = line.size
    if n == 0 or k <= 0:
        return np.arange(n)
    p = np.stack([sample, line], axis=1)
    if n >= 3 and k >= 3:
        best, trio = -1.0, (0, 1, 2)
        for a in range(n):
            b = np.arange(a + 1, n)
            for bb in b:
                c = np.arange(bb + 1, n)
                if c.size == 0:
                    continue
                u, v = p[bb] - p[a], p[c] - p[a]
                area = np.abs(u[0] * v[:, 1] - u[1] * v[:, 0])
                kk = int(np.argmax(area))
                if area[kk] > best:
                    best, trio = float(area[kk]), (a, int(bb), int(c[kk]))
        chosen = list(trio)
    else:
        chosen = [0]
    while len(chosen) < min(k, n):
        d = np.min(np.linalg.norm(p[:, None] - p[chosen][None], axis=2), axis=1)
        d[chosen] = -1
        chosen.append(int(np.argmax(d)))
    rest = [i for i in range(n) if i not in chosen]
    return np.array(chosen + rest)


def write_gcps(path: Path, rows: list[dict]) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["id", "line", "sample", "lon", "lat", "height", "role"])
        for r in rows:
            w.writerow([r["id"], f"{r['line']:.4f}", f"{r['sample']:.4f}", f"{r['lon']:.9f}",
                        f"{r['lat']:.9f}", f"{r['height']:.4f}", r["role"]])


def simulate(outdir: str | Path, opts: SimulationOptions, progress=None) -> dict:
    """Simulate a scene into ``outdir``; returns a summary (paths, sizes, injected errors).
    ``progress(stage, done, total)``: the stages (terrain, texture, rendering by lines, GCPs)."""
    def say(stage: str, done: int = 0, total: int = 0) -> None:
        if progress is not None:
            progress(stage, done, total)

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    sensor = sensors.get(opts.sensor)
    if opts.pitch is not None:
        sensor = dataclasses.replace(sensor, along_view_deg=float(opts.pitch))
    if opts.terrain not in TERRAINS:
        raise ValueError(f"unknown terrain {opts.terrain!r} (known: {', '.join(TERRAINS)})")
    if opts.render:  # the OpenCL context and program built while the orbit and terrain are made
        from ..engine.device import prefetch_engine

        prefetch_engine()
    rng = np.random.default_rng(opts.seed)
    nominal = make_scene(sensor, rng, opts.lines, opts.samples, opts.lon, opts.lat,
                         jitter=opts.jitter, roll_deg=opts.roll)
    nominal.source = str(out / "scene.json")
    err_rng = rng if opts.error_seed is None else np.random.default_rng(opts.error_seed)
    truth, injected = inject_errors(nominal, err_rng)
    truth.source = str(out / "truth.json")
    model = SensorModel(truth)

    # terrain under the footprint
    say("terrain")
    lon0, lat0, lon1, lat1 = footprint_bounds(model, 0.0, 2000.0)
    width_m = min((lon1 - lon0) * 111320 * np.cos(np.radians(lat0)), (lat1 - lat0) * 110574)
    # real relief without cliffs: up to 2000 m, at most a quarter of the footprint width
    city = opts.terrain == "city"
    relief = opts.relief if opts.relief is not None else (
        20.0 if city else float(min(2000.0, 0.25 * width_m)))
    base = float(rng.uniform(50, 400))
    gsd = sensor.gsd_across
    cell = opts.dem_cell or (2.0 if city else float(np.clip(4 * gsd, 8.0, 30.0)))
    bounds = footprint_bounds(model, base, base + relief + (CITY_TOP if city else 0.0))
    tr, ny, nx, dem_crs = dem_grid(bounds, cell, opts.dem_crs)
    roofs = None
    if city:
        heights, roofs = terrain.city(rng, ny, nx, cell, relief, base)
    else:
        heights = terrain.terrain(rng, ny, nx, relief, base)
    write_geotiff(out / "dem.tif", heights.astype(np.float32), tr, dem_crs, nodata=-32768.0,
                  **FAST_DEFLATE)
    dem = Dem(Grid(heights, tr, dem_crs, str(out / "dem.tif")))

    holes = 0
    if opts.render:
        # texture at about half the ground sample distance, made by tiles as the rays ask
        # for them (each written to texture.tif when made), then the tiles no ray saw
        ttr, tny, tnx = terrain.grid_for(bounds, min(sensor.gsd_across, sensor.gsd_along) / 2)
        spec = texture.TextureSpec.draw(rng, tny, tnx)
        post = None
        if roofs is not None:  # roofs bright and plain on the texture: ghosts are easy to see
            def post(tile: np.ndarray, tile_tr) -> np.ndarray:
                return roof_texture(tile, tile_tr, dem, roofs)
        tex_path = out / "texture.tif"
        # (numpy's BLAS on one thread: its idle threads spin on the cores of the ray kernel's
        # PoCL threads, measured 2000^2 rays 2.6 -> 6.3 s, texture 0.4 -> 8.9 s with two;
        # one is also faster for the tiles' small products, 0.54 against 0.85 ms a tile)
        from ..engine.blas import one_blas_thread

        with one_blas_thread(), \
                texture.tiled_writer(tex_path, tny, tnx, ttr, **texture.TEXTURE_CO) as ds:
            tex = texture.TiledTexture(spec, ttr, ds, post)
            raw, holes = render(model, dem, tex, progress=progress)
            say("texture")
            tex.finish()
        write_geotiff(out / "image.tif", raw, nodata=0, **FAST_DEFLATE)
    else:  # not the texture seen through the model: only the geometry files are truth
        write_procedural_image(out / "image.tif", opts.lines, opts.samples)

    say("GCPs")
    gcps = make_gcps(model, dem, opts, rng)
    write_gcps(out / "gcps.csv", gcps)
    save(nominal, out / "scene.json")
    save(truth, out / "truth.json")
    return {
        "outdir": str(out), "sensor": sensor.name, "lines": opts.lines,
        "samples": opts.samples, "dem_cells": [ny, nx], "relief_m": relief,
        "holes": holes, "gcps": len(gcps), "injected": injected,
    }
