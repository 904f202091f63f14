"""One set of BLAS kernels on every x86-64 machine, so that a scenario flies bit for bit the same on any of them.

numpy's OpenBLAS picks its matrix kernels by the CPU it finds at load time: SkylakeX kernels on an Intel CPU
with AVX-512, Haswell kernels on an AMD one, and so on.  The kernels sum in different orders, so products
differ in their last bits; the closed loop (filter, pose fix, guidance) turns those bits into a different
flight.  Measured (nineteenth session): the landing references under ``scenarios/`` had been written on an Intel
AVX-512 machine; on an AMD EPYC, 30 of the 42 vision, fault and condition scenarios differed from them (every
one that navigates on vision; navigation error at 10 m height 0.0698 -> 0.0662 m in vision/offset, one camera
frame more or fewer in others), and all 42 matched again with ``OPENBLAS_CORETYPE=SkylakeX``.  No other library
mattered there: numpy's own SIMD, OpenCV's dispatch and Mesa's vector width made no difference.

:func:`pin_openblas_kernels` sets ``OPENBLAS_CORETYPE=Haswell`` (AVX2 and FMA: every x86-64 CPU since 2013-2015,
Intel and AMD) before numpy loads OpenBLAS, so every such machine runs the same kernels and the committed
references hold on each.  ``sim/__init__.py`` calls it, and ``aircraft``, ``guidance``,
``vision`` and ``tests/conftest.py`` import ``sim`` first thing; a program that imports numpy before any of them gets its machine's own kernels, and so
does one that sets ``OPENBLAS_CORETYPE`` itself (any value is left alone).  Not x86-64, or no AVX2 and FMA: nothing
is set, and the references may not be met bit for bit there (``autoland check`` says where they differ).
"""
from __future__ import annotations

import os
import platform
import sys

OPENBLAS_CORETYPE = "Haswell"      # the kernel set pinned (OpenBLAS's name for AVX2 + FMA)
NEEDED_CPU_FLAGS = ("avx2", "fma")  # /proc/cpuinfo flags those kernels execute


def _cpu_flags() -> set[str]:
    """The CPU's feature flags from /proc/cpuinfo (Linux), empty where it cannot be read."""
    try:
        with open("/proc/cpuinfo", encoding="ascii", errors="replace") as f:
            for line in f:
                if line.startswith("flags"):
                    return set(line.partition(":")[2].split())
    except OSError:
        pass
    return set()


def pin_openblas_kernels() -> str | None:
    """Set ``OPENBLAS_CORETYPE`` to :data:`OPENBLAS_CORETYPE` for this process (and the ones it starts) where it can
    still take effect; return the kernel set in force by the environment (None: OpenBLAS chooses).

    Does nothing where the variable is set already, where numpy is imported already (OpenBLAS has read it), on
    other machines than x86-64 and on CPUs without :data:`NEEDED_CPU_FLAGS`."""
    if "OPENBLAS_CORETYPE" in os.environ:
        return os.environ["OPENBLAS_CORETYPE"]
    if "numpy" in sys.modules or platform.machine().lower() not in ("x86_64", "amd64"):
        return None
    if not set(NEEDED_CPU_FLAGS) <= _cpu_flags():
        return None
    os.environ["OPENBLAS_CORETYPE"] = OPENBLAS_CORETYPE
    return OPENBLAS_CORETYPE
