"""sim.heap: with the policy set, a frame's worth of arrays allocated and freed again costs no new page faults."""
from __future__ import annotations

import ctypes
import subprocess
import sys

import pytest

from sim.heap import retain_freed_memory

# In a fresh interpreter: eight 1 MiB arrays written and freed, 20 times (a frame's feature planes and masks);
# prints the minor page faults of the last 19 rounds.
_FRAMES = """
import resource, sys
import numpy as np
if sys.argv[1] == "retain":
    from sim.heap import retain_freed_memory
    assert retain_freed_memory()
def frame():
    arrays = [np.ones(1 << 20, np.uint8) for _ in range(8)]
    return sum(int(a[::4096].sum()) for a in arrays)
frame()
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(19):
    frame()
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
"""


def _faults(mode: str) -> int:
    out = subprocess.run([sys.executable, "-c", _FRAMES, mode], capture_output=True, text=True, check=True)
    return int(out.stdout.strip())


def _has_mallopt() -> bool:
    try:
        ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    return True


@pytest.mark.skipif(not _has_mallopt(), reason="the C library has no mallopt (not glibc)")
def test_retained_heap_reuses_a_frames_pages():
    default, retained = _faults("default"), _faults("retain")
    # 19 rounds x 8 MiB = 38912 pages if every round faulted its arrays in again; glibc's default trims them
    assert default > 19 * 8 * 256 // 2
    assert retained < 100


def test_thresholds_out_of_order_are_refused():
    with pytest.raises(ValueError, match="larger trim threshold"):
        retain_freed_memory(mmap_threshold_bytes=64 << 20, trim_threshold_bytes=1 << 20)
