"""Environment variables that size the BLAS and OpenMP thread pools (no imports: read before numpy)."""

from __future__ import annotations

#: set to "1" for every run (its numbers must not depend on a pool's size), and by the console
#: script before numpy is imported: OpenBLAS reads them when it loads, and a pool of more than one
#: thread is re-created in every forked run, where its idle workers spin (measured: a short
#: isolated run took about 2.5 times as long)
ONE_THREAD_ENV: tuple[str, ...] = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS",
                                   "BLIS_NUM_THREADS")
