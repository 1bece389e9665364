"""OpenCL context, device choice and the program cache.

The device is chosen by ``--device`` or ``ORTHORECT_DEVICE``: an index ``P:D`` (platform, device)
or a case-insensitive substring of the platform or device name (``pocl``, ``cpu``, ``nvidia``).
The default is the first device that supports doubles, preferring GPUs. Programs are built once
per context from the ``.cl`` sources of ``orthorect.kernels`` and cached.
"""

from __future__ import annotations

import functools
import os
import threading
from dataclasses import dataclass
from importlib import resources

from ..errors import OrthorectError

KERNEL_FILES = ("common.h", "dem.cl", "ground.cl", "inverse.cl", "grid3d.cl", "ray.cl",
                "resample.cl", "fused.cl", "rpc.cl", "occlusion.cl")
INSTALL_HINT = (
    "No OpenCL platform found. Install PoCL, the portable CPU implementation: "
    "pip install 'pyopencl[pocl]' (or your GPU vendor's OpenCL driver and ocl-icd)."
)


class DeviceError(OrthorectError, RuntimeError):
    pass


@dataclass
class Engine:
    """An OpenCL context, a queue on one device, and the built program."""

    context: object
    queue: object
    device: object
    program: object

    def kernel(self, name: str):
        """The kernel ``name``, retrieved once per engine (retrieval is expensive in pyopencl).

        Kernel objects hold their arguments: use them from one thread at a time.
        """
        cache = self.__dict__.setdefault("_kernels", {})
        if name not in cache:
            import pyopencl as cl

            cache[name] = cl.Kernel(self.program, name)
        return cache[name]

    @property
    def name(self) -> str:
        d = self.device
        return f"{d.platform.name.strip()} / {d.name.strip()}"


def set_threads(n: int | None) -> None:
    """PoCL's CPU threads (``--threads N``): ``POCL_MAX_PTHREAD_COUNT`` (the PoCL 3 of the
    ``pyopencl[pocl]`` wheel honours it: compute units 2 -> 1 measured with N = 1) and
    ``POCL_CPU_MAX_CU_NUM`` (newer PoCL). PoCL reads them once, when the platform first loads:
    call before any device is used in this process (child processes inherit them)."""
    if n is None:
        return
    if n < 1:
        raise DeviceError(f"--threads {n}: must be >= 1")
    os.environ["POCL_MAX_PTHREAD_COUNT"] = str(int(n))
    os.environ["POCL_CPU_MAX_CU_NUM"] = str(int(n))


def kernel_source(name: str) -> str:
    return resources.files("orthorect.kernels").joinpath(name).read_text(encoding="utf-8")


def _all_devices():
    import pyopencl as cl

    try:
        platforms = cl.get_platforms()
    except cl.Error as exc:  # pragma: no cover - depends on the machine
        raise DeviceError(f"{INSTALL_HINT} ({exc})") from None
    out = []
    for pi, p in enumerate(platforms):
        try:
            devs = p.get_devices()
        except cl.Error:  # pragma: no cover
            continue
        for di, d in enumerate(devs):
            out.append((pi, di, p, d))
    if not out:
        raise DeviceError(INSTALL_HINT)
    return out


def list_devices() -> list[str]:
    return [f"{pi}:{di}  {p.name.strip()} / {d.name.strip()}"
            + ("" if d.double_fp_config else "  (no doubles)")
            for pi, di, p, d in _all_devices()]


def choose_device(spec: str | None = None):
    """The OpenCL device named by ``spec`` (or ``ORTHORECT_DEVICE``), or the best default."""
    import pyopencl as cl

    spec = spec or os.environ.get("ORTHORECT_DEVICE") or None
    devs = _all_devices()
    if spec:
        if ":" in spec and all(x.strip().isdigit() for x in spec.split(":", 1)):
            pi, di = (int(x) for x in spec.split(":", 1))
            hit = [x for x in devs if x[0] == pi and x[1] == di]
        else:
            key = spec.lower()
            hit = [x for x in devs if key in x[2].name.lower() or key in x[3].name.lower()
                   or (key == "cpu" and x[3].type & cl.device_type.CPU)
                   or (key == "gpu" and x[3].type & cl.device_type.GPU)]
        if not hit:
            raise DeviceError(f"no OpenCL device matches {spec!r}; devices: "
                              + "; ".join(list_devices()))
        dev = hit[0][3]
    else:
        good = [x for x in devs if x[3].double_fp_config]
        if not good:
            raise DeviceError("no OpenCL device supports double precision; devices: "
                              + "; ".join(list_devices()))
        good.sort(key=lambda x: 0 if x[3].type & cl.device_type.GPU else 1)
        dev = good[0][3]
    if not dev.double_fp_config:
        raise DeviceError(f"OpenCL device {dev.name.strip()!r} has no double precision, which "
                          "the geometry kernels need")
    return dev


def program_source() -> str:
    """All kernel sources in dependency order (common.h textually first)."""
    parts = []
    for name in KERNEL_FILES:
        text = kernel_source(name)
        if name != "common.h":
            text = text.replace('#include "common.h"', "")
        parts.append(f"// ---- {name} ----\n{text}")
    return "\n".join(parts)


def get_engine(spec: str | None = None) -> Engine:
    """The engine for a device spec, built once per process (programs are cached); waits for
    one that :func:`prefetch_engine` is building."""
    key = spec or os.environ.get("ORTHORECT_DEVICE") or None
    with _PREFETCH_LOCK:
        fut = _PREFETCH.get(key)
    if fut is not None:
        return fut.result()  # (its DeviceError, if any, raised here)
    return _engine(key)


_PREFETCH: dict = {}
_PREFETCH_LOCK = threading.Lock()


def prefetch_engine(spec: str | None = None) -> None:
    """Start building the engine of ``spec`` in a thread while the caller reads its inputs (the
    context, the program from PoCL's cache: ~0.08 s of a job's serial start-up); the next
    :func:`get_engine` of that spec waits for it."""
    import concurrent.futures as cf

    key = spec or os.environ.get("ORTHORECT_DEVICE") or None
    with _PREFETCH_LOCK:
        if key in _PREFETCH:
            return
        pool = cf.ThreadPoolExecutor(1, thread_name_prefix="orthorect-engine")
        _PREFETCH[key] = pool.submit(_engine, key)
        pool.shutdown(wait=False)  # the thread ends with its one task


@functools.lru_cache(maxsize=4)
def _engine(spec: str | None) -> Engine:
    import pyopencl as cl

    dev = choose_device(spec)
    ctx = cl.Context([dev])
    queue = cl.CommandQueue(ctx)
    try:
        prg = cl.Program(ctx, program_source()).build(options=["-cl-std=CL1.2"])
    except cl.RuntimeError as exc:
        raise DeviceError(f"building the OpenCL kernels failed on {dev.name.strip()}: {exc}"
                          ) from None
    return Engine(ctx, queue, dev, prg)
