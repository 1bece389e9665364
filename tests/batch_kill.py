"""Test hooks of tests/test_batch.py: kill a batch process in the middle of a scene, once;
make the test's order of events certain instead of a matter of timing.

``ORTHORECT_TEST_KILL_ONCE=MARKER:OUTNAME`` makes the job writing OUTNAME SIGKILL its own
process at its first tile (a split scene: at its second tile task) unless the file MARKER
exists, which it writes first ("killed pid PID at ...").

``ORTHORECT_TEST_BARRIER=DIR:N``: a whole job first writes ``DIR/PID`` then waits (up to 60 s)
until jobs have started in N processes, so N workers certainly take jobs.

``ORTHORECT_TEST_PAUSE=FILE``: the first split scene's second tile task writes FILE (the
scene's output) and waits, up to 60 s, until ``FILE.go`` exists: the test interrupts the batch
at a known point.

Installed by wrapping two functions of :mod:`orthorect.batch` in the process that runs them:

- in Dask workers, as a preload (``distributed.worker.preload: [this file]``), whose
  :func:`dask_setup` runs in each worker as it starts (the tasks name the functions by module
  and name, so the workers run the wrapped ones);
- in an in-process batch, by running this file: ``python batch_kill.py batch ARGS...``.
"""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

ENV = "ORTHORECT_TEST_KILL_ONCE"
BARRIER_ENV = "ORTHORECT_TEST_BARRIER"
PAUSE_ENV = "ORTHORECT_TEST_PAUSE"
WAIT_S = 60.0


def _marker(out: str) -> str | None:
    """The marker when the job writing ``out`` is to be killed, else None."""
    marker, _, name = os.environ.get(ENV, "").rpartition(":")
    if marker and Path(out).name == name and not os.path.exists(marker):
        return marker
    return None


def _kill(marker: str, where: str) -> None:
    Path(marker).write_text(f"killed pid {os.getpid()} at {where}\n")
    os.kill(os.getpid(), signal.SIGKILL)


def _wait_for(done, what: str) -> None:
    import time

    t0 = time.monotonic()
    while not done():
        if time.monotonic() - t0 > WAIT_S:
            raise RuntimeError(f"test hook: {what} did not happen within {WAIT_S:.0f} s")
        time.sleep(0.02)


def _barrier() -> None:
    spec = os.environ.get(BARRIER_ENV)
    if not spec:
        return
    folder, _, n = spec.rpartition(":")
    Path(folder, str(os.getpid())).write_text("started\n")
    _wait_for(lambda: len(list(Path(folder).iterdir())) >= int(n), f"jobs in {n} processes")


def _pause(out: str) -> None:
    flag = os.environ.get(PAUSE_ENV)
    if not flag:
        return
    try:
        open(flag + ".claim", "x").close()  # the first scene to get here only
    except FileExistsError:
        return
    Path(flag + ".tmp").write_text(f"{out}\n")
    os.replace(flag + ".tmp", flag)  # whole when it appears
    _wait_for(lambda: os.path.exists(flag + ".go"), "the test's go-ahead")


def install() -> None:
    """Wrap ``orthorectify`` as whole jobs call it and the tile task of split scenes."""
    from orthorect.batch import run, split

    orthorectify, tiles_task = run.orthorectify, split.tiles_task

    def killing_orthorectify(image, model, dem, out, opts=None, geoid=None, progress=None,
                             **kw):
        _barrier()
        marker = _marker(str(out))
        if marker is not None:
            def progress(done: int, total: int) -> None:
                _kill(marker, f"tile {done}/{total}")

        return orthorectify(image, model, dem, out, opts, geoid=geoid, progress=progress, **kw)

    def killing_tiles_task(job: dict, tiles: list, index: int = 0) -> list:
        marker = _marker(job["out"])
        if marker is not None and index == 1:
            _kill(marker, f"tile task {index}")
        if index == 1:
            _pause(job["out"])
        return tiles_task(job, tiles, index)

    run.orthorectify = killing_orthorectify
    split.tiles_task = killing_tiles_task


def dask_setup(worker) -> None:  # Dask's preload entry point
    install()


if __name__ == "__main__":
    install()
    from orthorect.cli import main

    main(sys.argv[1:], prog_name="orthorect")
