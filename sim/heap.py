"""The process's heap policy: keep freed memory for the next frame instead of handing it back to the kernel.

Every camera frame allocates and frees the same few megabytes of arrays (the detector's feature planes and
masks, OpenCV's outputs).  glibc's malloc, by default, serves blocks above its mmap threshold with fresh
mappings and trims the top of the heap once more than the trim threshold lies free there, so each frame's
arrays come back as new pages, and every first touch of a page is a page fault.  On this project's 2-core VM a
fault costs 1-2 us: a full-frame detection took 500-700 of them per 640x480 photograph (0.5-1 ms of its 7-9
ms), a lockstep comparison of two processes (one with the policy below) gave a paired time ratio of 0.94 and
1 fault per frame instead of 557 (``bench/bench_detector.py`` prints its figures with the policy on).

The entry points set it (``autoland``, the sweep workers, the benchmarks), not the library: it is a property of
the process.  A script that calls :func:`vision.detect_markers` in a loop can call :func:`retain_freed_memory`
once, or set ``MALLOC_MMAP_THRESHOLD_`` and ``MALLOC_TRIM_THRESHOLD_`` in its environment (the same settings).
"""
from __future__ import annotations

import ctypes

# glibc <malloc.h>
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3

MMAP_THRESHOLD_BYTES = 32 << 20   # blocks below this come from the heap: glibc's largest allowed value on 64-bit
                                  # (HEAP_MAX_SIZE / 2); a 1280x960 RGB float32 frame is 14.7 MB
TRIM_THRESHOLD_BYTES = 256 << 20  # free memory at the heap's top is returned only above this (range: >= the mmap
                                  # threshold; the process keeps at most this much it does not use)


def retain_freed_memory(*, mmap_threshold_bytes: int = MMAP_THRESHOLD_BYTES,
                        trim_threshold_bytes: int = TRIM_THRESHOLD_BYTES) -> bool:
    """Set glibc malloc's mmap and trim thresholds (``mallopt``) for this process; True where both were set,
    False where the C library has no ``mallopt`` (not glibc: nothing changes) or refused a value.

    Setting either threshold turns off glibc's own adjustment of them (which raises the mmap threshold to the
    largest block freed so far); the fixed values here are above any per-frame array of this project.
    """
    if not 0 < mmap_threshold_bytes <= trim_threshold_bytes:
        raise ValueError(f"retain_freed_memory: need 0 < mmap_threshold_bytes ({mmap_threshold_bytes}) <= "
                         f"trim_threshold_bytes ({trim_threshold_bytes}); pass a larger trim threshold")
    try:
        mallopt = ctypes.CDLL(None).mallopt      # the process's own C library
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return (mallopt(M_MMAP_THRESHOLD, mmap_threshold_bytes) == 1
            and mallopt(M_TRIM_THRESHOLD, trim_threshold_bytes) == 1)


def policy_line(retained: bool) -> str:
    """One line for a benchmark's header: which heap policy its timings ran under."""
    return ("heap: freed memory kept for reuse (sim.heap.retain_freed_memory)" if retained
            else "heap: the C library's default policy (sim.heap.retain_freed_memory: not available here)")
