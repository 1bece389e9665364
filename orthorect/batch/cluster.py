"""Jobs on Dask: a LocalCluster of our own or an existing scheduler; whole jobs as one task
each, large scenes as tile tasks (:mod:`.split`), tile progress from the workers' event log
(see docs/batch.md)."""

from __future__ import annotations

import click

from .progress import TILE_TOPIC, Progress, job_progress
from .results import lost_result
from .run import run_job
from .split import job_key, run_split_job

PREPARED_SPLIT_JOBS = 4  # split scenes written at once (= the workers' scene cache)


class ClusterError(click.ClickException):
    """The cluster cannot be used (scheduler unreachable, LocalCluster did not start): nothing
    ran (exit 2)."""

    exit_code = 2


def worker_env(n_workers: int, pocl_threads: int | None) -> dict:
    """The environment of our LocalCluster's workers (one BLAS thread; ``pocl_threads``)."""
    env = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    if pocl_threads:
        # the same variables as engine.device.set_threads (--threads in this process)
        env.update(POCL_MAX_PTHREAD_COUNT=str(pocl_threads),
                   POCL_CPU_MAX_CU_NUM=str(pocl_threads))
    return env


def _source_px(path: str) -> float:
    """Pixels of a job's source image (0 when it does not open: the job reports why)."""
    try:
        import rasterio

        with rasterio.open(path) as ds:
            return float(ds.width) * ds.height
    except Exception:  # noqa: BLE001
        return 0.0


def connect(workers: int | None, scheduler: str | None, retries: int,
            pocl_threads: int | None):
    """``(client, cluster)``: a client of ``scheduler`` (cluster None) or of a new LocalCluster
    of ``workers`` processes, 1 thread each."""
    import logging

    from distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise ClusterError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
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
                               env=worker_env(workers, pocl_threads))
    return Client(cluster), cluster


def _announce(client, echo) -> None:
    """The dashboard's address, and a note on workers of more than one thread."""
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


def _run(client, dicts: list[dict], progress: Progress, split_mpx: float, chunk_mpx: float,
         results: list) -> None:
    """Every job on ``client``, its result into ``results`` as it comes."""
    import concurrent.futures as cf
    import threading
    import uuid

    from distributed import as_completed

    sizes = [_source_px(j["image"]) for j in dicts]
    split = [i for i in range(len(dicts)) if sizes[i] and sizes[i] >= split_mpx * 1e6]
    whole = [i for i in range(len(dicts)) if i not in split]
    # largest first (Dask runs higher priorities first): the last to start are the short
    # ones; the tile runs of a split scene in their order, so that its writer keeps up
    futs = {}
    for i in whole:
        j = dicts[i]
        f = client.submit(run_job, j, key=f"ortho-{i}-{job_key(j)}-{uuid.uuid4().hex[:8]}",
                          retries=0, pure=False, priority=int(sizes[i]))
        futs[f] = i
    stop = threading.Event()
    writers = cf.ThreadPoolExecutor(max(1, min(PREPARED_SPLIT_JOBS, len(split))))
    try:
        threads = {
            writers.submit(run_split_job, client, dicts[i], chunk_mpx * 1e6,
                           job_progress(dicts[i]["id"], progress.tile),
                           int(sizes[i]) << 8, stop): i
            for i in split}
        for f in as_completed(list(futs)):
            i = futs[f]
            if f.status == "finished":
                results[i] = f.result()
            else:
                results[i] = lost_result(dicts[i], f.exception())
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


def run_on_cluster(dicts: list[dict], workers: int | None = None,
                   scheduler: str | None = None, retries: int = 2,
                   progress: Progress | None = None, echo=None,
                   pocl_threads: int | None = None, split_mpx: float = 64.0,
                   chunk_mpx: float = 4.0, results: list | None = None) -> list[dict]:
    """The jobs (as dicts) on a LocalCluster of ``workers`` processes or on the scheduler at
    ``scheduler``; results in job order, put into ``results`` as they come."""
    echo = echo or (lambda s: None)
    progress = progress or Progress(len(dicts))
    results = [None] * len(dicts) if results is None else results
    client, cluster = connect(workers, scheduler, retries, pocl_threads)
    try:
        _announce(client, echo)
        # tile progress of whole jobs running on the workers (split jobs report it here)
        client.subscribe_topic(TILE_TOPIC, lambda event: progress.tile(
            event[1]["job"], event[1]["done"], event[1]["total"]))
        _run(client, dicts, progress, split_mpx, chunk_mpx, results)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return results  # type: ignore[return-value]
