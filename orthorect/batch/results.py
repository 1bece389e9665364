"""A job's result: the row of the batch report (status, error, seconds, Mpx/s, size, grid
error, where it ran)."""

from __future__ import annotations

import os

from .job import Job

_REPORT_KEYS = ("seconds", "mpx_per_s", "width", "height", "grid_error_max_px",
                "grid_error_rms_px", "crs", "bounds")


def new_result(job: dict) -> dict:
    """A job's result before it ran: failed, no error yet, run by this process."""
    return {"id": job["id"], "where": job["where"], "image": job["image"], "out": job["out"],
            "status": "failed", "error": None, "seconds": None, "mpx_per_s": None,
            "width": None, "height": None, "grid_error_max_px": None, "grid_error_rms_px": None,
            "pid": os.getpid(), "host": os.uname().nodename, "tile_tasks": None}


def mark_ok(res: dict, rep: dict) -> None:
    """The job wrote its output (``rep``: the report of ``orthorectify`` / ``write_output``)."""
    res.update(status="ok", **{k: rep[k] for k in _REPORT_KEYS})


def skipped_result(job: Job, doc: dict) -> dict:
    """A job ``--resume`` skips, with the figures of its sidecar ``doc``."""
    r = doc.get("report", {})
    return {"id": job.id, "where": job.where, "image": job.image, "out": job.out,
            "status": "skipped", "error": None, **{k: r.get(k) for k in _REPORT_KEYS}}


def interrupted_result(job: Job) -> dict:
    """A job that had not finished when the batch was interrupted (Ctrl-C, SIGTERM): its
    output was not written (the run removed its temporaries); rerun with ``--resume``."""
    return {"id": job.id, "where": job.where, "image": job.image, "out": job.out,
            "status": "interrupted", "error": "the batch was interrupted before this job "
            "finished; nothing of it was written (rerun with --resume)",
            **{k: None for k in _REPORT_KEYS}}


def lost_result(job: dict, exc: BaseException | None) -> dict:
    """A job whose task's workers all died."""
    res = new_result(job)
    res.update(pid=None, host=None,
               error=f"{type(exc).__name__}: {exc} (its workers died; Dask's allowed-failures "
                     "exhausted)")
    return res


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
