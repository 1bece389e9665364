"""The readers that ``bench/fuzz.py`` and ``tests/test_fuzz.py`` fuzz: their seed files (made by
the simulator, plus the shared sample files where they are there) and what a model they load
must satisfy -- the promises of its format (finite values, positive sizes, increasing times,
unit quaternions) and the bounds of :mod:`orthorect.scene.limits`.
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve()


@dataclass
class Target:
    """A reader: ``inputs`` are ``(file mutated, entry given to the reader)`` pairs in the seed
    folder ``folder``; ``load(entry, scratch)`` reads a model and ``sanity`` lists what in it
    breaks its format's promises. ``folder_mutations``: files may also be removed or added."""

    name: str
    folder: Path
    inputs: list[tuple[str, str]]
    load: Callable[[Path, Path], object]
    sanity: Callable[[object], list[str]]
    folder_mutations: bool = False


def data_dir() -> Path | None:
    """The shared sample data (``../shared/data`` beside the clone, else
    ``/work/shared/data``), or None."""
    for p in (HERE.parents[2] / "shared" / "data", Path("/work/shared/data")):
        if p.is_dir():
            return p
    return None


# ------------------------------------------------------------------------------------------------
# what a loaded model must satisfy
# ------------------------------------------------------------------------------------------------


def _finite(problems: list[str], what: str, a) -> None:
    if a is None:
        return
    a = np.asarray(a, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        problems.append(f"{what} not finite")


def _increasing(problems: list[str], what: str, t) -> None:
    t = np.asarray(t, dtype=np.float64)
    if t.size < 2 or not np.all(np.diff(t) > 0):
        problems.append(f"{what} not increasing (or fewer than 2)")


def scene_problems(scene) -> list[str]:
    """What in a :class:`~orthorect.scene.SceneModel` breaks ``orthorect-scene/1``'s promises
    or the bounds of :mod:`orthorect.scene.limits`."""
    from orthorect.scene.limits import (
        MAX_LINES,
        MAX_SAMPLES,
        MAX_TIME_SPAN_S,
        ORBIT_RADIUS_M,
    )

    p: list[str] = []
    for what, v, top in (("lines", scene.lines, MAX_LINES), ("samples", scene.samples,
                                                               MAX_SAMPLES)):
        if not (isinstance(v, int) and 1 <= v <= top):
            p.append(f"image.{what} = {v!r}")
    lt, la, att, eph = scene.line_time, scene.look_angles, scene.attitude, scene.ephemeris
    if lt.is_table:
        _finite(p, "line_time.lines", lt.lines)
        _finite(p, "line_time.times", lt.times)
        _increasing(p, "line_time.lines", lt.lines)
        _increasing(p, "line_time.times", lt.times)
        t_lines = np.asarray(lt.times, dtype=np.float64)
    else:
        _finite(p, "line_time", [lt.reference_line, lt.reference_time, lt.line_period])
        if not lt.line_period > 0:
            p.append(f"line_period {lt.line_period!r}")
        t_lines = lt.reference_time + lt.line_period * (
            np.array([0.0, scene.lines - 1.0]) - lt.reference_line)
    for what, t in (("attitude.times", att.times), ("ephemeris.times", eph.times)):
        _finite(p, what, t)
        _increasing(p, what, t)
    _finite(p, "attitude.quaternions", att.quaternions)
    _finite(p, "ephemeris.positions", eph.positions)
    _finite(p, "ephemeris.velocities", eph.velocities)
    if p:
        return p
    q = np.asarray(att.quaternions)
    if q.shape != (att.times.size, 4) or np.any(np.abs(np.linalg.norm(q, axis=1) - 1) > 1e-6):
        p.append("attitude.quaternions not unit, or not one per time")
    if np.asarray(eph.positions).shape != (eph.times.size, 3):
        p.append("ephemeris.positions not one per time")
    r = np.linalg.norm(eph.positions, axis=1)
    if not np.all((r >= ORBIT_RADIUS_M[0]) & (r <= ORBIT_RADIUS_M[1])):
        p.append(f"ephemeris radius {r.min():.4g} .. {r.max():.4g} m")
    every = np.concatenate([att.times, eph.times, t_lines])
    if every.max() - every.min() > MAX_TIME_SPAN_S or np.abs(every).max() > MAX_TIME_SPAN_S:
        p.append(f"times span {every.min():.6g} .. {every.max():.6g} s")
    for k in ("psi_x", "psi_y"):
        a = getattr(la, k)
        if la.kind == "table" and (a is None or a.size != scene.samples
                                   or not np.all(np.abs(a) < math.pi / 2)):
            p.append(f"look_angles.{k}")
    if la.kind == "look_vectors":
        v = np.asarray(la.vectors)
        if v.shape != (scene.samples, 3) or not np.all(np.isfinite(v)) or np.any(
                np.linalg.norm(v, axis=1) == 0):
            p.append("look_angles.look_vectors")
    if la.kind in ("table", "polynomial") and not p:
        from orthorect.model.los import corrected_angles, look_angles

        s = np.arange(scene.samples, dtype=np.float64)
        for line in (0.0, scene.lines - 1.0):
            with np.errstate(all="ignore"):
                a = corrected_angles(*look_angles(la, s), scene.correction, line, s)
            if not np.all(np.abs(np.concatenate(a)) < math.pi / 2):
                p.append(f"look angles (corrected) beyond pi/2 at line {line:g}")
    if la.kind == "focal_plane" and not (la.focal_length > 0 and la.pixel_size > 0):
        p.append("look_angles.focal_plane")
    m = scene.mounting
    _finite(p, "mounting", [m.roll, m.pitch, m.yaw])
    if scene.correction is not None:
        _finite(p, "correction", np.concatenate([scene.correction.psi_x,
                                                 scene.correction.psi_y]))
    return p


def rpc_problems(rpc) -> list[str]:
    """What in an :class:`~orthorect.rpc.model.Rpc` no real RPC00B has."""
    p: list[str] = []
    c = np.concatenate([rpc.line_num, rpc.line_den, rpc.samp_num, rpc.samp_den])
    if c.size != 80 or not np.all(np.isfinite(c)):
        p.append("coefficients not 80 finite numbers")
    vals = {k: float(getattr(rpc, k)) for k in ("line_off", "samp_off", "lat_off", "lon_off",
                                                "h_off", "line_scale", "samp_scale",
                                                "lat_scale", "lon_scale", "h_scale")}
    for k, v in vals.items():
        if not math.isfinite(v):
            p.append(f"{k} = {v!r}")
    for k in ("line_scale", "samp_scale", "lat_scale", "lon_scale", "h_scale"):
        if vals[k] == 0:  # (negative: Planet's L1B RPCs have a negative LAT_SCALE)
            p.append(f"{k} = 0")
    if not (abs(vals["lat_off"]) <= 90 and -180 <= vals["lon_off"] <= 360
            and abs(vals["lat_scale"]) <= 90 and abs(vals["lon_scale"]) <= 180):
        p.append(f"lat/lon offsets or scales {vals['lat_off']!r} {vals['lon_off']!r} "
                 f"{vals['lat_scale']!r} {vals['lon_scale']!r}")
    if p:
        return p
    with np.errstate(all="ignore"):
        line, samp = rpc.project(rpc.lon_off, rpc.lat_off, rpc.h_off)
    if not (np.isfinite(line) and np.isfinite(samp)):
        p.append("the RPC is singular at its own centre")
    if rpc.size is not None and not all(isinstance(n, int) and n > 0 for n in rpc.size):
        p.append(f"size {rpc.size!r}")
    return p


def gcp_problems(g, lines: int | None = None, samples: int | None = None) -> list[str]:
    """What in a :class:`~orthorect.gcps.GcpSet` its format promises not to hold."""
    from orthorect.gcps import HEIGHT_RANGE, ROLES

    p: list[str] = []
    if len(g) < 1:
        p.append("no points")
    for k in ("line", "sample", "lon", "lat", "height"):
        _finite(p, k, getattr(g, k))
    if p:
        return p
    if np.any(np.abs(g.lat) > 90) or np.any((g.lon < -180) | (g.lon > 360)):
        p.append("lon/lat out of range")
    if np.any((g.height < HEIGHT_RANGE[0]) | (g.height > HEIGHT_RANGE[1])):
        p.append("height out of range")
    if len(set(g.ids.tolist())) != len(g) or any(r not in ROLES for r in g.role.tolist()):
        p.append("ids not unique or roles unknown")
    if lines is not None and np.any((g.line < -0.5) | (g.line > lines - 0.5)
                                    | (g.sample < -0.5) | (g.sample > samples - 0.5)):
        p.append("a point outside the image")
    return p


def job_problems(jobs, out_dir: Path) -> list[str]:
    """What in the jobs of a manifest its validation promises not to hold."""
    from orthorect.ortho.options import DEM_RESAMPLING, MODES, RESAMPLING

    p: list[str] = []
    if not jobs:
        p.append("no jobs")
    if out_dir.exists():
        p.append(f"{out_dir} was created by reading a manifest")
    outs = [j.out for j in jobs]
    if len(set(outs)) != len(outs):
        p.append("two jobs write one output")
    for j in jobs:
        for k in ("image", "dem") + (("model",) if j.model else ()) + (
                ("rpc",) if j.rpc and j.rpc != "@image" else ()):
            if not Path(getattr(j, k)).is_file():
                p.append(f"{j.id}: {k} {getattr(j, k)!r} is not a file")
        if (j.model is None) == (j.rpc is None):
            p.append(f"{j.id}: model and rpc")
        if not Path(j.out).resolve().is_relative_to(out_dir.resolve()):
            p.append(f"{j.id}: out {j.out} outside {out_dir}")
        o = j.options
        for k in ("res", "tolerance"):
            if o[k] is not None and not (isinstance(o[k], float) and math.isfinite(o[k])
                                         and o[k] > 0):
                p.append(f"{j.id}: {k} = {o[k]!r}")
        b = o["bounds"]
        if b is not None and not (len(b) == 4 and all(math.isfinite(x) for x in b)
                                  and b[0] < b[2] and b[1] < b[3]):
            p.append(f"{j.id}: bounds = {b!r}")
        if not (isinstance(o["tile"], int) and 16 <= o["tile"] <= 4096):
            p.append(f"{j.id}: tile = {o['tile']!r}")
        if (o["resampling"] not in RESAMPLING or o["mode"] not in MODES
                or o["dem-resampling"] not in DEM_RESAMPLING):
            p.append(f"{j.id}: resampling/mode")
        if not isinstance(o["cog"], bool) or not isinstance(o["co"], dict):
            p.append(f"{j.id}: cog/co")
        if not (isinstance(o["crs"], str) and o["crs"].strip()):
            p.append(f"{j.id}: crs = {o['crs']!r}")
    return p


# ------------------------------------------------------------------------------------------------
# loading: what a user's command does with the file
# ------------------------------------------------------------------------------------------------


def _info(scene) -> None:
    """What ``orthorect info`` computes (the hang of issue 14 was there)."""
    from orthorect.info import describe
    from orthorect.model.sensor import SensorModel

    describe(SensorModel(scene))


def load_scene(entry: Path, scratch: Path):
    from orthorect.scene import load

    scene = load(entry)
    _info(scene)
    return scene


def _imported(scene, scratch: Path):
    """``orthorect import`` then ``orthorect info`` on its output: the reader's scene is checked
    as the reader made it (garbage there is the reader's), then saved, read back, described."""
    from orthorect.scene import load, save

    problems = scene_problems(scene)
    if problems:
        return scene
    out = scratch.parent / f"{scratch.name}-imported.json"
    try:
        save(scene, out)
        _info(load(out))
    finally:
        out.unlink(missing_ok=True)
    return scene


def load_zy3(entry: Path, scratch: Path):
    from orthorect.readers import read_zy3

    return _imported(read_zy3(entry), scratch)


def _product(fmt: str) -> Callable[[Path, Path], object]:
    def load(entry: Path, scratch: Path):  # noqa: ARG001 - the loaders' signature
        from orthorect.readers import READERS

        scene = READERS[fmt](entry)
        if not scene_problems(scene):
            _info(scene)
        return scene

    return load


def load_rpc(entry: Path, scratch: Path):  # noqa: ARG001 - the loaders' signature
    from orthorect.rpc.read import read_rpc

    return read_rpc(entry)


GCP_SIZE = (64, 48)  # the simulated image the GCPs belong to


def load_gcps(entry: Path, scratch: Path):  # noqa: ARG001 - the loaders' signature
    from orthorect.gcps import read_gcps

    return read_gcps(entry, *GCP_SIZE)


def load_manifest(entry: Path, scratch: Path):
    from orthorect.batch import read_manifest

    return read_manifest(entry, scratch / "fixture-out"), scratch / "fixture-out"


# ------------------------------------------------------------------------------------------------
# seed files
# ------------------------------------------------------------------------------------------------


def _dimap_v2(rpc) -> str:
    """A DIMAP v2 ``RPC_*.XML`` of ``rpc`` (1-based offsets, as the format has them)."""
    d = rpc.as_dict()
    d["LINE_OFF"] += 1.0
    d["SAMP_OFF"] += 1.0
    # plain floats: numpy 2 writes a numpy scalar's repr as "np.float64(...)"
    coef = "".join(f"<{k}_{i + 1}>{float(v)!r}</{k}_{i + 1}>\n" for k in ("LINE_NUM_COEFF",
                   "LINE_DEN_COEFF", "SAMP_NUM_COEFF", "SAMP_DEN_COEFF")
                   for i, v in enumerate(d[k]))
    val = "".join(f"<{k}>{float(d[k])!r}</{k}>\n" for k in ("LONG_SCALE", "LONG_OFF", "LAT_SCALE",
                  "LAT_OFF", "HEIGHT_SCALE", "HEIGHT_OFF", "SAMP_SCALE", "SAMP_OFF",
                  "LINE_SCALE", "LINE_OFF"))
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<Dimap_Document>\n<Metadata_Identification>'
            '\n<METADATA_FORMAT version="2.0">DIMAP</METADATA_FORMAT>\n'
            '</Metadata_Identification>\n<Rational_Function_Model>\n<Global_RFM>\n'
            f'<Inverse_Model>\n{coef}</Inverse_Model>\n<RFM_Validity>\n{val}</RFM_Validity>\n'
            '</Global_RFM>\n</Rational_Function_Model>\n</Dimap_Document>\n')


def _digitalglobe(rpc) -> str:
    """A DigitalGlobe ``<isd><RPB>`` XML of ``rpc``."""
    from orthorect.rpc.parse import DG_NAMES

    d = rpc.as_dict()
    vals = "".join(f"<{DG_NAMES[k]}>{float(d[k])!r}</{DG_NAMES[k]}>\n" for k in d
                   if not k.endswith("COEFF"))
    lists = "".join(f"<{DG_NAMES[k]}List><{DG_NAMES[k]}>"
                    f"{' '.join(repr(float(v)) for v in d[k])}"
                    f"</{DG_NAMES[k]}></{DG_NAMES[k]}List>\n" for k in d if k.endswith("COEFF"))
    return ('<?xml version="1.0" encoding="UTF-8"?>\n<isd>\n<RPB>\n<SATID>WV02</SATID>\n'
            '<SPECID>RPC00B</SPECID>\n<IMAGE>\n<ERRBIAS>1.5</ERRBIAS>\n<ERRRAND>0.2</ERRRAND>\n'
            f'{vals}{lists}</IMAGE>\n</RPB>\n</isd>\n')


def _vrt(rpc, source: str, lines: int, samples: int) -> str:
    """A GDAL VRT of ``source`` with ``rpc`` in its RPC metadata domain."""
    d = rpc.as_dict()
    mdi = "".join(f'    <MDI key="{k}">{" ".join(map(repr, v)) if isinstance(v, list) else v!r}'
                  f'</MDI>\n' for k, v in d.items())
    return (f'<VRTDataset rasterXSize="{samples}" rasterYSize="{lines}">\n'
            f'  <Metadata domain="RPC">\n{mdi}  </Metadata>\n'
            '  <VRTRasterBand dataType="UInt16" band="1">\n    <SimpleSource>\n'
            f'      <SourceFilename relativeToVRT="1">{source}</SourceFilename>\n'
            '      <SourceBand>1</SourceBand>\n    </SimpleSource>\n  </VRTRasterBand>\n'
            '</VRTDataset>\n')


def _huge_npy(path: Path) -> None:
    """An ``.npy`` whose header declares 10^10 values (and holds 80 bytes)."""
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (10000000000,), }"
    header += " " * (-(len(header) + 11) % 64) + "\n"
    path.write_bytes(b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little")
                     + header.encode() + bytes(80))


def _scene_seeds(folder: Path, sim: Path, aux: Path) -> list[tuple[str, str]]:
    from orthorect.readers import read_zy3
    from orthorect.scene import save

    shutil.copy(sim / "truth.json", folder / "truth.json")
    save(read_zy3(aux), folder / "table.json")
    doc = json.loads((sim / "truth.json").read_text())
    arrays = {"psi_x.npy": ("look_angles", "psi_x"), "psi_y.npy": ("look_angles", "psi_y"),
              "q.npy": ("attitude", "quaternions"), "pos.npy": ("ephemeris", "positions")}
    for name, (a, b) in arrays.items():
        np.save(folder / name, np.asarray(doc[a][b], dtype=np.float64))
        doc[a][b] = "@" + name
    (folder / "npy.json").write_text(json.dumps(doc, indent=1))
    for name, form in _look_forms(json.loads((sim / "truth.json").read_text())).items():
        (folder / name).write_text(json.dumps(form, indent=1))
    _huge_npy(folder / "huge.npy")
    (folder / "seed.json").write_text("{}")
    return ([(n, n) for n in ("truth.json", "table.json", "npy.json", "poly.json",
                              "vectors.json", "focal.json")]
            + [(n, "npy.json") for n in arrays])


def _look_forms(doc: dict) -> dict[str, dict]:
    """The scene ``doc`` with its look angles in the other forms (and other interpolations,
    fixed Earth orientation, a correction): every branch of the format gets mutated."""
    psi_x, psi_y = (np.asarray(doc["look_angles"][k]) for k in ("psi_x", "psi_y"))
    n = psi_x.size
    x = (np.arange(n) - (n - 1) / 2) / (n / 2)
    fit = np.polynomial.polynomial.polyfit
    poly = json.loads(json.dumps(doc))
    poly["look_angles"] = {"polynomial": {"psi_x": fit(x, psi_x, 3).tolist(),
                                          "psi_y": fit(x, psi_y, 3).tolist(),
                                          "center": (n - 1) / 2, "scale": n / 2}}
    poly["correction"] = {"psi_x": [1e-6, 1e-9, -1e-9], "psi_y": [-2e-6, 0.0, 1e-9]}
    poly["attitude"]["interpolation"] = "lagrange4"
    poly["ephemeris"]["interpolation"] = "hermite"
    poly["earth_orientation"] = {"dut1": -0.1, "xp": 1e-6, "yp": 2e-6}
    vectors = json.loads(json.dumps(doc))
    vectors["look_angles"] = {"look_vectors": np.stack(
        [-np.tan(psi_y), np.tan(psi_x), -np.ones(n)], axis=1).tolist()}
    vectors["attitude"]["interpolation"] = "linear"
    vectors["ephemeris"]["interpolation"] = "linear"
    focal = json.loads(json.dumps(doc))
    focal["look_angles"] = {"focal_plane": {"focal_length": 1.7, "pixel_size": 7e-6,
                                            "center_sample": (n - 1) / 2}}
    return {"poly.json": poly, "vectors.json": vectors, "focal.json": focal}


def _copy_data(data: Path | None, folder: Path, names: list[str]) -> list[tuple[str, str]]:
    out = []
    for rel in names:
        src = None if data is None else data / rel
        if src is not None and src.is_file():
            dst = rel.replace("/", "_")
            shutil.copy(src, folder / dst)
            (folder / dst).chmod(0o644)
            out.append((dst, dst))
    return out


DATA_RPC_TEXT = ["worldview/sample.RPB", "rpc/rpcm/rpc_IKONOS.txt", "rpc/rpcm/rpc_PLANET_L1B.txt",
                 "rpc/rpcm/20191015_073816_ssc1d3_0011_basic_l1a_panchromatic_dn_RPC.TXT",
                 "rpc/otb/ikonos-1.geom", "rpc/otb/qb-1.geom", "ventoux/left_image.geom"]
DATA_RPC_XML = ["rpc/rpcm/rpc_PLEIADES.xml", "rpc/rpcm/rpc_SPOT6.xml", "rpc/rpcm/rpc_WV2.xml",
                "ventoux/RPC_PHR1B_P_201308051042194_SEN_690908101-001.XML"]
DATA_RPC_GDAL = ["rpc/gdal/rpc_5395.vrt", "rpc/gdal/rpc_RPC_domain_only.vrt"]
DATA_PRODUCTS = {"pleiades": "pleiades/PHRDIMAP_P1BP--2018122638935449CP.XML",
                 "spot5-geom": "spot5/spot5-1.geom",
                 "spot5-dimap": "spot5/hrs_antarctica_METADATA.DIM.xml"}


def prepare(workdir: Path, data: Path | None) -> list[str]:
    """Write every target's seed folder under ``workdir`` (once) and ``targets.json``; the
    names of the targets (those of the vendor products only with the sample data)."""
    index = workdir / "targets.json"
    if index.exists():
        return list(json.loads(index.read_text()))
    from orthorect.model.sensor import SensorModel
    from orthorect.rpc.fit import fit_rpc
    from orthorect.rpc.gdal import attach_rpc
    from orthorect.rpc.write import write_rpb, write_rpc_json, write_rpc_txt
    from orthorect.scene import load
    from orthorect.simulate import SimulationOptions, simulate
    from orthorect.simulate.zy3_aux import write_zy3_aux

    sim = workdir / "sim"
    simulate(sim, SimulationOptions(lines=GCP_SIZE[0], samples=GCP_SIZE[1], render=False,
                                    n_gcps=12, n_control=6))
    write_zy3_aux(load(sim / "truth.json"), sim / "aux")
    rpc, _ = fit_rpc(SensorModel(load(sim / "truth.json")), -100.0, 3000.0, n_xy=7)
    folders = {n: workdir / "seeds" / n for n in ("scene", "zy3", "rpc-text", "rpc-xml",
                                                  "rpc-gdal", "gcp-csv", "manifest")}
    for f in folders.values():
        f.mkdir(parents=True, exist_ok=True)
    spec: dict[str, dict] = {"scene": {"inputs": _scene_seeds(folders["scene"], sim,
                                                              sim / "aux")}}
    shutil.copytree(sim / "aux", folders["zy3"], dirs_exist_ok=True)
    spec["zy3"] = {"inputs": [(p.name, ".") for p in sorted(folders["zy3"].iterdir())],
                   "folder_mutations": True}
    write_rpb(rpc, folders["rpc-text"] / "sim.RPB")
    write_rpc_txt(rpc, folders["rpc-text"] / "sim_RPC.TXT")
    write_rpc_json(replace(rpc, bias=np.array([[0.5, 1e-5, 0.0], [-0.3, 0.0, 2e-5]])),
                   folders["rpc-text"] / "sim_rpc.json")
    spec["rpc-text"] = {"inputs": [("sim.RPB", "sim.RPB"), ("sim_RPC.TXT", "sim_RPC.TXT"),
                                   ("sim_rpc.json", "sim_rpc.json")]
                        + _copy_data(data, folders["rpc-text"], DATA_RPC_TEXT)}
    (folders["rpc-xml"] / "RPC_sim.XML").write_text(_dimap_v2(rpc))
    (folders["rpc-xml"] / "sim_dg.XML").write_text(_digitalglobe(rpc))
    spec["rpc-xml"] = {"inputs": [("RPC_sim.XML", "RPC_sim.XML"), ("sim_dg.XML", "sim_dg.XML")]
                       + _copy_data(data, folders["rpc-xml"], DATA_RPC_XML)}
    g = folders["rpc-gdal"]
    shutil.copy(sim / "image.tif", g / "plain.tif")
    attach_rpc(sim / "image.tif", g / "sim_rpc.tif", rpc)
    (g / "sim.vrt").write_text(_vrt(rpc, "plain.tif", *GCP_SIZE))
    spec["rpc-gdal"] = {"inputs": [("sim_rpc.tif", "sim_rpc.tif"), ("sim.vrt", "sim.vrt")]
                        + _copy_data(data, g, DATA_RPC_GDAL)}
    shutil.copy(sim / "gcps.csv", folders["gcp-csv"] / "gcps.csv")
    spec["gcp-csv"] = {"inputs": [("gcps.csv", "gcps.csv")]}
    spec["manifest"] = {"inputs": _manifest_seeds(folders["manifest"], sim, rpc)}
    for name, rel in DATA_PRODUCTS.items():
        folder = workdir / "seeds" / name
        folder.mkdir(parents=True, exist_ok=True)
        found = _copy_data(data, folder, [rel])
        if found:
            spec[name] = {"inputs": found}
    index.write_text(json.dumps(spec, indent=1))
    return list(spec)


def _manifest_seeds(folder: Path, sim: Path, rpc) -> list[tuple[str, str]]:
    from orthorect.rpc.write import write_rpb

    for name in ("image.tif", "truth.json", "dem.tif"):
        shutil.copy(sim / name, folder / name)
    write_rpb(rpc, folder / "sim.RPB")
    (folder / "jobs.csv").write_text(
        "id,image,model,rpc,dem,out,res,bounds,resampling,mode,tile,cog,nodata,co,tolerance\n"
        "a,image.tif,truth.json,,dem.tif,a.tif,5,,bilinear,grid,256,false,0,"
        "COMPRESS=DEFLATE,0.01\n"
        "b,image.tif,,sim.RPB,dem.tif,sub/b.tif,,\"0,0,1,1\",bicubic,exact,512,true,,,\n"
        "c,image.tif,,@image,dem.tif,c.tif,2.5,,nearest,grid,1024,no,-9999,"
        "TILED=YES BLOCKXSIZE=256,0.1\n")
    jobs = [{"id": "a", "image": "image.tif", "model": "truth.json", "dem": "dem.tif",
             "out": "a.tif", "res": 5, "tile": 256, "cog": False, "co": {"COMPRESS": "LZW"},
             "bounds": [0, 0, 1, 1], "crs": "EPSG:32650"},
            {"id": "b", "image": "image.tif", "rpc": "sim.RPB", "dem": "dem.tif",
             "out": "b.tif", "mode": "exact", "nodata": 0, "tolerance": 0.05,
             "dem_resampling": "bicubic"}]
    (folder / "jobs.json").write_text(json.dumps(jobs, indent=1))
    return [("jobs.csv", "jobs.csv"), ("jobs.json", "jobs.json")]


def make_targets(workdir: Path) -> dict[str, Target]:
    """The targets whose seeds :func:`prepare` wrote under ``workdir``."""
    spec = json.loads((workdir / "targets.json").read_text())
    loads = {"scene": (load_scene, scene_problems), "zy3": (load_zy3, scene_problems),
             "rpc-text": (load_rpc, rpc_problems), "rpc-xml": (load_rpc, rpc_problems),
             "rpc-gdal": (load_rpc, rpc_problems),
             "gcp-csv": (load_gcps, lambda g: gcp_problems(g, *GCP_SIZE)),
             "manifest": (load_manifest, lambda jo: job_problems(*jo)),
             **{n: (_product(n), scene_problems) for n in DATA_PRODUCTS}}
    return {name: Target(name, workdir / "seeds" / name,
                         [tuple(x) for x in s["inputs"]], *loads[name],
                         folder_mutations=s.get("folder_mutations", False))
            for name, s in spec.items()}
