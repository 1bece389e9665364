"""A job's output record: the inputs' fingerprint, the sidecar ``OUT.batch.json`` written once
the output is complete, and ``--resume``'s check of both (see docs/batch.md)."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from ..io.outputs import remove_stale_parts
from .job import Job

SIDECAR_SUFFIX = ".batch.json"
SIDECAR_FORMAT = "orthorect-batch-job/1"
HASH_FULL_MAX = 8 << 20  # files up to this size are hashed whole, larger ones head + tail
HASH_PART = 1 << 20
INPUT_KEYS = ("image", "model", "rpc", "dem", "geoid")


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
           **{k: _file_id(job[k]) for k in INPUT_KEYS}}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def sidecar_path(out: str | os.PathLike) -> Path:
    out = Path(out)
    return out.with_name(out.name + SIDECAR_SUFFIX)


def sha256_file(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(8 << 20):
            h.update(chunk)
    return h.hexdigest()


def prepare_output(job: dict) -> str:
    """Before a job writes: no sidecar (not complete until it says so), no stale parts; the
    inputs' fingerprint."""
    out = Path(job["out"])
    out.parent.mkdir(parents=True, exist_ok=True)
    side = sidecar_path(out)
    if side.exists():
        side.unlink()
    remove_stale_parts(out, only_dead=False)  # a job owns its output, on any machine
    return fingerprint(job)


def _shape(ds) -> list[int]:
    return [ds.count, ds.height, ds.width]


def write_sidecar(job: dict, rep: dict, fp: str) -> None:
    """The output is written: record it in the sidecar (size, mtime, shape, SHA-256)."""
    import rasterio

    from ..io.outputs import write_json

    out = Path(job["out"])
    st = out.stat()
    with rasterio.open(out) as ds:
        shape = _shape(ds)
    summary = {k: v for k, v in rep.items() if k != "tile_reports"}
    doc = {"format": SIDECAR_FORMAT, "fingerprint": fp, "job": job,
           "output": {"size": st.st_size, "mtime_ns": st.st_mtime_ns, "shape": shape,
                      "sha256": sha256_file(out)},
           "report": summary}
    write_json(sidecar_path(out), doc, default=str)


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
            shape = _shape(ds)
            ds.read(1, window=((ds.height - 1, ds.height), (0, ds.width)))  # last row decodes
    except Exception as exc:  # noqa: BLE001
        return False, f"output does not open: {exc}", None
    if shape != rec.get("shape"):
        return False, f"output shape {shape} differs from the record {rec.get('shape')}", None
    if rec.get("sha256") != sha256_file(out):
        return False, "output content differs from the record (SHA-256)", None
    if (j.get("options") or {}).get("stac"):
        why = _stac_missing(out)
        if why:
            return False, why, None
    return True, "complete", doc


def _stac_missing(out: Path) -> str | None:
    """Why the STAC Item a job asked for (``stac``) is not beside its output, or None: it
    exists, is a JSON Feature and its data asset names the output."""
    from ..stac import stac_path

    path = stac_path(out)
    try:
        item = json.loads(path.read_text(encoding="utf-8"))
        href = item["assets"]["data"]["href"]
    except OSError:
        return f"no STAC Item {path.name} (the job asks for one)"
    except (ValueError, KeyError, TypeError):
        return f"STAC Item {path.name} is not an Item of the output"
    if item.get("type") != "Feature" or (path.parent / href).resolve() != out.resolve():
        return f"STAC Item {path.name} is not an Item of the output"
    return None
