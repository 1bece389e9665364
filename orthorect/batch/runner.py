"""Running a batch: ``--resume``'s skips, the jobs in-process or on a cluster, the report (see
docs/batch.md)."""

from __future__ import annotations

import os
import time

from .cluster import run_on_cluster
from .job import Job
from .progress import Line, Progress, job_progress
from .report import REPORT_FORMAT, summarise, write_report
from .results import interrupted_result, skipped_result
from .run import run_job
from .sidecar import check_complete


def run_jobs(jobs: list[Job], workers: int | None = None, scheduler: str | None = None,
             retries: int = 2, progress: Progress | None = None, echo=None,
             pocl_threads: int | None = None, split_mpx: float = 64.0,
             chunk_mpx: float = 4.0, results: list | None = None) -> list[dict]:
    """Run ``jobs`` in-process (neither given), on a LocalCluster of ``workers`` processes or
    on the scheduler at ``scheduler``; results in job order, also put into ``results`` (a
    list of ``len(jobs)``) as each job ends, so that an interrupted run keeps what finished.

    On a cluster, a job whose source image has at least ``split_mpx`` Mpx is split into tile
    tasks of about ``chunk_mpx`` output Mpx each (:func:`~.split.run_split_job`), so that one
    large scene also spreads over the workers; smaller jobs are one task each.
    """
    progress = progress or Progress(len(jobs))
    dicts = [j.as_dict() for j in jobs]
    results = [None] * len(jobs) if results is None else results
    if workers or scheduler:
        return run_on_cluster(dicts, workers=workers, scheduler=scheduler, retries=retries,
                              progress=progress, echo=echo, pocl_threads=pocl_threads,
                              split_mpx=split_mpx, chunk_mpx=chunk_mpx, results=results)
    for i, j in enumerate(dicts):
        results[i] = run_job(j, progress=job_progress(j["id"], progress.tile))
        progress.job(results[i]["status"] == "ok")
    return results


def run_batch(jobs: list[Job], report_path: str | os.PathLike | None = None,
              resume: bool = False, workers: int | None = None, scheduler: str | None = None,
              retries: int = 2, progress: Line | None = None, echo=None,
              pocl_threads: int | None = None, split_mpx: float = 64.0,
              chunk_mpx: float = 4.0) -> dict:
    """Run (or resume) ``jobs``; returns the report (and writes it when ``report_path``).

    ``progress``: the line the jobs and tiles are drawn on (None: nothing drawn). Interrupted
    (Ctrl-C, SIGTERM, SIGHUP), the report of the jobs that finished is still written, the
    others ``interrupted``, before the interruption goes on."""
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
    ran: list = [None] * len(todo)
    mode = (f"scheduler {scheduler}" if scheduler else f"LocalCluster, {workers} workers"
            if workers else "in-process")
    try:
        run_jobs([jobs[i] for i in todo], workers=workers, scheduler=scheduler,
                 retries=retries, progress=bar, echo=echo, pocl_threads=pocl_threads,
                 split_mpx=split_mpx, chunk_mpx=chunk_mpx, results=ran)
    except KeyboardInterrupt:
        bar.close()
        report = _report(jobs, todo, ran, results, time.perf_counter() - t0,
                         mode + ", interrupted")
        if report_path:
            write_report(report, report_path)
            if echo is not None:
                t = report["totals"]
                echo(f"interrupted: {t['ok']} jobs finished, {t['interrupted']} not; "
                     f"report {report_path}")
        raise
    bar.close()
    return _finish(_report(jobs, todo, ran, results, time.perf_counter() - t0, mode),
                   report_path)


def _report(jobs: list[Job], todo: list[int], ran: list, results: list, wall: float,
            mode: str) -> dict:
    """The batch report: ``results`` (the skipped ones) with ``ran`` of the jobs ``todo``;
    a job without a result was interrupted."""
    for i, r in zip(todo, ran, strict=True):
        results[i] = r if r is not None else interrupted_result(jobs[i])
    return {"format": REPORT_FORMAT, "totals": summarise(results, wall, mode),
            "jobs": results}


def _finish(report: dict, report_path) -> dict:
    if report_path:
        write_report(report, report_path)
    return report
