"""One BLAS thread for the planner: the same inputs give the same plan in every process.

CasADi's IPOPT factorises with MUMPS on CasADi's own OpenBLAS (``libcasadi-tp-openblas``,
loaded with the IPOPT plugin), which threads its larger kernels over the machine's cores. The
threads' summation order changes the rounding, and on the 3D hopper's KKT systems that is
enough to move IPOPT to another local optimum: measured 2026-12-18, the default soft hop took
442 iterations (cost 11.24) in a plain process with 2 BLAS threads and 701 iterations (cost
8.22) in a Ray worker, which sets ``OMP_NUM_THREADS=1``, so ``trajopt solve`` and ``validate
study`` made different plans of the same task. :func:`pin_blas_threads` sets CasADi's OpenBLAS
to one thread at run time (the environment variables are read only when the library loads).
numpy's own BLAS is a different library and is left alone.
"""
from __future__ import annotations

import ctypes
import glob
import os
import re
from functools import lru_cache

#: BLAS threads of the planner's linear algebra
PLANNER_BLAS_THREADS = 1


#: the file name IPOPT's and MUMPS's libraries ask for (their DT_NEEDED, the library's soname)
_SONAME = re.compile(r"^libcasadi-tp-openblas\.so\.\d+$")


@lru_cache(maxsize=1)
def _casadi_openblas():
    """The copy of CasADi's OpenBLAS that IPOPT and MUMPS call.

    The wheel ships the library three times as plain files (``.so``, ``.so.0``, ``.so.0.3``;
    pip keeps no symlinks), and the dynamic loader maps each path as its own library, with its
    own thread pool. ``libipopt`` and ``libcoinmumps`` need ``libcasadi-tp-openblas.so.0``:
    that file, opened here by its path, is the copy they use whether they were loaded before
    (the same file) or are loaded later (the same soname). Opening ``.so`` instead, as this
    function did until 2026-12-25, pinned a copy nothing used whenever IPOPT had been loaded
    first (``assets.provenance.ipopt_version``, called by every benchmark before its first
    solve): MUMPS then ran two BLAS threads, the idle one spinning in ``sched_yield``."""
    import casadi

    paths = sorted(glob.glob(os.path.join(os.path.dirname(casadi.__file__), "libcasadi-tp-openblas.so*")))
    paths.sort(key=lambda path: not _SONAME.match(os.path.basename(path)))  # the soname's file first
    return ctypes.CDLL(paths[0]) if paths else None


def mapped_casadi_openblas() -> list[str]:
    """The paths of every copy of CasADi's OpenBLAS mapped into this process (Linux; else [])."""
    try:
        with open("/proc/self/maps") as maps:
            found = {line.split()[-1] for line in maps if "libcasadi-tp-openblas" in line}
    except OSError:
        return []
    return sorted(found)


def pin_blas_threads(n: int = PLANNER_BLAS_THREADS) -> int | None:
    """Set CasADi's OpenBLAS to ``n`` threads; returns the count now in effect (None where
    CasADi ships no OpenBLAS of its own, e.g. another platform's wheel)."""
    lib = _casadi_openblas()
    if lib is None or not hasattr(lib, "openblas_set_num_threads"):
        return None
    lib.openblas_set_num_threads(int(n))
    return int(lib.openblas_get_num_threads())
