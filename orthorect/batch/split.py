"""One large scene as tile tasks on a Dask cluster, and the one writer in the batch process that
assembles their blocks into the file one ``ortho`` writes (see docs/batch.md)."""

from __future__ import annotations

import hashlib
import json
import os
import threading
import time
import uuid

from .._warnings import quiet_warnings
from ..ortho import DEVICE_LOCK, PreparedScene, forget_prepared, prepared, write_output
from .results import error_text, mark_ok, new_result
from .run import job_model, job_options, job_scene
from .sidecar import INPUT_KEYS, prepare_output, write_sidecar


def job_key(job: dict) -> str:
    """A short name of the job's output, for the keys of its Dask tasks."""
    return hashlib.sha1(job["out"].encode()).hexdigest()[:10]


def _scene_key(job: dict) -> str:
    """A prepared scene's identity in a worker: inputs (with their size and mtime) + options."""
    ids = {}
    for k in INPUT_KEYS:
        v = job[k]
        if v is not None and v != "@image" and os.path.exists(v):
            st = os.stat(v)
            v = [v, st.st_size, st.st_mtime_ns]
        ids[k] = v
    return json.dumps({"inputs": ids, "options": job["options"]}, sort_keys=True, default=str)


def _prepared(job: dict) -> PreparedScene:
    def build() -> PreparedScene:
        model, info = job_scene(job)  # the image read once
        return PreparedScene(job["image"], model, job["dem"], job_options(job), job["geoid"],
                             info=info)

    return prepared(_scene_key(job), build)


def plan_task(job: dict):
    """Worker task: prepare the scene (kept for its tile tasks) and return its output plan."""
    quiet_warnings()
    with DEVICE_LOCK:
        return _prepared(job).plan


def tiles_task(job: dict, tiles: list, index: int = 0) -> list:
    """Worker task: ``(tile, block, TileReport)`` of each of ``tiles`` (run ``index`` of the
    plan's tiles), computed exactly as ``ortho`` computes them."""
    quiet_warnings()
    with DEVICE_LOCK:
        return list(_prepared(job).compute(tiles))


def forget_task(job: dict) -> bool:
    """Worker-side clean-up after a split scene: drop its prepared scene (DEM, device buffers)."""
    return forget_prepared(_scene_key(job))


class Stopped(Exception):
    """The batch is being interrupted: a split job stops where it is."""


def _first_plan(client, job: dict, priority: int, run_id: str, plans: list):
    """The plan task on every worker at once (up to 16; measured 2 s of set-up per worker on a
    10k scene: doing it everywhere at once keeps it off the critical path), its futures added
    to ``plans``: the first success gives the plan, the others warm their cache."""
    from distributed import as_completed

    addrs = list(client.nthreads())[:16] or [None]
    plans.extend(client.submit(plan_task, job, retries=0, pure=False, priority=priority + 1,
                               workers=[a] if a else None, allow_other_workers=True,
                               key=f"plan-{i}-{run_id}")
                 for i, a in enumerate(addrs))
    errors = []
    for f in as_completed(plans):
        if f.status == "finished":
            return f.result()
        errors.append(f)
    return errors[0].result()  # every worker failed the plan: its error is the job's (raises)


def run_split_job(client, job: dict, chunk_px: float = 4e6, progress=None, priority: int = 0,
                  stop: threading.Event | None = None) -> dict:
    """One scene as tile tasks on a Dask cluster, assembled by this process: the plan on every
    worker at once (the first success gives it, the others warm their cache), then runs of
    ``chunk_px`` output pixels as tasks, written here in the plan's order by
    :func:`~orthorect.ortho.write_output` as they arrive, so one process writes the file and it
    has the bytes one ``ortho`` writes. A task whose worker died is rerun by Dask (its
    allowed-failures); a task's own error is the job's error (not retried: it would fail
    again). ``stop`` set: the job ends as failed at the next task boundary."""
    t0 = time.perf_counter()
    res = new_result(job)
    futs: list = []
    plans: list = []
    run_id = f"{job_key(job)}-{uuid.uuid4().hex[:8]}"  # keys unique per run on a shared scheduler

    def check_stop() -> None:
        if stop is not None and stop.is_set():
            raise Stopped("interrupted")

    try:
        fp = prepare_output(job)
        check_stop()
        plan = _first_plan(client, job, priority, run_id, plans)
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

        rep = write_output(plan, job["out"], job_options(job), blocks(), t0)
        if job["options"].get("stac"):  # the Item beside the output (stac.py)
            from ..stac import write_job_item

            rep["stac"] = write_job_item(job, rep, job_model(job))
        write_sidecar(job, rep, fp)
        mark_ok(res, rep)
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
