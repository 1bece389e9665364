"""Batch production: many scenes, in-process, on a local Dask cluster or on an existing one.

Two ways to name the jobs::

    orthorect batch jobs.csv --out-dir ortho/                     # a manifest (CSV or JSON)
    orthorect batch 'scenes/*/image.tif' --model-pattern '{dir}/truth.json' \\
        --dem '{dir}/dem.tif' --out-dir ortho/                     # one layout, by glob

**Manifest.** A CSV with a header, or a JSON list of objects, one job per row. Columns:
``image``, exactly one of ``model`` (an orthorect-scene/1 JSON) and ``rpc`` (an RPC file, or
``@image`` for the RPC inside the image), ``dem``, ``out``; optional ``id`` (the job's name in
the report; default: ``out`` relative to ``--out-dir``), ``geoid`` and any ``ortho`` option by
its long name: ``crs``, ``res``, ``bounds`` (``W S E N``), ``resampling``, ``mode``,
``tolerance``, ``nodata``, ``co`` (``KEY=VALUE`` pairs separated by ``;``; a JSON object or
list in a JSON manifest), ``cog`` (true/false), ``tile``, ``dem-resampling`` (or
``dem_resampling``), ``device``. Empty cells take the default: the option given to ``batch``
itself (``--crs`` ...) if any, else the ``ortho`` default. Relative input paths are relative to
the manifest's folder, relative ``out`` names are under ``--out-dir``. Every row is validated
(keys, values, files present, no two jobs writing one output) before any work starts, and each
error names the row and the key.

**Glob.** ``IMAGES`` is a glob (``**`` recursive); each match is a job. The paths of the other
inputs and of the output are patterns filled per match with Python ``str.format`` fields:

========== ==========================================================================
``{path}`` the image path as matched (``scenes/s1/image.tif``)
``{dir}``  its folder (``scenes/s1``)
``{name}`` its file name (``image.tif``)
``{stem}`` the name without its extension (``image``)
``{ext}``  the extension, with its dot (``.tif``)
``{parent}`` the folder's own name (``s1``)
``{reldir}`` the folder relative to the glob's fixed prefix (``s1``; ``.`` when none)
========== ==========================================================================

``--model-pattern`` or ``--rpc-pattern`` (``{path}``: the RPC inside the image), ``--dem`` and
``--geoid`` (a plain path or a pattern), ``--out-pattern`` (default ``{reldir}/{stem}_ortho.tif``
under ``--out-dir``).

**Execution.** Default: in-process, one job after the other, one OpenCL context driving all the
cores. ``--workers N`` starts a ``dask.distributed.LocalCluster`` (N processes, 1 thread each);
``--scheduler ADDRESS`` submits to an existing scheduler (the workers need the package and see
the input and output paths at the same names). Each worker process builds its own OpenCL context
once (``get_engine`` caches it per process) and computes one scene at a time on it (a lock: the
kernels hold their arguments; workers should run 1 thread each, more processes instead). A task
whose worker is killed mid-run is rerun elsewhere by Dask, up to ``--retries`` times (the
scheduler's ``allowed-failures``, set for our LocalCluster; an external scheduler keeps its own);
a task is not retried for its own error, which would only repeat. A job's own error (corrupt
TIFF, DEM not covering the image, unreadable file) is caught in the job: it fails alone with its
message and the rest finish; the exit status is 1 when any job failed, 2 when the manifest is
invalid (then nothing ran).

**Outputs and --resume.** ``orthorectify`` writes to a temporary name and renames it when
complete. After that, the job writes a sidecar ``OUT.batch.json``: a fingerprint of the inputs
(path, size, mtime and a SHA-256 of the content of files up to 8 MiB, of the first and last MiB of
larger ones) and of the options, the output's size, mtime, shape and SHA-256, and the job's
report.
``--resume`` skips a job only when its sidecar matches the current inputs and options, the output
has the recorded size and mtime, opens as a GeoTIFF, has the recorded shape and the recorded
SHA-256 of its whole content (measured 0.9 s per GB here, little against redoing it); anything else
(missing, truncated, options changed, killed before the sidecar was written) is redone.

**Report.** ``--report`` (default ``OUT_DIR/batch-report.json``) and a Markdown twin: per job
status (ok, failed, skipped), error, seconds, Mpx/s (output pixels), measured grid error; totals
(wall time, scenes per hour, Mpx/s). A progress bar over jobs (and the tiles of the running job
when in-process) is drawn on a terminal, nothing otherwise.

**How work is split on PoCL** (measured with bench/batch.py, PoCL 3.0 pthread device, ortho
defaults, every variant a fresh process timed end to end; two 2-core machines of this project,
the first shared with other work so +-10 %):

================================  ===========  ===========  ====================================
variant                           EPYC 4 x 2k  EPYC 8 x     Xeon 8 scenes 2k..6k (186 Mpx)
                                  (median/3)   2k..6k
================================  ===========  ===========  ====================================
shell loop of ``ortho``           5.16 s       30.7 s       18.5 s, 1560 scenes/h, 10.1 Mpx/s
in-process (the default)          4.60 s       26.1 s       16.4 s (1.13x), 1759 scenes/h
``--workers 1``                   4.55 s       25.6 s       17.7 s
``--workers 2``                   4.42 s       23.2 s       15.1 s (1.23x), 1912 scenes/h
``--workers 2 --pocl-threads 1``  4.38 s       26.4 s       15.1 s
``--workers 2 --split-mpx 0``                               17.0 s (1.08x)
================================  ===========  ===========  ====================================

(``bench/results/batch.json`` holds the Intel run.) Splitting every scene into tile tasks costs
~13 % when there are enough scenes to keep the workers busy (each worker prepares each scene,
the blocks travel to the writer), hence the split only for large scenes (``--split-mpx``).

One process already keeps both cores busy in the kernels (PoCL spreads each NDRange over all
cores); a second process only overlaps the host-side serial parts (reading the source
windows, pyproj grids, writing), worth ~10 % on a long batch and nothing on a short one, where
the cluster start-up (~2 s) eats it. Giving each of 2 workers one PoCL thread is no better than
PoCL's default (each uses all cores, the OS interleaves them). So the default stays in-process
(no start-up, one DEM and one set of tile buffers in memory, 1.12-1.18x the shell loop, which
pays a process, the imports and the OpenCL context per scene); use ``--workers N`` for long
batches, machines with more cores than one process keeps busy, and ``--scheduler`` beyond one
machine. Dask's default ``MALLOC_TRIM_THRESHOLD_=65536`` made every worker job 30 % slower
(1.07 vs 0.82 s per 2k scene); our LocalCluster unsets it, and workers of an external cluster
should run with ``distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_: null``.

**Large scenes on a cluster** (``--split-mpx``, default 64 source Mpx, i.e. 8k x 8k and up):
the scene is not one task but a plan task (the output grid, computed on a worker, which keeps
the prepared scene: tables and DEM on its device) and tile tasks of about ``--chunk-mpx`` output
Mpx each (a run of consecutive tiles of the plan), spread over all workers; each worker prepares
the scene once and keeps it for its next tile tasks. The blocks come back to the ``batch``
process, whose one writer (:func:`~orthorect.ortho.write_output`, the same code ``ortho``
writes with) puts them into the temporary output in the plan's order and renames it when
complete: no two processes ever write one file, and the file has the bytes a single ``ortho``
writes (the grid-error sample pixels are seeded per tile, so a tile computes the same anywhere).
A killed worker's tile tasks are rerun by Dask (``--retries``); a tile task's error fails the
job alone. Tile progress of split scenes is drawn as for in-process jobs. The plan task goes to
every worker at once (up to 16): the first success gives the plan, the others have the scene
prepared when its tiles arrive; at most ``max(8, 3 x worker threads)`` tile tasks are in flight
per scene, which bounds the finished blocks waiting for the writer; up to 4 split scenes are
written at once, and the workers keep 4 prepared scenes, dropped when their scene is done.
Ctrl-C stops the split scenes at their next task (no output, the temporary file removed). The
file has the bytes of ``ortho`` given the same inputs, options, device and library versions
(the ``ORTHORECT`` tag records absolute input paths, whatever the working directory).

Measured (bench/batch.py ``--sizes 10000``, one 10k x 10k scene, 139 Mpx out, job seconds,
median of 3, this 2-core machine): in-process 10.3 s; ``--workers 2`` whole 10.3 s, split 9.6 s;
one single-core worker (``--pocl-threads 1``) split 15.5 s, two 10.6 s (1.46x: the writer and the
block transfers run on the same two cores). Scene set-up is ~2 s per worker.
"""

from __future__ import annotations

import csv
import glob
import hashlib
import json
import os
import signal
import sys
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import click

SIDECAR_SUFFIX = ".batch.json"
SIDECAR_FORMAT = "orthorect-batch-job/1"
HASH_FULL_MAX = 8 << 20  # files up to this size are hashed whole, larger ones head + tail
HASH_PART = 1 << 20
PREPARED_SPLIT_JOBS = 4  # split scenes written at once (= the workers' scene cache)
# test hook: ``MARKER:OUTNAME`` makes the job writing OUTNAME kill its own process (SIGKILL) at
# its first tile (a split scene: at its second tile task), once (the marker file records that it
# happened). Used to test Dask's rerun of a killed worker's task.
KILL_ONCE_ENV = "ORTHORECT_BATCH_KILL_ONCE"

ORTHO_DEFAULTS: dict = {
    "crs": "utm", "res": None, "bounds": None, "resampling": "bilinear", "mode": "grid",
    "tolerance": 0.01, "nodata": None, "co": {}, "cog": False, "tile": 512,
    "dem-resampling": "bilinear", "device": None,
}
PATH_KEYS = ("image", "model", "rpc", "dem", "geoid", "out")
ALIASES = {"dem_resampling": "dem-resampling", "creation_options": "co"}


class ManifestError(click.ClickException):
    """Errors found in the jobs before any work: each names the row and the key (exit 2)."""

    exit_code = 2


class ClusterError(click.ClickException):
    """The cluster cannot be used (scheduler unreachable, LocalCluster did not start): nothing
    ran (exit 2)."""

    exit_code = 2


# ---------------------------------------------------------------- option values

def _bad(what: str, v: object) -> ValueError:
    return ValueError(f"expected {what}, got {v!r}")


def _p_float(v: object, positive: bool = False) -> float:
    try:
        x = float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise _bad("a number" + (" > 0" if positive else ""), v) from None
    if isinstance(v, bool) or (positive and not x > 0):
        raise _bad("a number" + (" > 0" if positive else ""), v)
    return x


def _p_bounds(v: object) -> tuple[float, float, float, float]:
    parts = v.replace(",", " ").split() if isinstance(v, str) else v
    if not isinstance(parts, list | tuple) or len(parts) != 4:
        raise _bad("4 numbers W S E N", v)
    b = tuple(_p_float(x) for x in parts)
    if not (b[0] < b[2] and b[1] < b[3]):
        raise _bad("W < E and S < N", v)
    return b  # type: ignore[return-value]


def _p_choice(choices: tuple[str, ...]):
    def parse(v: object) -> str:
        if not isinstance(v, str) or v.strip().lower() not in choices:
            raise _bad("one of " + ", ".join(choices), v)
        return v.strip().lower()

    return parse


def _p_int_range(lo: int, hi: int):
    def parse(v: object) -> int:
        try:
            x = float(v)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise _bad(f"an integer {lo}..{hi}", v) from None
        if isinstance(v, bool) or x != int(x) or not lo <= x <= hi:
            raise _bad(f"an integer {lo}..{hi}", v)
        return int(x)

    return parse


def _p_bool(v: object) -> bool:
    if isinstance(v, bool):
        return v
    s = str(v).strip().lower()
    if s in ("1", "true", "yes", "y", "on"):
        return True
    if s in ("0", "false", "no", "n", "off"):
        return False
    raise _bad("true or false", v)


def _p_co(v: object) -> dict:
    if isinstance(v, dict):
        items = [f"{k}={val}" for k, val in v.items()]
    elif isinstance(v, list | tuple):
        items = [str(x) for x in v]
    elif isinstance(v, str):
        items = [x for x in v.replace(";", " ").split() if x]
    else:
        raise _bad("KEY=VALUE pairs", v)
    out = {}
    for it in items:
        if "=" not in it:
            raise _bad("KEY=VALUE", it)
        k, val = it.split("=", 1)
        out[k.strip().upper()] = val.strip()
    return out


def _p_str(v: object) -> str:
    if not isinstance(v, str) or not v.strip():
        raise _bad("a string", v)
    return v.strip()


OPTION_PARSERS = {
    "crs": _p_str,
    "res": lambda v: _p_float(v, positive=True),
    "bounds": _p_bounds,
    "resampling": _p_choice(("nearest", "bilinear", "bicubic", "lanczos")),
    "mode": _p_choice(("grid", "exact")),
    "tolerance": lambda v: _p_float(v, positive=True),
    "nodata": _p_float,
    "co": _p_co,
    "cog": _p_bool,
    "tile": _p_int_range(16, 4096),
    "dem-resampling": _p_choice(("bilinear", "bicubic")),
    "device": _p_str,
}
KNOWN_KEYS = ("id",) + PATH_KEYS + tuple(OPTION_PARSERS)


# ---------------------------------------------------------------- jobs

@dataclass
class Job:
    """One scene: absolute paths, the full option set, where it came from (for messages)."""

    id: str
    where: str  # "jobs.csv row 3" / "scenes/s1/image.tif"
    image: str
    dem: str
    out: str
    model: str | None = None
    rpc: str | None = None  # a path, or "@image"
    geoid: str | None = None
    options: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("id", "where", "image", "model", "rpc", "dem",
                                              "geoid", "out", "options")}


def _is_empty(v: object) -> bool:
    return v is None or (isinstance(v, str) and not v.strip())


def _resolve(p: str, base: Path) -> str:
    q = Path(os.path.expanduser(p))
    return str((q if q.is_absolute() else base / q).resolve())


def build_job(row: dict, where: str, base: Path, out_dir: Path | None, defaults: dict
              ) -> tuple[Job | None, list[str]]:
    """A Job from one manifest row (keys already normalised), or the row's errors."""
    errs: list[str] = []

    def err(key: str, msg: str) -> None:
        errs.append(f"{where}, key {key!r}: {msg}")

    for key in row:
        if key not in KNOWN_KEYS:
            err(key, "unknown key; expected one of " + ", ".join(KNOWN_KEYS))
    vals = {k: v for k, v in row.items() if not _is_empty(v)}
    for key in ("image", "dem", "out"):
        if key not in vals:
            err(key, "missing (required)")
    if ("model" in vals) == ("rpc" in vals):
        err("model" if "model" not in vals else "rpc",
            "give exactly one of 'model' and 'rpc'")
    paths: dict = {}
    for key in PATH_KEYS:
        if key not in vals:
            continue
        v = vals[key]
        if not isinstance(v, str):
            err(key, f"expected a path, got {v!r}")
            continue
        if key == "rpc" and v.strip() == "@image":
            paths[key] = "@image"
            continue
        if key == "out":
            if out_dir is None and not Path(v).is_absolute():
                err(key, f"relative output {v!r} needs --out-dir")
                continue
            paths[key] = _resolve(v, out_dir or base)
            continue
        p = _resolve(v.strip(), base)
        if not os.path.exists(p):
            err(key, f"no such file: {p}")
        elif os.path.isdir(p):
            err(key, f"is a folder, not a file: {p}")
        paths[key] = p
    options = dict(ORTHO_DEFAULTS)
    options.update(defaults)
    for key, parse in OPTION_PARSERS.items():
        if key in vals:
            try:
                options[key] = parse(vals[key])
            except ValueError as exc:
                err(key, str(exc))
    if errs:
        return None, errs
    job_id = str(vals.get("id") or (os.path.relpath(paths["out"], out_dir) if out_dir
                                    else paths["out"]))
    return Job(id=job_id, where=where, image=paths["image"], dem=paths["dem"], out=paths["out"],
               model=paths.get("model"), rpc=paths.get("rpc"), geoid=paths.get("geoid"),
               options=options), []


def _normalise_keys(row: dict) -> dict:
    out = {}
    for k, v in row.items():
        key = str(k).strip().lower() if k is not None else "<extra cells>"
        out[ALIASES.get(key, key)] = v
    return out


def read_manifest(path: str | os.PathLike, out_dir: str | os.PathLike | None,
                  defaults: dict | None = None) -> list[Job]:
    """Jobs from a CSV (header row) or JSON (a list of objects) manifest; validated whole."""
    p = Path(path)
    base = p.resolve().parent
    od = Path(out_dir).resolve() if out_dir else None
    name = p.name
    try:
        text = p.read_text(encoding="utf-8-sig")
    except OSError as exc:
        raise ManifestError(f"{path}: cannot read the manifest: {exc}") from None
    rows: list[tuple[str, dict]] = []
    if p.suffix.lower() == ".json" or text.lstrip().startswith("["):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ManifestError(f"{name}: not valid JSON: {exc}") from None
        if not isinstance(data, list):
            raise ManifestError(f"{name}: expected a JSON list of objects (one per job)")
        for i, item in enumerate(data, start=1):
            if not isinstance(item, dict):
                raise ManifestError(f"{name} row {i}: expected an object, got {item!r}")
            rows.append((f"{name} row {i}", _normalise_keys(item)))
    else:
        reader = csv.DictReader(text.splitlines())
        if not reader.fieldnames:
            raise ManifestError(f"{name}: empty manifest (expected a header row)")
        header = [ALIASES.get(k.strip().lower(), k.strip().lower()) for k in reader.fieldnames]
        unknown = [k for k in header if k not in KNOWN_KEYS]
        if unknown:
            raise ManifestError(f"{name} header, key {unknown[0]!r}: unknown column; expected "
                                "one of " + ", ".join(KNOWN_KEYS)
                                + (f" (also unknown: {', '.join(unknown[1:])})"
                                   if unknown[1:] else ""))
        for i, item in enumerate(reader, start=1):
            rows.append((f"{name} row {i} (line {reader.line_num})", _normalise_keys(item)))
    if not rows:
        raise ManifestError(f"{name}: no jobs")
    return _validate(rows, base, od, defaults or {})


def _validate(rows: list[tuple[str, dict]], base: Path, out_dir: Path | None, defaults: dict
              ) -> list[Job]:
    jobs, errs = [], []
    for where, row in rows:
        job, e = build_job(row, where, base, out_dir, defaults)
        errs.extend(e)
        if job is not None:
            jobs.append(job)
    seen: dict[str, str] = {}
    for j in jobs:
        if j.out in seen:
            errs.append(f"{j.where}, key 'out': {j.out} is also the output of {seen[j.out]}")
        else:
            seen[j.out] = j.where
    if errs:
        n = len(errs)
        more = f"\n  ... and {n - 50} more" if n > 50 else ""
        raise ManifestError(f"{n} error{'s' if n > 1 else ''} in the jobs, nothing was run:\n  "
                            + "\n  ".join(errs[:50]) + more)
    return jobs


def _fixed_prefix(pattern: str) -> str:
    parts = Path(pattern).parts
    fixed = []
    for part in parts[:-1]:
        if glob.has_magic(part):
            break
        fixed.append(part)
    return str(Path(*fixed)) if fixed else "."


def pattern_fields(path: str, prefix: str) -> dict:
    p = Path(path)
    return {"path": str(p), "dir": str(p.parent), "name": p.name, "stem": p.stem,
            "ext": p.suffix, "parent": p.parent.name or ".",
            "reldir": os.path.relpath(p.parent, prefix)}


def _fill(pattern: str, fields: dict, key: str, where: str) -> str:
    try:
        return pattern.format(**fields)
    except KeyError as exc:
        raise ManifestError(f"{where}, key {key!r}: unknown field {{{exc.args[0]}}} in "
                            f"{pattern!r}; known: " + ", ".join(f"{{{k}}}" for k in fields)
                            ) from None
    except (ValueError, IndexError) as exc:
        raise ManifestError(f"{where}, key {key!r}: bad pattern {pattern!r}: {exc}") from None


def glob_jobs(pattern: str, out_dir: str | os.PathLike, model_pattern: str | None,
              rpc_pattern: str | None, dem: str, geoid: str | None, out_pattern: str,
              defaults: dict | None = None) -> list[Job]:
    """Jobs for each image matching ``pattern``, the other paths filled from the match."""
    if (model_pattern is None) == (rpc_pattern is None):
        raise ManifestError("give exactly one of --model-pattern and --rpc-pattern")
    matches = sorted(glob.glob(os.path.expanduser(pattern), recursive=True))
    matches = [m for m in matches if os.path.isfile(m)]
    if not matches:
        raise ManifestError(f"no image matches {pattern!r}")
    prefix = _fixed_prefix(os.path.expanduser(pattern))
    rows = []
    for m in matches:
        f = pattern_fields(m, prefix)
        row = {"image": m, "dem": _fill(dem, f, "dem", m), "out": _fill(out_pattern, f, "out", m)}
        if model_pattern is not None:
            row["model"] = _fill(model_pattern, f, "model", m)
        else:
            row["rpc"] = _fill(rpc_pattern, f, "rpc", m)
        if geoid:
            row["geoid"] = _fill(geoid, f, "geoid", m)
        rows.append((m, row))
    return _validate(rows, Path.cwd(), Path(out_dir).resolve(), defaults or {})


# ---------------------------------------------------------------- one job (runs on a worker)

def _file_id(path: str | None) -> list | None:
    if path is None or path == "@image":
        return path  # type: ignore[return-value]
    st = os.stat(path)
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        if st.st_size <= HASH_FULL_MAX:
            h.update(fh.read())
        else:
            h.update(fh.read(HASH_PART))
            fh.seek(-HASH_PART, os.SEEK_END)
            h.update(fh.read(HASH_PART))
    return [path, st.st_size, st.st_mtime_ns, h.hexdigest()]


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("orthorect")
    except PackageNotFoundError:  # pragma: no cover - a source checkout
        return "unknown"


def fingerprint(job: dict) -> str:
    """SHA-256 of the inputs (path, size, mtime, content hash) and the options."""
    doc = {"version": _version(), "options": job["options"],
           **{k: _file_id(job[k]) for k in ("image", "model", "rpc", "dem", "geoid")}}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def sidecar_path(out: str | os.PathLike) -> Path:
    out = Path(out)
    return out.with_name(out.name + SIDECAR_SUFFIX)


def ortho_options(options: dict):
    from .ortho import OrthoOptions

    o = options
    return OrthoOptions(crs=o["crs"], res=o["res"],
                        bounds=tuple(o["bounds"]) if o["bounds"] else None,
                        resampling=o["resampling"], mode=o["mode"], tolerance=o["tolerance"],
                        nodata=o["nodata"], creation_options=dict(o["co"]), cog=o["cog"],
                        device=o["device"], tile=o["tile"],
                        dem_bicubic=o["dem-resampling"] == "bicubic", quiet=True)


def _kill_hook(out: str):
    spec = os.environ.get(KILL_ONCE_ENV)
    if not spec or ":" not in spec:
        return None
    marker, name = spec.rsplit(":", 1)
    if Path(out).name != name or os.path.exists(marker):
        return None

    def kill(done: int, total: int) -> None:
        Path(marker).write_text(f"killed pid {os.getpid()} at tile {done}/{total}\n")
        os.kill(os.getpid(), signal.SIGKILL)

    return kill


def _remove_stale_parts(out: Path) -> None:
    """Temporary outputs of an earlier attempt of this job (a killed process leaves them)."""
    for p in out.parent.glob(f".{glob.escape(out.name)}.part-*"):
        try:
            p.unlink()
        except OSError:
            pass


def _job_progress(job_id: str, publish):
    """A tile callback that forwards to ``publish`` (in-process) or the Dask event log."""
    if publish is not None:
        return lambda done, total: publish(job_id, done, total)
    return None


TILE_TOPIC = "orthorect-tiles"


def _worker_progress(job_id: str):
    """In a Dask worker: a tile callback that logs ``(job, done, total)`` events on
    :data:`TILE_TOPIC` (at most 5 a second, and the last), which the batch process draws."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return None
    last = [0.0]

    def publish(done: int, total: int) -> None:
        now = time.monotonic()
        if now - last[0] >= 0.2 or done == total:
            last[0] = now
            worker.log_event(TILE_TOPIC, {"job": job_id, "done": done, "total": total})

    return publish


def error_text(exc: BaseException) -> str:
    """``Type: message`` of an exception and of those it came from (GDAL's real reason is
    often in the chained one: "Read failed. See previous exception for details.")."""
    parts, seen = [], set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen and len(parts) < 4:
        seen.add(id(e))
        msg = str(e).strip() or repr(e)
        if msg not in parts:
            parts.append(f"{type(e).__name__}: {msg}")
        e = e.__cause__ or e.__context__
    return " <- ".join(parts)


def _quiet_warnings() -> None:
    from ._warnings import quiet_warnings

    quiet_warnings()


def _new_result(job: dict) -> dict:
    return {"id": job["id"], "where": job["where"], "image": job["image"], "out": job["out"],
            "status": "failed", "error": None, "seconds": None, "mpx_per_s": None,
            "width": None, "height": None, "grid_error_max_px": None, "grid_error_rms_px": None,
            "pid": os.getpid(), "host": os.uname().nodename, "tile_tasks": None}


def _begin(job: dict) -> str:
    """Before a job writes: no sidecar (not complete until it says so), no stale parts; the
    inputs' fingerprint."""
    out = Path(job["out"])
    out.parent.mkdir(parents=True, exist_ok=True)
    side = sidecar_path(out)
    if side.exists():
        side.unlink()
    _remove_stale_parts(out)
    return fingerprint(job)


def _job_model(job: dict):
    from .open_model import open_model

    return open_model(model=job["model"], rpc=job["rpc"], image=job["image"])


def sha256_file(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(8 << 20):
            h.update(chunk)
    return h.hexdigest()


def _complete(job: dict, rep: dict, fp: str, res: dict) -> None:
    """The output is written: record it in the sidecar (size, mtime, shape, SHA-256)."""
    import rasterio

    from .io.raster import atomic_path

    out = Path(job["out"])
    st = out.stat()
    with rasterio.open(out) as ds:
        shape = [ds.count, ds.height, ds.width]
    summary = {k: v for k, v in rep.items() if k != "tile_reports"}
    doc = {"format": SIDECAR_FORMAT, "fingerprint": fp, "job": job,
           "output": {"size": st.st_size, "mtime_ns": st.st_mtime_ns, "shape": shape,
                      "sha256": sha256_file(out)},
           "report": summary}
    with atomic_path(sidecar_path(out)) as tmp:
        tmp.write_text(json.dumps(doc, indent=1, default=str) + "\n", encoding="utf-8")
    res.update(status="ok", seconds=rep["seconds"], mpx_per_s=rep["mpx_per_s"],
               width=rep["width"], height=rep["height"],
               grid_error_max_px=rep["grid_error_max_px"],
               grid_error_rms_px=rep["grid_error_rms_px"])


def run_job(job: dict, progress=None) -> dict:
    """Run one job; never raises for the job's own errors (they go into the result)."""
    t0 = time.perf_counter()
    res = _new_result(job)
    _quiet_warnings()
    try:
        from .ortho import orthorectify

        fp = _begin(job)
        cb = _kill_hook(job["out"]) or progress or _worker_progress(job["id"])
        rep = orthorectify(job["image"], _job_model(job), job["dem"], job["out"],
                           ortho_options(job["options"]), geoid=job["geoid"], progress=cb)
        _complete(job, rep, fp, res)
    except Exception as exc:  # noqa: BLE001 - a job's failure is its result
        res["error"] = error_text(exc)
    res["wall_seconds"] = time.perf_counter() - t0
    return res


# ---------------------------------------------------------------- one scene as tile tasks

def _scene_key(job: dict) -> str:
    """A prepared scene's identity in a worker: inputs (with their size and mtime) + options."""
    ids = {}
    for k in ("image", "model", "rpc", "dem", "geoid"):
        v = job[k]
        if v is not None and v != "@image" and os.path.exists(v):
            st = os.stat(v)
            v = [v, st.st_size, st.st_mtime_ns]
        ids[k] = v
    return json.dumps({"inputs": ids, "options": job["options"]}, sort_keys=True, default=str)


def _prepared(job: dict):
    from .ortho import PreparedScene, prepared

    return prepared(_scene_key(job), lambda: PreparedScene(
        job["image"], _job_model(job), job["dem"], ortho_options(job["options"]),
        job["geoid"]))


def plan_task(job: dict):
    """Worker task: prepare the scene (kept for its tile tasks) and return its output plan."""
    from .ortho import DEVICE_LOCK

    _quiet_warnings()
    with DEVICE_LOCK:
        return _prepared(job).plan


def tiles_task(job: dict, tiles: list, index: int = 0) -> list:
    """Worker task: ``(tile, block, TileReport)`` of each of ``tiles`` (a run of the plan's
    tiles), computed exactly as ``ortho`` computes them."""
    from .ortho import DEVICE_LOCK

    _quiet_warnings()
    kill = _kill_hook(job["out"]) if index == 1 else None
    if kill is not None:
        kill(index, -1)
    with DEVICE_LOCK:
        return list(_prepared(job).compute(tiles))


def forget_task(job: dict) -> bool:
    """Worker-side clean-up after a split scene: drop its prepared scene (DEM, device buffers)."""
    from .ortho import forget_prepared

    return forget_prepared(_scene_key(job))


class Stopped(Exception):
    """The batch is being interrupted: a split job stops where it is."""


def run_split_job(client, job: dict, chunk_px: float = 4e6, progress=None, priority: int = 0,
                  stop: threading.Event | None = None) -> dict:
    """One scene as tile tasks on a Dask cluster, assembled by this process: the plan on every
    worker at once (the first success gives it, the others warm their cache), then runs of
    ``chunk_px`` output pixels as tasks, written here in the plan's order by
    :func:`write_output` as they arrive, so one process writes the file and it has the bytes
    one ``ortho`` writes. A task whose worker died is rerun by Dask (its allowed-failures); a
    task's own error is the job's error (not retried: it would fail again). ``stop`` set: the
    job ends as failed at the next task boundary."""
    import uuid

    from distributed import as_completed

    from .ortho import write_output

    t0 = time.perf_counter()
    res = _new_result(job)
    futs: list = []
    plans: list = []
    run_id = f"{_job_key(job)}-{uuid.uuid4().hex[:8]}"  # keys unique per run on a shared scheduler

    def check_stop() -> None:
        if stop is not None and stop.is_set():
            raise Stopped("interrupted")

    try:
        fp = _begin(job)
        check_stop()
        # measured 2 s of set-up per worker on a 10k scene: doing it everywhere at once keeps
        # it off the critical path (up to 16 workers)
        addrs = list(client.nthreads())[:16] or [None]
        plans = [client.submit(plan_task, job, retries=0, pure=False, priority=priority + 1,
                               workers=[a] if a else None, allow_other_workers=True,
                               key=f"plan-{i}-{run_id}")
                 for i, a in enumerate(addrs)]
        plan, errors = None, []
        for f in as_completed(plans):
            if f.status == "finished":
                plan = f.result()
                break
            errors.append(f)
        if plan is None:
            errors[0].result()  # every worker failed the plan: its error is the job's
        check_stop()
        per = max(1, int(chunk_px // (job["options"]["tile"] ** 2)))
        runs = [plan.tiles[i:i + per] for i in range(0, len(plan.tiles), per)]
        res["tile_tasks"] = len(runs)
        # a window of tasks in flight: enough to keep every worker busy while this process
        # writes, few enough that finished blocks waiting for the writer stay bounded
        ahead = max(8, 3 * max(1, sum(client.nthreads().values())))

        def submit(k: int):
            return client.submit(tiles_task, job, runs[k], k, retries=0, pure=False,
                                 priority=priority - k, key=f"tiles-{k}-{run_id}")

        futs.extend(submit(k) for k in range(min(ahead, len(runs))))

        def blocks():
            done = 0
            for k in range(len(runs)):
                check_stop()
                items = futs[k].result()
                futs[k] = None  # let the worker drop it
                if k + ahead < len(runs):
                    futs.append(submit(k + ahead))
                yield from items
                done += len(items)
                del items
                if progress is not None:
                    progress(done, len(plan.tiles))

        rep = write_output(plan, job["out"], ortho_options(job["options"]), blocks(), t0)
        _complete(job, rep, fp, res)
    except Exception as exc:  # noqa: BLE001 - a job's failure is its result
        res["error"] = error_text(exc)
        for f in futs:
            if f is not None:
                f.cancel()
    finally:
        for f in plans:
            f.cancel()
        try:  # the workers drop the scene (its DEM and device buffers)
            if stop is None or not stop.is_set():
                client.run(forget_task, job)
        except Exception:  # noqa: BLE001 - best effort
            pass
    res["pid"], res["wall_seconds"] = os.getpid(), time.perf_counter() - t0
    return res


def _job_key(job: dict) -> str:
    return hashlib.sha1(job["out"].encode()).hexdigest()[:10]


def _source_px(path: str) -> float:
    """Pixels of a job's source image (0 when it does not open: the job reports why)."""
    try:
        import rasterio

        with rasterio.open(path) as ds:
            return float(ds.width) * ds.height
    except Exception:  # noqa: BLE001
        return 0.0


def check_complete(job: Job | dict) -> tuple[bool, str, dict | None]:
    """Is the job's output complete and made from the current inputs and options?"""
    j = job.as_dict() if isinstance(job, Job) else job
    out = Path(j["out"])
    side = sidecar_path(out)
    if not out.exists():
        return False, "no output", None
    try:
        doc = json.loads(side.read_text(encoding="utf-8"))
        rec = doc["output"]
    except (OSError, ValueError, KeyError, TypeError):
        return False, "no valid sidecar (the run did not finish)", None
    if doc.get("format") != SIDECAR_FORMAT:
        return False, "unknown sidecar format", None
    try:
        if doc.get("fingerprint") != fingerprint(j):
            return False, "inputs or options changed", None
    except OSError as exc:
        return False, f"input unreadable: {exc}", None
    st = out.stat()
    if st.st_size != rec.get("size") or st.st_mtime_ns != rec.get("mtime_ns"):
        return False, "output size or time differs from the record", None
    try:
        import rasterio

        with rasterio.open(out) as ds:
            shape = [ds.count, ds.height, ds.width]
            ds.read(1, window=((ds.height - 1, ds.height), (0, ds.width)))  # last row decodes
    except Exception as exc:  # noqa: BLE001
        return False, f"output does not open: {exc}", None
    if shape != rec.get("shape"):
        return False, f"output shape {shape} differs from the record {rec.get('shape')}", None
    if rec.get("sha256") != sha256_file(out):
        return False, "output content differs from the record (SHA-256)", None
    return True, "complete", doc


# ---------------------------------------------------------------- running many

class Progress:
    """One line on a terminal: jobs done / failed, and the running job's tiles."""

    def __init__(self, total: int, enabled: bool, stream=None):
        self.total, self.enabled = total, enabled
        self.stream = stream or sys.stderr
        self.done = self.failed = 0
        self.tiles = ""
        self._last = 0.0
        self._lock = threading.Lock()  # the writers of split scenes report from threads

    def tile(self, job_id: str, done: int, total: int) -> None:
        with self._lock:
            self.tiles = f"  {job_id}: tile {done}/{total}"
            if time.monotonic() - self._last > 0.1 or done == total:
                self.draw()

    def job(self, ok: bool) -> None:
        with self._lock:
            self.done += 1
            self.failed += 0 if ok else 1
            self.tiles = ""
            self.draw()

    def draw(self) -> None:
        if not self.enabled:
            return
        self._last = time.monotonic()
        width = 30
        k = int(width * self.done / max(self.total, 1))
        fail = f", {self.failed} failed" if self.failed else ""
        line = f"batch [{'#' * k}{'.' * (width - k)}] {self.done}/{self.total} jobs{fail}"
        self.stream.write(f"\r{line}{self.tiles}\x1b[K")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()


def _worker_env(n_workers: int, pocl_threads: int | None) -> dict:
    env = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    if pocl_threads:
        env.update(POCL_MAX_PTHREAD_COUNT=str(pocl_threads),
                   POCL_CPU_MAX_CU_COUNT=str(pocl_threads))
    return env


def _lost_result(job: dict, exc: BaseException | None) -> dict:
    res = _new_result(job)
    res.update(pid=None, host=None,
               error=f"{type(exc).__name__}: {exc} (its workers died; Dask's allowed-failures "
                     "exhausted)")
    return res


def run_jobs(jobs: list[Job], workers: int | None = None, scheduler: str | None = None,
             retries: int = 2, progress: Progress | None = None, echo=None,
             pocl_threads: int | None = None, split_mpx: float = 64.0,
             chunk_mpx: float = 4.0) -> list[dict]:
    """Run ``jobs`` in-process (neither given), on a LocalCluster of ``workers`` processes or
    on the scheduler at ``scheduler``; results in job order.

    On a cluster, a job whose source image has at least ``split_mpx`` Mpx is split into tile
    tasks of about ``chunk_mpx`` output Mpx each (:func:`run_split_job`), so that one large
    scene also spreads over the workers; smaller jobs are one task each.
    """
    echo = echo or (lambda s: None)
    progress = progress or Progress(len(jobs), False)
    dicts = [j.as_dict() for j in jobs]
    results: list[dict | None] = [None] * len(jobs)
    if not workers and not scheduler:
        for i, j in enumerate(dicts):
            results[i] = run_job(j, progress=_job_progress(j["id"], progress.tile))
            progress.job(results[i]["status"] == "ok")
        return results  # type: ignore[return-value]

    import concurrent.futures as cf
    import logging

    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        try:
            client = Client(scheduler)
        except (OSError, TimeoutError, ValueError) as exc:
            raise ClusterError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
    else:
        import dask

        # Dask sets MALLOC_TRIM_THRESHOLD_=65536 in its workers, which also pins glibc's mmap
        # threshold: every tile-sized array is then mmap'd and faulted in afresh, measured 30 %
        # slower per scene on PoCL (bench/batch.py); unset it (None) for our own workers
        # --retries: how often a task whose worker died is rerun (the scheduler's
        # allowed-failures; an external scheduler keeps its own setting)
        with dask.config.set({"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_":
                              None, "distributed.scheduler.allowed-failures": retries}):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   silence_logs=logging.ERROR,
                                   env=_worker_env(workers, pocl_threads))
        client = Client(cluster)
    try:
        info = client.scheduler_info()
        if "dashboard" in info.get("services", {}):
            echo(f"dask dashboard: {client.dashboard_link}")
        else:
            echo(f"dask scheduler {client.scheduler.address} (no dashboard: install bokeh "
                 "for one)")
        threads_per_worker = set(client.nthreads().values())
        if threads_per_worker - {1}:
            echo(f"dask workers with {sorted(threads_per_worker)} threads: each process "
                 "computes one scene at a time on its device (start workers with --nthreads 1 "
                 "and more processes instead)")
        # tile progress of whole jobs running on the workers (split jobs report it here)
        client.subscribe_topic(TILE_TOPIC, lambda event: progress.tile(
            event[1]["job"], event[1]["done"], event[1]["total"]))
        sizes = [_source_px(j["image"]) for j in dicts]
        split = [i for i in range(len(dicts)) if sizes[i] and sizes[i] >= split_mpx * 1e6]
        whole = [i for i in range(len(dicts)) if i not in split]
        # largest first (Dask runs higher priorities first): the last to start are the short
        # ones; the tile runs of a split scene in their order, so that its writer keeps up
        futs = {}
        for i in whole:
            j = dicts[i]
            f = client.submit(run_job, j, key=f"ortho-{i}-{_job_key(j)}-{uuid.uuid4().hex[:8]}",
                              retries=0, pure=False, priority=int(sizes[i]))
            futs[f] = i
        stop = threading.Event()
        writers = cf.ThreadPoolExecutor(max(1, min(PREPARED_SPLIT_JOBS, len(split))))
        try:
            threads = {
                writers.submit(run_split_job, client, dicts[i], chunk_mpx * 1e6,
                               _job_progress(dicts[i]["id"], progress.tile),
                               int(sizes[i]) << 8, stop): i
                for i in split}
            for f in as_completed(list(futs)):
                i = futs[f]
                if f.status == "finished":
                    results[i] = f.result()
                else:
                    results[i] = _lost_result(dicts[i], f.exception())
                progress.job(results[i]["status"] == "ok")
            for t in cf.as_completed(threads):
                i = threads[t]
                results[i] = t.result()
                progress.job(results[i]["status"] == "ok")
        except BaseException:
            # Ctrl-C or an error here: the split jobs stop at their next task, the queued ones
            # never start, the cluster goes (its pending .result() calls then raise)
            stop.set()
            writers.shutdown(wait=False, cancel_futures=True)
            client.close()
            raise
        writers.shutdown(wait=True)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return results  # type: ignore[return-value]


def skipped_result(job: Job, doc: dict) -> dict:
    r = doc.get("report", {})
    return {"id": job.id, "where": job.where, "image": job.image, "out": job.out,
            "status": "skipped", "error": None, "seconds": r.get("seconds"),
            "mpx_per_s": r.get("mpx_per_s"), "width": r.get("width"), "height": r.get("height"),
            "grid_error_max_px": r.get("grid_error_max_px"),
            "grid_error_rms_px": r.get("grid_error_rms_px")}


def summarise(results: list[dict], wall: float, mode: str) -> dict:
    ran = [r for r in results if r["status"] == "ok"]
    mpx = sum(r["width"] * r["height"] for r in ran) / 1e6
    errs = [r["grid_error_max_px"] for r in results if r.get("grid_error_max_px") is not None]
    return {
        "jobs": len(results), "ok": len(ran),
        "failed": sum(r["status"] == "failed" for r in results),
        "skipped": sum(r["status"] == "skipped" for r in results),
        "execution": mode, "wall_seconds": wall,
        "job_seconds": sum(r["seconds"] or 0.0 for r in ran),
        "output_mpx": mpx, "mpx_per_s": mpx / wall if wall > 0 else None,
        "scenes_per_hour": len(ran) / wall * 3600 if wall > 0 else None,
        "grid_error_max_px": max(errs) if errs else None,
    }


def _fmt(v, spec: str = ".3f") -> str:
    return "" if v is None else format(v, spec)


def markdown(report: dict) -> str:
    t = report["totals"]
    lines = [
        "# Batch report", "",
        f"{t['jobs']} jobs: {t['ok']} ok, {t['failed']} failed, {t['skipped']} skipped "
        f"(resume); {t['execution']}; wall {t['wall_seconds']:.2f} s, "
        f"{_fmt(t['mpx_per_s'], '.2f')} Mpx/s, {_fmt(t['scenes_per_hour'], '.0f')} scenes/hour; "
        f"grid error max {_fmt(t['grid_error_max_px'], '.4f')} px.", "",
        "| job | status | seconds | Mpx/s | size | tile tasks | grid error max (px) | error |",
        "|---|---|---:|---:|---|---:|---:|---|",
    ]
    for r in report["jobs"]:
        size = f"{r['width']} x {r['height']}" if r.get("width") else ""
        err = (r.get("error") or "").replace("|", "\\|").replace("\n", " ")
        lines.append(f"| {r['id']} | {r['status']} | {_fmt(r['seconds'], '.2f')} | "
                     f"{_fmt(r['mpx_per_s'], '.2f')} | {size} | {r.get('tile_tasks') or ''} | "
                     f"{_fmt(r['grid_error_max_px'], '.4f')} | {err} |")
    return "\n".join(lines) + "\n"


def write_report(report: dict, path: str | os.PathLike) -> Path:
    from .io.raster import atomic_path

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(p) as tmp:
        tmp.write_text(json.dumps(report, indent=1, default=str) + "\n", encoding="utf-8")
    md = p.with_suffix(".md")
    with atomic_path(md) as tmp:
        tmp.write_text(markdown(report), encoding="utf-8")
    return md


def run_batch(jobs: list[Job], report_path: str | os.PathLike | None = None,
              resume: bool = False, workers: int | None = None, scheduler: str | None = None,
              retries: int = 2, progress: bool = False, echo=None,
              pocl_threads: int | None = None, split_mpx: float = 64.0,
              chunk_mpx: float = 4.0) -> dict:
    """Run (or resume) ``jobs``; returns the report (and writes it when ``report_path``)."""
    t0 = time.perf_counter()
    results: list[dict | None] = [None] * len(jobs)
    todo = []
    for i, j in enumerate(jobs):
        if resume:
            ok, _why, doc = check_complete(j)
            if ok:
                results[i] = skipped_result(j, doc)
                continue
        todo.append(i)
    bar = Progress(len(todo), progress)
    ran = run_jobs([jobs[i] for i in todo], workers=workers, scheduler=scheduler,
                   retries=retries, progress=bar, echo=echo, pocl_threads=pocl_threads,
                   split_mpx=split_mpx, chunk_mpx=chunk_mpx)
    bar.close()
    for i, r in zip(todo, ran, strict=True):
        results[i] = r
    wall = time.perf_counter() - t0
    mode = (f"scheduler {scheduler}" if scheduler else f"LocalCluster, {workers} workers"
            if workers else "in-process")
    report = {"format": "orthorect-batch-report/1", "totals": summarise(results, wall, mode),
              "jobs": results}
    if report_path:
        write_report(report, report_path)
    return report


# ---------------------------------------------------------------- the command

@click.command()
@click.argument("jobs_arg", metavar="MANIFEST|IMAGES")
@click.option("--out-dir", required=True, type=click.Path(file_okay=False),
              help="Folder of the relative outputs and of the report.")
@click.option("--model-pattern", default=None,
              help="Glob form: scene model path per image, e.g. '{dir}/truth.json'.")
@click.option("--rpc-pattern", default=None,
              help="Glob form: RPC path per image ('{path}': the RPC inside the image).")
@click.option("--dem", default=None, help="Glob form: DEM path or pattern ('{dir}/dem.tif').")
@click.option("--geoid", default=None, help="Glob form: geoid grid path or pattern.")
@click.option("--out-pattern", default="{reldir}/{stem}_ortho.tif", show_default=True,
              help="Glob form: output path per image, under --out-dir.")
@click.option("--crs", default=None, help="Default output CRS of the jobs (ortho: utm).")
@click.option("--res", type=float, default=None, help="Default output resolution.")
@click.option("--bounds", type=float, nargs=4, default=None, metavar="W S E N",
              help="Default output bounds.")
@click.option("--resampling", default=None,
              type=click.Choice(["nearest", "bilinear", "bicubic", "lanczos"]))
@click.option("--mode", default=None, type=click.Choice(["grid", "exact"]))
@click.option("--tolerance", default=None, type=float)
@click.option("--nodata", default=None, type=float)
@click.option("--co", "co", multiple=True, metavar="KEY=VALUE",
              help="GeoTIFF creation option for every job (repeatable).")
@click.option("--cog", is_flag=True, default=None, help="Write Cloud Optimized GeoTIFFs.")
@click.option("--tile", default=None, type=click.IntRange(16, 4096))
@click.option("--dem-resampling", default=None, type=click.Choice(["bilinear", "bicubic"]))
@click.option("--device", default=None, help="OpenCL device (see ortho --device).")
@click.option("--workers", default=None, type=click.IntRange(1, None),
              help="Start a Dask LocalCluster of N processes (1 thread each).")
@click.option("--scheduler", default=None, metavar="ADDRESS",
              help="Submit to this running dask.distributed scheduler (tcp://host:8786).")
@click.option("--retries", default=2, show_default=True, type=click.IntRange(0, None),
              help="Reruns of a task whose worker died (LocalCluster: Dask's allowed-failures; "
                   "an external scheduler keeps its own).")
@click.option("--pocl-threads", default=None, type=click.IntRange(1, None),
              help="--workers: PoCL threads per worker (default: PoCL's own, all cores).")
@click.option("--split-mpx", default=64.0, show_default=True, type=click.FloatRange(0, None),
              help="On a cluster, split scenes of at least this many source Mpx into tile "
                   "tasks (assembled by one writer here).")
@click.option("--chunk-mpx", default=4.0, show_default=True,
              type=click.FloatRange(0, None, min_open=True),
              help="Output Mpx per tile task of a split scene.")
@click.option("--resume", is_flag=True,
              help="Skip jobs whose output is complete (verified against its sidecar).")
@click.option("--report", "report_path", default=None, type=click.Path(dir_okay=False),
              help="JSON report (and a .md twin); default OUT_DIR/batch-report.json.")
@click.option("--dry-run", is_flag=True, help="Validate and list the jobs, run nothing.")
@click.option("--quiet", is_flag=True, help="No progress bar, no summary.")
def batch(jobs_arg, out_dir, model_pattern, rpc_pattern, dem, geoid, out_pattern, crs, res,
          bounds, resampling, mode, tolerance, nodata, co, cog, tile, dem_resampling, device,
          workers, scheduler, retries, pocl_threads, split_mpx, chunk_mpx, resume, report_path,
          dry_run, quiet) -> None:
    """Orthorectify many scenes: from a MANIFEST (CSV or JSON) or the IMAGES glob.

    \b
    orthorect batch jobs.csv --out-dir ortho/
    orthorect batch 'scenes/*/image.tif' --model-pattern '{dir}/truth.json' \\
        --dem '{dir}/dem.tif' --out-dir ortho/ --workers 4 --resume

    Manifest columns: image, model or rpc, dem, out; optional id, geoid and any ortho option
    by its long name (crs, res, bounds, resampling, mode, tolerance, nodata, co, cog, tile,
    dem-resampling, device). Pattern fields: {path} {dir} {name} {stem} {ext} {parent}
    {reldir}. Exit status 1 when any job failed, 2 when the jobs are invalid (nothing ran).
    """
    if workers and scheduler:
        raise click.UsageError("give --workers or --scheduler, not both")
    defaults = {k: v for k, v in {
        "crs": crs, "res": res, "bounds": tuple(bounds) if bounds else None,
        "resampling": resampling, "mode": mode, "tolerance": tolerance, "nodata": nodata,
        "cog": cog, "tile": tile, "dem-resampling": dem_resampling, "device": device}.items()
        if v is not None}
    if co:
        try:
            defaults["co"] = _p_co(list(co))
        except ValueError as exc:
            raise click.BadParameter(str(exc), param_hint="--co") from None
    if res is not None and not res > 0:
        raise click.BadParameter(f"must be > 0, got {res}", param_hint="--res")
    glob_form = model_pattern is not None or rpc_pattern is not None
    if glob_form:
        if dem is None:
            raise click.UsageError("the glob form needs --dem (a path or a pattern)")
        jobs = glob_jobs(jobs_arg, out_dir, model_pattern, rpc_pattern, dem, geoid,
                         out_pattern, defaults)
    else:
        if dem or geoid:
            raise click.UsageError("--dem and --geoid go with the glob form "
                                   "(--model-pattern / --rpc-pattern); a manifest names them "
                                   "per row")
        if not os.path.isfile(jobs_arg):
            raise click.UsageError(f"{jobs_arg!r} is not a manifest file; for a glob of images "
                                   "give --model-pattern or --rpc-pattern")
        jobs = read_manifest(jobs_arg, out_dir, defaults)
    if dry_run:
        for j in jobs:
            done = "  (complete)" if resume and check_complete(j)[0] else ""
            click.echo(f"{j.id}: {j.image} -> {j.out}{done}")
        return
    echo = (lambda s: None) if quiet else (lambda s: click.echo(s, err=True))
    rp = report_path or str(Path(out_dir) / "batch-report.json")
    rep = run_batch(jobs, report_path=rp, resume=resume, workers=workers, scheduler=scheduler,
                    retries=retries, progress=not quiet and sys.stderr.isatty(), echo=echo,
                    pocl_threads=pocl_threads, split_mpx=split_mpx, chunk_mpx=chunk_mpx)
    t = rep["totals"]
    if not quiet:
        click.echo(f"{t['jobs']} jobs: {t['ok']} ok, {t['failed']} failed, {t['skipped']} "
                   f"skipped; {t['wall_seconds']:.2f} s, {_fmt(t['mpx_per_s'], '.2f')} Mpx/s, "
                   f"{_fmt(t['scenes_per_hour'], '.0f')} scenes/hour; report {rp}")
    if t["failed"]:
        failed = [r for r in rep["jobs"] if r["status"] == "failed"]
        lines = "\n  ".join(f"{r['id']} ({r['where']}): {r['error']}" for r in failed[:20])
        raise click.ClickException(f"{len(failed)} of {t['jobs']} jobs failed:\n  {lines}")
