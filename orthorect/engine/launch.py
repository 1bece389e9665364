"""Launching a kernel and making its buffers: the one place that talks to pyopencl's queue."""

from __future__ import annotations

import time

import numpy as np

from .device import Engine


def launch(eng: Engine, name: str, n: int, *args, queue=None, wait_for=None):
    """Run a 1-D per-item kernel over ``n`` items (the kernels ignore ids >= n) on ``queue``
    (default: the engine's) after the events ``wait_for``; returns its event.

    On CPU devices work-groups of 128 items let PoCL vectorise across work-items (measured:
    2x the throughput of the implementation's default choice); elsewhere the driver chooses.
    """
    import pyopencl as cl

    queue = queue or eng.queue
    local = None
    if eng.device.type & cl.device_type.CPU:
        local = (128,)
        n = -(-n // 128) * 128
    timings = eng.__dict__.get("timings")
    if timings is None:
        return eng.kernel(name)(queue, (max(n, 1),), local, *args, wait_for=wait_for)
    queue.finish()  # benchmarks: time each kernel alone (engine.timings = {})
    t0 = time.perf_counter()
    ev = eng.kernel(name)(queue, (max(n, 1),), local, *args, wait_for=wait_for)
    queue.finish()
    timings[name] = timings.get(name, 0.0) + time.perf_counter() - t0
    return ev


def const_buffer(eng: Engine, a: np.ndarray, dtype=np.float64):
    """A read-only device copy of ``a`` (as ``dtype``, C order)."""
    import pyopencl as cl

    a = np.ascontiguousarray(a, dtype=dtype)
    return cl.Buffer(eng.context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                     hostbuf=a)


def work_buffer(eng: Engine, nbytes: int):
    """A read-write device buffer of ``nbytes`` (at least 1)."""
    import pyopencl as cl

    return cl.Buffer(eng.context, cl.mem_flags.READ_WRITE, max(int(nbytes), 1))


def read_back(eng: Engine, buf, shape: tuple[int, ...], dtype=np.float64, queue=None,
              wait: bool = True):
    """The content of a device buffer as a host array of ``shape`` (after ``queue``'s work);
    ``wait=False``: at once a :class:`InFlight` whose ``result()`` waits for it (the host
    prepares the next tile meanwhile)."""
    import pyopencl as cl

    out = np.empty(shape, dtype=dtype)
    ev = cl.enqueue_copy(queue or eng.queue, out, buf, is_blocking=wait)
    return out if wait else InFlight(out, ev)


class InFlight:
    """A block on its way back from the device: :meth:`result` waits for its copy and gives
    it."""

    def __init__(self, host: np.ndarray, event):
        self.host, self.event = host, event

    def result(self) -> np.ndarray:
        self.event.wait()
        return self.host

