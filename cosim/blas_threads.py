"""One BLAS thread for the project's processes (the matrices are tiny).

OpenBLAS's worker threads spin after each call: in a single run they take a second core for
nothing, and in a pool of one process per core they take the cores from the other runs.
:data:`BLAS_THREAD_VARS` are the environment variables the BLAS / OpenMP runtimes read when
they load (what the sweep's worker processes inherit); :func:`one_blas_thread` limits the
runtimes already loaded in this process (what a ``cosim`` command runs in).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

__all__ = ["BLAS_THREAD_VARS", "one_blas_thread"]

#: thread counts of the BLAS / OpenMP runtimes numpy and scipy load
BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextlib.contextmanager
def one_blas_thread() -> Iterator[None]:
    """One BLAS thread while the block runs, unless the user chose a count in the environment.

    ``threadpoolctl`` can only limit libraries that are loaded, and numpy and scipy each bring
    their own OpenBLAS: both are loaded here first, so the limit does not depend on what the
    caller happened to import before.
    """
    if any(v in os.environ for v in BLAS_THREAD_VARS):
        yield
        return
    import numpy  # noqa: F401  (loads numpy's OpenBLAS)
    import scipy.linalg  # noqa: F401  (loads scipy's)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield
