"""One whole job: the scene orthorectified by ``orthorectify``, in this process or as a task on
a Dask worker; its errors are its result (see docs/batch.md)."""

from __future__ import annotations

import time

from .._warnings import quiet_warnings
from ..io.image import read_image_info
from ..open_model import model_for_image, open_model
from ..ortho import OrthoOptions, orthorectify
from .progress import worker_progress
from .results import error_text, mark_ok, new_result
from .sidecar import prepare_output, write_sidecar


def job_scene(job: dict):
    """``(model, info)``: the job's :class:`~orthorect.geomodel.GeoModel` (its scene model or
    RPC) for the image's pixels (a crop's offset applied as ``ortho`` applies it), and the
    image's :class:`~orthorect.io.image.ImageInfo`, read once for the whole job."""
    model = open_model(model=job["model"], rpc=job["rpc"], image=job["image"])
    info = read_image_info(job["image"])
    return model_for_image(model, job["image"], from_image=job["rpc"] == "@image",
                           info=info), info


def job_model(job: dict):
    """The job's model for the image's pixels (:func:`job_scene`)."""
    return job_scene(job)[0]


def job_options(job: dict) -> OrthoOptions:
    return OrthoOptions.from_mapping(job["options"])


def run_job(job: dict, progress=None) -> dict:
    """Run one job; never raises for the job's own errors (they go into the result).

    ``progress``: a tile callback ``(done, total)``; on a Dask worker, default: tile events
    for the batch process (:func:`~.progress.worker_progress`)."""
    t0 = time.perf_counter()
    res = new_result(job)
    quiet_warnings()
    try:
        fp = prepare_output(job)
        model, info = job_scene(job)  # the image read once: crop, bands, STAC datetime
        rep = orthorectify(job["image"], model, job["dem"], job["out"],
                           job_options(job), geoid=job["geoid"],
                           progress=progress or worker_progress(job["id"]), info=info)
        if job["options"].get("stac"):  # batch --stac / a stac column: the Item beside
            from ..stac import write_job_item

            rep["stac"] = write_job_item(job, rep, model, info.tags)
        write_sidecar(job, rep, fp)
        mark_ok(res, rep)
    except Exception as exc:  # noqa: BLE001 - a job's failure is its result
        res["error"] = error_text(exc)
    res["wall_seconds"] = time.perf_counter() - t0
    return res
