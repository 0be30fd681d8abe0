"""Keep freed heap memory in the process during solves: MUMPS allocates and frees its
factorisation workspace at every factorisation (two to three per IPOPT iteration), and with
glibc's default thresholds each of those large blocks is mapped and unmapped again, so every
factorisation page-faults its workspace in anew. Measured 2026-12-18 on the 3D hop (soft,
Hermite-Simpson, 249 iterations): 1.13 M minor page faults and 1.7 s of system time per solve
with the defaults, 0.16 M and 0.4 s with the thresholds below; solve 17.3 / 18.2 s → 16.3 /
16.8 s (two runs each, alternating), the same plan, 12 MB more resident memory.

Process-wide, like :func:`trajopt.blas.pin_blas_threads`; a no-op where the C library is not
glibc.
"""
from __future__ import annotations

import ctypes
import ctypes.util
from functools import lru_cache

#: glibc's mallopt parameters (malloc.h)
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3
#: blocks below this are served from the heap, not mmap (glibc's maximum on 64-bit: 32 MiB)
MMAP_THRESHOLD_BYTES = 32 << 20
#: free memory at the heap's top is returned to the system only above this
TRIM_THRESHOLD_BYTES = 1 << 30
#: extra heap requested from the system whenever the heap grows
TOP_PAD_BYTES = 64 << 20


@lru_cache(maxsize=1)
def keep_heap_memory() -> bool:
    """Set glibc's malloc thresholds once per process; True where they took effect."""
    name = ctypes.util.find_library("c")
    try:
        mallopt = ctypes.CDLL(name).mallopt
    except (OSError, AttributeError, TypeError):
        return False
    return all(mallopt(param, value) == 1 for param, value in (
        (_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES), (_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES),
        (_M_TOP_PAD, TOP_PAD_BYTES)))
