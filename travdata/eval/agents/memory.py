"""Keep freed memory inside the process (glibc's malloc), so CPU learners do not page-fault every step.

A 10-critic update allocates and frees (10, 256, 256) activations, 2.6 MB each, dozens of times per
critic step. glibc's default policy hands such blocks back to the kernel when they are freed at the top
of the heap (trim threshold ~2x the block) and the next step faults every page in again: measured on the
2-core benchmark machine, 31,000 minor faults and ~12 % of the CPU time of one RLPD UTD-20 call. Raising
the mmap and trim thresholds once per process keeps those pages mapped for reuse (the price: the heap stays
at its high-water mark, which for a learner is its steady state anyway).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

M_TRIM_THRESHOLD = -1
"""glibc mallopt parameter: free memory kept at the heap top before it is returned to the kernel."""
M_MMAP_THRESHOLD = -3
"""glibc mallopt parameter: blocks at least this large get their own mapping (and unmap on free)."""
MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
"""Largest value glibc accepts on 64-bit (HEAP_MAX / 2); larger blocks (replay buffers) stay mmapped."""
TRIM_THRESHOLD_BYTES = 512 * 1024 * 1024
"""Free heap kept for reuse; well above one learner step's turnover."""

_done: bool | None = None


def keep_freed_memory() -> bool:
    """Tune glibc's malloc as the module docstring says, once per process; False where it is not glibc."""
    global _done
    if _done is not None:
        return _done
    _done = False
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            libc.gnu_get_libc_version  # noqa: B018  (absent outside glibc: musl has no mallopt thresholds)
        except (OSError, AttributeError):
            return _done
        ok_mmap = libc.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
        ok_trim = libc.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
        _done = bool(ok_mmap and ok_trim)
    return _done


__all__ = ["keep_freed_memory"]
