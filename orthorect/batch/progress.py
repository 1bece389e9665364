"""Progress of a batch: jobs done / failed and the running job's tiles, drawn on one progress
line (the command passes its own, :class:`orthorect.cli.options.ProgressLine`); the tile events
of jobs running on Dask workers."""

from __future__ import annotations

import threading
import time
from typing import Protocol

TILE_TOPIC = "orthorect-tiles"


class Line(Protocol):
    """What :class:`Progress` draws on (``label [###...] done/total unit{extra}{tail}``)."""

    def update(self, done: int, total: int | None = None, tail: str | None = None,
               extra: str | None = None, force: bool = False) -> None: ...

    def close(self) -> None: ...


class Progress:
    """Jobs done / failed, and the running job's tiles, on ``line`` (None: nothing drawn).

    ``batch [###...] 3/8 jobs, 1 failed  job: tile 2/5``
    """

    def __init__(self, total: int = 0, line: Line | None = None):
        self.total, self.line = total, line
        self.done = self.failed = 0
        self._lock = threading.Lock()  # the writers of split scenes report from threads

    def tile(self, job_id: str, done: int, total: int) -> None:
        with self._lock:
            if self.line is not None:
                self.line.update(self.done, self.total, tail=f"  {job_id}: tile {done}/{total}",
                                 force=done == total)

    def job(self, ok: bool) -> None:
        with self._lock:
            self.done += 1
            self.failed += 0 if ok else 1
            if self.line is not None:
                self.line.update(self.done, self.total, tail="",
                                 extra=f", {self.failed} failed" if self.failed else "",
                                 force=True)

    def close(self) -> None:
        if self.line is not None:
            self.line.close()


def job_progress(job_id: str, publish):
    """A tile callback ``(done, total)`` that forwards to ``publish(job_id, done, total)``."""
    if publish is not None:
        return lambda done, total: publish(job_id, done, total)
    return None


def worker_progress(job_id: str):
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
