"""numpy's BLAS on one thread while the OpenCL kernels run on the same CPU cores.

OpenBLAS keeps its worker threads spinning for a while after each call: interleaved with PoCL's
worker threads they take cores from the kernels. The pipeline's BLAS calls are small (an RPC's
20-term products per tile, the simulator's texture tiles), where one thread is also the fastest.
Measured (2-core AMD EPYC, PoCL 3.0): the 54 Mpx RPC ortho job 2.24 -> 2.16 CPU-s; the
simulator's 2000^2 render 6.3 -> 2.6 s. Done with threadpoolctl, which finds the BLAS that
numpy loaded, whatever its build.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """numpy's BLAS (and OpenMP pools, if any) limited to one thread inside the block; the
    previous limits back after it."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
